"""On-disk Parquet cache of decoded columns, keyed by what the log contains.

Key of one entry: sha256 of (the log's full sha256, :data:`DECODER_VERSION`, topic, the
fields asked for). The log's sha256 is its real content hash, computed from every byte (or
given by a caller that has just computed it, ``open_log(..., sha256=...)``): no quick key of
size, mtime or edge bytes stands in for it, so an edit that keeps a file's size and mtime
still reaches new entries.

The cache lives where the caller says (its project's cache folder); the ingest never picks
a folder of its own.

Entries are written atomically (:func:`analysis.fsutil.atomic_write_bytes`); an entry that
does not read back (half-written by something else, corrupted, another key in its metadata)
is ignored, counted in ``stats["corrupt"]`` and rebuilt by the caller.
"""
from __future__ import annotations

import hashlib
import io
import os
from pathlib import Path
from typing import Any

import numpy as np
import orjson

from analysis.fsutil import atomic_write_bytes
from analysis.ingest.errors import IngestError
from analysis.provenance import sha256_file

#: bump when decoded values could change for the same bytes
DECODER_VERSION = "ingest-3"  # 3: schemaless JSON entries hold every field (their key said so; 2 stored the fields asked)
_META = b"breve_ingest"


class CacheError(IngestError):
    """Raised internally when columns cannot be represented in Parquet (the entry is skipped)."""


class ColumnCache:
    """Parquet entries under ``root``; ``stats`` counts hits, misses, writes, corrupt, skipped."""

    def __init__(self, root: str | os.PathLike) -> None:
        self.root = Path(root)
        self.stats = {"hits": 0, "misses": 0, "writes": 0, "corrupt": 0, "skipped": 0}

    @staticmethod
    def content_sha256(path: str | os.PathLike[str]) -> str:
        """The full sha256 of ``path``, computed from its bytes every time.

        Kept for callers of the earlier fast-key lookup; it is now
        :func:`analysis.provenance.sha256_file` (no quick key stands in for the content).
        """
        return sha256_file(path)

    @staticmethod
    def entry_key(sha: str, topic: str, fields: list[str] | None) -> str:
        blob = orjson.dumps([sha, DECODER_VERSION, topic, fields])
        return hashlib.sha256(blob).hexdigest()

    def _path(self, key: str) -> Path:
        return self.root / "columns" / key[:2] / f"{key}.parquet"

    def get(self, key: str) -> tuple[dict[str, np.ndarray], list[dict[str, Any]]] | None:
        """(columns, damage records) of a stored entry, or None (miss or unreadable entry)."""
        p = self._path(key)
        if not p.exists():
            self.stats["misses"] += 1
            return None
        try:
            import pyarrow.parquet as pq

            table = pq.read_table(p)
            meta = orjson.loads(table.schema.metadata[_META])
            if meta["key"] != key:
                raise ValueError("entry holds another key")
            cols = {c["name"]: _from_arrow(table.column(i).combine_chunks(), c) for i, c in enumerate(meta["columns"])}
            if any(len(v) != meta["rows"] for v in cols.values()):
                raise ValueError("row count mismatch")
        except Exception:  # any unreadable entry is treated as absent and rebuilt
            self.stats["corrupt"] += 1
            self.stats["misses"] += 1
            return None
        self.stats["hits"] += 1
        return cols, meta.get("damage", [])

    def put(self, key: str, cols: dict[str, np.ndarray], damage: list[dict[str, Any]]) -> bool:
        """Store an entry atomically; False when the columns cannot be represented."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        try:
            arrays, metas = [], []
            for name, arr in cols.items():
                a, m = _to_arrow(arr)
                m["name"] = name
                arrays.append(a)
                metas.append(m)
        except (CacheError, pa.ArrowException, TypeError, ValueError):
            self.stats["skipped"] += 1
            return False
        rows = len(next(iter(cols.values()))) if cols else 0
        meta = {"key": key, "version": DECODER_VERSION, "rows": rows, "columns": metas, "damage": damage}
        table = pa.table(arrays, names=[f"c{i}" for i in range(len(arrays))]).replace_schema_metadata({_META: orjson.dumps(meta)})
        bio = io.BytesIO()
        pq.write_table(table, bio, compression="zstd")
        try:
            atomic_write_bytes(self._path(key), bio.getvalue())
        except IngestError:
            return False
        except Exception:
            return False
        self.stats["writes"] += 1
        return True


def _to_arrow(arr: np.ndarray) -> tuple[Any, dict[str, Any]]:
    import pyarrow as pa

    if arr.dtype != object:
        flat = np.ascontiguousarray(arr).reshape(len(arr), -1) if arr.ndim > 1 else arr
        if arr.ndim == 1:
            return pa.array(arr), {"kind": "plain", "dtype": arr.dtype.str}
        width = flat.shape[1]
        return (pa.FixedSizeListArray.from_arrays(pa.array(flat.reshape(-1)), width),
                {"kind": "fixed", "dtype": arr.dtype.str, "shape": list(arr.shape[1:])})
    items = arr.reshape(-1).tolist()
    if all(isinstance(x, str) for x in items):
        values = pa.array(items, pa.string())
        if arr.ndim == 1:
            return values, {"kind": "str"}
        width = int(np.prod(arr.shape[1:]))
        return pa.FixedSizeListArray.from_arrays(values, width), {"kind": "strfixed", "shape": list(arr.shape[1:])}
    if arr.ndim == 1 and all(isinstance(x, np.ndarray) and x.ndim == 1 and x.dtype != object for x in items):
        dts = {x.dtype.str for x in items}
        if len(dts) <= 1:
            dt = dts.pop() if dts else "<f8"
            offsets = np.zeros(len(items) + 1, np.int64)
            offsets[1:] = np.cumsum([len(x) for x in items])
            values = np.concatenate(items) if items else np.zeros(0, dt)
            return (pa.LargeListArray.from_arrays(pa.array(offsets), pa.array(values.astype(dt))),
                    {"kind": "ragged", "dtype": dt})
    if arr.ndim == 1 and all(isinstance(x, np.ndarray) and x.ndim == 1 and x.dtype == object
                             and all(isinstance(y, str) for y in x) for x in items):
        offsets = np.zeros(len(items) + 1, np.int64)
        offsets[1:] = np.cumsum([len(x) for x in items])
        values = pa.array([y for x in items for y in x], pa.string())
        return pa.LargeListArray.from_arrays(pa.array(offsets), values), {"kind": "raggedstr"}
    raise CacheError("column of nested objects")


def _from_arrow(col: Any, meta: dict[str, Any]) -> np.ndarray:
    kind = meta["kind"]
    if kind == "plain":
        return col.to_numpy(zero_copy_only=False).astype(np.dtype(meta["dtype"]), copy=False)
    if kind == "fixed":
        vals = col.flatten().to_numpy(zero_copy_only=False).astype(np.dtype(meta["dtype"]), copy=False)
        return vals.reshape((len(col), *meta["shape"]))
    if kind == "str":
        out = np.empty(len(col), dtype=object)
        out[:] = col.to_pylist()
        return out
    if kind == "strfixed":
        vals = col.flatten().to_pylist()
        out = np.empty(len(vals), dtype=object)
        out[:] = vals
        return out.reshape((len(col), *meta["shape"]))
    if kind == "ragged":
        offs = col.offsets.to_numpy()
        vals = col.values.to_numpy(zero_copy_only=False).astype(np.dtype(meta["dtype"]), copy=False)
        out = np.empty(len(col), dtype=object)
        for i in range(len(col)):
            out[i] = vals[offs[i]:offs[i + 1]].copy()
        return out
    if kind == "raggedstr":
        offs = col.offsets.to_numpy()
        vals = col.values.to_pylist()
        out = np.empty(len(col), dtype=object)
        for i in range(len(col)):
            row = np.empty(int(offs[i + 1] - offs[i]), dtype=object)
            row[:] = vals[offs[i]:offs[i + 1]]
            out[i] = row
        return out
    raise ValueError(f"unknown column kind {kind}")
