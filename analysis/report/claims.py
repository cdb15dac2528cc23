"""The claims' ledgers: a check-in's verdicts recorded in CLAIMS.md, claims.jsonl, verdicts.json.

The verdicts themselves come from the adjudication stage (:mod:`analysis.adjudication`: the
inference, the decision rule and its lenses; :data:`RULE`). Here: which claims a check-in is
judged on (:func:`claim_specs`) and :func:`adjudicate`, which judges them and records them.

Each adjudication appends one timestamped entry per claim to the day folder's ``CLAIMS.md``
and ``claims.jsonl`` (append-only, locked, atomic) and writes ``verdicts.json`` in the
check-in folder for the report and the placer.
"""
from __future__ import annotations

import json
import re
import uuid
from pathlib import Path
from typing import Any

from analysis.adjudication import (
    ACCEPT,
    INCONCLUSIVE,
    REJECT,
    RULE,
    ClaimsError,
    decide,
    evaluate_claim,
    evaluate_claims,
    normalise_regime_value,
)
from analysis.contract.folder import Checkin, load_checkin
from analysis.contract.layout import CLAIMS_LOCK, LEDGER_JSONL, LEDGER_MD
from analysis.contract.records import Adjudication, Lens, Verdict
from analysis.errors import CheckinError
from analysis.fsutil import append_locked_many, atomic_write_many, clear_stale_temps, file_lock
from analysis.provenance import git_commit, now_iso, tool_version
from analysis.report.render import md_environment, render
from analysis.schema.claims import ClaimSpec, load_claims
from analysis.schema.template import load_template

#: re-exported for the callers that judged claims through this module before the stage split
__all__ = ["ACCEPT", "INCONCLUSIVE", "REJECT", "RULE", "ClaimsError", "Lens", "adjudicate", "claim_specs", "decide",
           "evaluate", "evaluate_claim", "ledger_ref", "normalise_regime_value"]


# --- claim specs ----------------------------------------------------------------------

def claim_specs(checkin: Checkin, claims_file: Path | None = None) -> list[ClaimSpec]:
    """The claims to adjudicate: ``claims_file`` if given, else the check-in's template's.

    The template is the check-in's own copy (``template.yaml``); a template that names a
    ``claims_file`` is read with the check-in's copy of it (``claims.yaml``).

    Raises:
        TemplateError: the template or the claims cannot be read (file:line: key path).
    """
    paths = checkin.paths
    copy = paths.claims_copy
    template = load_template(paths.template_copy, claims_file=copy if copy.is_file() else None)
    if claims_file is not None:
        return list(load_claims(claims_file, template.claim_scope))
    return list(template.claims)


def evaluate(checkin: Checkin, claims_file: Path | None = None) -> list[Verdict]:
    """Adjudicate every claim of a loaded check-in; no file is written."""
    return evaluate_claims(checkin, claim_specs(checkin, claims_file))


def ledger_ref(checkin: Checkin) -> str:
    """How a ledger names the check-in it judged: relative to the ledger's folder when inside
    it (as in the dated layout), else absolute."""
    try:
        return str(checkin.path.resolve().relative_to(checkin.ledger_dir.resolve()))
    except ValueError:
        return str(checkin.path.resolve())


def adjudicate(checkin_dir: Path, *, claims_file: Path | None = None) -> list[Verdict]:
    """Adjudicate a check-in's claims and record them.

    Appends one entry per claim to the check-in's day ledgers (``CLAIMS.md`` and
    ``claims.jsonl`` in its ``ledger_dir``; locked, atomic, earlier entries kept byte for byte)
    and writes ``checkin_dir/verdicts.json``.

    Args:
        checkin_dir: the folder holding the check-in's manifest.json.
        claims_file: claims YAML to use instead of the template's.

    Returns:
        The verdicts, in the order the claims are declared.

    Raises:
        CheckinError: (subclasses) a bad check-in folder, bad claims, an unwritable ledger.
    """
    checkin = load_checkin(checkin_dir, verify_figures=False)
    verdicts = evaluate(checkin, Path(claims_file) if claims_file else None)
    adj = Adjudication(id=uuid.uuid4().hex, time=now_iso(), checkin_id=checkin.checkin_id, experiment=checkin.experiment,
                       checkin=ledger_ref(checkin), template_sha256=checkin.manifest.template.sha256,
                       tool_version=tool_version(), git_commit=git_commit(), rule=RULE, verdicts=tuple(verdicts))
    day = checkin.ledger_dir
    verdicts_json = {checkin.paths.verdicts_json: (json.dumps(adj.to_dict(), indent=1, sort_keys=True) + "\n").encode()}
    meta = adj.meta()
    entry = render(md_environment(), "claims_entry.md.j2", meta=meta, verdicts=verdicts, rule=RULE)
    lines = "".join(json.dumps({**meta, **v.to_dict()}, sort_keys=True) + "\n" for v in verdicts)
    ledger = day / LEDGER_MD
    # one adjudication at a time per day: the header goes in once, and the two ledgers
    # receive entries in the same order. Both ledgers and verdicts.json are one update: a
    # full disk leaves all three as they were, so CLAIMS.md and claims.jsonl never disagree.
    with file_lock(day / CLAIMS_LOCK):
        clear_stale_temps(checkin.paths.verdicts_json)  # its writers all hold this lock
        if not verdicts:
            atomic_write_many(verdicts_json)
            return verdicts
        twin = day / LEDGER_JSONL
        entry = _unrecorded_entries(ledger, twin) + entry
        if not ledger.exists() or ledger.stat().st_size == 0:
            entry = render(md_environment(), "claims_header.md.j2", day=day.name, rule=RULE) + entry
        # claims.jsonl first: it is the journal CLAIMS.md is repaired from (above) when a
        # crash falls between the two renames
        append_locked_many({twin: lines, ledger: entry}, also=verdicts_json)
    return verdicts


_ENTRY_ID_RE = re.compile(r"<!-- adjudication (?P<id>[0-9a-f]{32}) -->")


def _unrecorded_entries(ledger: Path, twin: Path) -> str:
    """CLAIMS.md entries for the claims.jsonl records it lacks, rendered from those records.

    A crash after claims.jsonl was renamed in but before CLAIMS.md leaves an adjudication in
    the journal only; the next adjudication (under the day's lock) writes its entry first.
    Entries are matched by the adjudication's unique id, which every CLAIMS.md entry carries
    in a comment (two adjudications in one second are still two).
    """
    try:
        md = ledger.read_text(encoding="utf-8") if ledger.is_file() else ""
        records = [json.loads(x) for x in twin.read_text(encoding="utf-8").splitlines() if x.strip()] \
            if twin.is_file() else []
    except (OSError, ValueError):
        return ""  # an unreadable ledger is reported when it is written
    have = {m["id"] for m in _ENTRY_ID_RE.finditer(md)}
    groups: dict[str, list[dict[str, Any]]] = {}
    for rec in records:
        if isinstance(rec, dict) and isinstance(rec.get("adjudication_id"), str) and rec["adjudication_id"] not in have:
            groups.setdefault(rec["adjudication_id"], []).append(rec)
    out = []
    for recs in groups.values():
        meta = {k: recs[0].get(k) for k in ("adjudication_id", "time", "checkin_id", "experiment", "checkin",
                                             "template_sha256", "tool_version", "git_commit", "rule")}
        try:
            verdicts = [Verdict.from_dict(r) for r in recs]
            out.append(render(md_environment(), "claims_entry.md.j2", meta=meta, verdicts=verdicts, rule=RULE))
        except CheckinError:
            continue  # a record this version cannot read stays in claims.jsonl only
    return "".join(out)
