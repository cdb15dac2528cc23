"""Parse ROS 2 ``.msg`` definitions as MCAP stores them (``ros2msg`` schema encoding).

A schema's text is the main definition, then each dependency after a line of ``=`` and a
``MSG: pkg/Name`` line. Field lines are ``TYPE NAME [DEFAULT]``; constants ``TYPE NAME=VALUE``
(their values, and default values including quoted strings and ``[a, b]`` arrays, are parsed
and kept but never change the wire format). Types: primitives, ``string<=N``, arrays ``T[N]``,
sequences ``T[]`` and bounded ``T[<=N]``, and message types written ``pkg/Name``,
``pkg/msg/Name`` or ``Name`` (same package).

Service events. rosbag2 (Iron, Jazzy) records ``pkg/srv/X_Event`` channels whose schema text is
the *service* definition (request fields, ``---``, response fields) instead of the event
message; mcap-ros2-support and rosbags both fail on it. The wire format is the event message:
``service_msgs/ServiceEventInfo info``, ``X_Request[<=1] request``, ``X_Response[<=1] response``;
:func:`parse_schema` builds exactly that.
"""
from __future__ import annotations

import ast
import re
from dataclasses import dataclass, field

from analysis.ingest.errors import IngestError

#: primitive -> (numpy dtype char, size in bytes)
PRIMITIVES: dict[str, tuple[str, int]] = {
    "bool": ("u1", 1), "byte": ("u1", 1), "char": ("u1", 1), "octet": ("u1", 1),
    "int8": ("i1", 1), "uint8": ("u1", 1), "int16": ("i2", 2), "uint16": ("u2", 2),
    "int32": ("i4", 4), "uint32": ("u4", 4), "int64": ("i8", 8), "uint64": ("u8", 8),
    "float32": ("f4", 4), "float64": ("f8", 8),
}
STRINGS = ("string", "wstring")
#: deepest nesting of message types a decoder is built for (the decoders' own bound)
MAX_NESTING = 32
#: the member rosidl gives a message without fields
EMPTY_MEMBER = "structure_needs_at_least_one_member"

_BUILTIN = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec\n",
    "builtin_interfaces/Duration": "int32 sec\nuint32 nanosec\n",
    "service_msgs/ServiceEventInfo": (
        "uint8 REQUEST_SENT=0\nuint8 REQUEST_RECEIVED=1\nuint8 RESPONSE_SENT=2\nuint8 RESPONSE_RECEIVED=3\n"
        "uint8 event_type\nbuiltin_interfaces/Time stamp\nchar[16] client_gid\nint64 sequence_number\n"
    ),
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
}


class SchemaError(IngestError):
    """A ``.msg`` definition does not parse or names a type it does not define."""


@dataclass(frozen=True)
class Field:
    """One field: ``type`` is a primitive, ``string``/``wstring`` or a full ``pkg/Name``.

    ``array`` is None for a scalar, an int N for ``T[N]``, or -1 for a sequence (``bound`` its
    ``<=N`` when bounded).
    """

    name: str
    type: str
    array: int | None = None
    bound: int | None = None
    default: object = None

    @property
    def is_sequence(self) -> bool:
        return self.array == -1

    @property
    def is_primitive(self) -> bool:
        return self.type in PRIMITIVES


@dataclass
class MsgDef:
    name: str
    fields: list[Field] = field(default_factory=list)
    constants: dict[str, object] = field(default_factory=dict)


_LINE = re.compile(r"^\s*([A-Za-z_][\w/]*(?:<=\d+)?(?:\[[^\]]*\])?)\s+([A-Za-z_]\w*)\s*(=)?\s*(.*?)\s*$")
_ARR = re.compile(r"^(.*?)\[(<=)?(\d*)\]$")


def _strip_comment(text: str) -> str:
    """Drop a trailing ``# comment`` that is not inside quotes."""
    quote = None
    for i, c in enumerate(text):
        if quote:
            if c == "\\":
                continue
            if c == quote and text[i - 1] != "\\":
                quote = None
        elif c in "'\"":
            quote = c
        elif c == "#":
            return text[:i].rstrip()
    return text.strip()


def _value(text: str, base: str) -> object:
    """Parse a constant or default value; unparsable text is kept as text."""
    if not text:
        return None
    if base in STRINGS or base.startswith("string<="):
        if text[:1] in "'\"":
            try:
                return ast.literal_eval(text)
            except (ValueError, SyntaxError):
                return text[1:-1]
        return text
    t = text.replace("true", "True").replace("false", "False")
    try:
        return ast.literal_eval(t)
    except (ValueError, SyntaxError):
        return text


def _resolve(typ: str, package: str) -> str:
    if typ in PRIMITIVES or typ in STRINGS:
        return typ
    if typ == "Header":
        return "std_msgs/Header"
    if typ in ("time", "duration"):
        return "builtin_interfaces/" + typ.capitalize()
    parts = typ.split("/")
    if len(parts) == 3:
        return f"{parts[0]}/{parts[2]}"
    if len(parts) == 1:
        return f"{package}/{typ}"
    return typ


def _short(name: str) -> str:
    parts = name.split("/")
    return f"{parts[0]}/{parts[-1]}" if len(parts) >= 2 else name


def _parse_body(name: str, text: str, where: str) -> MsgDef:
    msg = MsgDef(name)
    package = name.split("/")[0]
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        m = _LINE.match(line)
        if not m:
            raise SchemaError(f"{where}: definition of {name}, line {lineno}: cannot parse {raw.strip()!r}")
        typ, fname, eq, rest = m.groups()
        if eq:  # constant: strings keep the whole rest of the line
            base = typ.split("<=")[0]
            msg.constants[fname] = _value(rest if base in STRINGS else _strip_comment(rest), base)
            continue
        rest = _strip_comment(rest)
        array = bound = None
        am = _ARR.match(typ)
        if am:
            typ, le, num = am.groups()
            if le:
                array, bound = -1, int(num)
            elif num:
                array = int(num)
            else:
                array = -1
        base = typ.split("<=")[0]  # bounded string: same wire format
        if base not in PRIMITIVES and base not in STRINGS:
            base = _resolve(base, package)
        msg.fields.append(Field(fname, base, array, bound, _value(rest, typ) if rest else None))
    if not msg.fields:
        # as rosidl does when converting to IDL: an empty struct carries one uint8 on the wire
        msg.fields.append(Field(EMPTY_MEMBER, "uint8"))
    return msg


def parse_schema(name: str, text: str, where: str = "<schema>") -> dict[str, MsgDef]:
    """All message definitions in a ``ros2msg`` schema, keyed by ``pkg/Name``.

    The main type is under ``_short(name)`` (``pkg/msg/Name`` -> ``pkg/Name``), also returned
    as the first key.

    Args:
        name: the schema name (``pkg/msg/Name``, legacy ``pkg/Name``, or ``pkg/srv/X_Event``).
        text: the schema data as text.
        where: the file and channel, for error messages.

    Raises:
        SchemaError: a line does not parse, or a field names a type defined nowhere.
    """
    main = _short(name)
    sections = re.split(r"^=+\s*$", text, flags=re.M)
    defs: dict[str, MsgDef] = {}
    first = sections[0]
    for sec in sections[1:]:
        lines = sec.strip("\n").splitlines()
        while lines and not lines[0].strip():
            lines.pop(0)
        if not lines or not lines[0].startswith("MSG:"):
            raise SchemaError(f"{where}: schema {name}: a dependency section lacks its 'MSG: pkg/Name' line")
        dep = _short(lines[0][4:].strip())
        defs[dep] = _parse_body(dep, "\n".join(lines[1:]), where)
    if re.search(r"^---\s*$", first, flags=re.M):
        if not main.endswith("_Event"):
            raise SchemaError(f"{where}: schema {name} holds a service definition ('---') but is not a service event")
        req_text, resp_text = re.split(r"^---\s*$", first, maxsplit=1, flags=re.M)
        stem = main[: -len("_Event")]
        defs[stem + "_Request"] = _parse_body(stem + "_Request", req_text, where)
        defs[stem + "_Response"] = _parse_body(stem + "_Response", resp_text, where)
        first = (
            "service_msgs/ServiceEventInfo info\n"
            f"{stem.split('/')[-1]}_Request[<=1] request\n{stem.split('/')[-1]}_Response[<=1] response\n"
        )
    out = {main: _parse_body(main, first, where)}
    out.update(defs)
    for bname, btext in _BUILTIN.items():
        if bname not in out:
            out[bname] = _parse_body(bname, btext, where)
    # check every referenced type exists (fall back to a unique short-name match)
    shorts: dict[str, list[str]] = {}
    for k in out:
        shorts.setdefault(k.split("/")[-1], []).append(k)
    for d in list(out.values()):
        for i, f in enumerate(d.fields):
            if f.type in PRIMITIVES or f.type in STRINGS or f.type in out:
                continue
            cands = shorts.get(f.type.split("/")[-1], [])
            if len(cands) == 1:
                d.fields[i] = Field(f.name, cands[0], f.array, f.bound, f.default)
            else:
                raise SchemaError(f"{where}: schema {name}: field {d.name}.{f.name} has type {f.type}, defined nowhere in the schema")
    return out


def is_fixed(defs: dict[str, MsgDef], typ: str) -> bool:
    """True when every message of ``typ`` has the same size (no strings, no sequences).

    Iterative (an explicit stack), so a deep chain of nested types costs no Python recursion;
    :func:`check_size` bounds the depth before any decoder is built.
    """
    seen: set[str] = set()
    stack = [typ]
    while stack:
        t = stack.pop()
        if t in seen:
            continue
        seen.add(t)
        for f in defs[t].fields:
            if f.is_sequence or f.type in STRINGS:
                return False
            if not f.is_primitive:
                stack.append(f.type)
    return True


def main_type(name: str) -> str:
    """The key :func:`parse_schema` stores the schema's own type under."""
    return _short(name)


def _too_deep(typ: str, max_depth: int) -> SchemaError:
    return SchemaError(f"type {typ} nests message types more than {max_depth} levels deep; not decoded")


def check_size(defs: dict[str, MsgDef], typ: str, max_fields: int, max_bytes: int,
               max_depth: int = MAX_NESTING) -> int:
    """Refuse a type whose layout is too large to decode: a bound on work, not on the wire format.

    Counts the fields ``typ`` expands to (a nested type once per place it appears, a fixed
    array of messages or strings once per element; a sequence's elements are bounded by the
    bytes of each message instead), the smallest size a message of it can have on the wire,
    and how deep its message types nest. Each is computed per type once (memoised), so a
    schema of K types that each hold two fields of the next is checked in K steps, although
    it expands to 2**K fields. The walk is iterative (an explicit stack, no Python
    recursion), so a chain of thousands of nested types is refused in one line, not a
    RecursionError.

    Returns:
        The number of fields the type expands to (what its decoder will cost).

    Raises:
        SchemaError: the type nests more than ``max_depth`` levels, expands to more than
            ``max_fields`` fields, a message of it needs more than ``max_bytes`` bytes, or it
            contains itself.
    """
    done: dict[str, tuple[int, int, int]] = {}  # type -> (fields, wire bytes, nesting levels)
    on_path: set[str] = set()
    stack: list[tuple[str, bool]] = [(typ, False)]
    while stack:
        t, expanded = stack.pop()
        if t in done:
            continue
        if not expanded:
            if t in on_path:
                raise SchemaError(f"type {t} contains itself")
            if len(on_path) > max_depth:  # (early: the chain is refused before it is walked whole)
                raise _too_deep(typ, max_depth)
            on_path.add(t)
            stack.append((t, True))
            for f in defs[t].fields:
                if not f.is_primitive and f.type not in STRINGS and f.type not in done:
                    if f.type in on_path:
                        raise SchemaError(f"type {f.type} contains itself")
                    stack.append((f.type, False))
            continue
        on_path.discard(t)
        n_fields = n_bytes = levels = 0
        for f in defs[t].fields:
            if f.is_primitive:
                per, size = 1, PRIMITIVES[f.type][1]
            elif f.type in STRINGS:
                per, size = 1, 4
            else:
                per, size, sub = done[f.type]
                levels = max(levels, sub)
            if f.is_sequence:
                n_fields, n_bytes = n_fields + per, n_bytes + 4
            elif f.array is not None:
                elems = 1 if f.is_primitive else f.array  # a primitive array is one column, one read
                n_fields, n_bytes = n_fields + per * elems, n_bytes + size * f.array
            else:
                n_fields, n_bytes = n_fields + per, n_bytes + size
            # capped so a fan-out bomb's counts stay small integers while being refused
            n_fields, n_bytes = min(n_fields, max_fields + 1), min(n_bytes, max_bytes + 1)
        done[t] = (n_fields, n_bytes, levels + 1)
    n_fields, n_bytes, levels = done[typ]
    if levels - 1 > max_depth:  # a type reached first by a shorter path is memoised: its depth counts here
        raise _too_deep(typ, max_depth)
    if n_fields > max_fields:
        raise SchemaError(f"type {typ} expands to more than {max_fields} fields (Limits.max_schema_fields); "
                          "not decoded")
    if n_bytes > max_bytes:
        raise SchemaError(f"a message of type {typ} needs at least {n_bytes} bytes, more than any chunk may hold "
                          "(Limits.max_chunk_bytes); not decoded")
    return n_fields
