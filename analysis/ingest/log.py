"""The :class:`Log`: one MCAP file as channels, metadata, attachments, damage and columns.

``open_log(path)`` checks the magic, then scans the file's structure
(:mod:`analysis.ingest.scanner`), so opening is cheap: nothing is decompressed when the
summary accounts for the file. ``arrays(topic)`` then reads only the chunks holding that
topic, one at a time, and decodes its messages with the channel's decoder
(:mod:`analysis.ingest.decoders`), through the Parquet cache (:mod:`analysis.ingest.cache`)
when one is given. ``read(topics)`` does the same for several topics in one pass over the
chunks (each chunk decompressed once), which is what a caller wanting most of a log should
use. ``messages(topic)`` yields the raw records (times, sequence, payload bytes) lazily, for
any encoding.

Damage found at open (truncation, a bad summary, unparsable records) is in ``log.damage`` and
announced by one :class:`~analysis.ingest.errors.DamageWarning`. A chunk whose content is bad
(CRC, decompression, a size bound, inner records) or a payload that does not match its
schema is found when first read; it is then added to ``log.damage`` and announced by one more
warning for that read. :meth:`Log.check` reads every chunk and verifies the data section's
CRC, so after it ``log.damage`` is complete. Rules of the MCAP specification the file breaks
while its data read intact are in ``log.spec_notes`` (no warning; see
:mod:`analysis.ingest.findings`).
"""
from __future__ import annotations

import difflib
import functools
import os
import re
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np

from analysis.ingest import chunks as ck
from analysis.ingest.cache import ColumnCache
from analysis.ingest.crc import crc32_range
from analysis.ingest.decoders import ChannelDecoder, Columns, DecoderBudget, DecoderError, Sink, decoder_for
from analysis.ingest.errors import DamageWarning, IngestError
from analysis.ingest.fileio import LogFile, check_magic, open_file
from analysis.ingest.findings import Damage, SpecNote
from analysis.ingest.limits import DEFAULT_LIMITS, Limits
from analysis.ingest.records import MESSAGE_HEAD, Malformed
from analysis.ingest.scanner import scan as scan_file
from analysis.ingest.structure import ChunkRef
from analysis.provenance import sha256_file

if TYPE_CHECKING:
    import pandas as pd

_SHA256 = re.compile(r"[0-9a-f]{64}")


class LogError(IngestError):
    """A topic or field that the log does not have, or a channel that cannot be decoded."""


@dataclass(frozen=True)
class ChannelInfo:
    """One channel as the log holds it (``count``: messages in readable chunks).

    ``metadata`` is the Channel record's metadata map; ``schema_id`` 0 means no schema.
    """

    id: int
    topic: str
    schema_name: str
    schema_encoding: str
    message_encoding: str
    count: int
    rate_hz: float | None
    first_ns: int | None
    last_ns: int | None
    schema_id: int = 0
    metadata: dict[str, str] = field(default_factory=dict, hash=False)


@dataclass(frozen=True)
class SchemaInfo:
    """One Schema record: ``data`` is the schema text or descriptor bytes as stored."""

    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class Attachment:
    """One Attachment record (times in ns as the writer stored them; create time 0 when unknown)."""

    name: str
    media_type: str
    log_time_ns: int
    data: bytes
    create_time_ns: int = 0


class RawMessage(NamedTuple):
    """One Message record as stored: ``data`` is the payload in the channel's encoding."""

    channel_id: int
    sequence: int
    log_time_ns: int
    publish_time_ns: int
    data: bytes


@dataclass
class _Rejects:
    """Payloads of one topic that did not decode during one read."""

    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    offset: int = 0
    reason: str = ""

    def add(self, ref: ChunkRef, times: np.ndarray, reason: str) -> None:
        if not self.count:
            self.offset, self.reason = ref.offset, reason
        self.count += len(times)
        lo, hi = int(times.min()), int(times.max())
        self.first_ns = lo if self.first_ns is None else min(self.first_ns, lo)
        self.last_ns = hi if self.last_ns is None else max(self.last_ns, hi)


def _rate(times: np.ndarray) -> float | None:
    if len(times) < 2 or times[-1] <= times[0]:
        return None
    return float((len(times) - 1) / ((int(times.max()) - int(times.min())) * 1e-9))


CacheArg = str | os.PathLike[str] | Literal[False] | None


class Log:
    """An opened MCAP log. See :func:`open_log`."""

    def __init__(self, path: str | os.PathLike[str], cache_dir: CacheArg = None, cache_fixed: bool = False, *,
                 sha256: str | None = None, limits: Limits | None = None) -> None:
        if cache_dir is True:  # type: ignore[comparison-overlap]  # (a caller that does not type-check)
            raise TypeError("cache_dir=True: pass the cache folder, or None / False for no cache")
        if sha256 is not None and not _SHA256.fullmatch(sha256):
            raise ValueError(f"sha256 must be 64 lowercase hex digits, not {sha256!r}")
        self.path = Path(path)
        check_magic(self.path)  # before any other work: a non-MCAP file costs one small read
        self.limits = limits or DEFAULT_LIMITS
        self._cache_fixed = cache_fixed
        self._sha256 = sha256
        self._scan = scan_file(self.path, self.limits)
        self._cache = ColumnCache(cache_dir) if cache_dir is not None and cache_dir is not False else None
        self._decoders: dict[int, ChannelDecoder | LogError] = {}
        self._topic_decoders: dict[str, ChannelDecoder | LogError] = {}  # (a topic's first channel's)
        self._by_schema: dict[tuple[int, str], ChannelDecoder | DecoderError] = {}
        self._budget = DecoderBudget(self.limits)  # decoders are built lazily, for the channels asked for
        self._times: dict[int, np.ndarray] = {}
        self._order: dict[int, tuple[int, int]] = {}
        self.damage: list[Damage] = list(self._scan.damage)
        self.spec_notes: list[SpecNote] = list(self._scan.spec_notes)
        self._bad_chunks: set[int] = set()
        self._located: dict[int, set[int]] = {}  # chunk offset -> channels whose messages were found in it
        self._bypassed = 0
        self._build_channels()
        if self.damage:
            self._warn(self.damage)

    # ------------------------------------------------------------------ structure
    def _build_channels(self) -> None:
        per: dict[int, list[np.ndarray]] = {}
        for ref in self._scan.chunks:
            for ch, (_, t) in (ref.index or {}).items():
                per.setdefault(ch, []).append(t)
        infos = []
        empty = np.zeros(0, np.int64)
        for cid, chan in sorted(self._scan.channels.items()):
            parts = per.get(cid)
            raw = (parts[0] if len(parts) == 1 else np.concatenate(parts)) if parts else empty
            first: int | None
            last: int | None
            if len(raw) > 1:
                t = np.sort(raw)
                self._order[cid] = (int(np.count_nonzero(raw[1:] < raw[:-1])), int(np.count_nonzero(t[1:] == t[:-1])))
                first, last, rate = int(t[0]), int(t[-1]), _rate(t)
            else:  # (a file of many one-message channels: no numpy per channel)
                t = raw
                first = last = int(t[0]) if len(t) else None
                rate = None
            self._times[cid] = t
            schema = self._scan.schemas.get(chan.schema_id)
            infos.append(ChannelInfo(
                cid, chan.topic, schema.name if schema else "", schema.encoding if schema else "",
                chan.message_encoding, len(t), rate, first, last, chan.schema_id, dict(chan.metadata),
            ))
        self.channels: list[ChannelInfo] = infos
        self._by_id = {c.id: c for c in infos}
        self._by_topic: dict[str, list[ChannelInfo]] = {}
        for c in infos:
            self._by_topic.setdefault(c.topic, []).append(c)

    def _warn(self, items: list[Damage]) -> None:
        lost = sum(d.count or 0 for d in items)
        first = items[0].detail
        more = f" (+{len(items) - 1} more problems)" if len(items) > 1 else ""
        counted = f"; {lost} messages known lost" if lost and len(items) > 1 else ""
        warnings.warn(f"{self.path}: damaged log: {first}{more}{counted}; see Log.damage", DamageWarning, stacklevel=3)

    @property
    def metadata(self) -> dict[str, dict[str, str]]:
        """Metadata records, name -> map (a later record of the same name wins)."""
        return {m.name: dict(m.metadata) for _, m in self._scan.metadata}

    @property
    def attachments(self) -> list[Attachment]:
        """Attachment records in file order (those failing their CRC are damage, not here)."""
        return [Attachment(a.name, a.media_type, a.log_time, a.data, a.create_time) for _, a in self._scan.attachments]

    @property
    def schemas(self) -> list[SchemaInfo]:
        """Every Schema record, by id."""
        return [SchemaInfo(s.id, s.name, s.encoding, s.data) for _, s in sorted(self._scan.schemas.items())]

    @property
    def topics(self) -> list[str]:
        return [c.topic for c in self.channels]

    @property
    def profile(self) -> str:
        """The Header record's profile (``ros2``, ...; empty when not given)."""
        return self._scan.profile

    @property
    def cache_stats(self) -> dict[str, int]:
        """Cache hits, misses, writes, corrupt entries rebuilt, columns not cacheable, topics bypassed."""
        stats = dict(self._cache.stats) if self._cache else {"hits": 0, "misses": 0, "writes": 0, "corrupt": 0, "skipped": 0}
        stats["bypassed"] = self._bypassed
        return stats

    @functools.cached_property
    def sha256(self) -> str:
        """The file's sha256: the one given to :func:`open_log`, else computed once from the file."""
        return self._sha256 if self._sha256 is not None else sha256_file(self.path)

    def __repr__(self) -> str:
        return f"Log({str(self.path)!r}, {len(self.channels)} channels, {len(self.damage)} damage)"

    def __enter__(self) -> Log:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    # ------------------------------------------------------------------ lookup
    def channel(self, topic: str) -> ChannelInfo:
        """The (first) channel of ``topic``; raises :class:`LogError` naming the nearest topics."""
        found = self._by_topic.get(topic)
        if found:
            return found[0]
        near = difflib.get_close_matches(topic, list(self._by_topic), n=3, cutoff=0.4)
        shown = ", ".join(list(self._by_topic)[:20]) + (" ..." if len(self._by_topic) > 20 else "")
        hint = f"; nearest: {', '.join(near)}" if near else f"; topics: {shown or 'none'}"
        raise LogError(f"{self.path}: no topic {topic!r}{hint}")

    def channel_ids(self, topic: str) -> list[int]:
        """Every channel id of ``topic`` (a recorder may open several with one schema).

        Raises:
            LogError: unknown topic, or its channels disagree on schema or encoding.
        """
        first = self.channel(topic)
        same = self._by_topic[topic]
        for c in same[1:]:
            if (c.schema_name, c.message_encoding) != (first.schema_name, first.message_encoding):
                raise LogError(
                    f"{self.path}: topic {topic} has channels of different types "
                    f"({first.schema_name}/{first.message_encoding} and {c.schema_name}/{c.message_encoding})"
                )
        return [c.id for c in same]

    def log_times(self, topic: str) -> np.ndarray:
        """Sorted log times (ns) of every indexed message of ``topic`` (no decoding)."""
        ids = self.channel_ids(topic)
        return self._times[ids[0]] if len(ids) == 1 else np.sort(np.concatenate([self._times[i] for i in ids]))

    def channel_log_times(self, channel_id: int) -> np.ndarray:
        """Sorted log times (ns) of one channel's indexed messages (empty for an unknown id)."""
        return self._times.get(channel_id, np.zeros(0, np.int64))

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
        """The channel's decoder (one per schema and encoding, shared by its channels).

        Raises:
            LogError: unknown topic, or the channel has no decoder (encoding, schema, bound).
        """
        dec = self._topic_decoders.get(topic)
        if dec is None:
            info = self.channel(topic)
            dec = self._decoders.get(info.id)
            if dec is None:
                dec = self._decoders[info.id] = self._make_decoder(info, topic)
            self._topic_decoders[topic] = dec
        if isinstance(dec, LogError):
            raise dec
        return dec

    def _make_decoder(self, info: ChannelInfo, topic: str) -> ChannelDecoder | LogError:
        where = f"{self.path}: channel {topic}"
        schema = self._scan.schemas.get(info.schema_id)
        if info.schema_id and schema is None:
            return LogError(f"{where}: its schema (id {info.schema_id}) is not in the file")
        key = (info.schema_id, info.message_encoding)
        shared = self._by_schema.get(key)
        if shared is None:  # channels of one schema and encoding share one decoder (and its reason)
            try:
                shared = decoder_for(info.message_encoding, schema, where, self.limits, self._budget)
            except DecoderError as err:
                msg = str(err)
                shared = DecoderError(msg[len(where) + 2:] if msg.startswith(where + ": ") else msg)
            self._by_schema[key] = shared
        if isinstance(shared, DecoderError):
            return LogError(f"{where}: {shared}")
        return shared

    def fields(self, topic: str) -> list[str]:
        """Leaf field names of ``topic`` (from its schema; from its data for schemaless JSON)."""
        dec = self.decoder(topic)
        if dec.leaf_keys is None:
            return [k for k in self._decode_one(topic, None) if k != "log_time_ns"]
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

    # ------------------------------------------------------------------ reading chunks
    def _locate(self, fh: LogFile, ref: ChunkRef, cids: list[int],
                found: list[Damage]) -> tuple[bytes, dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]]] | None:
        """Read one chunk and find the messages of ``cids`` in it: (buffer, {cid: (starts, lens, times)}).

        A bad chunk (CRC, decompression, a bound) is damage and None. A wrong message index
        (it has no CRC) over an intact chunk is repaired by parsing the chunk's records instead.
        """
        try:
            buf = ck.read_chunk(fh, ref, self.limits)
        except ck.ChunkError as err:
            self._bad_chunks.add(ref.offset)
            found.append(self._chunk_damage(ref, err.detail))
            return None
        index = ref.index or {}
        try:
            found_all = ck.locate_all(buf, {c: index[c][0] for c in cids})
            self._located.setdefault(ref.offset, set()).update(cids)
            return buf, found_all
        except Malformed as err:
            try:
                fresh = ck.parse_records(buf)
            except Malformed as err2:
                self._bad_chunks.add(ref.offset)
                found.append(self._chunk_damage(ref, f"chunk at byte {ref.offset}: records do not parse ({err2})"))
                return None
            found.append(Damage(
                "index", ref.offset,
                f"message index of the chunk at byte {ref.offset} is wrong ({err}); "
                "its messages were found by reading the chunk itself",
            ))
            ref.index = fresh
            self._located[ref.offset] = set(fresh)
            empty = np.zeros(0, np.int64)
            return buf, {c: ck.locate_messages(buf, fresh[c][0], c) if c in fresh else (empty, empty, empty) for c in cids}

    def _chunk_damage(self, ref: ChunkRef, why: str) -> Damage:
        idx = ref.index or {}
        topics = tuple(sorted({self._scan.topic(c) for c in idx}))
        count = ref.count()
        return Damage("chunk", ref.offset, f"{why}; its {count} messages are skipped", topics, ref.start_ns, ref.end_ns, count)

    def _wanted_chunks(self, cids: set[int] | dict[int, str]) -> Iterator[tuple[ChunkRef, list[int]]]:
        """Chunks (not known bad) holding messages of ``cids``, with those channels."""
        for ref in self._scan.chunks:
            if not ref.index or ref.offset in self._bad_chunks:
                continue
            hit = [c for c in ref.index if c in cids] if len(ref.index) < len(cids) else [c for c in cids if c in ref.index]
            if hit:
                yield ref, hit

    def _decode_many(self, wanted: dict[str, list[str] | None]) -> dict[str, Columns | LogError]:
        """Decode several topics in one pass over the chunks (each chunk read once).

        Topics whose channels share one fixed-layout decoder and ask for the same fields are fed
        to one sink, a chunk's messages of all of them at once, and split by topic at the end:
        a log of thousands of small channels of one type costs one vectorized decode, not one
        per channel (the rows are the same: a fixed layout has one shape whatever the topic). A
        topic whose columns cannot be built gives its :class:`LogError`; the others decode.
        """
        topic_of = {cid: t for t in wanted for cid in self.channel_ids(t)}
        totals = dict.fromkeys(wanted, 0)
        for ref, hit in self._wanted_chunks(topic_of):
            for c in hit:
                totals[topic_of[c]] += len(ref.index[c][0]) if ref.index else 0
        group_of: dict[str, tuple[int, tuple[str, ...] | None]] = {}
        for t, keys in wanted.items():
            dec = self.decoder(t)
            if dec.fast:
                group_of[t] = (id(dec), None if keys is None else tuple(keys))
        members: dict[tuple[int, tuple[str, ...] | None], list[str]] = {}
        for t, g in group_of.items():
            members.setdefault(g, []).append(t)
        shared = {t: g for t, g in group_of.items() if len(members[g]) > 1}
        sinks: dict[object, Sink] = {t: self.decoder(t).sink(totals[t], keys) for t, keys in wanted.items() if t not in shared}
        for g, ts in members.items():
            if len(ts) > 1:
                sinks[g] = self.decoder(ts[0]).sink(sum(totals[t] for t in ts), wanted[ts[0]])
        owner_index = {t: i for g, ts in members.items() if len(ts) > 1 for i, t in enumerate(ts)}
        owners: dict[object, list[np.ndarray]] = {g: [] for g, ts in members.items() if len(ts) > 1}
        times: dict[str, list[np.ndarray]] = {t: [] for t in wanted}
        rejects: dict[str, _Rejects] = {}
        failed: dict[str, LogError] = {}
        found: list[Damage] = []
        with open_file(self.path) as fh:
            try:
                for ref, hit in self._wanted_chunks(topic_of):
                    located = self._locate(fh, ref, hit, found)
                    if located is None:
                        continue
                    buf, per = located
                    del located  # (the chunk buffer is freed before the next one is read)
                    batches: dict[object, list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]] = {}
                    for c, (starts, lens, tm) in per.items():
                        t = topic_of[c]
                        batches.setdefault(shared.get(t, t), []).append((t, starts, lens, tm))
                    for key, parts in batches.items():
                        if isinstance(key, tuple):  # a group of topics sharing one sink
                            self._feed_shared(ref, buf, key, parts, sinks, owner_index, owners, times, rejects, failed)
                            continue
                        for t, starts, lens, tm in parts:
                            if t in failed:
                                continue
                            try:
                                rej = sinks[t].feed(buf, starts, lens)
                            except IngestError as err:
                                failed[t] = LogError(f"{self.path}: channel {t}: {err}")
                                continue
                            if rej is not None:
                                rejects.setdefault(t, _Rejects()).add(ref, tm[rej.index], rej.reason)
                                tm = np.delete(tm, rej.index)
                            times[t].append(tm)
                    del buf, per
            finally:
                found.extend(self._message_damage(rejects, totals))
                if found:
                    self._record(found)
        result: dict[str, Columns | LogError] = {}
        split: dict[object, dict[str, Columns | LogError]] = {}
        for g, ts in members.items():
            if len(ts) > 1:
                split[g] = self._split(ts, sinks[g], owners[g], failed)
        for t in wanted:
            if t in failed:
                result[t] = failed[t]
            elif t in shared:
                got = split[shared[t]][t]
                result[t] = got if isinstance(got, LogError) else self._columns(t, got, times[t])
            else:
                result[t] = self._finish(t, sinks[t], times[t])
        return result

    def _feed_shared(self, ref: ChunkRef, buf: bytes, key: object, parts: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]],
                     sinks: dict[object, Sink], owner_index: dict[str, int], owners: dict[object, list[np.ndarray]],
                     times: dict[str, list[np.ndarray]], rejects: dict[str, _Rejects], failed: dict[str, LogError]) -> None:
        """One chunk's messages of the topics sharing one fixed-layout sink, fed at once."""
        parts = [p for p in parts if p[0] not in failed]
        if not parts:
            return
        starts = np.concatenate([p[1] for p in parts])
        lens = np.concatenate([p[2] for p in parts])
        owner = np.concatenate([np.full(len(p[1]), owner_index[p[0]], np.int64) for p in parts])
        try:
            rej = sinks[key].feed(buf, starts, lens)
        except IngestError as err:
            for t, *_ in parts:
                failed[t] = LogError(f"{self.path}: channel {t}: {err}")
            return
        keep = np.ones(len(starts), bool)
        if rej is not None:
            keep[rej.index] = False
        at = 0
        for t, s, _, tm in parts:
            mine = keep[at:at + len(s)]
            at += len(s)
            if not mine.all():
                rejects.setdefault(t, _Rejects()).add(ref, tm[~mine], rej.reason if rej is not None else "")
                tm = tm[mine]
            times[t].append(tm)
        owners[key].append(owner[keep])

    def _split(self, topics: list[str], sink: Sink, owners: list[np.ndarray], failed: dict[str, LogError]) -> dict[str, Columns | LogError]:
        """The columns of one shared sink, split back into its topics (rows in feed order)."""
        try:
            cols = sink.finish()
        except IngestError as err:
            return {t: LogError(f"{self.path}: channel {t}: {err}") for t in topics}
        owner = np.concatenate(owners) if owners else np.zeros(0, np.int64)
        order = np.argsort(owner, kind="stable") if len(owner) > 1 and (np.diff(owner) < 0).any() else None
        edges = np.searchsorted(owner if order is None else owner[order], np.arange(len(topics) + 1))
        out: dict[str, Columns | LogError] = {}
        for i, t in enumerate(topics):
            if t in failed:
                continue
            a, b = int(edges[i]), int(edges[i + 1])
            rows = slice(a, b) if order is None else order[a:b]
            out[t] = {k: v[rows] for k, v in cols.items()}
        return out

    def _finish(self, topic: str, sink: Sink, times: list[np.ndarray]) -> Columns | LogError:
        try:
            cols = sink.finish()
        except IngestError as err:
            msg = str(err)
            return LogError(msg if msg.startswith(str(self.path)) else f"{self.path}: channel {topic}: {msg}")
        except (ValueError, TypeError, OverflowError) as err:  # values numpy cannot hold as columns
            return LogError(f"{self.path}: channel {topic}: its values do not form columns ({err})")
        return self._columns(topic, cols, times)

    def _columns(self, topic: str, cols: Columns, times: list[np.ndarray]) -> Columns:
        tt = np.concatenate(times) if times else np.zeros(0, np.int64)
        out = {"log_time_ns": tt.astype(np.int64, copy=False)}
        out.update(cols)
        if len(tt) > 1 and (np.diff(tt) < 0).any():
            order = np.argsort(tt, kind="stable")
            out = {k: v[order] for k, v in out.items()}
        return out

    def _message_damage(self, rejects: dict[str, _Rejects], totals: dict[str, int]) -> list[Damage]:
        out = []
        for t, r in rejects.items():
            schema = self.channel(t).schema_name or "its schema"
            rest = "; skipped, the rest of the channel decoded" if r.count < totals.get(t, 0) else "; none decodes"
            out.append(Damage(
                "message", r.offset,
                f"{r.count} messages of {t} do not decode as {schema} (first in the chunk at byte {r.offset}: "
                f"{r.reason}){rest}", (t,), r.first_ns, r.last_ns, r.count,
            ))
        return out

    def _decode_one(self, topic: str, keys: list[str] | None) -> Columns:
        got = self._decode_many({topic: keys})[topic]
        if isinstance(got, LogError):
            raise got
        return got

    def _record(self, found: list[Damage]) -> None:
        seen = {(d.kind, d.offset, d.topics) for d in self.damage}
        new = []
        for d in found:
            key = (d.kind, d.offset, d.topics)
            if key not in seen:
                seen.add(key)
                new.append(d)
        if new:
            self.damage.extend(new)
            self._warn(new)

    # ------------------------------------------------------------------ columns
    def arrays(self, topic: str, fields: list[str] | str | None = None) -> Columns:
        """Columns of ``topic`` as numpy arrays (see docs/ingest.md).

        Args:
            topic: the channel's topic.
            fields: leaf names or whole sub-messages (dotted prefixes) to keep; None for all.

        Returns:
            ``log_time_ns`` (int64) and one array per leaf field, rows sorted by log time.
            Messages that do not decode are left out and counted in ``damage``.

        Raises:
            LogError: unknown topic or field (naming the nearest), or the channel does not decode.
        """
        return self.read([topic], {topic: fields})[topic]

    def read(self, topics: list[str] | None = None,
             fields: dict[str, list[str] | str | None] | None = None) -> dict[str, Columns]:
        """:meth:`arrays` of several topics, decoding those not cached in one pass over the chunks.

        Args:
            topics: topics to read (None: every channel that has a decoder).
            fields: per topic, the ``fields`` argument of :meth:`arrays`.

        Raises:
            LogError: as :meth:`arrays`, for the first topic that fails.
        """
        out: dict[str, Columns] = {}
        for t, got in self._read(topics, fields, stop=True).items():
            if isinstance(got, LogError):
                raise got
            out[t] = got
        return out

    def read_each(self, topics: list[str] | None = None,
                  fields: dict[str, list[str] | str | None] | None = None) -> dict[str, Columns | LogError]:
        """As :meth:`read`, but a topic that fails gives its :class:`LogError` and the others decode.

        Args:
            topics: topics to read (None: every channel that has a decoder).
            fields: per topic, the ``fields`` argument of :meth:`arrays`.

        Returns:
            ``{topic: columns or the LogError saying why that topic does not decode}``.
        """
        return self._read(topics, fields, stop=False)

    def _read(self, topics: list[str] | None, fields: dict[str, list[str] | str | None] | None,
              stop: bool) -> dict[str, Columns | LogError]:
        fields = fields or {}
        if topics is None:
            topics = []
            for t in self._by_topic:
                try:
                    self.decoder(t)
                    topics.append(t)
                except LogError:
                    pass
        result: dict[str, Columns | LogError] = {}
        todo: dict[str, list[str] | None] = {}
        cache_keys: dict[str, str] = {}
        for topic in topics:
            try:
                dec = self.decoder(topic)
                f = fields.get(topic)
                keys = self._select(topic, dec.leaf_keys, f) if dec.leaf_keys is not None else None
            except LogError as err:
                if stop:
                    raise
                result[topic] = err
                continue
            if self._cache is not None and dec.fast and not self._cache_fixed:
                self._bypassed += 1  # decoding a fixed layout is as fast as reading it back
            elif self._cache is not None:
                # the key says exactly what the entry holds: the fields asked for, or (None) every
                # field, which is what a channel whose fields only its data can tell always stores
                cache_keys[topic] = self._cache.entry_key(self.sha256, topic, keys if f is not None else None)
                hit = self._cache.get(cache_keys[topic])
                if hit is not None:
                    cols, dmg = hit
                    try:
                        cols = self._trim(topic, cols, f)
                    except LogError as err:
                        if stop:
                            raise
                        result[topic] = err
                        continue
                    self._record([Damage(**{**d, "topics": tuple(d["topics"])}) for d in dmg])
                    result[topic] = cols
                    continue
            todo[topic] = keys
        if todo:
            for topic, got in self._decode_many(todo).items():
                if isinstance(got, LogError):
                    if stop:
                        raise got
                    result[topic] = got
                    continue
                if topic in cache_keys and self._cache is not None:  # (untrimmed: see the key above)
                    dmg = [d.to_dict() for d in self.damage if d.kind in ("chunk", "message") and topic in d.topics]
                    self._cache.put(cache_keys[topic], got, dmg)
                try:
                    cols = self._trim(topic, got, fields.get(topic))
                except LogError as err:
                    if stop:
                        raise
                    result[topic] = err
                    continue
                result[topic] = cols
        return {t: result[t] for t in topics}

    def _trim(self, topic: str, cols: Columns, f: list[str] | str | None) -> Columns:
        """Select ``f`` from columns whose keys only the data could tell (schemaless JSON)."""
        if self.decoder(topic).leaf_keys is not None or f is None:
            return cols
        sel = self._select(topic, [k for k in cols if k != "log_time_ns"], f) or []
        return {"log_time_ns": cols["log_time_ns"], **{k: cols[k] for k in sel}}

    def frame(self, topic: str, fields: list[str] | str | None = None) -> pd.DataFrame:
        """Columns of ``topic`` as a pandas DataFrame: fixed arrays and equal-length sequences
        become ``name[i]`` columns (``name[i][j]`` for 2-D), ragged ones one column of arrays."""
        import pandas as pd

        cols = self.arrays(topic, fields)
        data: dict[str, np.ndarray] = {}
        for k, v in cols.items():
            if v.ndim == 1:
                data[k] = v
            else:
                flat = v.reshape(len(v), -1)
                for j, idx in enumerate(np.ndindex(*v.shape[1:])):
                    data[k + "".join(f"[{i}]" for i in idx)] = flat[:, j]
        return pd.DataFrame(data)

    # ------------------------------------------------------------------ raw records
    def messages(self, topics: str | Iterable[str] | None = None) -> Iterator[RawMessage]:
        """The Message records of ``topics`` (None: every channel) in file order, lazily.

        One chunk is held at a time; payloads are returned as stored, whatever the encoding.
        A chunk that cannot be read is damage (recorded when met) and skipped.

        Raises:
            LogError: an unknown topic (before anything is read).
        """
        if topics is None:
            cids: set[int] = set(self._by_id)
        else:
            names = [topics] if isinstance(topics, str) else list(topics)
            cids = {c for t in names for c in self.channel_ids(t)}
        return self._iter_messages(cids)

    def _iter_messages(self, cids: set[int]) -> Iterator[RawMessage]:
        found: list[Damage] = []
        try:
            with open_file(self.path) as fh:
                for ref, hit in self._wanted_chunks(cids):
                    located = self._locate(fh, ref, hit, found)
                    if located is None:
                        continue
                    buf, per = located
                    del located
                    ids = np.concatenate([np.full(len(per[c][0]), c, np.int64) for c in hit])
                    starts = np.concatenate([per[c][0] for c in hit])
                    lens = np.concatenate([per[c][1] for c in hit])
                    times = np.concatenate([per[c][2] for c in hit])
                    order = np.argsort(starts, kind="stable")
                    seq, pub = ck.message_meta(buf, starts[order] - MESSAGE_HEAD)
                    for i, k in enumerate(order.tolist()):
                        s = int(starts[k])
                        yield RawMessage(int(ids[k]), int(seq[i]), int(times[k]), int(pub[i]), buf[s:s + int(lens[k])])
        finally:
            if found:
                self._record(found)

    # ------------------------------------------------------------------ checking
    def check(self) -> list[Damage]:
        """Read and CRC-check every chunk (no decoding) and the data section's CRC.

        A chunk already read whole (every channel in it located, e.g. by a :meth:`read_each` of
        every topic just before) was checked then and is not read again.

        Returns:
            The complete ``damage``. A data-section CRC that fails is damage kind
            ``data_crc``, located by the chunks' own CRCs: either the chunks named in the
            other damage, or (every chunk passing) bytes outside the chunks' records.
        """
        found: list[Damage] = []
        with open_file(self.path) as fh:
            for ref in self._scan.chunks:
                if ref.offset in self._bad_chunks or not ref.index or set(ref.index) <= self._located.get(ref.offset, set()):
                    continue
                self._locate(fh, ref, list(ref.index), found)
            crc = self._data_crc_damage(fh)
        self._record(found + ([crc] if crc else []))
        return list(self.damage)

    def _data_crc_damage(self, fh: LogFile) -> Damage | None:
        scan = self._scan
        if not scan.data_crc or scan.data_end is None:
            return None
        if crc32_range(fh, 0, scan.data_end) == scan.data_crc:
            return None
        bad = sorted(self._bad_chunks)
        where = (f"the chunks at bytes {', '.join(map(str, bad[:5]))} fail their own checks (reported above)" if bad else
                 "every chunk passes its own CRC, so the change is outside the chunks' records (a record header, a "
                 "message index, a metadata or attachment record): what was read there may not be what was written")
        return Damage("data_crc", scan.data_end, f"the data section fails its CRC (DataEnd at byte {scan.data_end}); {where}")


def open_log(path: str | os.PathLike[str], cache_dir: CacheArg = None, cache_fixed: bool = False, *,
             sha256: str | None = None, limits: Limits | None = None) -> Log:
    """Open the MCAP log at ``path``.

    Args:
        path: the ``.mcap`` file.
        cache_dir: folder of the Parquet column cache (the caller's project cache, e.g.
            ``<outputs.root>/.cache``); None or False: no on-disk cache.
        cache_fixed: also cache channels of fixed-layout types. Off by default: they decode
            at about twice the decompression time, as fast as Parquet reads them back, while a
            cache miss costs a full sha256, a Parquet write and an fsync (BENCHMARKS.md,
            Ingest); ``cache_stats["bypassed"]`` counts the topics that skipped the cache.
        sha256: the file's sha256 when the caller has just computed it (``Log.sha256`` then
            returns it instead of hashing the file again).
        limits: the bounds on what the file may make the ingest do (default
            :data:`~analysis.ingest.limits.DEFAULT_LIMITS`; see docs/ingest.md).

    Returns:
        A :class:`Log`; damage recovered from is in ``log.damage`` (and a ``DamageWarning``),
        rules of the specification the file breaks in ``log.spec_notes``.

    Raises:
        IngestError: the file is missing, not a regular file, not an MCAP file, or unreadable.
        TypeError: ``cache_dir=True`` (name the folder instead).
        ValueError: ``sha256`` is not a hex sha256.
    """
    return Log(path, cache_dir=cache_dir, cache_fixed=cache_fixed, sha256=sha256, limits=limits)
