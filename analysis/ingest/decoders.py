"""Channel decoders, one small factory per message encoding (a registry, not an if-chain).

A channel decoder turns the payloads of one channel, given chunk by chunk as
``(buffer, payload starts, payload lengths)``, into columns keyed by leaf name. ``leaf_keys``
lists the names the schema declares (None when only the data can tell, e.g. JSON without a
schema). Add an encoding by registering a factory in :data:`DECODERS`.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any, Protocol

import numpy as np
import orjson

from analysis.ingest import rows as rowcols
from analysis.ingest.cdr import CdrError, make_decoder
from analysis.ingest.errors import IngestError
from analysis.ingest.ros2msg import main_type, parse_schema

Batch = tuple[bytes, np.ndarray, np.ndarray]


class DecoderError(IngestError):
    """A channel's encoding is unsupported or its payloads do not decode."""


class ChannelDecoder(Protocol):
    leaf_keys: list[str] | None
    fast: bool

    def start(self, total: int, keys: list[str] | None) -> Any:
        ...

    def feed(self, state: Any, buf: bytes, starts: np.ndarray, lens: np.ndarray) -> None:
        ...

    def finish(self, state: Any) -> dict[str, np.ndarray]:
        ...


class Ros2Decoder:
    """ROS 2 CDR payloads (``cdr`` message encoding, ``ros2msg`` schema)."""

    def __init__(self, schema: Any, where: str) -> None:
        text = schema.data.decode("utf-8", "replace")
        defs = parse_schema(schema.name, text, where)
        self.typ = main_type(schema.name)
        self.dec = make_decoder(defs, self.typ)
        self.fast = self.dec.fast
        self.leaf_keys = [leaf.key for leaf in self.dec.leaves]

    @staticmethod
    def _endian_runs(buf: bytes, starts: np.ndarray, lens: np.ndarray) -> list[tuple[slice, bool]]:
        if (lens < 4).any():
            raise CdrError("a payload is shorter than the 4-byte CDR encapsulation header")
        arr = np.frombuffer(buf, np.uint8)
        b0, b1 = arr[starts], arr[starts + 1]
        if (b0 != 0).any() or (b1 > 1).any():
            i = int(np.flatnonzero((b0 != 0) | (b1 > 1))[0])
            raise CdrError(f"unsupported CDR encapsulation {int(b0[i]):#04x}{int(b1[i]):02x} (only plain CDR, little or big endian)")
        little = b1 == 1
        cuts = np.flatnonzero(np.diff(little.view(np.int8))) + 1
        edges = [0, *cuts.tolist(), len(starts)]
        return [(slice(a, b), bool(little[a])) for a, b in zip(edges[:-1], edges[1:]) if b > a]

    def start(self, total: int, keys: list[str] | None) -> Any:
        keys = self.leaf_keys if keys is None else keys
        if self.fast:
            return {"out": self.dec.alloc(total, keys), "row": 0, "total": total}
        return {"lists": self.dec.start(), "keys": keys}

    def feed(self, st: Any, buf: bytes, starts: np.ndarray, lens: np.ndarray) -> None:
        for sl, little in self._endian_runs(buf, starts, lens):
            if self.fast:
                n = sl.stop - sl.start
                if st["row"] + n > st["total"]:  # a repaired index found more: grow
                    st["total"] = max(2 * st["total"], st["row"] + n)
                    st["out"] = {k: _grown(v, st["total"]) for k, v in st["out"].items()}
                self.dec.fill(st["out"], st["row"], buf, starts[sl] + 4, lens[sl] - 4, little)
                st["row"] += n
            else:
                self.dec.feed(st["lists"], buf, starts[sl] + 4, little)

    def finish(self, st: Any) -> dict[str, np.ndarray]:
        if self.fast:
            out, row = st["out"], st["row"]
            return out if row == st["total"] else {k: v[:row].copy() for k, v in out.items()}
        return self.dec.finish(st["lists"], st["keys"])

    def decode(self, batches: Iterable[Batch], total: int, keys: list[str] | None) -> dict[str, np.ndarray]:
        return _decode_all(self, batches, total, keys)


def _grown(a: np.ndarray, n: int) -> np.ndarray:
    out = np.empty((n,) + a.shape[1:], a.dtype)
    out[: len(a)] = a
    return out


def _decode_all(dec: Any, batches: Iterable[Batch], total: int, keys: list[str] | None) -> dict[str, np.ndarray]:
    st = dec.start(total, keys)
    for buf, starts, lens in batches:
        dec.feed(st, buf, starts, lens)
    return dec.finish(st)


def _json_schema_keys(schema: dict[str, Any], prefix: str = "", depth: int = 0) -> list[str]:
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


class JsonDecoder:
    """JSON payloads (``json`` message encoding; a ``jsonschema`` names the fields)."""

    fast = False

    def __init__(self, schema: Any, where: str) -> None:
        self.leaf_keys = None
        if schema is not None and schema.data:
            try:
                keys = _json_schema_keys(orjson.loads(schema.data))
            except orjson.JSONDecodeError as err:
                raise DecoderError(f"{where}: its JSON schema does not parse ({err})") from err
            self.leaf_keys = keys or None

    def start(self, total: int, keys: list[str] | None) -> Any:
        return {"rows": [], "keys": keys}

    def feed(self, st: Any, buf: bytes, starts: np.ndarray, lens: np.ndarray) -> None:
        rows, loads, mv = st["rows"], orjson.loads, memoryview(buf)
        for s, n in zip(starts.tolist(), lens.tolist()):
            try:
                obj = loads(mv[s:s + n])
            except orjson.JSONDecodeError as err:
                raise DecoderError(f"message {len(rows)} is not valid JSON ({err})") from err
            rows.append(obj if isinstance(obj, dict) else {"value": obj})

    def finish(self, st: Any) -> dict[str, np.ndarray]:
        return rowcols.columns(st["rows"], st["keys"])

    def decode(self, batches: Iterable[Batch], total: int, keys: list[str] | None) -> dict[str, np.ndarray]:
        return _decode_all(self, batches, total, keys)


def _pb_is_repeated(f: Any) -> bool:
    rep = getattr(f, "is_repeated", None)
    return bool(rep) if rep is not None else f.label == f.LABEL_REPEATED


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

    def __init__(self, schema: Any, where: str) -> None:
        from mcap_protobuf.decoder import DecoderFactory

        try:
            self._decode = DecoderFactory().decoder_for("protobuf", schema)
            if self._decode is None:
                raise DecoderError(f"{where}: mcap-protobuf-support cannot decode schema {schema.name}")
            self._cls = None
        except DecoderError:
            raise
        except Exception as err:
            raise DecoderError(f"{where}: protobuf schema {schema.name} does not load ({err})") from err
        self.leaf_keys = None
        self._schema_name = schema.name

    def start(self, total: int, keys: list[str] | None) -> Any:
        return {"rows": [], "keys": keys}

    def feed(self, st: Any, buf: bytes, starts: np.ndarray, lens: np.ndarray) -> None:
        rows, mv = st["rows"], memoryview(buf)
        for s, n in zip(starts.tolist(), lens.tolist()):
            try:
                msg = self._decode(bytes(mv[s:s + n]))
            except Exception as err:
                raise DecoderError(f"message {len(rows)} does not parse as {self._schema_name} ({err})") from err
            if self.leaf_keys is None:
                self.leaf_keys = _pb_keys(msg.DESCRIPTOR)
            rows.append(_pb_to_dict(msg))

    def finish(self, st: Any) -> dict[str, np.ndarray]:
        return rowcols.columns(st["rows"], st["keys"] if st["keys"] is not None else self.leaf_keys)

    def decode(self, batches: Iterable[Batch], total: int, keys: list[str] | None) -> dict[str, np.ndarray]:
        return _decode_all(self, batches, total, keys)


Factory = Callable[[Any, str], ChannelDecoder]

#: message encoding -> (accepted schema encodings, factory)
DECODERS: dict[str, tuple[tuple[str, ...], Factory]] = {
    "cdr": (("ros2msg",), Ros2Decoder),
    "json": (("jsonschema", ""), JsonDecoder),
    "protobuf": (("protobuf",), ProtobufDecoder),
}


def decoder_for(message_encoding: str, schema: Any, where: str) -> ChannelDecoder:
    """The decoder of one channel.

    Raises:
        DecoderError: the encoding (or its schema encoding) is not supported, or the schema
            does not parse; the message names ``where`` (file and topic).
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
        return factory(schema, where)
    except IngestError as err:
        if str(err).startswith(where):
            raise DecoderError(str(err)) from err
        raise DecoderError(f"{where}: {err}") from err
