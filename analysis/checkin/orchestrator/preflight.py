"""What is checked against the logs before any run's work starts.

A misspelt topic or field would otherwise fail every run, one identical line per run, after
all the work: here each topic and field the template reads is looked up in the logs' schemas
(the summary of each log, no message decoded), and one that no log has is one
:class:`~analysis.schema.template.TemplateError` at the template's line, with the nearest
names. The runs' identities are read from their metadata at the same time, so a missing
incumbent is an error before any work, and logs named by their file name (no metadata record)
are said once. A log that cannot be opened is left to fail alone in the per-run work.
"""
from __future__ import annotations

import difflib
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from analysis.checkin.runwork import Identity, run_identity
from analysis.checkin.signals import fields_per_topic
from analysis.errors import CheckinError
from analysis.ingest import open_log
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


def preflight(template: Template, logs: Sequence[Path], *, known_good: int = 0) -> Preflight:
    """Check the template's topics and fields against ``logs``; read each run's identity.

    Args:
        template: the loaded template.
        logs: the logs whose work is still to do.
        known_good: runs already checked in from the result cache with these topics and
            fields; with any, a topic the new logs lack fails those runs alone instead.

    Raises:
        TemplateError: a topic or field the template reads is in none of the readable logs
            (at its line, with the nearest names).
    """
    seen = _Seen()
    identities: dict[str, Identity] = {}
    wanted = fields_per_topic(template)
    for path in logs:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # damage is the per-run work's to report
                log = open_log(path, cache_dir=False)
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
        except CheckinError:
            continue  # not openable: fails alone, with its own reason
    if seen.logs and not known_good:
        _check(template, wanted, seen)
    return Preflight(identities, _notes(template, identities))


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
