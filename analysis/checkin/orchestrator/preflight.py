"""What is checked against the logs before any run's work starts.

A misspelt topic or field would otherwise fail every run, one identical line per run, after
all the work: here each topic and field the template reads is looked up in the logs' schemas
(the summary of each log, no message decoded), and one that no log has is one
:class:`~analysis.schema.template.TemplateError` at the template's line, with the nearest
names. The runs' identities are read from their metadata at the same time, so a missing
incumbent is an error before any work, and logs named by their file name (no metadata record)
are said once. A log that cannot be opened is left to fail alone in the per-run work.

Names whose meaning is in the messages are checked the same way: each element a signal
selects by name (``select: panda_joint7``) against the names the logs' ``names`` arrays carry,
each value a window selects (``equals: place``, ``in: [...]``) against the values its signal's
field takes. Only the topics holding them are decoded, log by log until every name was found
(the first log, as a rule), into the ingest's column cache with every field the per-run work
reads of them, so that work reads them back instead of decoding them again.
:func:`check_claims` checks the variants and regime values the claims name against the runs'
metadata.
"""
from __future__ import annotations

import difflib
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from analysis.checkin.runwork import Identity, run_identity
from analysis.checkin.signals import fields_per_topic
from analysis.errors import CheckinError
from analysis.ingest import Log, open_log
from analysis.schema.names import check_claim_names, claims_doc, hint
from analysis.schema.template import Template, TemplateError
from analysis.yamlio import Path_


@dataclass
class _Seen:
    """What the readable logs hold: per topic, how many logs have it and every field known."""

    logs: int = 0
    topics: dict[str, int] = field(default_factory=dict)
    fields: dict[str, set[str]] = field(default_factory=dict)


def _known(fields: Iterable[str], wanted: str) -> bool:
    return any(f == wanted or f.startswith(wanted + ".") for f in fields)


def _prefixes(fields: Iterable[str]) -> set[str]:
    out: set[str] = set()
    for f in fields:
        parts = f.split(".")
        out.update(".".join(parts[:i]) for i in range(1, len(parts) + 1))
    return out


def _where(template: Template, topic: str, field_: str | None) -> Path_:
    """The template key that reads ``topic`` (and ``field_``), for the error's line."""
    if topic == template.alignment.clock and (field_ is None or field_ == template.alignment.time):
        return ("alignment", "time") if field_ else ("alignment", "clock")
    for name, spec in template.signals.items():
        if spec.kind == "topic" and spec.topic == topic:
            if field_ is None:
                return ("signals", name, "topic")
            for key, value in (("field", spec.field), ("names", spec.names), ("time", spec.time)):
                if value == field_:
                    return ("signals", name, key)
    return ("signals",)


def _fail(template: Template, at: Path_, message: str) -> TemplateError:
    return TemplateError(str(template.doc.error(at, message)))


@dataclass(frozen=True)
class Preflight:
    """The identities read from each opened log (by path) and what to say once."""

    identities: dict[str, Identity]
    notes: tuple[str, ...]


def preflight(template: Template, logs: Sequence[Path], *, known_good: int = 0, cache_dir: Path | None = None,
              sha256: Mapping[str, str | None] | None = None) -> Preflight:
    """Check the template's topics, fields, selected names and window values against
    ``logs``; read each run's identity.

    Args:
        template: the loaded template.
        logs: the logs whose work is still to do.
        known_good: runs already checked in from the result cache with these topics and
            fields; with any, a topic the new logs lack fails those runs alone instead (and the
            names and values, which those runs had, are not looked for again).
        cache_dir: the ingest column cache the per-run work reads (the decoded names and
            window fields go there), None for none.
        sha256: each log's content hash by path, when known (the cache's key; not hashed again).

    Raises:
        TemplateError: a topic or field the template reads is in none of the readable logs, a
            name a signal selects is in none of their names arrays, a value a window selects
            is one its field takes in none of them (at its line, with the nearest names).
    """
    seen = _Seen()
    identities: dict[str, Identity] = {}
    wanted = fields_per_topic(template)
    looks = [] if known_good else _looks(template)
    for path in logs:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # damage is the per-run work's to report
                log = open_log(path, cache_dir=cache_dir if cache_dir is not None else False,
                               sha256=(sha256 or {}).get(str(path)))
                identities[str(path)] = run_identity(log.metadata, template.runs, path)
                seen.logs += 1
                for topic in log.topics:
                    seen.topics[topic] = seen.topics.get(topic, 0) + 1
                    if topic in wanted:
                        try:
                            fields = log.fields(topic)
                        except CheckinError:
                            continue  # no decoder for the channel: the run says why (its real cause)
                        seen.fields.setdefault(topic, set()).update(fields)
                _look_in(log, looks, wanted if cache_dir is not None else None)
        except CheckinError:
            continue  # not openable: fails alone, with its own reason
    if seen.logs and not known_good:
        _check(template, wanted, seen)
        _check_looks(template, looks, seen.logs)
    return Preflight(identities, _notes(template, identities))


# --- names in the messages ---------------------------------------------------------------

@dataclass
class _Look:
    """Names (or values) the template expects in one field of one topic, and those found."""

    topic: str
    leaf: str                                 # the field read
    wanted: dict[str | float, Path_]          # the name or value -> the template key naming it
    subject: str                              # "signal 'q7'" / "window 'place'": for the error
    names: bool                               # a names array (else a window's field values)
    found: set[str | float] = field(default_factory=set)
    logs: int = 0                             # logs that held the topic and decoded
    kinds: set[str] = field(default_factory=set)   # "text" / "number": what the field held

    @property
    def done(self) -> bool:
        return all(w in self.found for w in self.wanted)


def _looks(template: Template) -> list[_Look]:
    """What the messages must hold: each selected name in its topic's names array, each window
    value in the (topic) field its window's signal reads (a value only a linear interpolation
    could produce is not asked for)."""
    out: list[_Look] = []
    for name, spec in template.signals.items():
        if spec.kind == "topic" and spec.names and spec.select:
            topic, _ = spec.source
            one = len(spec.select) == 1 and spec.select_one
            wanted: dict[str | float, Path_] = {
                s: ("signals", name, "select") if one else ("signals", name, "select", i) for i, s in enumerate(spec.select)}
            out.append(_Look(topic, spec.names, wanted, f"signal '{name}'", True))
    for wname, w in template.windows.items():
        sig = template.signals.get(w.signal or "")
        if sig is None or sig.kind != "topic" or sig.names or (w.equals is None and w.in_ is None):
            continue
        linear = (sig.align or template.alignment.method) == "linear"
        values = {w.equals: ("windows", wname, "equals")} if w.equals is not None else \
            {v: ("windows", wname, "in", i) for i, v in enumerate(w.in_ or ())}
        wanted = {v: at for v, at in values.items() if isinstance(v, str) or not linear}
        if wanted:
            out.append(_Look(sig.source[0], sig.source[1], wanted, f"window '{wname}' (signal '{w.signal}')", False))
    return out


def _distinct(column: np.ndarray, names: bool) -> tuple[set[str | float], str]:
    """The distinct names in a names column (one array per message), or the distinct values
    of a field, with what it holds (``text`` / ``number``)."""
    if names:
        layouts = {tuple(map(str, row)) for row in column} if column.dtype == object or column.ndim == 2 else set()
        return {n for layout in layouts for n in layout}, "text"
    if column.ndim != 1:
        return set(), "other"
    if column.dtype == object:
        return {v for v in set(column.tolist()) if isinstance(v, str)}, "text"
    if column.dtype == bool or np.issubdtype(column.dtype, np.number):
        u = np.unique(column.astype(np.float64))
        return set(u[np.isfinite(u)].tolist()), "number"
    return set(), "other"


def _look_in(log: Log, looks: list[_Look], cached: Mapping[str, list[str]] | None) -> None:
    """Decode the fields of ``log`` the unfinished looks need (every field the per-run work
    reads of those topics when its cache is there: ``cached``) and add what they hold."""
    todo = [lk for lk in looks if not lk.done and lk.topic in log.topics]
    if not todo:
        return
    topics = list(dict.fromkeys(lk.topic for lk in todo))
    fields: dict[str, list[str] | str | None] = {}
    for t in topics:
        need = list(dict.fromkeys(lk.leaf for lk in todo if lk.topic == t))
        fields[t] = list(dict.fromkeys([*(cached or {}).get(t, []), *need]))
    got = log.read_each(topics, fields)
    for lk in todo:
        cols = got.get(lk.topic)
        if not isinstance(cols, dict) or lk.leaf not in cols:
            continue  # the topic does not decode, or lacks the field: said by the checks above / the run
        values, kind = _distinct(cols[lk.leaf], lk.names)
        lk.found |= values
        lk.kinds.add(kind)
        lk.logs += 1


def _check_looks(template: Template, looks: list[_Look], n_logs: int) -> None:
    for lk in looks:
        if not lk.logs:
            continue  # no log decoded the topic: the topic and field checks, or the runs, say why
        have = [_num(x) for x in lk.found]
        for want, at in lk.wanted.items():
            if want in lk.found:
                continue
            where = f"'{lk.leaf}' of {lk.topic} in the {lk.logs} log(s) read"
            if not lk.names and lk.kinds == {"text"} and not isinstance(want, str):
                raise _fail(template, at, f"{lk.subject}: {where} holds text, the window asks for the number "
                            f"{want:g}{hint(str(want), have, 'values')}")
            if not lk.names and lk.kinds == {"number"} and isinstance(want, str):
                raise _fail(template, at, f"{lk.subject}: {where} holds numbers, the window asks for the text "
                            f"'{want}'{hint(want, have, 'values')}")
            shown = f"'{want}'" if isinstance(want, str) else _num(want)
            if lk.names:
                said = f"{shown} is in none of the '{lk.leaf}' arrays of {lk.topic} in the {lk.logs} log(s) read"
            else:
                said = f"{shown} is not a value of '{lk.leaf}' on {lk.topic} in any of the {lk.logs} log(s) read"
            raise _fail(template, at, f"{lk.subject}: {said}{hint(_num(want), have, 'names' if lk.names else 'values')}")


def _num(x: str | float) -> str:
    return x if isinstance(x, str) else f"{x:g}"


def check_claims(template: Template, runs: Iterable[tuple[str, Mapping[str, str]]]) -> None:
    """The variants and regime values the template's claims name are among the runs'.

    Raises:
        TemplateError: at the claim's line in the template or its claims file.
    """
    if not template.claims:
        return
    runs = list(runs)
    if template.claims_file is not None:
        doc, base = claims_doc(template.claims_file)
    else:
        doc, base = template.doc, ("claims",)
    check_claim_names(template.claims, doc, base, runs, what=f"the {len(runs)} run(s) of the logs")


def _check(template: Template, wanted: dict[str, list[str]], seen: _Seen) -> None:
    for topic, fields in wanted.items():
        if topic not in seen.topics:
            near = difflib.get_close_matches(topic, list(seen.topics), n=3, cutoff=0.4)
            hint = f"nearest: {', '.join(near)}" if near else f"topics: {', '.join(sorted(seen.topics)) or 'none'}"
            raise _fail(template, _where(template, topic, None),
                        f"topic '{topic}' is in none of the {seen.logs} log(s); {hint}")
        known = seen.fields.get(topic)
        if known is None:
            continue  # the channel cannot be decoded: every run says why
        for f in fields:
            if not _known(known, f):
                near = difflib.get_close_matches(f, sorted(_prefixes(known)), n=3, cutoff=0.5)
                hint = f"nearest: {', '.join(near)}" if near else f"fields: {', '.join(sorted(known)[:12])}"
                raise _fail(template, _where(template, topic, f),
                            f"topic '{topic}' has no field '{f}' in any of the {seen.topics[topic]} log(s) "
                            f"that have the topic; {hint}")


def _notes(template: Template, identities: dict[str, Identity]) -> tuple[str, ...]:
    by_name = sorted(Path(p).name for p, ident in identities.items() if ident.source == "file name")
    if not by_name:
        return ()
    shown = ", ".join(by_name[:4]) + (f" and {len(by_name) - 4} more" if len(by_name) > 4 else "")
    if template.runs.metadata is None:
        return (f"runs.metadata names no metadata record: the {len(by_name)} run(s) are named by their file names "
                f"({shown})",)
    return (f"{len(by_name)} of {len(identities)} log(s) have no metadata record '{template.runs.metadata}' with "
            f"'{template.runs.variant_key}': named by their file names ({shown})",)


def check_incumbent(template: Template, variants: Iterable[str]) -> None:
    """The template's incumbent is among the runs' variants.

    Raises:
        TemplateError: at ``runs.incumbent``, naming the variants there are.
    """
    have = sorted(set(variants))
    if template.runs.incumbent not in have:
        near = difflib.get_close_matches(template.runs.incumbent, have, n=1, cutoff=0.6)
        hint = f" (did you mean '{near[0]}'?)" if near else ""
        raise _fail(template, ("runs", "incumbent"),
                    f"incumbent '{template.runs.incumbent}' is the variant of none of the runs{hint}; "
                    f"variants: {', '.join(have) or 'none'}")
