"""Find every readable message in an MCAP file, even a damaged one.

MCAP is simple: 8 magic bytes, then records (opcode u8, body length u64, body). Messages live
in Chunk records (compressed, with a CRC of the uncompressed bytes), each followed by one
MessageIndex record per channel (log time and offset of every message in the chunk). At the
end, a Summary section (schemas, channels, statistics, one ChunkIndex per chunk, metadata and
attachment indexes) and a Footer that points to it, then the magic again.

Recovery strategy (the reason this module exists: mcap's seeking reader yields nothing from a
file without a footer, and no reader we know continues past a bad chunk):

1. **Summary first.** If the file ends with a Footer + magic, the footer's summary CRC
   matches, every summary record parses, every ChunkIndex points inside the data section at
   a Chunk record of the stated length, every MessageIndex record parses, and the message
   counts of the indexes equal the Statistics record, the summary is trusted: the chunk list
   and per-channel message offsets come from it without decompressing anything.
2. **Linear scan otherwise.** Any failure above is recorded as damage (kind ``summary``,
   ``footer``) and the data section is read record by record from byte 8 (record headers
   only: bodies are read when needed). A chunk followed by MessageIndex records that name
   only channels already known is kept as indexed, without decompressing it now; any other
   chunk (the first ones, which carry the Schema and Channel records; one whose indexes were
   cut off or interrupted by damage, since they may then name only some of its channels) is
   decompressed, CRC-checked and parsed to learn schemas, channels and message
   offsets. Messages outside chunks are gathered into pseudo-chunks ("loose" runs).
   - A record whose declared length runs past the end of the file ends the scan: damage kind
     ``truncated`` (where the file ends, which record was cut, its time range when its
     header survived). Every complete chunk before it is kept.
   - A record with an impossible opcode or length is skipped by *resynchronising*: the bytes
     after it are searched for the next Chunk record whose header is self-consistent
     (lengths add up, compression known); damage kind ``corrupt``. A Chunk record whose own
     header does not add up, or any record whose body does not parse (or has a user opcode,
     or belongs in the summary),
     is skipped the same way when a good chunk starts before the end its (then untrusted)
     record length declares.
   - A record other than Chunk, Metadata, Attachment, DataEnd or Footer right after a
     chunk's MessageIndex records (or a Chunk record that does not parse) may be a damaged
     index that happens to parse as something else: the chunk is then parsed rather than
     indexed from them.
   - A chunk that does not decompress, fails its CRC or whose inner records do not parse is
     skipped (kind ``chunk``) with its channels, time range and count taken from the
     MessageIndex records that follow it (or the summary's ChunkIndex); other chunks go on.
3. **Chunk content is checked when read.** Chunks kept as indexed (all of them with a
   trusted summary) are decompressed and CRC-checked when first read (:func:`read_chunk`); a
   failure raises :class:`ChunkError`, which the caller records as damage with the counts of
   the index. MessageIndex records have no CRC: :func:`locate_messages` rejects offsets that
   do not point at non-overlapping message records of their channel, and the caller then
   parses the (CRC-checked) chunk itself instead (:func:`parse_records`).

Only file offsets, headers and index arrays are held; chunk data is read and decompressed one
chunk at a time.
"""
from __future__ import annotations

import io
import os
import struct
import zlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from mcap import records as mr
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode

from analysis.ingest.errors import IngestError

MAGIC = b"\x89MCAP0\r\n"
_FOOTER_LEN = 1 + 8 + 20
_REC = struct.Struct("<BQ")
_MSG_HDR = 31  # opcode 1 + length 8 + channel 2 + sequence 4 + log_time 8 + publish_time 8
_KNOWN_COMPRESSION = ("", "zstd", "lz4")
#: Records that may follow a chunk's MessageIndex records in a well-formed file; anything else
#: there (a Schema, a Message, a user opcode) may be a damaged index: the chunk is parsed.
_AFTER_INDEXES = frozenset({Opcode.CHUNK, Opcode.METADATA, Opcode.ATTACHMENT, Opcode.DATA_END, Opcode.FOOTER})
#: Records of the summary section: one in the data section is out of place (damage, likely).
_SUMMARY_ONLY = frozenset({Opcode.CHUNK_INDEX, Opcode.ATTACHMENT_INDEX, Opcode.STATISTICS, Opcode.METADATA_INDEX,
                           Opcode.SUMMARY_OFFSET})
_HDR_DT = np.dtype({"names": ["op", "length", "channel", "log_time"], "formats": ["u1", "<u8", "<u2", "<u8"],
                    "offsets": [0, 1, 9, 15], "itemsize": _MSG_HDR})


class ScanError(IngestError):
    """The file is not an MCAP file at all, or cannot be opened."""


class ChunkError(ScanError):
    """One chunk cannot be read (decompression, CRC, inner records); the others still can."""


@dataclass
class Damage:
    """One problem found in a log: what, where, and what it cost.

    Attributes:
        kind: ``truncated``, ``corrupt``, ``chunk``, ``summary``, ``footer``, ``attachment``,
            ``encoding`` (a channel that cannot be decoded) or ``count``.
        offset: byte offset in the file where the problem is.
        detail: a sentence a user can act on.
        topics: the topics whose messages were lost (when known).
        first_ns, last_ns: log-time range of what was lost (when known).
        count: messages lost (when known).
    """

    kind: str
    offset: int
    detail: str
    topics: tuple[str, ...] = ()
    first_ns: int | None = None
    last_ns: int | None = None
    count: int | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready form."""
        return {
            "kind": self.kind, "offset": self.offset, "detail": self.detail,
            "topics": list(self.topics), "first_ns": self.first_ns, "last_ns": self.last_ns,
            "count": self.count,
        }


@dataclass
class ChunkRef:
    """Where one chunk (or one run of messages outside chunks) is, and what it holds.

    ``index`` maps channel id -> (record offsets in the uncompressed records, log times), or is
    None when the chunk has no message index and must be parsed to find its messages.
    """

    offset: int
    length: int
    compression: str
    uncompressed_size: int
    uncompressed_crc: int
    start_ns: int
    end_ns: int
    data_offset: int
    data_length: int
    loose: bool = False
    index: dict[int, tuple[np.ndarray, np.ndarray]] | None = None


@dataclass
class Scan:
    """Everything :func:`scan` learned about a file's structure."""

    path: str
    size: int
    profile: str = ""
    library: str = ""
    schemas: dict[int, mr.Schema] = field(default_factory=dict)
    channels: dict[int, mr.Channel] = field(default_factory=dict)
    chunks: list[ChunkRef] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: list[mr.Attachment] = field(default_factory=list)
    damage: list[Damage] = field(default_factory=list)
    used_summary: bool = False
    summary_bytes: bytes = b""
    stated_counts: dict[int, int] | None = None


class _Bad(Exception):
    """Internal: a structure does not parse (turned into damage, never escapes)."""


def _parse(cls: Any, body: bytes) -> Any:
    """Parse one record body with the ``mcap`` package's record class, checking its length."""
    stream = ReadDataStream(io.BytesIO(body))
    try:
        rec = cls.read(stream)
    except (EndOfFile, struct.error, UnicodeDecodeError, ValueError, OverflowError, MemoryError) as err:
        # (a flipped length field: OverflowError past 2**63, MemoryError below it)
        raise _Bad(f"{cls.__name__} record does not parse ({err or type(err).__name__})") from err
    if stream.count > len(body):
        raise _Bad(f"{cls.__name__} record is shorter than its fields")
    return rec


class _File:
    """Positional reads of a file (no shared file position, no mmap resident pages)."""

    def __init__(self, path: str) -> None:
        self.path = path
        try:
            self.fd = os.open(path, os.O_RDONLY)
        except FileNotFoundError as err:
            raise ScanError(f"{path}: no such file") from err
        except IsADirectoryError as err:
            raise ScanError(f"{path}: is a folder, not an MCAP file") from err
        except OSError as err:
            raise ScanError(f"{path}: cannot open ({err.strerror or err})") from err
        self.size = os.fstat(self.fd).st_size

    def read(self, offset: int, length: int) -> bytes:
        if length <= 0 or offset >= self.size:
            return b""
        return os.pread(self.fd, min(length, self.size - offset), offset)

    def close(self) -> None:
        os.close(self.fd)


def open_file(path: str) -> _File:
    """Open ``path`` for positional reads; raises :class:`ScanError` naming it."""
    if os.path.isdir(path):
        raise ScanError(f"{path}: is a folder, not an MCAP file")
    return _File(path)


# ---------------------------------------------------------------------------- chunks

def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "":
        return bytes(data)
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    raise _Bad(f"unknown compression {compression!r}")


def read_chunk(fh: _File, ref: ChunkRef) -> bytes:
    """The uncompressed records of one chunk, CRC-checked.

    Raises:
        ChunkError: the chunk is cut short, does not decompress, or fails its CRC.
    """
    data = fh.read(ref.data_offset, ref.data_length)
    if len(data) != ref.data_length:
        raise ChunkError(f"{fh.path}: chunk at byte {ref.offset} is cut short by the end of the file")
    if ref.loose:
        return data
    try:
        out = _decompress(ref.compression, data, ref.uncompressed_size)
    except _Bad as err:
        raise ChunkError(f"{fh.path}: chunk at byte {ref.offset}: {err}") from err
    except Exception as err:  # zstandard.ZstdError, lz4 RuntimeError: any failure means a bad chunk
        raise ChunkError(f"{fh.path}: chunk at byte {ref.offset} does not decompress ({err})") from err
    if len(out) != ref.uncompressed_size:
        raise ChunkError(
            f"{fh.path}: chunk at byte {ref.offset} decompresses to {len(out)} bytes, "
            f"its header says {ref.uncompressed_size}"
        )
    if ref.uncompressed_crc and zlib.crc32(out) != ref.uncompressed_crc:
        raise ChunkError(f"{fh.path}: chunk at byte {ref.offset} fails its CRC check")
    return out


def locate_messages(buf: bytes, offsets: np.ndarray, channel_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vectorised: (data start, data length, log time) of the message records at ``offsets``.

    Raises:
        _Bad: an offset does not point at a message record of ``channel_id`` inside ``buf``.
    """
    n = len(offsets)
    if n == 0:
        z = np.zeros(0, np.int64)
        return z, z, z
    arr = np.frombuffer(buf, np.uint8)
    if int(offsets.max()) + _MSG_HDR > len(arr) or int(offsets.min()) < 0:
        raise _Bad("message index points past the end of the chunk")
    stride = int(offsets[1] - offsets[0]) if n > 1 else 0
    if n > 1 and stride >= _MSG_HDR and (np.diff(offsets) == stride).all():
        # one channel per chunk and equal sizes: view the record headers in place
        hdr = np.ndarray((n,), _HDR_DT, buffer=buf, offset=int(offsets[0]), strides=(stride,))
    else:
        win = np.lib.stride_tricks.as_strided(arr, shape=(len(arr) - _MSG_HDR + 1, _MSG_HDR), strides=(1, 1), writeable=False)
        hdr = win[offsets].view(_HDR_DT)[:, 0]
    if not (hdr["op"] == Opcode.MESSAGE).all():
        raise _Bad("message index points at a record that is not a message")
    if not (hdr["channel"] == channel_id).all():
        raise _Bad("message index points at a message of another channel")
    rec_len = hdr["length"].astype(np.int64)
    log_time = hdr["log_time"].astype(np.int64)
    starts = offsets + _MSG_HDR
    lens = rec_len - 22
    if (lens < 0).any() or int((starts + lens).max()) > len(arr):
        raise _Bad("a message runs past the end of its chunk")
    # message indexes carry no CRC: a corrupted offset can point at another message
    if n > 1 and (starts[:-1] + lens[:-1] > offsets[1:]).any():
        raise _Bad("message index lists overlapping or repeated messages")
    return starts, lens, log_time


def parse_records(buf: bytes, scan: Scan | None = None) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Walk the records of an uncompressed chunk: message offsets per channel.

    Schema and Channel records met on the way are added to ``scan``.

    Raises:
        _Bad: a record runs past the end of the chunk or does not parse.
    """
    pos, end = 0, len(buf)
    offs: dict[int, list[int]] = {}
    times: dict[int, list[int]] = {}
    unpack = _REC.unpack_from
    while pos < end:
        if pos + 9 > end:
            raise _Bad(f"record header cut short at byte {pos} of the chunk")
        op, length = unpack(buf, pos)
        if pos + 9 + length > end:
            raise _Bad(f"record at byte {pos} of the chunk runs past its end")
        if op == Opcode.MESSAGE:
            if length < 22:
                raise _Bad(f"message record at byte {pos} of the chunk is too short")
            (ch,) = struct.unpack_from("<H", buf, pos + 9)
            (t,) = struct.unpack_from("<Q", buf, pos + 15)
            offs.setdefault(ch, []).append(pos)
            times.setdefault(ch, []).append(t)
        elif scan is not None and op in (Opcode.SCHEMA, Opcode.CHANNEL):
            _learn(scan, op, buf[pos + 9:pos + 9 + length])
        pos += 9 + length
    return {ch: (np.asarray(o, np.int64), np.asarray(times[ch], np.int64)) for ch, o in offs.items()}


def _learn(scan: Scan, op: int, body: bytes) -> None:
    if op == Opcode.SCHEMA:
        s = _parse(mr.Schema, body)
        scan.schemas.setdefault(s.id, s)
    else:
        c = _parse(mr.Channel, body)
        scan.channels.setdefault(c.id, c)


def _parse_message_index(body: bytes) -> tuple[int, np.ndarray, np.ndarray]:
    if len(body) < 6:
        raise _Bad("message index record is too short")
    ch, rlen = struct.unpack_from("<HI", body, 0)
    if 6 + rlen > len(body) or rlen % 16:
        raise _Bad("message index record length does not add up")
    pairs = np.frombuffer(body, "<u8", rlen // 8, 6).reshape(-1, 2).astype(np.int64)
    order = np.argsort(pairs[:, 1], kind="stable")  # file order, not time order
    return ch, pairs[order, 1], pairs[order, 0]


# ---------------------------------------------------------------------------- summary

def _read_summary(fh: _File, scan: Scan) -> bool:
    """Fill ``scan`` from the summary section; False (with damage noted) when untrustworthy."""
    if fh.size < len(MAGIC) * 2 + _FOOTER_LEN:
        scan.damage.append(Damage("footer", fh.size, f"file is {fh.size} bytes: too short for a footer"))
        return False
    tail = fh.read(fh.size - len(MAGIC) - _FOOTER_LEN, _FOOTER_LEN + len(MAGIC))
    foot_off = fh.size - len(MAGIC) - _FOOTER_LEN
    if tail[-8:] != MAGIC or tail[0] != Opcode.FOOTER:
        scan.damage.append(Damage(
            "footer", fh.size,
            f"no footer: the file ends at byte {fh.size} without the closing magic "
            "(a recorder that stopped early); reading it record by record",
        ))
        return False
    s_start, s_off_start, s_crc = struct.unpack_from("<QQI", tail, 9)
    if s_start == 0:
        return False  # a valid file without a summary: linear scan, no damage
    if not (8 <= s_start <= foot_off):
        scan.damage.append(Damage("summary", foot_off, f"footer points at summary byte {s_start}, outside the file"))
        return False
    summary = fh.read(s_start, foot_off - s_start)
    if s_crc:
        crc = zlib.crc32(tail[:1 + 8 + 16], zlib.crc32(summary))
        if crc != s_crc:
            scan.damage.append(Damage("summary", s_start, "summary section fails its CRC check; reading the file record by record"))
            return False
    try:
        ok = _parse_summary(fh, scan, summary, s_start)
        if not ok and not s_crc:
            scan.schemas.clear()
            scan.channels.clear()
        return ok
    except _Bad as err:
        scan.damage.append(Damage("summary", s_start, f"summary section unusable ({err}); reading the file record by record"))
        if not s_crc:  # a summary that passed its CRC still defines the schemas and channels
            scan.schemas.clear()  # (the linear scan needs them when the first chunk is lost)
            scan.channels.clear()
        scan.chunks.clear()
        scan.metadata.clear()
        scan.attachments.clear()
        return False


def _parse_summary(fh: _File, scan: Scan, summary: bytes, s_start: int) -> bool:
    pos = 0
    chunk_idx: list[mr.ChunkIndex] = []
    meta_idx: list[mr.MetadataIndex] = []
    att_idx: list[mr.AttachmentIndex] = []
    stats = None
    while pos < len(summary):
        if pos + 9 > len(summary):
            raise _Bad("a summary record is cut short")
        op, length = _REC.unpack_from(summary, pos)
        body = summary[pos + 9:pos + 9 + length]
        if len(body) != length:
            raise _Bad("a summary record runs past the footer")
        if op in (Opcode.SCHEMA, Opcode.CHANNEL):
            _learn(scan, op, body)
        elif op == Opcode.CHUNK_INDEX:
            chunk_idx.append(_parse(mr.ChunkIndex, body))
        elif op == Opcode.STATISTICS:
            stats = _parse(mr.Statistics, body)
        elif op == Opcode.METADATA_INDEX:
            meta_idx.append(_parse(mr.MetadataIndex, body))
        elif op == Opcode.ATTACHMENT_INDEX:
            att_idx.append(_parse(mr.AttachmentIndex, body))
        pos += 9 + length
    if stats is not None and stats.message_count and not chunk_idx:
        return False  # messages outside chunks: only a linear scan finds them
    for ci in sorted(chunk_idx, key=lambda c: c.chunk_start_offset):
        scan.chunks.append(_chunk_from_index(fh, scan, ci, s_start))
    counts: dict[int, int] = {}
    for ref in scan.chunks:
        for ch, (o, _) in (ref.index or {}).items():
            counts[ch] = counts.get(ch, 0) + len(o)
            if ch not in scan.channels:
                raise _Bad(f"message index names channel {ch}, which the summary does not declare")
    if any(ref.index is None for ref in scan.chunks):
        return False  # valid, just unindexed: the linear scan finds the messages
    if stats is not None:
        stated = {k: v for k, v in stats.channel_message_counts.items() if v}
        if sum(counts.values()) != stats.message_count or (stated and stated != counts):
            raise _Bad("the message indexes do not add up to the statistics' message counts")
        scan.stated_counts = dict(stats.channel_message_counts)
    for mi in meta_idx:
        rec = _read_record(fh, mi.offset, mi.length, Opcode.METADATA, mr.Metadata)
        scan.metadata[rec.name] = dict(rec.metadata)
    for ai in att_idx:
        body = fh.read(ai.offset + 9, ai.length - 9)
        _add_attachment(scan, ai.offset, body)
    scan.summary_bytes = summary
    return True


def _chunk_from_index(fh: _File, scan: Scan, ci: mr.ChunkIndex, s_start: int) -> ChunkRef:
    if ci.chunk_start_offset < 8 or ci.chunk_start_offset + ci.chunk_length > s_start:
        raise _Bad(f"chunk index points at bytes {ci.chunk_start_offset}+{ci.chunk_length}, past the data section")
    head = fh.read(ci.chunk_start_offset, 9 + 40 + 64)
    op, length = _REC.unpack_from(head, 0)
    if op != Opcode.CHUNK or 9 + length != ci.chunk_length:
        raise _Bad(f"chunk index points at byte {ci.chunk_start_offset}, where no chunk of that length starts")
    start, end, usize, crc, clen = struct.unpack_from("<QQQII", head, 9)
    if clen > 64:
        raise _Bad(f"chunk at byte {ci.chunk_start_offset} has an impossible header")
    comp = head[9 + 32:9 + 32 + clen].decode("ascii", "replace")
    (dlen,) = struct.unpack_from("<Q", head, 9 + 32 + clen)
    doff = ci.chunk_start_offset + 9 + 32 + clen + 8
    if doff + dlen != ci.chunk_start_offset + ci.chunk_length:
        raise _Bad(f"chunk at byte {ci.chunk_start_offset}: data length does not match the record")
    ref = ChunkRef(ci.chunk_start_offset, ci.chunk_length, comp, usize, crc, start, end, doff, dlen)
    index: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    if ci.message_index_offsets:
        lo = min(ci.message_index_offsets.values())
        block = fh.read(lo, ci.message_index_length)
        if len(block) != ci.message_index_length:
            raise _Bad("message indexes run past the end of the file")
        for ch, off in ci.message_index_offsets.items():
            p = off - lo
            if p < 0 or p + 9 > len(block):
                raise _Bad("message index offset outside its block")
            op, length = _REC.unpack_from(block, p)
            if op != Opcode.MESSAGE_INDEX:
                raise _Bad(f"no message index record at byte {off}")
            cid, o, t = _parse_message_index(block[p + 9:p + 9 + length])
            if cid != ch:
                raise _Bad(f"message index at byte {off} is for channel {cid}, not {ch}")
            if len(o):
                index[ch] = (o, t)
        ref.index = index
    elif ci.message_index_length == 0 and ci.uncompressed_size == 0:
        ref.index = {}
    return ref


def _read_record(fh: _File, offset: int, length: int, opcode: int, cls: Any) -> Any:
    raw = fh.read(offset, length)
    if len(raw) < 9:
        raise _Bad(f"record at byte {offset} is past the end of the file")
    op, blen = _REC.unpack_from(raw, 0)
    if op != opcode or 9 + blen != length:
        raise _Bad(f"index points at byte {offset}, where no {cls.__name__} record starts")
    return _parse(cls, raw[9:])


def _add_attachment(scan: Scan, offset: int, body: bytes) -> None:
    try:
        att = _parse(mr.Attachment, body)
    except _Bad as err:
        scan.damage.append(Damage("attachment", offset, f"attachment record does not parse ({err}); skipped"))
        return
    (crc,) = struct.unpack_from("<I", body, len(body) - 4)
    if crc and zlib.crc32(body[:-4]) != crc:
        scan.damage.append(Damage("attachment", offset, f"attachment {att.name!r} fails its CRC check; skipped"))
        return
    scan.attachments.append(att)


# ---------------------------------------------------------------------------- linear scan

def _resync(fh: _File, start: int) -> int | None:
    """The offset of the next self-consistent Chunk record at or after ``start``, or None."""
    block = 1 << 20
    pos = start
    while pos < fh.size:
        buf = fh.read(pos, block + 64)
        i = buf.find(b"\x06", 0)
        while 0 <= i < min(block, len(buf)):
            q = pos + i
            head = fh.read(q, 9 + 40 + 64)
            if len(head) >= 9 + 40:
                _, length = _REC.unpack_from(head, 0)
                if q + 9 + length <= fh.size and length >= 40:
                    try:
                        start_ns, end_ns, usize, crc, clen = struct.unpack_from("<QQQII", head, 9)
                        if clen <= 16 and head[9 + 32:9 + 32 + clen].decode("ascii") in _KNOWN_COMPRESSION:
                            (dlen,) = struct.unpack_from("<Q", head, 9 + 32 + clen)
                            if 32 + clen + 8 + dlen == length and start_ns <= end_ns:
                                return q
                    except (struct.error, UnicodeDecodeError):
                        pass
            i = buf.find(b"\x06", i + 1)
        pos += block
    return None


class _Pending:
    """A chunk met by the linear scan, waiting for the MessageIndex records that follow it."""

    def __init__(self, ref: ChunkRef | None, bad: Damage | None) -> None:
        self.ref, self.bad = ref, bad
        self.index: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _settle(fh: _File, scan: Scan, pend: _Pending) -> None:
    """Keep a scanned chunk, or record it as damage with what its message indexes say.

    When its message indexes are there and name only channels already known, they are
    trusted and nothing is decompressed now (the CRC is checked when the chunk is read);
    otherwise the chunk is decompressed, CRC-checked and parsed to learn its channels.
    """
    ref, bad = pend.ref, pend.bad
    if ref is not None and bad is None:
        if pend.index and all(c in scan.channels for c in pend.index):
            ref.index = pend.index
            scan.chunks.append(ref)
            return
        try:
            ref.index = parse_records(read_chunk(fh, ref), scan)
            scan.chunks.append(ref)
            return
        except ChunkError as err:
            bad = Damage("chunk", ref.offset, f"{str(err).split(': ', 1)[-1]}; skipped", first_ns=ref.start_ns, last_ns=ref.end_ns)
        except _Bad as err:
            bad = Damage("chunk", ref.offset, f"chunk at byte {ref.offset}: records do not parse ({err}); skipped",
                         first_ns=ref.start_ns, last_ns=ref.end_ns)
    known = {c: v for c, v in pend.index.items() if c >= 0}
    if bad is not None:
        if known:
            bad.count = sum(len(o) for o, _ in known.values())
            bad.topics = tuple(_topic(scan, c) for c in sorted(known))
        scan.damage.append(bad)


def _linear_scan(fh: _File, scan: Scan) -> None:
    pos = len(MAGIC)
    pending: _Pending | None = None
    loose: list[tuple[int, int]] = []  # (record offset, record length) of messages outside chunks

    def settle(interrupted: bool = False) -> None:
        nonlocal pending
        if pending is not None:
            if interrupted:  # its message indexes may stop short of its channels: parse it
                pending.index[-1] = (np.zeros(0, np.int64), np.zeros(0, np.int64))
            _settle(fh, scan, pending)
            pending = None

    def flush_loose() -> None:
        if loose:
            lo, hi = loose[0][0], loose[-1][0] + loose[-1][1]
            scan.chunks.append(ChunkRef(lo, hi - lo, "", hi - lo, 0, 0, 0, lo, hi - lo, loose=True))
            loose.clear()

    while pos < fh.size:
        head = fh.read(pos, 9)
        if len(head) < 9:
            settle(interrupted=True)
            scan.damage.append(Damage(
                "truncated", pos,
                f"file ends at byte {fh.size}, inside the header of a record starting at byte {pos}",
            ))
            break
        op, length = _REC.unpack_from(head, 0)
        end = pos + 9 + length
        if op == 0 or Opcode.DATA_END < op < 0x80 or end > fh.size:
            settle(interrupted=True)
            flush_loose()
            nxt = _resync(fh, pos + 1)
            if nxt is None:
                if end > fh.size:
                    scan.damage.append(_truncated(fh, scan, pos, op, length))
                else:
                    scan.damage.append(Damage("corrupt", pos, f"record at byte {pos} has opcode {op:#x} and length {length}, which cannot be; nothing readable follows"))
                break
            scan.damage.append(Damage(
                "corrupt", pos,
                f"bytes {pos}..{nxt} do not parse as records (opcode {op:#x}, length {length}); "
                f"skipped to the next chunk at byte {nxt}; messages in between are lost",
            ))
            pos = nxt
            continue
        suspect = False
        if op not in (Opcode.MESSAGE_INDEX, Opcode.CHUNK):  # (a chunk settles the previous one below)
            settle(interrupted=op not in _AFTER_INDEXES)
        if op != Opcode.MESSAGE:
            flush_loose()
        if op == Opcode.CHUNK:
            body = fh.read(pos + 9, min(length, 9 + 40 + 64))
            start = endt = None
            try:
                start, endt, usize, crc, clen = struct.unpack_from("<QQQII", body, 0)
                if clen > 64:
                    raise _Bad("chunk compression name length is impossible")
                comp = body[32:32 + clen].decode("ascii")
                (dlen,) = struct.unpack_from("<Q", body, 32 + clen)
                doff = 32 + clen + 8
                if doff + dlen != length:
                    raise _Bad(f"chunk data length {dlen} does not match its record length")
                if comp not in _KNOWN_COMPRESSION:
                    raise _Bad(f"unknown compression {comp!r}")
                ref = ChunkRef(pos, 9 + length, comp, usize, crc, start, endt, pos + 9 + doff, dlen)
                settle()
                pending = _Pending(ref, None)
            except (struct.error, UnicodeDecodeError, _Bad) as err:
                settle(interrupted=True)  # maybe a damaged MessageIndex of the previous chunk
                times = {"first_ns": start, "last_ns": endt} if start is not None and start <= endt else {}
                pending = _Pending(None, Damage("chunk", pos, f"chunk at byte {pos}: header does not parse ({err}); skipped", **times))
                nxt = _resync(fh, pos + 1)
                if nxt is not None and nxt < end:  # its record length is not to be trusted either:
                    settle()                       # it would skip the good chunk found inside it
                    pos = nxt
                    continue
        elif op == Opcode.MESSAGE_INDEX:
            if pending is not None:
                try:
                    ch, o, t = _parse_message_index(fh.read(pos + 9, length))
                    if len(o):
                        pending.index[ch] = (o, t)
                except _Bad:
                    pending.index.clear()  # an unreadable index: parse the chunk instead
                    pending.index[-1] = (np.zeros(0, np.int64), np.zeros(0, np.int64))
                    suspect = True
        elif op == Opcode.MESSAGE:
            loose.append((pos, 9 + length))
        elif op in (Opcode.SCHEMA, Opcode.CHANNEL):
            try:
                _learn(scan, op, fh.read(pos + 9, length))
            except _Bad as err:
                scan.damage.append(Damage("corrupt", pos, f"record at byte {pos}: {err}; skipped"))
                suspect = True
        elif op == Opcode.HEADER:
            try:
                h = _parse(mr.Header, fh.read(pos + 9, length))
                scan.profile, scan.library = h.profile, h.library
            except _Bad:
                pass
        elif op == Opcode.METADATA:
            try:
                m = _parse(mr.Metadata, fh.read(pos + 9, length))
                scan.metadata[m.name] = dict(m.metadata)
            except _Bad as err:
                scan.damage.append(Damage("corrupt", pos, f"metadata record at byte {pos}: {err}; skipped"))
                suspect = True
        elif op == Opcode.ATTACHMENT:
            _add_attachment(scan, pos, fh.read(pos + 9, length))
        elif op in (Opcode.DATA_END, Opcode.FOOTER):
            nxt = _resync(fh, min(end, fh.size))
            if nxt is None:
                break
            settle(interrupted=True)  # a flipped opcode, not the end: chunks follow it
            scan.damage.append(Damage("corrupt", pos, f"record at byte {pos} reads as {'DataEnd' if op == Opcode.DATA_END else 'Footer'}"
                                      f" but a chunk follows at byte {nxt}; read on from there"))
            pos = nxt
            continue
        if suspect or op >= 0x80 or op in _SUMMARY_ONLY:  # unparsable, unknown or out of place: maybe a bad length
            nxt = _resync(fh, pos + 1)
            if nxt is not None and nxt < end:  # it would skip a good chunk: its length is damaged too
                settle(interrupted=True)
                scan.damage.append(Damage("corrupt", pos, f"record at byte {pos} (opcode {op:#x}) declares "
                                          f"{length} bytes, past the chunk at byte {nxt}; skipped to that chunk"))
                pos = nxt
                continue
        pos = end
    settle(interrupted=pos >= fh.size)  # the file ran out (no DataEnd/Footer) right after a chunk
    flush_loose()
    for ref in scan.chunks:
        if ref.loose:
            try:
                ref.index = parse_records(fh.read(ref.data_offset, ref.data_length), scan)
            except _Bad as err:
                scan.damage.append(Damage("corrupt", ref.offset, f"messages at byte {ref.offset}: {err}"))
                ref.index = {}
            times = [t for _, t in ref.index.values() if len(t)]
            if times:
                ref.start_ns = int(min(t.min() for t in times))
                ref.end_ns = int(max(t.max() for t in times))
    scan.damage.sort(key=lambda d: d.offset)


def _topic(scan: Scan, channel_id: int) -> str:
    ch = scan.channels.get(channel_id)
    return ch.topic if ch else f"<channel {channel_id}>"


_OPNAMES = {int(o): o.name.lower().replace("_", " ") for o in Opcode}


def _truncated(fh: _File, scan: Scan, pos: int, op: int, length: int) -> Damage:
    what = _OPNAMES.get(op, f"opcode {op:#x}")
    missing = pos + 9 + length - fh.size
    d = Damage(
        "truncated", pos,
        f"file ends at byte {fh.size}, {missing} bytes into a {what} record starting at byte {pos} "
        f"(declared {9 + length} bytes); it and everything after it (summary, footer) are lost",
    )
    if op == Opcode.CHUNK:
        head = fh.read(pos + 9, 16)
        if len(head) == 16:
            d.first_ns, d.last_ns = struct.unpack("<QQ", head)
            d.detail += (
                f"; the cut chunk held messages logged {d.first_ns}..{d.last_ns} ns"
            )
    return d


def scan(path: str | os.PathLike) -> Scan:
    """Read the structure of the MCAP file at ``path`` (see the module docstring).

    Returns:
        A :class:`Scan`; ``damage`` lists what could not be read.

    Raises:
        ScanError: the file is missing, unreadable, or does not start with the MCAP magic.
    """
    path = os.fspath(path)
    fh = open_file(path)
    try:
        head = fh.read(0, len(MAGIC))
        if head != MAGIC:
            what = "is empty" if fh.size == 0 else "is not an MCAP file (no MCAP magic at byte 0)"
            raise ScanError(f"{path}: {what}")
        result = Scan(path=path, size=fh.size)
        try:
            rec = fh.read(8, 9)
            if len(rec) == 9 and rec[0] == Opcode.HEADER:
                (hlen,) = struct.unpack_from("<Q", rec, 1)
                h = _parse(mr.Header, fh.read(17, min(hlen, 1 << 16)))
                result.profile, result.library = h.profile, h.library
        except _Bad:
            pass
        result.used_summary = _read_summary(fh, result)
        if not result.used_summary:  # (schemas and channels of a CRC-checked summary are kept)
            result.chunks.clear()
            result.metadata.clear()
            result.attachments.clear()
            _linear_scan(fh, result)
        return result
    finally:
        fh.close()
