"""Channel decoders, one small factory per message encoding (a registry, not an if-chain).

A channel decoder turns the payloads of one channel into columns keyed by leaf name.
:meth:`ChannelDecoder.sink` starts one decode; the sink is then fed chunk by chunk as
``(buffer, payload starts, payload lengths)`` and returns the payloads it could not decode
(:class:`Rejected`: their positions in that batch and why), so one bad message is damage of
that message while the rest of the channel decodes. ``leaf_keys`` lists the names the schema
declares (None when only the data can tell, e.g. JSON without a schema). Add an encoding by
registering a factory in :data:`DECODERS`.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import orjson

from analysis.ingest import rows as rowcols
from analysis.ingest.cdr import FixedDecoder, GeneralDecoder, make_decoder, reason
from analysis.ingest.errors import IngestError
from analysis.ingest.limits import DEFAULT_LIMITS, Limits
from analysis.ingest.ros2msg import check_size, main_type, parse_schema

if TYPE_CHECKING:
    from analysis.ingest.records import Schema

Columns = dict[str, np.ndarray]


class DecoderError(IngestError):
    """A channel's encoding is unsupported, its schema does not load, or its values do not form columns."""


@dataclass(frozen=True)
class Rejected:
    """Payloads of one batch that did not decode: positions in the batch, and the first's reason."""

    index: np.ndarray
    reason: str


class Sink(Protocol):
    """One decode of one channel in progress."""

    def feed(self, buf: bytes, starts: np.ndarray, lens: np.ndarray) -> Rejected | None:
        """Decode the payloads ``buf[starts[i]:starts[i] + lens[i]]``; the ones that do not decode."""
        ...

    def finish(self) -> Columns:
        """The columns of everything fed (raises :class:`DecoderError` if they cannot be built)."""
        ...


class ChannelDecoder(Protocol):
    """The decoder of one channel's encoding and schema."""

    leaf_keys: list[str] | None
    fast: bool

    def sink(self, total: int, keys: list[str] | None) -> Sink:
        """Start decoding about ``total`` messages into the columns ``keys`` (None: all)."""
        ...


class DecoderBudget:
    """What the decoders of one file may cost together (``Limits.max_decoders`` and
    ``Limits.max_decoder_fields``), charged before a decoder is built.

    Once a decoder has been refused for the budget, every later one is too (the refusal names
    the bound), so the refusals of a file of 65,535 schemas cost no parsing each.
    """

    def __init__(self, limits: Limits = DEFAULT_LIMITS) -> None:
        self.limits = limits
        self.decoders = 0
        self.fields = 0
        self.spent: str | None = None

    def check(self) -> None:
        """Raises DecoderError once the budget is spent."""
        if self.spent is not None:
            raise DecoderError(self.spent)

    def charge(self, fields: int) -> None:
        """Count one more decoder of ``fields`` fields, or refuse it (DecoderError)."""
        self.check()
        lim = self.limits
        if self.decoders + 1 > lim.max_decoders:
            self.spent = (f"not decoded: this file needs more than {lim.max_decoders} decoders (one per distinct "
                          f"schema; Limits.max_decoders)")
        elif self.fields + fields > lim.max_decoder_fields:
            self.spent = (f"not decoded: this file's decoders would expand to more than {lim.max_decoder_fields} "
                          f"fields together ({self.decoders} decoders built so far; Limits.max_decoder_fields)")
        self.check()
        self.decoders += 1
        self.fields += fields


# ---------------------------------------------------------------------------- ROS 2 CDR

class Ros2Decoder:
    """ROS 2 CDR payloads (``cdr`` message encoding, ``ros2msg`` schema)."""

    def __init__(self, schema: Schema | None, where: str, limits: Limits = DEFAULT_LIMITS,
                 budget: DecoderBudget | None = None) -> None:
        if schema is None:
            raise DecoderError(f"{where}: a cdr channel needs a ros2msg schema")
        text = schema.data.decode("utf-8", "replace")
        defs = parse_schema(schema.name, text, where)
        self.typ = main_type(schema.name)
        n_fields = check_size(defs, self.typ, limits.max_schema_fields, limits.max_chunk_bytes)
        if budget is not None:
            budget.charge(n_fields)  # before the (costly) compilation
        self.dec: FixedDecoder | GeneralDecoder = make_decoder(defs, self.typ)
        self.fast = self.dec.fast
        self.leaf_keys: list[str] | None = [leaf.key for leaf in self.dec.leaves]

    def sink(self, total: int, keys: list[str] | None) -> Sink:
        chosen = self.leaf_keys if keys is None else keys
        assert chosen is not None
        if isinstance(self.dec, FixedDecoder):
            return _FixedSink(self.dec, total, chosen)
        return _GeneralSink(self.dec, chosen)


def _encapsulation(buf: bytes, starts: np.ndarray, lens: np.ndarray, need: int) -> tuple[np.ndarray, np.ndarray, str]:
    """(valid, little endian) per payload: plain CDR header and at least ``need`` bytes after it."""
    ok = lens >= 4 + need
    arr = np.frombuffer(buf, np.uint8)
    if ok.all():
        b0, b1 = arr[starts], arr[starts + 1]
    else:
        safe = np.where(lens >= 2, starts, 0)
        b0, b1 = arr[safe], arr[safe + 1]
    good_header = (b0 == 0) & (b1 <= 1)
    valid = ok & good_header
    why = ""
    if not valid.all():
        i = int(np.flatnonzero(~valid)[0])
        if lens[i] < 4:
            why = f"a payload of {int(lens[i])} bytes is shorter than the 4-byte CDR encapsulation header"
        elif not good_header[i]:
            why = f"unsupported CDR encapsulation {int(b0[i]):#04x}{int(b1[i]):02x} (only plain CDR, little or big endian)"
        else:
            why = f"a payload of {int(lens[i]) - 4} bytes, where its fixed-size type needs {need}"
    return valid, b1 == 1, why


def _runs(little: np.ndarray) -> list[tuple[slice, bool]]:
    """Stretches of one byte order (usually one)."""
    if little.all() or not little.any():
        return [(slice(0, len(little)), bool(little[0]))] if len(little) else []
    cuts = np.flatnonzero(np.diff(little.view(np.int8))) + 1
    edges = [0, *cuts.tolist(), len(little)]
    return [(slice(a, b), bool(little[a])) for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]


class _FixedSink:
    def __init__(self, dec: FixedDecoder, total: int, keys: list[str]) -> None:
        self.dec, self.total, self.row = dec, total, 0
        self.out = dec.alloc(total, keys)

    def feed(self, buf: bytes, starts: np.ndarray, lens: np.ndarray) -> Rejected | None:
        valid, little, why = _encapsulation(buf, starts, lens, self.dec.layout.size)
        rejected = None
        if not valid.all():
            rejected = Rejected(np.flatnonzero(~valid), why)
            starts, lens, little = starts[valid], lens[valid], little[valid]
        for sl, le in _runs(little):
            n = sl.stop - sl.start
            if self.row + n > self.total:  # a repaired index found more: grow
                self.total = max(2 * self.total, self.row + n)
                self.out = {k: _grown(v, self.total) for k, v in self.out.items()}
            self.dec.fill(self.out, self.row, buf, starts[sl] + 4, lens[sl] - 4, le)
            self.row += n
        return rejected

    def finish(self) -> Columns:
        out, row = self.out, self.row
        return out if row == self.total else {k: v[:row].copy() for k, v in out.items()}


class _GeneralSink:
    def __init__(self, dec: GeneralDecoder, keys: list[str]) -> None:
        self.dec, self.keys = dec, keys
        self.lists = dec.start()

    def feed(self, buf: bytes, starts: np.ndarray, lens: np.ndarray) -> Rejected | None:
        valid, little, why = _encapsulation(buf, starts, lens, 0)
        bad: list[np.ndarray] = []
        if not valid.all():
            bad.append(np.flatnonzero(~valid))
            keep = np.flatnonzero(valid)
            starts, lens, little = starts[keep], lens[keep], little[keep]
        else:
            keep = None
        for sl, le in _runs(little):
            s = starts[sl] + 4
            failed, errs = self.dec.feed(self.lists, buf, s, starts[sl] + lens[sl], le)
            if failed:
                pos = np.asarray(failed, np.int64) + sl.start
                bad.append(keep[pos] if keep is not None else pos)
                why = why or reason(errs[0])
        if not bad:
            return None
        return Rejected(np.sort(np.concatenate(bad)), why)

    def finish(self) -> Columns:
        return self.dec.finish(self.lists, self.keys)


def _grown(a: np.ndarray, n: int) -> np.ndarray:
    out = np.empty((n,) + a.shape[1:], a.dtype)
    out[: len(a)] = a
    return out


# ---------------------------------------------------------------------------- JSON

def _json_schema_keys(schema: Any, prefix: str = "", depth: int = 0) -> list[str]:
    props = schema.get("properties") if isinstance(schema, dict) else None
    if not isinstance(props, dict) or depth > 32:
        return []
    keys: list[str] = []
    for name, sub in props.items():
        sub = sub if isinstance(sub, dict) else {}
        if sub.get("type") == "object" and isinstance(sub.get("properties"), dict):
            keys.extend(_json_schema_keys(sub, f"{prefix}{name}.", depth + 1))
        else:
            keys.append(prefix + name)
    return keys


class _RowSink:
    """Payloads parsed one by one into dict rows, then turned into columns (:mod:`~analysis.ingest.rows`)."""

    def __init__(self, parse: Callable[[memoryview], dict[str, Any]], keys: Callable[[], list[str] | None],
                 max_fields: int) -> None:
        self.parse, self.keys, self.max_fields = parse, keys, max_fields
        self.rows: list[dict[str, Any]] = []

    def feed(self, buf: bytes, starts: np.ndarray, lens: np.ndarray) -> Rejected | None:
        mv = memoryview(buf)
        bad: list[int] = []
        why = ""
        for i, (s, n) in enumerate(zip(starts.tolist(), lens.tolist(), strict=True)):
            try:
                self.rows.append(self.parse(mv[s:s + n]))
            except DecoderError as err:
                bad.append(i)
                why = why or str(err)
        return Rejected(np.asarray(bad, np.int64), why) if bad else None

    def finish(self) -> Columns:
        try:
            return rowcols.columns(self.rows, self.keys(), self.max_fields)
        except rowcols.TooManyFields as err:
            raise DecoderError(f"its messages have more than {self.max_fields} distinct fields "
                               "(Limits.max_schema_fields); not decoded") from err


class JsonDecoder:
    """JSON payloads (``json`` message encoding; a ``jsonschema`` names the fields)."""

    fast = False

    def __init__(self, schema: Schema | None, where: str, limits: Limits = DEFAULT_LIMITS,
                 budget: DecoderBudget | None = None) -> None:
        if budget is not None:
            budget.charge(1)
        self.leaf_keys: list[str] | None = None
        self.max_fields = limits.max_schema_fields
        if schema is not None and schema.data:
            try:
                keys = _json_schema_keys(orjson.loads(schema.data))
            except orjson.JSONDecodeError as err:
                raise DecoderError(f"{where}: its JSON schema does not parse ({err})") from err
            self.leaf_keys = keys or None

    @staticmethod
    def _parse(data: memoryview) -> dict[str, Any]:
        try:
            obj = orjson.loads(data)
        except orjson.JSONDecodeError as err:
            raise DecoderError(f"a message is not valid JSON ({err})") from err
        return obj if isinstance(obj, dict) else {"value": obj}

    def sink(self, total: int, keys: list[str] | None) -> Sink:
        return _RowSink(self._parse, lambda: keys, self.max_fields)


# ---------------------------------------------------------------------------- protobuf

def _pb_is_repeated(f: Any) -> bool:
    rep = getattr(f, "is_repeated", None)
    return bool(rep) if rep is not None else bool(f.label == f.LABEL_REPEATED)


def _pb_to_dict(msg: Any, depth: int = 0) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in msg.DESCRIPTOR.fields:
        v = getattr(msg, f.name)
        if f.message_type is not None:
            if f.message_type.GetOptions().map_entry:
                out[f.name] = {str(k): (val if not hasattr(val, "DESCRIPTOR") else _pb_to_dict(val, depth + 1)) for k, val in v.items()}
            elif _pb_is_repeated(f):
                out[f.name] = [_pb_to_dict(x, depth + 1) for x in v]
            else:
                out[f.name] = _pb_to_dict(v, depth + 1)
        elif _pb_is_repeated(f):
            out[f.name] = list(v)
        else:
            out[f.name] = v
    return out


def _pb_keys(desc: Any, prefix: str = "", depth: int = 0) -> list[str]:
    keys: list[str] = []
    for f in desc.fields:
        if f.message_type is not None and not f.message_type.GetOptions().map_entry and depth < 16:
            keys.extend(_pb_keys(f.message_type, f"{prefix}{f.name}.", depth + 1))
        else:
            keys.append(prefix + f.name)
    return keys


class ProtobufDecoder:
    """Protobuf payloads (``protobuf`` encoding, a FileDescriptorSet schema), via mcap-protobuf-support."""

    fast = False

    def __init__(self, schema: Schema | None, where: str, limits: Limits = DEFAULT_LIMITS,
                 budget: DecoderBudget | None = None) -> None:
        from mcap.records import Schema as McapSchema
        from mcap_protobuf.decoder import DecoderFactory

        if schema is None:
            raise DecoderError(f"{where}: a protobuf channel needs a protobuf schema")
        if budget is not None:
            budget.charge(1)
        try:
            decode = DecoderFactory().decoder_for("protobuf", McapSchema(id=schema.id, name=schema.name, encoding=schema.encoding,
                                                                data=schema.data))
        except Exception as err:  # any failure to load a descriptor set: the channel does not decode
            raise DecoderError(f"{where}: protobuf schema {schema.name} does not load ({err})") from err
        if decode is None:
            raise DecoderError(f"{where}: mcap-protobuf-support cannot decode schema {schema.name}")
        self._decode: Callable[[bytes], Any] = decode
        self.leaf_keys: list[str] | None = None
        self.max_fields = limits.max_schema_fields
        self._schema_name = schema.name

    def _parse(self, data: memoryview) -> dict[str, Any]:
        try:
            msg = self._decode(bytes(data))
        except Exception as err:  # protobuf's DecodeError and friends: this message does not parse
            raise DecoderError(f"a message does not parse as {self._schema_name} ({err})") from err
        if self.leaf_keys is None:
            self.leaf_keys = _pb_keys(msg.DESCRIPTOR)
        return _pb_to_dict(msg)

    def sink(self, total: int, keys: list[str] | None) -> Sink:
        return _RowSink(self._parse, lambda: keys if keys is not None else self.leaf_keys, self.max_fields)


Factory = Callable[["Schema | None", str, Limits, "DecoderBudget | None"], ChannelDecoder]

#: message encoding -> (accepted schema encodings, factory)
DECODERS: dict[str, tuple[tuple[str, ...], Factory]] = {
    "cdr": (("ros2msg",), Ros2Decoder),
    "json": (("jsonschema", ""), JsonDecoder),
    "protobuf": (("protobuf",), ProtobufDecoder),
}


def decoder_for(message_encoding: str, schema: Schema | None, where: str, limits: Limits = DEFAULT_LIMITS,
                budget: DecoderBudget | None = None) -> ChannelDecoder:
    """The decoder of one channel.

    Args:
        message_encoding: the channel's message encoding.
        schema: its Schema record (None for a channel without one).
        where: the file and topic, for error messages.
        limits: the bounds a schema must stay within (``max_schema_fields``).
        budget: what the file's decoders may still cost (``max_decoders``,
            ``max_decoder_fields``); None: no per-file bound.

    Raises:
        DecoderError: the encoding (or its schema encoding) is not supported, or the schema
            does not parse or exceeds a bound; the message names ``where`` (file and topic).
    """
    entry = DECODERS.get(message_encoding)
    if entry is None:
        known = ", ".join(sorted(DECODERS))
        raise DecoderError(f"{where}: message encoding {message_encoding!r} is not supported (known: {known})")
    schema_encs, factory = entry
    enc = schema.encoding if schema is not None else ""
    if enc not in schema_encs:
        raise DecoderError(f"{where}: message encoding {message_encoding!r} with schema encoding {enc!r} is not supported")
    try:
        if budget is not None:
            budget.check()  # a spent budget refuses before any schema is parsed
        return factory(schema, where, limits, budget)
    except IngestError as err:
        if str(err).startswith(where):
            raise DecoderError(str(err)) from err
        raise DecoderError(f"{where}: {err}") from err
