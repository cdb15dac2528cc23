"""YAML for templates, campaigns and claims: line numbers, bounded loading, clear errors.

:func:`load_yaml` returns a :class:`YamlDoc`: the plain data (dicts, lists, scalars) plus the
line of every key path, so any later check can say ``file:line: key.path: what is wrong``.
Loading is bounded: a size cap on the file and a cap on the nodes produced when aliases are
expanded (a "billion laughs" YAML bomb stops at the cap instead of eating the memory).

:func:`check_fields` validates one mapping against a table of :class:`Field` specs: unknown
keys (with the nearest valid name suggested), missing required keys, wrong types, bad choices.
"""
from __future__ import annotations

import difflib
import math
import os
import stat
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from analysis.errors import CheckinError

Path_ = tuple[str | int, ...]

#: Largest YAML file we read (templates and campaigns are a few kB).
MAX_BYTES = 1 << 20
#: Largest number of nodes produced after alias expansion.
MAX_NODES = 200_000
_MERGE_TAG = "tag:yaml.org,2002:merge"
#: libyaml's composer when PyYAML has it: ~10x faster than the pure-Python one (a 1 MB file
#: in 0.2 s instead of 2 s) and it refuses nesting deeper than 1000 levels itself.
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class YamlError(CheckinError):
    """A YAML file that cannot be read or does not fit its schema."""


def dotted(path: Path_) -> str:
    """``("metrics", "pe_p99", "floor")`` -> ``metrics.pe_p99.floor``; list items as ``[i]``."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "<top level>"


def suggest(name: str, candidates: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the nearest candidate, or ``""``."""
    near = difflib.get_close_matches(str(name), [str(c) for c in candidates], n=1, cutoff=0.6)
    return f" (did you mean '{near[0]}'?)" if near else ""


@dataclass
class YamlDoc:
    """Parsed YAML plus where each key path sits in the file."""

    path: Path
    data: Any
    lines: dict[Path_, int] = field(default_factory=dict)

    def line(self, path: Path_) -> int | None:
        """The line of ``path``, else of its nearest ancestor that has one."""
        path = tuple(path)
        while path:
            if path in self.lines:
                return self.lines[path]
            path = path[:-1]
        return self.lines.get((), None)

    def error(self, path: Path_, message: str) -> YamlError:
        """A :class:`YamlError` that names the file, the line and the key path."""
        line = self.line(path)
        where = f"{self.path}:{line}" if line else f"{self.path}"
        return YamlError(f"{where}: {dotted(path)}: {message}")


def load_yaml(path: str | os.PathLike, *, max_bytes: int = MAX_BYTES, max_nodes: int = MAX_NODES) -> YamlDoc:
    """Read one YAML document with line numbers.

    Raises:
        YamlError: the file is missing, too large, not UTF-8, not valid YAML, holds duplicate
            keys, or expands past ``max_nodes`` nodes.
    """
    path = Path(path)
    try:  # opened without blocking, so a FIFO given as the file is refused, not waited on forever
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as err:
        raise YamlError(f"{path}: cannot read: {err.strerror or err}") from err
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        kind = "a folder" if stat.S_ISDIR(mode) else "not a regular file (a FIFO, socket or device)"
        raise YamlError(f"{path}: {kind}; a YAML file is needed")
    with os.fdopen(fd, "rb") as fh:
        try:
            raw = fh.read(max_bytes + 1)
        except OSError as err:
            raise YamlError(f"{path}: cannot read: {err.strerror or err}") from err
    if len(raw) > max_bytes:
        raise YamlError(f"{path}: larger than {max_bytes} bytes; not a template")
    return parse_yaml(raw, path, max_nodes=max_nodes)


def parse_yaml(raw: bytes | str, path: str | os.PathLike = "<string>", *, max_nodes: int = MAX_NODES) -> YamlDoc:
    """Parse YAML text (see :func:`load_yaml`); ``path`` only names it in errors."""
    path = Path(path)
    if isinstance(raw, bytes):
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as err:
            line = raw[: err.start].count(b"\n") + 1
            raise YamlError(f"{path}:{line}: not UTF-8 (byte 0x{raw[err.start]:02x} at offset {err.start})") from None
    else:
        text = raw
    try:
        node = yaml.compose(text, Loader=_LOADER)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = f"{path}:{mark.line + 1}" if mark else f"{path}"
        raise YamlError(f"{where}: invalid YAML: {err.problem or err.context}") from None
    except yaml.YAMLError as err:
        raise YamlError(f"{path}: invalid YAML: {err}") from None
    except RecursionError:
        raise YamlError(f"{path}: invalid YAML: nested too deeply") from None
    doc = YamlDoc(path=path, data=None)
    if node is None:
        raise YamlError(f"{path}: empty YAML document")
    builder = _Builder(doc, max_nodes)
    try:
        doc.data = builder.build(node, ())
    except RecursionError:
        raise YamlError(f"{path}: YAML nested too deeply") from None
    return doc


class _Builder:
    """Turns a composed node graph into plain data, recording lines and counting nodes."""

    def __init__(self, doc: YamlDoc, max_nodes: int) -> None:
        self.doc = doc
        self.max_nodes = max_nodes
        self.count = 0
        self.scalars = yaml.constructor.SafeConstructor()

    def _tick(self, node: yaml.Node, path: Path_) -> None:
        self.count += 1
        if self.count > self.max_nodes:
            raise self.doc.error(path, f"expands to more than {self.max_nodes} nodes (aliases?); refusing to load")
        self.doc.lines.setdefault(path, node.start_mark.line + 1)

    def build(self, node: yaml.Node, path: Path_) -> Any:
        self._tick(node, path)
        if isinstance(node, yaml.ScalarNode):
            try:
                return self.scalars.construct_object(node)
            except yaml.YAMLError as err:
                raise self.doc.error(path, f"bad value: {getattr(err, 'problem', err)}") from None
        if isinstance(node, yaml.SequenceNode):
            return [self.build(item, path + (i,)) for i, item in enumerate(node.value)]
        if isinstance(node, yaml.MappingNode):
            return self._mapping(node, path)
        raise self.doc.error(path, f"unsupported YAML node {type(node).__name__}")  # pragma: no cover

    def _mapping(self, node: yaml.MappingNode, path: Path_) -> dict[Any, Any]:
        out: dict[Any, Any] = {}
        merged: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            if key_node.tag == _MERGE_TAG:
                sources = value_node.value if isinstance(value_node, yaml.SequenceNode) else [value_node]
                for src in sources:
                    value = self.build(src, path)
                    if not isinstance(value, dict):
                        raise self.doc.error(path, "'<<' merges a mapping only")
                    merged = {**value, **merged}
                continue
            if not isinstance(key_node, yaml.ScalarNode):
                raise self.doc.error(path, f"line {key_node.start_mark.line + 1}: a key must be a plain scalar")
            key = self.scalars.construct_object(key_node)
            if isinstance(key, bool):  # YAML 1.1 turns `on`/`yes` keys into booleans; keep the text
                key = key_node.value
            if key in out:
                raise self.doc.error(path + (key,), f"duplicate key (line {key_node.start_mark.line + 1})")
            self.doc.lines[path + (key,)] = key_node.start_mark.line + 1
            out[key] = self.build(value_node, path + (key,))
        for key, value in merged.items():
            out.setdefault(key, value)
        return out


# --- schema checks --------------------------------------------------------------------

Check = Callable[[Any], "str | None"]


@dataclass(frozen=True)
class Field:
    """One key of a mapping: its type(s), whether required, a default, allowed choices.

    ``types`` of ``float`` accepts ints too; ``bool`` is never accepted as a number.
    ``check`` returns an error message or None.
    """

    types: type | tuple[type, ...] | None = None
    required: bool = False
    default: Any = None
    choices: Sequence[Any] | None = None
    check: Check | None = None
    help: str = ""


_TYPE_NAMES = {str: "a string", int: "an integer", float: "a number", bool: "true/false",
               list: "a list", dict: "a mapping"}


def type_ok(value: Any, types: type | tuple[type, ...]) -> bool:
    types = types if isinstance(types, tuple) else (types,)
    if isinstance(value, bool):
        return bool in types
    if float in types and isinstance(value, int):
        return True
    return isinstance(value, types)


def number_problem(value: Any, types: type | tuple[type, ...] | None) -> str | None:
    """Why ``value`` cannot be used as a float of a ``float`` field, or None.

    YAML integers have no size limit (``1e400`` written as digits) and ``.nan`` parses: the
    first overflows the moment it meets float arithmetic, the second compares false with
    everything. Both are refused wherever a number is expected.
    """
    if types is None:
        return None
    kinds = types if isinstance(types, tuple) else (types,)
    if float not in kinds or isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    if isinstance(value, int) and abs(value) > sys.float_info.max:
        return f"{_describe(value)} is too large for a number (at most about 1.8e308)"
    if isinstance(value, float) and math.isnan(value):
        return "must be a number, got nan"
    return None


def type_name(types: type | tuple[type, ...]) -> str:
    types = types if isinstance(types, tuple) else (types,)
    return " or ".join(_TYPE_NAMES.get(t, t.__name__) for t in types)


def check_fields(doc: YamlDoc, path: Path_, data: Any, fields: Mapping[str, Field], *, what: str = "") -> dict[str, Any]:
    """Validate the mapping at ``path`` against ``fields``; return it with defaults filled.

    Raises:
        YamlError: not a mapping, an unknown key (nearest valid name suggested), a missing
            required key, a wrong type, a value outside ``choices``, or a failed ``check``.
    """
    if not isinstance(data, dict):
        raise doc.error(path, f"expected a mapping{' (' + what + ')' if what else ''}, got {_describe(data)}")
    for key in data:
        if key not in fields:
            raise doc.error(path + (key,), f"unknown key '{key}'{suggest(key, fields)}; valid keys: {', '.join(fields)}")
    out: dict[str, Any] = {}
    for key, spec in fields.items():
        if key not in data or data[key] is None and spec.required:
            if spec.required:
                raise doc.error(path, f"missing required key '{key}'{' (' + spec.help + ')' if spec.help else ''}")
            out[key] = spec.default
            continue
        value = data[key]
        check_value(doc, path + (key,), value, spec)
        out[key] = value
    return out


def check_value(doc: YamlDoc, path: Path_, value: Any, spec: Field) -> None:
    """Type, choices and custom check of one value (see :class:`Field`)."""
    if spec.types is not None and not type_ok(value, spec.types):
        raise doc.error(path, f"expected {type_name(spec.types)}, got {_describe(value)}")
    if (problem := number_problem(value, spec.types)) is not None:
        raise doc.error(path, problem)
    if spec.choices is not None and value not in spec.choices:
        raise doc.error(path, f"'{value}' is not one of {', '.join(map(str, spec.choices))}{suggest(str(value), map(str, spec.choices))}")
    if spec.check is not None:
        problem = spec.check(value)
        if problem:
            raise doc.error(path, problem)


def _describe(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    if isinstance(value, (dict, list)):
        return type_name(type(value))
    text = repr(value)
    return f"{text[:40]}{'...' if len(text) > 40 else ''} ({type_name(type(value))})"
