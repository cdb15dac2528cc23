"""``checkin nightly``: check-in, adjudication, report and wiki placement in one go.

On a fresh clone with no logs it runs on the demo campaign (generated first): this is the
README's main command. Every precondition (the template, the logs or a campaign to generate
them, the night's date, a wiki it can write, the TeX engine, a writable output root whose
history paths stay inside it) is checked before the first write. It ends with a summary (the
metrics table, every verdict, where the PDF is) and exits 1 when the check-in is partial (a run
failed, a window was empty; its evidence is then not placed in the wiki), when the report's PDF
does not compile (everything else is done: pdflatex's own error is said), when the wiki check
finds a problem, or, with ``--fail-on-reject``, when a claim is REJECTed, so a nightly job can
alert.

After the adjudication the check-in is appended to its output root's history
(:mod:`analysis.history`): the steps found on this night and the change since the previous
night go into ``history.json``, which the report's first page and the wiki show. A history that
cannot be appended (a corrupt database) is said in one line with the way out and makes the
exit code 1; the report and the wiki go on without it. With ``--fail-on-regression`` a step on
this night that is worse, or in a direction no claim calls better, exits 1 too.

Last, the check-in's page (``index.html``, :mod:`analysis.publish`) and the experiment's
history index are written (``--no-html``: neither), and with ``--junit`` / ``--summary`` the
claims as JUnit XML and the night as Markdown for the CI job that ran it.
"""
from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import sys
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

from analysis.adjudication import verdict_text
from analysis.checkin.orchestrator import CheckinResult, night, run_checkin
from analysis.checkin.orchestrator.logs import find_logs
from analysis.checkin.orchestrator.summary import summary_table
from analysis.cli import EXIT_INCOMPLETE, EXIT_OK, outputs
from analysis.cli.demo import ensure_logs, needs_logs, seed_wiki
from analysis.cli.run import report_problems
from analysis.contract.records import Verdict
from analysis.errors import CheckinError
from analysis.fsutil import confined
from analysis.history.night import Appended, append, step_lines
from analysis.history.store import confine as confine_history
from analysis.project import Project, find_project
from analysis.report.claims import REJECT, adjudicate
from analysis.report.latex import CompileError, ReportResult, write_report
from analysis.report.placer import LOCK_NAME, PlaceResult, place
from analysis.report.wiki_check import Problem, blocking, check_wiki
from analysis.resources import DEMO_TEMPLATE
from analysis.schema.template import Template, load_template


class NightlyError(CheckinError):
    """A precondition of the nightly does not hold; nothing was written."""


@dataclass(frozen=True)
class NightlyResult:
    checkin: CheckinResult
    report: ReportResult
    verdicts: list[Verdict]
    placed: PlaceResult | None       # None: not placed (a partial check-in)
    wiki_problems: list[Problem]
    history: Appended | None = None  # None: not appended (``history_error`` says why)
    history_error: str | None = None
    page: Path | None = None         # the check-in's index.html (None: not written, ``page_error`` says why)
    history_index: Path | None = None
    page_error: str | None = None


def _writable(path: Path) -> bool:
    """The nearest existing ancestor of ``path`` can be written in (so ``path`` can be made)."""
    for p in [path, *path.absolute().parents]:
        if p.exists():
            return p.is_dir() and _can_create_in(p)
    return False


def _can_create_in(folder: Path) -> bool:
    """A file can be made in ``folder``: tried, not asked (``os.access`` answers from the
    permission bits, which say yes to root and to an immutable folder, and no to nothing an ACL
    or a network filesystem refuses). The probe is removed at once and the folder's times put
    back: nothing is left, not even a newer modification time."""
    times = folder.stat()
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".checkin-probe-")
    except OSError:
        return False
    os.close(fd)
    os.unlink(probe)
    with contextlib.suppress(OSError):
        os.utime(folder, ns=(times.st_atime_ns, times.st_mtime_ns))
    return True


def _can_open_to_write(path: Path) -> bool:
    """``path`` opens for writing (tried, as :func:`_can_create_in`; nothing is written)."""
    try:
        with open(path, "ab"):
            return True
    except OSError:
        return False


def _wiki_writable(wiki: Path) -> None:
    """The wiki (or, when it is still to be seeded, the folder it goes in), its ``assets`` folder
    and the placer's lock in it can be written, and ``assets`` stays inside the wiki: placing
    the evidence is the nightly's last write, so a wiki it cannot write would fail it after the
    check-in, the ledgers, the history and the report."""
    if not wiki.exists():
        if not _writable(wiki):
            raise NightlyError(f"{wiki}: the wiki folder cannot be created (its parent cannot be written)")
        return
    if not wiki.is_dir():
        raise NightlyError(f"{wiki}: the wiki is not a folder (pass --wiki DIR)")
    assets = wiki / "assets"
    if assets.exists() or assets.is_symlink():
        confined(wiki, assets, "wiki assets folder")
        if not assets.is_dir():
            raise NightlyError(f"{assets}: a file is in the way of the wiki's assets folder")
    for folder in (wiki, assets):
        if folder.is_dir() and not _can_create_in(folder):
            raise NightlyError(f"{folder}: the wiki cannot be written (placing the evidence would fail after the "
                               "check-in): make it writable, or pass --wiki DIR")
    lock = assets / LOCK_NAME
    if lock.exists() and not _can_open_to_write(lock):
        raise NightlyError(f"{lock}: the wiki's lock cannot be written: make it writable, or pass --wiki DIR")


def preconditions(template: Template, project: Project, *, logs: str | None, wiki: Path, pdf: bool) -> None:
    """Everything the nightly needs, checked before its first write.

    Raises:
        NightlyError: no logs and no campaign to generate them, no wiki folder (the demo's
            nightly starts one from its own pages), a wiki that cannot be written, no TeX
            engine for the PDF, or an output root that cannot be written.
        OutputError: a history path under the output root (its database, journal, lock or the
            experiment's trend folder) is a symlink leaving it.
    """
    if logs is not None:
        if not find_logs(logs, template.runs.glob).logs:
            raise NightlyError(f"--logs {logs}: no files matching {template.runs.glob!r}")
    elif not find_logs(project.resolve(template.runs.path), template.runs.glob).logs and not template.runs.demo_campaign:
        raise NightlyError(f"{template.path}: runs.path {project.resolve(template.runs.path)}: no files matching "
                           f"{template.runs.glob!r} (and no demo_campaign to generate them)")
    if not wiki.is_dir() and not template.runs.demo_campaign:
        raise NightlyError(f"{wiki}: wiki folder not found (pass --wiki DIR)")
    _wiki_writable(wiki)
    if pdf and shutil.which("latexmk") is None:
        raise NightlyError("no TeX engine (latexmk) on PATH for the PDF report: install TeX (scripts/bootstrap.sh "
                           "does) or pass --no-pdf")
    root = project.resolve(template.output_root)
    for what, folder in (("output root", root), ("project", project.root)):
        if not _writable(folder):
            raise NightlyError(f"{folder}: the {what} cannot be written")
    confine_history(root, template.experiment)


def run_nightly(template: str | Path | None = None, *, logs: str | Path | None = None, date: str | None = None,
                jobs: int | None = None, scheduler: str | None = None, pdf: bool = True,
                wiki_dir: str | Path | None = None, progress: bool = True, allow_partial: bool = False,
                project: str | Path | None = None, html: bool = True) -> NightlyResult:
    """Check the preconditions, then run the stages; each raises a CheckinError with a clear
    message on bad input. A partial check-in is adjudicated and reported, never placed."""
    template_path = Path(template) if template else DEMO_TEMPLATE
    spec = load_template(template_path)
    where = find_project(project, template=spec.path)
    wiki = Path(wiki_dir) if wiki_dir else where.wiki
    logs_arg = None if logs is None else str(logs)
    night(date)  # a bad --date is an error now, not after the campaign was generated
    preconditions(spec, where, logs=logs_arg, wiki=wiki, pdf=pdf)
    if not wiki.is_dir():
        seed_wiki(wiki, spec.experiment)  # the demo's own pages of this experiment (preconditions allow no other case)
    if needs_logs(spec, logs_arg, where):
        ensure_logs(spec, logs_arg, where, progress=progress)
    result = run_checkin(template_path, logs=logs, jobs=jobs, scheduler=scheduler, date=date, progress=progress,
                         allow_partial=allow_partial, project=where, claims=True)
    # every output names the project's git commit, as the manifest does
    verdicts = adjudicate(result.checkin_dir, project=where.root)  # first, so the report shows the recorded verdicts
    history, history_error = _append_history(result.checkin_dir, where.root)  # before the report: its page 1 shows the steps
    report = _write_report(result.checkin_dir, pdf, where.root)
    if result.manifest.partial:
        placed, problems = None, check_wiki(wiki)
    else:
        placed = place(result.checkin_dir, wiki_dir=wiki)
        problems = check_wiki(wiki, checkin_dir=result.checkin_dir)
    done = NightlyResult(result, report, verdicts, placed, problems, history, history_error)
    return _publish(done, wiki, where.root) if html else done


def _publish(done: NightlyResult, wiki: Path, project: Path) -> NightlyResult:
    """The experiment's history index (when the night was appended), then the check-in's page
    linking it, the PDF and the wiki pages placed; a page that cannot be written is said and
    makes the exit code 1 (every other output stays)."""
    folder = done.checkin.checkin_dir
    try:  # the page first, linking the index it is about to get; the index then links tonight's page
        index = outputs.history_index_path(folder) if done.history is not None else None
        page = outputs.page(folder, report_pdf=done.report.pdf_path, wiki=wiki, history_index=index, project=project)
        if index is not None:
            outputs.history_index(folder, project=project)
    except CheckinError as err:
        return replace(done, page_error=str(err))
    return replace(done, page=page, history_index=index)


def _write_report(checkin_dir: Path, pdf: bool, project: Path) -> ReportResult:
    """The report; a PDF that does not compile is said (exit 1) while the check-in, its verdicts
    and the wiki go on: the compile error names pdflatex's own first error."""
    try:
        return write_report(checkin_dir, pdf=pdf, project=project)
    except CompileError as err:
        return ReportResult(err.failed_tex or checkin_dir, None, None, str(err))


def _append_history(checkin_dir: Path, project: Path) -> tuple[Appended | None, str | None]:
    """The check-in appended to its history, or why it could not be (the nightly goes on)."""
    try:
        return append(checkin_dir, figures=True, project=project), None
    except CheckinError as err:
        return None, str(err)


def main(args: argparse.Namespace) -> int:
    for option, value in (("--junit", args.junit), ("--summary", args.summary)):
        if value and (Path(value).is_dir() or not _writable(Path(value).absolute().parent)):
            raise NightlyError(f"{option} {value}: cannot be written there (a folder, or its folder is missing or "
                               "read-only)")
    nightly = run_nightly(args.template, logs=args.logs, date=args.date, jobs=args.jobs, scheduler=args.scheduler,
                          pdf=not args.no_pdf, wiki_dir=args.wiki, allow_partial=args.allow_partial,
                          project=args.project, html=not args.no_html)
    checkin = nightly.checkin
    m = checkin.manifest
    print(summary_table(checkin.runs, checkin.records, m.summary_metrics, m.incumbent))
    partial = report_problems("nightly", checkin, args.allow_partial) != EXIT_OK
    print()
    print("Claims:")
    rejected = False
    for v in nightly.verdicts:
        rejected |= v.verdict == REJECT
        print(f"  {v.verdict:<12} {v.claim_id} ({v.candidate} vs {v.incumbent}): {verdict_text(v)}")
    print()
    print(f"check-in:  {checkin.checkin_dir}")
    rep = nightly.report
    if rep.pdf_error:
        print(f"report:    {rep.tex_path}  (the PDF did not compile: see below)")
    else:
        print(f"report:    {rep.pdf_path or rep.tex_path}" + (f"  (PDF skipped: {rep.pdf_skipped_reason})" if rep.pdf_skipped_reason else ""))
    if nightly.page is not None:
        print(f"page:      {nightly.page}" + (f"  (history: {nightly.history_index})" if nightly.history_index else ""))
    if nightly.placed is None:
        print(f"wiki:      not placed: the check-in is partial ({len(m.problems)} problem(s)); the wiki keeps its evidence")
    else:
        print(f"wiki:      {len(nightly.placed.changed)} file(s) updated, {len(nightly.placed.blocks)} evidence block(s)")
        for why in nightly.placed.skipped:
            print(f"  not placed (left as it was): {why}")
    failures = ["the check-in is partial"] if partial else []
    if rep.pdf_error:
        failures.append(f"the report did not compile: {rep.pdf_error}")
    failures += _report_history(nightly, args.fail_on_regression)
    failing = blocking(nightly.wiki_problems)
    if failing:
        print(f"wiki-check: {len(failing)} problem(s):", file=sys.stderr)
        for p in failing:
            print(f"  {p}", file=sys.stderr)
        failures.append("wiki-check found problems")
    else:
        print("wiki-check: OK")
    for p in nightly.wiki_problems:
        if not p.blocking:
            print(f"  note: {p}")
    if nightly.page_error is not None:
        print(f"page:      not written: {nightly.page_error}", file=sys.stderr)
        failures.append(f"the page could not be written: {nightly.page_error}")
    for path in outputs.ci_outputs(args, checkin.checkin_dir, nightly.verdicts):
        print(f"wrote:     {path}")
    if rejected and args.fail_on_reject:
        failures.append("a claim was REJECTed (--fail-on-reject)")
    for why in failures:
        print(f"nightly: {why}", file=sys.stderr)
    return EXIT_INCOMPLETE if failures else EXIT_OK


def _report_history(nightly: NightlyResult, fail_on_regression: bool) -> list[str]:
    """Print the night's place in the history; the failures it makes (the history could not be
    appended; with ``fail_on_regression``, a step on this night that is not an improvement)."""
    if nightly.history is None:
        print(f"history:   not appended: {nightly.history_error}", file=sys.stderr)
        return [f"the history could not be appended: {nightly.history_error}"]
    note = nightly.history.note
    print(f"history:   {nightly.history.database} ({note.nights} night(s) of {note.experiment}); "
          f"{len(note.steps)} step(s) on this night")
    for line in step_lines(note.steps):
        print(f"  {line}")
    if "png" in nightly.history.figures:
        print(f"trends:    {nightly.history.figures['png']}")
    bad = [s for s in note.steps if s.kind != "improvement"]
    if bad and fail_on_regression:
        return [f"{len(bad)} metric(s) stepped on this night (--fail-on-regression)"]
    return []
