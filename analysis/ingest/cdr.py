"""Decode ROS 2 CDR payloads into columns, many messages per call.

Two paths, chosen per message type (:func:`make_decoder`):

- **Fixed layout** (:class:`FixedDecoder`): a type with no strings and no sequences has the
  same byte layout in every message. CDR aligns each primitive to its size, *relative to the
  byte after the 4-byte encapsulation header*, so the layout is computed once (nested types
  and fixed arrays of them included) as a numpy structured dtype, little or big endian. The
  payloads of all messages of a channel in a chunk are then viewed at once: directly with a
  strided view when they are equally spaced in the chunk (one channel per chunk), otherwise
  gathered as an ``(n, size)`` uint8 block with one fancy index and ``.view()``-ed.
- **General** (:class:`GeneralDecoder`): the definition is compiled once into Python source
  (``struct`` formats merged across runs of primitives whose alignment is known statically,
  appends pre-bound, a loop over the batch inside the generated function) and ``exec``-ed.

Both produce the same keys and shapes: nested names joined with ``.``; fixed arrays and
fixed arrays of messages (``arr.field``) as ``(n, k, ...)``; sequences as 2-D when every message
has the same length, else an object array of 1-D arrays; strings as object arrays of ``str``.
Empty sequences are not aligned (as Fast-CDR, rosbags and mcap-ros2-support do).
"""
from __future__ import annotations

import re
import struct
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from analysis.ingest.errors import IngestError
from analysis.ingest.ros2msg import PRIMITIVES, STRINGS, MsgDef, SchemaError, is_fixed

_STRUCT_CH = {"u1": "B", "i1": "b", "i2": "h", "u2": "H", "i4": "i", "u4": "I", "i8": "q", "u8": "Q", "f4": "f", "f8": "d"}


class CdrError(IngestError):
    """A payload does not match its definition (wrong encapsulation, runs past its end)."""


def _np_dtype(prim: str) -> np.dtype:
    return np.dtype(bool) if prim == "bool" else np.dtype(PRIMITIVES[prim][0])


# ---------------------------------------------------------------------------- leaves

@dataclass
class Leaf:
    """One output column: its key, element dtype and per-row shape when fixed."""

    key: str
    dtype: np.dtype
    shape: tuple[int, ...] = ()


def _check_depth(depth: int, typ: str) -> None:
    if depth > 32:
        raise SchemaError(f"type {typ} nests more than 32 levels (recursive?)")


# ---------------------------------------------------------------------------- fixed path

@dataclass
class FixedLayout:
    size: int
    names: list[str] = field(default_factory=list)
    formats: list[tuple[str, int | None]] = field(default_factory=list)  # (code, array n)
    offsets: list[int] = field(default_factory=list)
    # key -> (internal field names in row-major order of the outer array dims, outer dims)
    groups: dict[str, tuple[list[str], tuple[int, ...]]] = field(default_factory=dict)
    leaves: dict[str, Leaf] = field(default_factory=dict)

    def dtype(self, order: str) -> np.dtype:
        """The structured dtype of one payload (after the header) in byte ``order``."""
        return np.dtype({
            "names": self.names,
            "formats": [order + c if n is None else (order + c, (n,)) for c, n in self.formats],
            # rounded up to 8 so that rows of an (n, itemsize) block keep every field aligned
            "offsets": self.offsets, "itemsize": max(self.size + (-self.size % 8), 8),
        })


def fixed_layout(defs: dict[str, MsgDef], typ: str) -> FixedLayout:
    """Byte layout of a fixed-size type (offsets relative to the byte after the header)."""
    lay = FixedLayout(0)

    def walk(t: str, off: int, prefix: str, outer: tuple[int, ...], depth: int) -> int:
        _check_depth(depth, t)
        for f in defs[t].fields:
            key = prefix + f.name
            if f.is_primitive:
                code, size = PRIMITIVES[f.type]
                off += -off % size
                name = f"f{len(lay.names)}"
                lay.names.append(name)
                lay.formats.append((code, f.array))
                lay.offsets.append(off)
                off += size * (f.array or 1)
                names, _ = lay.groups.setdefault(key, ([], outer))
                names.append(name)
                own = (f.array,) if f.array is not None else ()
                lay.leaves.setdefault(key, Leaf(key, _np_dtype(f.type), outer + own))
            elif f.array is None:
                off = walk(f.type, off, key + ".", outer, depth + 1)
            else:
                for _ in range(f.array):
                    off = walk(f.type, off, key + ".", outer + (f.array,), depth + 1)
        return off

    lay.size = walk(typ, 0, "", (), 0)
    return lay


class FixedDecoder:
    """All messages of a fixed-size type decoded with one structured-dtype view per batch."""

    fast = True

    def __init__(self, defs: dict[str, MsgDef], typ: str) -> None:
        self.layout = fixed_layout(defs, typ)
        self.leaves = list(self.layout.leaves.values())
        self._dtypes = {"<": self.layout.dtype("<"), ">": self.layout.dtype(">")}

    def alloc(self, n: int, keys: list[str]) -> dict[str, np.ndarray]:
        return {k: np.empty((n,) + self.layout.leaves[k].shape, self.layout.leaves[k].dtype) for k in keys}

    def fill(self, out: dict[str, np.ndarray], row0: int, buf: bytes, starts: np.ndarray,
             lens: np.ndarray, little: bool) -> None:
        """Decode the payloads at ``starts`` (past the 4-byte header) into rows ``row0...``."""
        n = len(starts)
        if n == 0:
            return
        size = self.layout.size
        if (lens < size).any():
            bad = int(np.flatnonzero(lens < size)[0])
            raise CdrError(f"a message is {int(lens[bad])} bytes, its fixed-size type needs {size}")
        dt = self._dtypes["<" if little else ">"]
        if not size:
            return
        # Copy the payloads into one aligned (n, size) block first: field views of the raw
        # chunk are unaligned (payloads start 35 bytes into each record) and numpy's
        # unaligned strided copies are several times slower than this one extra pass.
        arr = np.frombuffer(buf, np.uint8)
        stride = int(starts[1] - starts[0]) if n > 1 else size
        if n > 1 and stride >= size and (np.diff(starts) == stride).all():
            src = np.lib.stride_tricks.as_strided(arr[int(starts[0]):], shape=(n, size), strides=(stride, 1), writeable=False)
        else:
            # interleaved channels: row-level fancy index of a zero-copy sliding window, one
            # memcpy of `size` bytes per message (~50x faster than an element-level index)
            win = np.lib.stride_tricks.as_strided(arr, shape=(len(arr) - size + 1, size), strides=(1, 1), writeable=False)
            src = win[starts]
        if dt.itemsize == size:
            block = np.ascontiguousarray(src)
        else:
            block = np.empty((n, dt.itemsize), np.uint8)
            block[:, :size] = src
        rec = block.view(dt)[:, 0]
        rows = slice(row0, row0 + n)
        for key, dst in out.items():
            names, outer = self.layout.groups[key]
            if not outer:
                dst[rows] = rec[names[0]]
            else:
                view = dst[rows].reshape((n, len(names)) + dst.shape[1 + len(outer):])
                for j, nm in enumerate(names):
                    view[:, j] = rec[nm]


# ---------------------------------------------------------------------------- general path

class _Gen:
    """Source generator for one (type, byte order)."""

    def __init__(self, defs: dict[str, MsgDef], order: str) -> None:
        self.defs = defs
        self.order = order
        self.consts: dict[str, Any] = {"np": np, "_unpack": struct.unpack_from}
        self.funcs: dict[str, str] = {}
        self.sources: list[str] = []
        self.n_struct = 0

    def struct_const(self, fmt: str) -> str:
        name = f"S{self.n_struct}"
        self.n_struct += 1
        self.consts[name] = struct.Struct(self.order + fmt).unpack_from
        return name

    def leaves_of(self, typ: str, prefix: str, depth: int = 0) -> list[tuple[Leaf, str]]:
        """(leaf, kind) in decode order; kind says how rows are built at the end."""
        _check_depth(depth, typ)
        out: list[tuple[Leaf, str]] = []
        for f in self.defs[typ].fields:
            key = prefix + f.name
            if f.is_primitive or f.type in STRINGS:
                dt = np.dtype(object) if f.type in STRINGS else _np_dtype(f.type)
                shape = (f.array,) if (f.array is not None and f.array >= 0) else ()
                kind = "scalar" if f.array is None else ("fixed" if f.array >= 0 and f.type not in STRINGS else "list")
                if f.is_sequence:
                    kind = "strseq" if f.type in STRINGS else "seq"
                out.append((Leaf(key, dt, shape), kind))
            elif f.array is None:
                out.extend(self.leaves_of(f.type, key + ".", depth + 1))
            else:
                shape = (f.array,) if f.array >= 0 else ()
                for leaf, _ in self.leaves_of(f.type, key + ".", depth + 1):
                    out.append((Leaf(leaf.key, leaf.dtype, shape + leaf.shape if shape else ()), "list"))
        return out

    def body(self, typ: str, lines: list[str], ind: str, leaf_i: list[int], align: list[int], depth: int = 0,
             pending: tuple[list, list] | None = None) -> None:
        """Emit code decoding one ``typ`` at ``p``, appending to ``a<i>``; ``align`` = [m, r].

        ``align`` is what is known statically of ``(p - base) % m`` (``m`` = 1: nothing), so
        padding is folded into merged ``struct`` formats where it is known and computed at
        run time where it is not (after strings and sequences).
        """
        _check_depth(depth, typ)
        own = pending is None  # nested messages share the caller's pending struct format
        fmt: list[str]
        pend: list[tuple[int | str, int | None]]  # (leaf index or variable name, array n)
        fmt, pend = ([], []) if pending is None else pending

        def flush() -> None:
            if not fmt:
                return
            fs = "".join(fmt)
            size = struct.calcsize("<" + fs)
            if not pend:
                lines.append(f"{ind}p += {size}")
                fmt.clear()
                return
            sname = self.struct_const(fs)
            lines.append(f"{ind}v = {sname}(buf, p); p += {size}")
            i = 0
            for target, n in pend:
                if isinstance(target, str):
                    lines.append(f"{ind}{target} = v[{i}]")
                    i += 1
                elif n is None:
                    lines.append(f"{ind}a{target}(v[{i}])")
                    i += 1
                else:
                    lines.append(f"{ind}a{target}(v[{i}:{i + n}])")
                    i += n
            pend.clear()
            fmt.clear()

        def align_to(size: int) -> None:
            m, r = align
            if size <= m:
                pad = -r % size
                if pad:
                    fmt.append(f"{pad}x")
                align[1] = (r + pad) % m
            else:
                flush()
                if size > 1:
                    lines.append(f"{ind}p += -(p - base) & {size - 1}")
                align[0], align[1] = size, 0

        def consumed(nbytes: int) -> None:
            align[1] = (align[1] + nbytes) % align[0]

        def unknown() -> None:
            align[0], align[1] = 1, 0

        def read_u32(var: str) -> None:
            align_to(4)
            fmt.append("I")
            pend.append((var, None))
            consumed(4)
            flush()

        for f in self.defs[typ].fields:
            if f.is_primitive and (f.array is None or f.array >= 0):
                code, size = PRIMITIVES[f.type]
                align_to(size)
                li = leaf_i[0]
                leaf_i[0] += 1
                n = f.array
                fmt.append(_STRUCT_CH[code] if n is None else f"{n}{_STRUCT_CH[code]}")
                pend.append((li, n))
                consumed(size * (n or 1))
            elif f.is_primitive:  # sequence of primitives
                code, size = PRIMITIVES[f.type]
                read_u32("n")
                li = leaf_i[0]
                leaf_i[0] += 1
                if size == 1:
                    lines.append(f"{ind}a{li}(buf[p:p + n]); p += n")
                elif self.order == "<":  # raw bytes now, one numpy conversion per column at the end
                    lines.append(f"{ind}if n: p += -(p - base) & {size - 1}")
                    lines.append(f"{ind}a{li}(buf[p:p + n * {size}]); p += n * {size}")
                else:
                    dname = f"D{li}_{depth}_{len(self.consts)}"
                    self.consts[dname] = np.dtype(self.order + code)
                    lines.append(f"{ind}if n: p += -(p - base) & {size - 1}")
                    lines.append(f"{ind}a{li}(np.frombuffer(buf, {dname}, n, p).copy()); p += n * {size}")
                unknown()
            elif f.type in STRINGS:
                if f.type == "wstring":
                    raise SchemaError(f"field {typ}.{f.name}: wstring is not supported")
                li = leaf_i[0]
                leaf_i[0] += 1
                if f.array is None:
                    read_u32("n")
                    lines.append(f"{ind}a{li}(buf[p:p + n - 1].decode('utf-8', 'replace') if n else ''); p += n")
                else:
                    if f.array >= 0:
                        flush()
                        lines.append(f"{ind}k = {f.array}")
                    else:
                        read_u32("k")
                    lines.append(f"{ind}t = []")
                    lines.append(f"{ind}for _ in range(k):")
                    lines.append(f"{ind}    p += -(p - base) & 3; n = U32(buf, p)[0]; p += 4")
                    lines.append(f"{ind}    t.append(buf[p:p + n - 1].decode('utf-8', 'replace') if n else ''); p += n")
                    lines.append(f"{ind}a{li}(t)")
                unknown()
            elif f.array is None:  # nested message: inline
                self.body(f.type, lines, ind, leaf_i, align, depth + 1, (fmt, pend))
            else:  # array or sequence of messages: a per-element function, rows are lists
                fname = self.element_func(f.type, depth + 1)
                sub = self.leaves_of(f.type, "", depth + 1)
                if f.array >= 0:
                    flush()
                    lines.append(f"{ind}k = {f.array}")
                else:
                    read_u32("k")
                lis = list(range(leaf_i[0], leaf_i[0] + len(sub)))
                leaf_i[0] += len(sub)
                lines.append(f"{ind}T = [[] for _ in range({len(sub)})]")
                lines.append(f"{ind}for _ in range(k): p = {fname}(buf, base, p, T)")
                for j, li in enumerate(lis):
                    lines.append(f"{ind}a{li}(T[{j}])")
                unknown()
        if own:
            flush()

    def element_func(self, typ: str, depth: int) -> str:
        if typ in self.funcs:
            return self.funcs[typ]
        name = "e_" + typ.replace("/", "_")
        self.funcs[typ] = name
        sub = self.leaves_of(typ, "", depth)
        lines = [f"def {name}(buf, base, p, L):"]
        for i in range(len(sub)):
            lines.append(f"    a{i} = L[{i}].append")
        self.body(typ, lines, "    ", [0], [1, 0], depth)
        lines.append("    return p")
        self.sources.append("\n".join(_bind_locals(lines)))
        return name

    def batch(self, typ: str) -> Any:
        leaves = self.leaves_of(typ, "")
        lines = ["def decode_batch(buf, starts, L):"]
        for i in range(len(leaves)):
            lines.append(f"    a{i} = L[{i}].append")
        lines.append("    for base in starts:")
        lines.append("        p = base")
        self.body(typ, lines, "        ", [0], [8, 0])
        self.consts["U32"] = struct.Struct(self.order + "I").unpack_from
        src = "\n\n".join(self.sources + ["\n".join(_bind_locals(lines))])
        ns = dict(self.consts)
        exec(compile(src, f"<cdr decoder {typ} {self.order}>", "exec"), ns)  # noqa: S102 - our own generated code
        return ns["decode_batch"], src


_GLOBAL_NAME = re.compile(r"\b(S\d+|D\w+|U32|np|e_\w+)\b")


def _bind_locals(lines: list[str]) -> list[str]:
    """Turn the constants a generated function uses into keyword defaults (fast local lookups)."""
    used = sorted({m for line in lines[1:] for m in _GLOBAL_NAME.findall(line) if not line.lstrip().startswith("def ")})
    if not used:
        return lines
    head = lines[0].rstrip(":").rstrip(")")
    return [f"{head}, *, {', '.join(f'{u}={u}' for u in used)}):", *lines[1:]]


def _to_array(v: Any, dtype: np.dtype) -> Any:
    if isinstance(v, np.ndarray):
        return v.astype(bool) if dtype == bool else v
    if isinstance(v, (bytes, bytearray)):
        if dtype == bool:
            return np.frombuffer(v, np.uint8).astype(bool)
        return np.frombuffer(v, dtype.newbyteorder("<")).astype(dtype)
    if isinstance(v, (list, tuple)):
        if v and isinstance(v[0], (list, tuple, np.ndarray, bytes)):
            rows = [_to_array(x, dtype) for x in v]
            return stack_rows(rows, dtype)
        return np.array(v, dtype=dtype) if dtype != object else obj_array(v)
    return v


def obj_array(v: list) -> np.ndarray:
    """A 1-D object array holding the items of ``v`` as they are (never broadcast into 2-D)."""
    a = np.empty(len(v), dtype=object)
    for i, x in enumerate(v):
        a[i] = x
    return a


def stack_rows(rows: list, dtype: np.dtype) -> np.ndarray:
    """2-D (or more) when every row has one shape, else a 1-D object array of rows."""
    if rows and all(isinstance(r, np.ndarray) for r in rows):
        shp = rows[0].shape
        if all(r.shape == shp for r in rows):
            if dtype == object:
                out = np.empty((len(rows),) + shp, dtype=object)
                for i, r in enumerate(rows):
                    out[i] = r
                return out
            return np.stack(rows)
    return obj_array(rows)


def _join_sequences(values: list[bytes], dtype: np.dtype) -> np.ndarray:
    """One column from the raw little-endian bytes of each row's primitive sequence."""
    wire = np.dtype(np.uint8) if dtype == bool else dtype.newbyteorder("<")
    flat = np.frombuffer(b"".join(values), wire).astype(dtype)
    lens = np.fromiter(map(len, values), np.int64, len(values)) // wire.itemsize
    if (lens == lens[0]).all():
        return flat.reshape(len(values), int(lens[0]))
    ends = np.cumsum(lens).tolist()
    out = np.empty(len(values), dtype=object)
    lo = 0
    for i, hi in enumerate(ends):  # views of one array: much cheaper than np.split
        out[i] = flat[lo:hi]
        lo = hi
    return out


def finish_column(values: list, leaf: Leaf, kind: str) -> np.ndarray:
    """Turn the per-row values the generated code appended into one column array."""
    if kind == "scalar":
        if leaf.dtype == object:
            return obj_array(values)
        return np.array(values, dtype=leaf.dtype)
    if kind == "fixed":
        return np.array(values, dtype=leaf.dtype).reshape((len(values),) + leaf.shape)
    if kind == "seq" and values and all(type(v) is bytes for v in values):
        return _join_sequences(values, leaf.dtype)
    if kind == "strseq" and values:
        n0 = len(values[0])
        if all(len(v) == n0 for v in values):
            out = np.empty((len(values), n0), dtype=object)
            for i, v in enumerate(values):
                out[i, :] = v
            return out
        out = np.empty(len(values), dtype=object)
        for i, v in enumerate(values):
            row = np.empty(len(v), dtype=object)
            row[:] = v  # a list of str: element-wise, never broadcast
            out[i] = row
        return out
    rows = [_to_array(v, leaf.dtype) for v in values]
    if not rows:
        return np.empty((0,) + leaf.shape, dtype=leaf.dtype)
    return stack_rows(rows, leaf.dtype)


class GeneralDecoder:
    """Any ROS 2 type, through a decoder compiled from its definition."""

    fast = False

    def __init__(self, defs: dict[str, MsgDef], typ: str) -> None:
        self.defs, self.typ = defs, typ
        gen = _Gen(defs, "<")
        self._kinds = gen.leaves_of(typ, "")
        self.leaves = [leaf for leaf, _ in self._kinds]
        self._fns: dict[str, Any] = {}
        self._fns["<"], self.source = gen.batch(typ)

    def _fn(self, little: bool) -> Any:
        order = "<" if little else ">"
        if order not in self._fns:
            self._fns[order] = _Gen(self.defs, order).batch(self.typ)[0]
        return self._fns[order]

    def start(self) -> list[list]:
        return [[] for _ in self._kinds]

    def feed(self, lists: list[list], buf: bytes, starts: np.ndarray, little: bool) -> None:
        try:
            self._fn(little)(buf, starts.tolist(), lists)
        except (struct.error, IndexError, ValueError) as err:
            raise CdrError(f"a payload does not match the {self.typ} definition ({err})") from err

    def finish(self, lists: list[list], keys: list[str] | None = None) -> dict[str, np.ndarray]:
        want = set(keys) if keys is not None else None
        return {
            leaf.key: finish_column(vals, leaf, kind)
            for (leaf, kind), vals in zip(self._kinds, lists)
            if want is None or leaf.key in want
        }


def make_decoder(defs: dict[str, MsgDef], typ: str) -> FixedDecoder | GeneralDecoder:
    """The fastest decoder that handles ``typ``: fixed layout when it has one."""
    return FixedDecoder(defs, typ) if is_fixed(defs, typ) else GeneralDecoder(defs, typ)
