"""The nightly's part of the history: append a check-in, then say what its night means.

:func:`append` syncs the store of the check-in's output root (so the check-in is in it),
finds the steps of its experiment up to its night and compares its headline metrics with the
previous night's check-in; the result, a :class:`~analysis.contract.history.HistoryNote`, is
written into the check-in folder as ``history.json`` (atomically, under the history's lock)
for the report's first page and the wiki.
"""
from __future__ import annotations

from dataclasses import dataclass
from datetime import date, timedelta
from pathlib import Path

from analysis.contract.folder import Checkin, load_checkin
from analysis.contract.history import HistoryNote, MetricDelta, Step, history_document, load_history
from analysis.contract.layout import output_root_of
from analysis.contract.records import FileRef
from analysis.fsutil import atomic_write_bytes, clear_stale_temps
from analysis.history import series, trends
from analysis.history.detect import RULE, Rule
from analysis.history.rows import folder_key
from analysis.history.steps import checkin_changes, find, runs_by_variant, variant_changes
from analysis.history.store import HistoryError, Store, SyncResult, open_store
from analysis.provenance import now_iso, tool_version

#: Steps of the nights before this one that the note (and the report) still shows.
RECENT_NIGHTS = 14


@dataclass(frozen=True)
class Appended:
    note: HistoryNote
    synced: SyncResult
    database: Path
    figures: dict[str, Path]        # the experiment's trend figure (empty: not drawn)


def night_note(store: Store, checkin: Checkin, key: str, rule: Rule = RULE, *, project: Path | None = None) -> HistoryNote:
    """The history of ``checkin``'s night (it must be in the store under ``key``); it names
    ``project``'s git commit (default: the one the check-in recorded)."""
    night = checkin.manifest.date
    hist = series.load(store, checkin.experiment, until=night, pin=key)
    if hist.latest.key != key:
        raise HistoryError(f"{store.path}: check-in {key} is not in the history (see the lines about skipped "
                           "check-ins above)")
    steps = find(store, hist, rule)
    tonight = tuple(s for s in steps if s.night == night)
    first = (date.fromisoformat(night) - timedelta(days=RECENT_NIGHTS)).isoformat()
    recent = tuple(sorted((s for s in steps if first <= s.night < night), key=lambda s: s.night, reverse=True))
    prev = hist.nights[-2] if len(hist.nights) >= 2 else None
    deltas: list[MetricDelta] = []
    changes = []
    per_variant: dict[str, tuple] = {}
    if prev is not None:
        before = load_checkin(store.root / prev.key, verify_figures=False)
        variants = checkin.variants + [v for v in before.variants if v not in checkin.variants]
        for m in hist.metrics:
            for v in variants:
                deltas.append(MetricDelta(m, checkin.unit(m) or before.unit(m), v, checkin.mean(v, m), before.mean(v, m)))
        changes = checkin_changes(prev, hist.latest)
        runs_then, runs_now = runs_by_variant(store, prev.key), runs_by_variant(store, key)
        for v in variants:
            found = variant_changes(runs_then.get(v), runs_now.get(v))
            if found:
                per_variant[v] = tuple(found)
    return HistoryNote(
        experiment=checkin.experiment, checkin_id=checkin.checkin_id, night=night, nights=len(hist.nights),
        previous_checkin_id=prev.checkin_id if prev else None, previous_night=prev.night if prev else None,
        steps=tonight, recent_steps=recent, since_last_night=tuple(deltas), changes=tuple(changes),
        variant_changes=per_variant, rule=rule.text(), database=str(store.path),
        inputs=tuple(FileRef(f"{n.key}/manifest.json", n.manifest_sha256) for n in hist.nights),
        tool_version=tool_version(), git_commit=checkin.commit(project), time=now_iso())


def append(checkin_dir: Path, *, rule: Rule = RULE, figures: bool = False, project: Path | None = None) -> Appended:
    """Append a check-in to its output root's history and write its ``history.json``.

    With ``figures``, also draw the experiment's trend figure as ``checkin history`` does with
    its defaults (every night, the summary metrics, every variant), so that command finds it
    drawn (:func:`analysis.history.trends.write_figures` keeps a figure of unchanged data).
    ``history.json`` and the figures' provenance name ``project``'s git commit (default: the one
    the check-in recorded).

    Raises:
        HistoryError: the check-in is not in the dated layout under an output root, the
            database cannot be opened or written (the message says how to rebuild it).
        ContractError: the check-in folder cannot be read.
    """
    checkin = load_checkin(checkin_dir, verify_figures=False)
    root = output_root_of(checkin.path)
    if root is None:
        raise HistoryError(f"{checkin.path}: not in the dated layout (<root>/logs_<day>/<experiment>/run/...): "
                           "a check-in written with --out has no history")
    with open_store(root) as (store, synced):
        note = night_note(store, checkin, folder_key(root, checkin.path), rule, project=project)
        clear_stale_temps(checkin.paths.history_json)  # its writers all hold the history lock
        atomic_write_bytes(checkin.paths.history_json, history_document(note))
        drawn = {}
        if figures:
            drawn = trends.write_figures(trends.report(store, checkin.experiment, rule=rule,
                                                       project=project), root)
        return Appended(note=note, synced=synced, database=store.path, figures=drawn)


def night_trend(checkin_dir: Path, *, rule: Rule = RULE, project: Path | None = None) -> Path | None:
    """The experiment's trend figure as of the check-in's night, drawn into its ``trend/``
    (:attr:`~analysis.contract.layout.CheckinPaths.trend_dir`): the nights up to and including
    its own, it standing for its night, as ``checkin history`` draws them (every variant, the
    summary metrics). Kept when already drawn from the same data, copied when the experiment's
    latest figure is the same one (the nightly's own night). Returns the PNG; None when the
    check-in was never appended to a history (no ``history.json``).

    Raises:
        HistoryError: the store cannot be opened (none at the check-in's output root: never
            started there), or no longer holds the check-in.
        ContractError: the check-in folder cannot be read.
    """
    checkin = load_checkin(checkin_dir, verify_figures=False)
    root = output_root_of(checkin.path)
    note = load_history(checkin.path)
    if root is None or note is None:
        return None
    key = folder_key(root, checkin.path)
    # a reader: a check-in folder copied out alone has no history where it now is, and its page
    # says so, rather than starting one there whose only night is its own
    with open_store(root, create=False) as (store, _):
        if key not in {n.key for n in series.nights(store, checkin.experiment, until=note.night, pin=key)}:
            raise HistoryError(f"{checkin.path}: not in the history at {root} (its night {note.night} "
                               "stands for another check-in); run `checkin history` to rebuild it")
        rep = trends.report(store, checkin.experiment, until=note.night, pin=key, rule=rule, project=project)
        return trends.write_figures(rep, root, out=checkin.paths.trend_dir)["png"]


def step_lines(steps: tuple[Step, ...] | list[Step]) -> list[str]:
    """One line per step, for the terminal."""
    out = []
    for s in steps:
        rel = f" ({s.relative:+.1%})" if s.relative is not None else ""
        what = "; ".join(c.text() for c in s.changes) or "nothing recorded changed"
        out.append(f"{s.kind} {s.night}: {s.metric} of {s.variant} {s.before:.4g} -> {s.after:.4g}{rel} "
                   f"[{s.nights_before} nights before, z={s.z:.1f}]; changed: {what}")
    return out
