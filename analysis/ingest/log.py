"""The :class:`Log`: one MCAP file as channels, metadata, attachments, damage and columns.

``open_log(path)`` scans the file's structure (:mod:`analysis.ingest.scanner`), so opening
is cheap: nothing is decompressed when the summary is intact. ``arrays(topic)`` then reads
only the chunks holding that topic, one at a time, and decodes its messages with the
channel's decoder (:mod:`analysis.ingest.decoders`), through the Parquet cache
(:mod:`analysis.ingest.cache`) unless ``cache_dir=False``. ``read(topics)`` does the same for
several topics in one pass over the chunks (each chunk decompressed once), which is what a
caller wanting most of a log should use.

Damage found at open (truncation, a bad summary, unparsable records) is in ``log.damage`` and
announced by one :class:`~analysis.ingest.errors.DamageWarning`. A chunk whose content is bad
(CRC, decompression, inner records) is found when it is first read; it is then added to
``log.damage`` and announced by one more warning for that read. :meth:`Log.check` reads
every chunk, so after it ``log.damage`` is complete.
"""
from __future__ import annotations

import difflib
import functools
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from analysis.ingest import scanner as sc
from analysis.ingest.cache import ColumnCache
from analysis.ingest.decoders import ChannelDecoder, decoder_for
from analysis.ingest.errors import DamageWarning, IngestError
from analysis.ingest.scanner import Damage
from analysis.provenance import REPO_ROOT, sha256_file


class LogError(IngestError):
    """A topic or field that the log does not have, or a channel that cannot be decoded."""


@dataclass(frozen=True)
class ChannelInfo:
    """One channel as the log holds it (``count``: messages in readable chunks)."""

    id: int
    topic: str
    schema_name: str
    schema_encoding: str
    message_encoding: str
    count: int
    rate_hz: float | None
    first_ns: int | None
    last_ns: int | None


@dataclass(frozen=True)
class Attachment:
    name: str
    media_type: str
    log_time_ns: int
    data: bytes


def _rate(times: np.ndarray) -> float | None:
    if len(times) < 2 or times[-1] <= times[0]:
        return None
    return float((len(times) - 1) / ((int(times.max()) - int(times.min())) * 1e-9))


class Log:
    """An opened MCAP log. See :func:`open_log`."""

    def __init__(self, path: str | os.PathLike, cache_dir: str | os.PathLike | bool | None = None,
                 cache_fixed: bool = False) -> None:
        self.path = Path(path)
        self._cache_fixed = cache_fixed
        self._scan = sc.scan(self.path)
        if cache_dir is None or cache_dir is True:
            cache_dir = REPO_ROOT / "logs" / ".cache"
        self._cache = ColumnCache(cache_dir) if cache_dir is not False else None
        self._decoders: dict[int, ChannelDecoder | LogError] = {}
        self._times: dict[int, np.ndarray] = {}
        self._order: dict[int, tuple[int, int]] = {}
        self.damage: list[Damage] = list(self._scan.damage)
        self._bad_chunks: set[int] = set()
        self._bypassed = 0
        self._build_channels()
        self._check_counts()
        if self.damage:
            self._warn(self.damage)

    # ------------------------------------------------------------------ structure
    def _build_channels(self) -> None:
        per: dict[int, list[np.ndarray]] = {}
        for ref in self._scan.chunks:
            for ch, (_, t) in (ref.index or {}).items():
                per.setdefault(ch, []).append(t)
        infos = []
        for cid, ch in sorted(self._scan.channels.items()):
            raw = np.concatenate(per[cid]) if cid in per else np.zeros(0, np.int64)
            t = np.sort(raw)
            self._times[cid] = t
            self._order[cid] = (int(np.count_nonzero(raw[1:] < raw[:-1])), int(np.count_nonzero(t[1:] == t[:-1])))
            schema = self._scan.schemas.get(ch.schema_id)
            infos.append(ChannelInfo(
                cid, ch.topic, schema.name if schema else "", schema.encoding if schema else "",
                ch.message_encoding, int(len(t)), _rate(t),
                int(t[0]) if len(t) else None, int(t[-1]) if len(t) else None,
            ))
        self.channels: list[ChannelInfo] = infos

    def _check_counts(self) -> None:
        stated = self._scan.stated_counts
        if not stated:
            return
        for info in self.channels:
            want = stated.get(info.id, 0)
            if want != info.count:
                self.damage.append(Damage(
                    "count", 0, f"{info.topic}: the statistics state {want} messages, {info.count} are indexed",
                    (info.topic,), count=max(want - info.count, 0),
                ))

    def _warn(self, items: list[Damage]) -> None:
        lost = sum(d.count or 0 for d in items)
        first = items[0].detail
        more = f" (+{len(items) - 1} more problems)" if len(items) > 1 else ""
        counted = f"; {lost} messages known lost" if lost and len(items) > 1 else ""
        warnings.warn(f"{self.path}: damaged log: {first}{more}{counted}; see Log.damage", DamageWarning, stacklevel=3)

    @property
    def metadata(self) -> dict[str, dict[str, str]]:
        return {k: dict(v) for k, v in self._scan.metadata.items()}

    @property
    def attachments(self) -> list[Attachment]:
        return [Attachment(a.name, a.media_type, a.log_time, a.data) for a in self._scan.attachments]

    @property
    def topics(self) -> list[str]:
        return [c.topic for c in self.channels]

    @property
    def cache_stats(self) -> dict[str, int]:
        """Cache hits, misses, writes, corrupt entries rebuilt, columns not cacheable."""
        stats = dict(self._cache.stats) if self._cache else {"hits": 0, "misses": 0, "writes": 0, "corrupt": 0, "skipped": 0}
        stats["bypassed"] = self._bypassed
        return stats

    @functools.cached_property
    def sha256(self) -> str:
        """Full sha256 of the file (computed once; through the cache's fast-key map if cached)."""
        return self._cache.content_sha256(self.path) if self._cache else sha256_file(self.path)

    def __repr__(self) -> str:
        return f"Log({str(self.path)!r}, {len(self.channels)} channels, {len(self.damage)} damage)"

    def __enter__(self) -> Log:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    # ------------------------------------------------------------------ lookup
    def channel(self, topic: str) -> ChannelInfo:
        """The channel of ``topic``; raises :class:`LogError` naming the nearest topics."""
        for c in self.channels:
            if c.topic == topic:
                return c
        near = difflib.get_close_matches(topic, self.topics, n=3, cutoff=0.4)
        hint = f"; nearest: {', '.join(near)}" if near else f"; topics: {', '.join(self.topics) or 'none'}"
        raise LogError(f"{self.path}: no topic {topic!r}{hint}")

    def channel_ids(self, topic: str) -> list[int]:
        """Every channel id of ``topic`` (a recorder may open several with one schema).

        Raises:
            LogError: unknown topic, or its channels disagree on schema or encoding.
        """
        first = self.channel(topic)
        ids = [c.id for c in self.channels if c.topic == topic]
        for c in self.channels:
            if c.topic == topic and (c.schema_name, c.message_encoding) != (first.schema_name, first.message_encoding):
                raise LogError(
                    f"{self.path}: topic {topic} has channels of different types "
                    f"({first.schema_name}/{first.message_encoding} and {c.schema_name}/{c.message_encoding})"
                )
        return ids

    def log_times(self, topic: str) -> np.ndarray:
        """Sorted log times (ns) of every indexed message of ``topic`` (no decoding)."""
        ids = self.channel_ids(topic)
        return self._times[ids[0]] if len(ids) == 1 else np.sort(np.concatenate([self._times[i] for i in ids]))

    def time_order(self, topic: str) -> tuple[int, int]:
        """How far ``topic``'s indexed messages are from one message per log time, in order.

        Returns:
            ``(backwards, repeated)``: messages logged earlier than the message before them on
            their channel (in file order), and messages whose log time another message of the
            same channel already has. ``(0, 0)`` for a recorder's normal output; columns
            (:meth:`arrays`) are sorted by log time either way.

        Raises:
            LogError: unknown topic (as :meth:`channel_ids`).
        """
        pairs = [self._order.get(i, (0, 0)) for i in self.channel_ids(topic)]
        return sum(b for b, _ in pairs), sum(r for _, r in pairs)

    def decoder(self, topic: str) -> ChannelDecoder:
        """The channel's decoder; raises :class:`LogError` when it has none."""
        info = self.channel(topic)
        dec = self._decoders.get(info.id)
        if dec is None:
            where = f"{self.path}: channel {topic}"
            schema = self._scan.schemas.get(self._scan.channels[info.id].schema_id)
            try:
                dec = decoder_for(info.message_encoding, schema, where)
            except IngestError as err:
                dec = LogError(str(err))
            self._decoders[info.id] = dec
        if isinstance(dec, LogError):
            raise dec
        return dec

    def fields(self, topic: str) -> list[str]:
        """Leaf field names of ``topic`` (from its schema; from its data for schemaless JSON)."""
        dec = self.decoder(topic)
        if dec.leaf_keys is None:
            return [k for k in self._decode(topic, None) if k != "log_time_ns"]
        return list(dec.leaf_keys)

    def _select(self, topic: str, known: list[str], fields: list[str] | str | None) -> list[str] | None:
        if fields is None:
            return None
        if isinstance(fields, str):
            fields = [fields]
        out: list[str] = []
        for f in fields:
            hits = [k for k in known if k == f or k.startswith(f + ".")]
            if not hits:
                prefixes = {k.rsplit(".", i)[0] for k in known for i in range(1, k.count(".") + 1)}
                near = difflib.get_close_matches(f, sorted(set(known) | prefixes), n=3, cutoff=0.5)
                hint = f"; nearest: {', '.join(near)}" if near else f"; fields: {', '.join(known[:12])}"
                raise LogError(f"{self.path}: topic {topic}: no field {f!r}{hint}")
            out.extend(h for h in hits if h not in out)
        return out

    # ------------------------------------------------------------------ decoding
    def _locate(self, fh: Any, ref: sc.ChunkRef, cids: list[int], found: list[Damage]) -> dict | None:
        """Read one chunk and find the messages of ``cids`` in it: {cid: located, -1: buffer}.

        A bad chunk (CRC, decompression) is damage and None. A wrong message index (it has no
        CRC) over an intact chunk is repaired by parsing the chunk's records instead.
        """
        try:
            buf = sc.read_chunk(fh, ref)
        except sc.ChunkError as err:
            self._bad_chunks.add(ref.offset)
            found.append(self._chunk_damage(ref, err))
            return None
        try:
            out: dict = {c: sc.locate_messages(buf, ref.index[c][0], c) for c in cids}
        except sc._Bad as err:
            try:
                fresh = sc.parse_records(buf)
            except sc._Bad as err2:
                self._bad_chunks.add(ref.offset)
                found.append(self._chunk_damage(ref, err2))
                return None
            found.append(Damage(
                "index", ref.offset,
                f"message index of the chunk at byte {ref.offset} is wrong ({err}); "
                "its messages were found by reading the chunk itself",
            ))
            ref.index = fresh
            empty = np.zeros(0, np.int64)
            out = {c: sc.locate_messages(buf, fresh[c][0], c) if c in fresh else (empty, empty, empty) for c in cids}
        out[-1] = buf
        return out

    def _chunk_damage(self, ref: sc.ChunkRef, err: Exception) -> Damage:
        idx = ref.index or {}
        topics = tuple(sorted(self._scan.channels[c].topic for c in idx if c in self._scan.channels))
        count = sum(len(o) for o, _ in idx.values())
        why = str(err).split(": ", 1)[-1] if isinstance(err, sc.ChunkError) else f"chunk at byte {ref.offset}: records do not parse ({err})"
        return Damage("chunk", ref.offset, f"{why}; its {count} messages are skipped", topics, ref.start_ns, ref.end_ns, count)

    def _decode_many(self, wanted: dict[str, list[str] | None]) -> dict[str, dict[str, np.ndarray]]:
        """Decode several topics in one pass over the chunks (each chunk read once)."""
        decs = {t: self.decoder(t) for t in wanted}
        topic_of = {cid: t for t in wanted for cid in self.channel_ids(t)}
        states: dict[str, Any] = {}
        times: dict[str, list[np.ndarray]] = {t: [] for t in wanted}
        for t, keys in wanted.items():
            total = sum(len(ref.index[cid][0]) for cid, tt in topic_of.items() if tt == t for ref in self._scan.chunks
                        if ref.index and cid in ref.index and ref.offset not in self._bad_chunks)
            states[t] = decs[t].start(total, keys)
        found: list[Damage] = []
        fh = sc.open_file(str(self.path))
        try:
            for ref in self._scan.chunks:
                cids = [c for c in topic_of if ref.index and c in ref.index]
                if not cids or ref.offset in self._bad_chunks:
                    continue
                located = self._locate(fh, ref, cids, found)
                if located is None:
                    continue
                buf = located.pop(-1)
                for c, (starts, lens, tm) in located.items():
                    t = topic_of[c]
                    try:
                        decs[t].feed(states[t], buf, starts, lens)
                    except IngestError as err:
                        msg = str(err)
                        raise LogError(msg if msg.startswith(str(self.path)) else f"{self.path}: channel {t}: {msg}") from err
                    times[t].append(tm)
                del buf
        finally:
            fh.close()
            if found:
                self._record(found)
        result: dict[str, dict[str, np.ndarray]] = {}
        for t in wanted:
            try:
                cols = decs[t].finish(states[t])
            except IngestError as err:
                raise LogError(f"{self.path}: channel {t}: {err}") from err
            except (ValueError, TypeError, OverflowError) as err:  # values numpy cannot hold as columns
                raise LogError(f"{self.path}: channel {t}: its values do not form columns ({err})") from err
            tt = np.concatenate(times[t]) if times[t] else np.zeros(0, np.int64)
            out = {"log_time_ns": tt.astype(np.int64, copy=False)}
            out.update(cols)
            if len(tt) > 1 and (np.diff(tt) < 0).any():
                order = np.argsort(tt, kind="stable")
                out = {k: v[order] for k, v in out.items()}
            result[t] = out
        return result

    def _decode(self, topic: str, keys: list[str] | None) -> dict[str, np.ndarray]:
        return self._decode_many({topic: keys})[topic]

    def _record(self, found: list[Damage]) -> None:
        new = [d for d in found if all((d.kind, d.offset) != (o.kind, o.offset) for o in self.damage)]
        if new:
            self.damage.extend(new)
            self._warn(new)

    def arrays(self, topic: str, fields: list[str] | str | None = None) -> dict[str, np.ndarray]:
        """Columns of ``topic`` as numpy arrays (see docs/architecture.md section 1).

        Args:
            topic: the channel's topic.
            fields: leaf names or whole sub-messages (dotted prefixes) to keep; None for all.

        Returns:
            ``log_time_ns`` (int64) and one array per leaf field, rows sorted by log time.

        Raises:
            LogError: unknown topic or field (naming the nearest), or the channel does not decode.
        """
        return self.read([topic], {topic: fields})[topic]

    def read(self, topics: list[str] | None = None,
             fields: dict[str, list[str] | str | None] | None = None) -> dict[str, dict[str, np.ndarray]]:
        """:meth:`arrays` of several topics, decoding those not cached in one pass over the chunks.

        Args:
            topics: topics to read (None: every channel that has a decoder).
            fields: per topic, the ``fields`` argument of :meth:`arrays`.

        Raises:
            LogError: as :meth:`arrays`, for the first topic that fails.
        """
        fields = fields or {}
        if topics is None:
            topics = []
            for c in self.channels:
                try:
                    self.decoder(c.topic)
                    topics.append(c.topic)
                except LogError:
                    pass
        result: dict[str, dict[str, np.ndarray]] = {}
        todo: dict[str, list[str] | None] = {}
        cache_keys: dict[str, str] = {}
        for topic in topics:
            dec = self.decoder(topic)
            f = fields.get(topic)
            keys = self._select(topic, dec.leaf_keys, f) if dec.leaf_keys is not None else None
            if self._cache is not None and dec.fast and not self._cache_fixed:
                self._bypassed += 1  # decoding a fixed layout is as fast as reading it back
            elif self._cache is not None:
                cache_keys[topic] = self._cache.entry_key(self.sha256, topic, keys if f is not None else None)
                hit = self._cache.get(cache_keys[topic])
                if hit is not None:
                    cols, dmg = hit
                    self._record([Damage(**{**d, "topics": tuple(d["topics"])}) for d in dmg])
                    result[topic] = cols
                    continue
            todo[topic] = keys
        if todo:
            decoded = self._decode_many(todo)
            for topic, cols in decoded.items():
                dec = self.decoder(topic)
                f = fields.get(topic)
                if dec.leaf_keys is None and f is not None:
                    sel = self._select(topic, [k for k in cols if k != "log_time_ns"], f)
                    cols = {"log_time_ns": cols["log_time_ns"], **{k: cols[k] for k in sel}}
                if topic in cache_keys:
                    dmg = [d.to_dict() for d in self.damage if d.kind == "chunk" and topic in d.topics]
                    self._cache.put(cache_keys[topic], cols, dmg)
                result[topic] = cols
        return {t: result[t] for t in topics}

    def frame(self, topic: str, fields: list[str] | str | None = None) -> Any:
        """Columns of ``topic`` as a pandas DataFrame: fixed arrays and equal-length sequences
        become ``name[i]`` columns (``name[i][j]`` for 2-D), ragged ones one column of arrays."""
        import pandas as pd

        cols = self.arrays(topic, fields)
        data: dict[str, Any] = {}
        for k, v in cols.items():
            if v.ndim == 1:
                data[k] = v
            else:
                flat = v.reshape(len(v), -1)
                for j, idx in enumerate(np.ndindex(*v.shape[1:])):
                    data[k + "".join(f"[{i}]" for i in idx)] = flat[:, j]
        return pd.DataFrame(data)

    def check(self) -> list[Damage]:
        """Read and CRC-check every chunk (no decoding); returns the complete ``damage``."""
        fh = sc.open_file(str(self.path))
        found: list[Damage] = []
        try:
            for ref in self._scan.chunks:
                if ref.offset in self._bad_chunks or not ref.index:
                    continue
                self._locate(fh, ref, list(ref.index), found)
        finally:
            fh.close()
        self._record(found)
        return list(self.damage)


def open_log(path: str | os.PathLike, cache_dir: str | os.PathLike | bool | None = None,
             cache_fixed: bool = False) -> Log:
    """Open the MCAP log at ``path``.

    Args:
        path: the ``.mcap`` file.
        cache_dir: folder of the Parquet column cache; None for ``logs/.cache`` under the
            repository, False to disable caching.
        cache_fixed: also cache channels of fixed-layout types. Off by default: they decode
            at about twice the decompression time, as fast as Parquet reads them back, while a
            cache miss costs a full sha256, a Parquet write and an fsync (BENCHMARKS.md,
            Ingest); ``cache_stats["bypassed"]`` counts the topics that skipped the cache.

    Returns:
        A :class:`Log`; damage recovered from is in ``log.damage`` (and a ``DamageWarning``).

    Raises:
        IngestError: the file is missing, not an MCAP file, or unreadable.
    """
    return Log(path, cache_dir=cache_dir, cache_fixed=cache_fixed)
