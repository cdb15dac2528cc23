"""The claims' ledgers: a check-in's verdicts recorded in CLAIMS.md, claims.jsonl, verdicts.json.

The verdicts themselves come from the adjudication stage (:mod:`analysis.adjudication`: the
inference, the decision rule and its lenses; :data:`RULE`). Here: which claims a check-in is
judged on (:func:`claims_source`, :func:`claim_specs`) and :func:`adjudicate`, which judges them
and records them.

Each adjudication appends one timestamped entry per claim to the day folder's ``CLAIMS.md``
and ``claims.jsonl`` (append-only, locked, atomic) and writes ``verdicts.json`` in the
check-in folder for the report and the placer. The claims decided are those of the template
(or claims file) the user gives, else of the check-in's copy of its template
(:func:`claims_source` says which, in one line); each entry carries the hash of the file they
were read from, and an entry that adjudicates a claim of a check-in already adjudicated says
which earlier entry it supersedes (earlier entries are never rewritten).
"""
from __future__ import annotations

import json
import re
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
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
from analysis.provenance import now_iso, sha256_file, tool_version
from analysis.report.render import md_environment, render
from analysis.schema.claims import ClaimScope, ClaimSpec, load_claims, parse_claims
from analysis.schema.names import check_claim_names, claims_doc
from analysis.schema.template import load_template
from analysis.yamlio import Path_, YamlDoc

#: re-exported for the callers that judged claims through this module before the stage split
__all__ = ["ACCEPT", "INCONCLUSIVE", "REJECT", "RULE", "ClaimsError", "Lens", "adjudicate", "claim_specs",
           "claims_source", "decide", "evaluate", "evaluate_claim", "ledger_ref", "normalise_regime_value"]


# --- claim specs ----------------------------------------------------------------------

def claim_specs(checkin: Checkin, claims_file: Path | None = None) -> list[ClaimSpec]:
    """The claims to adjudicate: ``claims_file`` if given, else the check-in's template's.

    The template is the check-in's own copy (``template.yaml``); a template that names a
    ``claims_file`` is read with the check-in's copy of it (``claims.yaml``).

    Raises:
        TemplateError: the template or the claims cannot be read (file:line: key path).
    """
    return list(claims_source(checkin, claims_file=claims_file).claims)


@dataclass(frozen=True)
class ClaimsSource:
    """The claims an adjudication decides and where they were read from: ``path`` (the
    template, or the claims file they are written in), the hashes its ledger entries carry,
    ``doc``/``base`` (their lines, for errors) and ``said``, one line naming them."""

    claims: tuple[ClaimSpec, ...]
    path: Path
    template_sha256: str
    claims_sha256: str | None
    doc: YamlDoc
    base: Path_
    said: str


def claims_source(checkin: Checkin, *, claims_file: Path | None = None, template: Path | None = None) -> ClaimsSource:
    """The claims to decide: those of ``claims_file``, or of the template ``template`` (its
    inline claims or its claims file), else of the check-in's copy of its template. Either is
    checked against the check-in's metrics and regime keys.

    Raises:
        ClaimsError: both ``claims_file`` and ``template`` given.
        TemplateError: the file or the claims cannot be read (file:line: key path).
    """
    if claims_file is not None and template is not None:
        raise ClaimsError("give the claims file (--claims) or the template (--template), not both")
    paths = checkin.paths
    copy = paths.claims_copy
    own = load_template(paths.template_copy, claims_file=copy if copy.is_file() else None)
    scope = own.claim_scope
    if claims_file is not None:
        doc, base = claims_doc(claims_file)
        file_sha = sha256_file(claims_file)
        return ClaimsSource(load_claims(claims_file, scope), Path(claims_file), checkin.manifest.template.sha256,
                            file_sha, doc, base, f"claims: {claims_file} (sha256 {file_sha[:12]})")
    if template is not None:
        given = load_template(template)
        scope = ClaimScope(metrics=scope.metrics, regime_keys=scope.regime_keys, incumbent=given.runs.incumbent)
        if given.claims_file is not None:
            doc, base = claims_doc(given.claims_file)
            claims = load_claims(given.claims_file, scope)
            sha: str | None = sha256_file(given.claims_file)
        else:
            doc, base, sha = given.doc, ("claims",), None
            raw = given.doc.data.get("claims") if isinstance(given.doc.data, dict) else None
            claims = parse_claims(given.doc, base, raw, scope) if raw is not None else ()
        said = f"claims: of {template} (sha256 {given.sha256[:12]})" + (f", in {given.claims_file}" if sha else "")
        return ClaimsSource(claims, given.claims_file or given.path, given.sha256, sha, doc, base, said)
    said = (f"claims: the check-in's copy of its template ({paths.template_copy}); to decide an edited template's, "
            "pass --template FILE")
    original = Path(checkin.manifest.template.path)
    if original.is_file() and _changed(original, checkin.manifest.template.sha256, own.claims_file, checkin):
        said += f" ({original} has changed since this check-in)"
    if own.claims_file is not None:
        doc, base = claims_doc(own.claims_file)
        cf = checkin.manifest.claims_file
        return ClaimsSource(own.claims, own.claims_file, checkin.manifest.template.sha256, cf.sha256 if cf else None,
                            doc, base, said)
    return ClaimsSource(own.claims, paths.template_copy, checkin.manifest.template.sha256, None, own.doc, ("claims",),
                        said)


def _changed(original: Path, sha: str, claims_copy: Path | None, checkin: Checkin) -> bool:
    """The template the check-in was made from (or its claims file) differs from its copy."""
    try:
        if sha256_file(original) != sha:
            return True
        cf = checkin.manifest.claims_file
        return cf is not None and Path(cf.path).is_file() and sha256_file(Path(cf.path)) != cf.sha256
    except (OSError, CheckinError):
        return False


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


def adjudicate(checkin_dir: Path, *, claims_file: Path | None = None, template: Path | None = None,
               dry_run: bool = False, project: Path | None = None) -> list[Verdict]:
    """Adjudicate a check-in's claims and record them.

    Appends one entry per claim to the check-in's day ledgers (``CLAIMS.md`` and
    ``claims.jsonl`` in its ``ledger_dir``; locked, atomic, earlier entries kept byte for byte)
    and writes ``checkin_dir/verdicts.json``. An entry for a claim this check-in's ledger has
    an entry for already says which one it supersedes.

    Args:
        checkin_dir: the folder holding the check-in's manifest.json.
        claims_file: claims YAML to use instead of the template's.
        template: a template whose claims to decide instead of the check-in's copy's (an
            edited one); not together with ``claims_file``.
        dry_run: decide and return the verdicts; write and append nothing.
        project: the project root, whose git commit the entries and verdicts.json name
            (default: the commit the check-in recorded).

    Returns:
        The verdicts, in the order the claims are declared.

    Raises:
        CheckinError: (subclasses) a bad check-in folder, bad claims (a variant or regime value
            no run of the check-in has: at its line), an unwritable ledger.
    """
    checkin = load_checkin(checkin_dir, verify_figures=False)
    source = claims_source(checkin, claims_file=Path(claims_file) if claims_file else None,
                           template=Path(template) if template else None)
    check_claim_names(source.claims, source.doc, source.base, ((r.variant, r.regime) for r in checkin.runs),
                      what=f"the {len(checkin.runs)} run(s) of check-in {checkin.checkin_id}")
    verdicts = evaluate_claims(checkin, list(source.claims))
    if dry_run:
        return verdicts
    adj = Adjudication(id=uuid.uuid4().hex, time=now_iso(), checkin_id=checkin.checkin_id, experiment=checkin.experiment,
                       checkin=ledger_ref(checkin), template_sha256=source.template_sha256,
                       tool_version=tool_version(), git_commit=checkin.commit(project), rule=RULE, verdicts=tuple(verdicts),
                       claims_from=str(source.path), claims_sha256=source.claims_sha256)
    day = checkin.ledger_dir
    verdicts_json = {checkin.paths.verdicts_json: (json.dumps(adj.to_dict(), indent=1, sort_keys=True) + "\n").encode()}
    meta = adj.meta()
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
        records = _journal(twin)
        supersedes = {v.claim_id: _previous(records, meta, v.claim_id) for v in verdicts}
        entry = render(md_environment(), "claims_entry.md.j2", meta=meta, verdicts=verdicts, rule=RULE,
                       supersedes=supersedes)
        lines = "".join(json.dumps({**meta, **v.to_dict(), "supersedes": supersedes[v.claim_id]}, sort_keys=True) + "\n"
                        for v in verdicts)
        entry = _unrecorded_entries(ledger, twin) + entry
        if not ledger.exists() or ledger.stat().st_size == 0:
            entry = render(md_environment(), "claims_header.md.j2", day=day.name, rule=RULE) + entry
        # claims.jsonl first: it is the journal CLAIMS.md is repaired from (above) when a
        # crash falls between the two renames
        append_locked_many({twin: lines, ledger: entry}, also=verdicts_json)
    return verdicts


_ENTRY_ID_RE = re.compile(r"<!-- adjudication (?P<id>[0-9a-f]{32}) -->")
#: what a ledger record says of the entry it supersedes
_SUPERSEDED_KEYS = ("adjudication_id", "time", "verdict", "template_sha256", "claims_sha256")


def _journal(twin: Path) -> list[dict[str, Any]]:
    """The records of claims.jsonl (none when it is missing or unreadable: that is said when
    it is written)."""
    try:
        text = twin.read_text(encoding="utf-8") if twin.is_file() else ""
        return [r for r in (json.loads(x) for x in text.splitlines() if x.strip()) if isinstance(r, dict)]
    except (OSError, ValueError):
        return []


def _previous(records: Sequence[dict[str, Any]], meta: dict[str, Any], claim_id: str) -> dict[str, Any] | None:
    """The latest ledger record of ``claim_id`` on the same check-in (its id and where the
    ledger names it): the entry a new one supersedes (it superseded any before it)."""
    for rec in reversed(records):
        if rec.get("claim_id") == claim_id and rec.get("checkin_id") == meta["checkin_id"] \
                and rec.get("checkin") == meta["checkin"] and rec.get("experiment") == meta["experiment"]:
            return {k: rec.get(k) for k in _SUPERSEDED_KEYS}
    return None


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
                                             "template_sha256", "tool_version", "git_commit", "rule", "claims_from",
                                             "claims_sha256")}
        try:
            verdicts = [Verdict.from_dict(r) for r in recs]
            supersedes = {r.get("claim_id"): r.get("supersedes") if isinstance(r.get("supersedes"), dict) else None
                          for r in recs}
            out.append(render(md_environment(), "claims_entry.md.j2", meta=meta, verdicts=verdicts, rule=RULE,
                              supersedes=supersedes))
        except CheckinError:
            continue  # a record this version cannot read stays in claims.jsonl only
    return "".join(out)
