"""The LaTeX run report of a check-in: ``report.tex`` (jinja2) and ``report.pdf`` (latexmk).

Layout: the check-in ``<run>/checkin_<AM|PM><HHMM>/`` gets its report in
``<run>/reports/run_<AM|PM><HHMM>/`` (the slot taken from the manifest's ``checkin_id``, so the
two pair up): ``report.tex``, the figure PDFs beside it, ``report.pdf``.

The .tex comes from ``templates/report.tex.j2`` through the sandboxed, LaTeX-escaping
environment of :mod:`analysis.report.render`: every string from a log or a template prints
literally. It is written atomically. The PDF is compiled by ``latexmk -pdf`` in a temporary
folder inside the report folder, with ``-no-shell-escape`` and ``openin_any=p`` /
``openout_any=p`` (paranoid: TeX reads and writes only below its working folder), under a
timeout; only a successful compile replaces ``report.pdf`` (``os.replace``), so a failed
compile never destroys a good PDF. Without latexmk the .tex is still written and the result
says why the PDF was skipped.
"""
from __future__ import annotations

import contextlib
import math
import os
import re
import shutil
import signal
import statistics
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from analysis.adjudication import runs_needed_text
from analysis.contract.folder import Checkin, better_directions, load_checkin
from analysis.contract.headline import MARK_LEGEND, Headline, exclusion_note
from analysis.contract.layout import REPORT_LOCK
from analysis.contract.records import GateResult, ImprovementResult, Verdict, WitnessSummary
from analysis.errors import CheckinError
from analysis.fsutil import atomic_write_bytes, atomic_write_text, confined, file_lock, try_lock
from analysis.inference import Interval
from analysis.plots.distribution import draw as draw_distribution
from analysis.plots.overlay import save
from analysis.plots.text import FULL_NAME_LIMIT, Shortener, bounded, short_names
from analysis.provenance import stamp
from analysis.report import history_view
from analysis.report.claims import evaluate
from analysis.report.render import (
    TexSafe,
    number_form,
    render,
    tex_change,
    tex_change_interval,
    tex_column,
    tex_environment,
    tex_num,
    tex_number,
)
from analysis.views.distributions import distribution_figure, zooms

#: Seconds latexmk may run before the compile is abandoned.
COMPILE_TIMEOUT_S = 180.0
#: Metrics per block of the appendix table (a landscape page's width of columns).
APPENDIX_COLUMNS = 12
#: Summary metrics per block of page 1's headline table: eight columns of 8 pt text (48 pt
#: each) hold a change with its interval (``-85.6+-4.9%``: 46 pt; ``+1.00+-0.003``: 48 pt) or a
#: spread with its mark (``+-1.2% (4/5)``: 47 pt) beside the variant column; more metrics take
#: blocks of columns, variants grow down the page.
HEADLINE_COLUMNS = 8
#: The variant column's share of the text width on page 1: a 22-character name on two lines, a
#: regime of one key (``targeting=off``) on one (the runs a variant flew say it once, in the
#: header, when every variant flew as many).
HEADLINE_NAME_WIDTH = 0.14
#: The deciding reason on page 1 is cut to this many characters, two lines of its column (the
#: claim's section has all).
REASON_CHARS = 94
#: The title is printed up to this many characters (a name listed in full up to
#: plots.text.FULL_NAME_LIMIT, every other value up to render.TEX_TEXT_LIMIT).
TITLE_TEXT_LIMIT = 300
#: -norc: no latexmkrc (perl) from the user's home or the folder is run
LATEXMK = ("latexmk", "-norc", "-pdf", "-interaction=nonstopmode", "-halt-on-error", "-no-shell-escape",
           "report.tex")


#: verdict -> the macro report.tex.j2 defines for it (coloured)
VERDICT_MACROS = {"ACCEPT": "\\ACCEPT{}", "REJECT": "\\REJECT{}", "INCONCLUSIVE": "\\INCONCLUSIVE{}"}


class ReportError(CheckinError):
    """The report cannot be written or its PDF does not compile."""


class CompileError(ReportError):
    """report.tex was rendered but its PDF did not compile: ``failed_tex`` holds the source the
    log (``log``) refers to; report.tex and report.pdf are left as they were."""

    def __init__(self, message: str, failed_tex: Path | None = None, log: Path | None = None) -> None:
        super().__init__(message)
        self.failed_tex, self.log = failed_tex, log


@dataclass(frozen=True)
class ReportResult:
    """What a report wrote: the .tex, the PDF (None when skipped or failed) and why not;
    ``pdf_error`` is the failed compile's one line (:class:`CompileError`), for the nightly,
    which goes on without the PDF."""

    tex_path: Path
    pdf_path: Path | None
    pdf_skipped_reason: str | None
    pdf_error: str | None = None


def report_dir(checkin: Checkin) -> Path:
    """The check-in's report folder (:func:`analysis.contract.layout.report_dir`).

    Raises:
        OutputError: ``reports`` (or the slot's folder) is a symlink that leaves the check-in's parent.
        ContractError: the check-in id is not of the layout's form.
    """
    checkin.slot  # noqa: B018 - refuses an id the layout cannot pair with a report
    run = checkin.path.resolve().parent
    return confined(run, checkin.report_dir, "report folder")


# --- context --------------------------------------------------------------------------

class Names(Shortener):
    """How the report prints variant names and claim ids (:class:`analysis.plots.text.Shortener`,
    as the figures' legends: two names of the check-in never alike), each shortened one listed
    once in full at the end."""

    def listing(self) -> list[dict[str, str]]:
        """Each shortened name and its full form (a full form past :data:`FULL_NAME_LIMIT` is cut
        there and says its length: runs.json and the manifest hold it whole)."""
        return [{"short": s, "full": bounded(n, FULL_NAME_LIMIT)} for n, s in self.long.items()]


def _variant_rows(checkin: Checkin, names: Names) -> list[dict[str, Any]]:
    """One row per variant: runs, seeds, regime, the parameters that differ across variants."""
    params_of: dict[str, dict[str, Any]] = {v: {} for v in checkin.variants}
    for run in checkin.runs:
        params_of[run.variant].update(run.params)
    keys = sorted({k for p in params_of.values() for k in p})
    differing = [k for k in keys if len({repr(p.get(k)) for p in params_of.values()}) > 1]
    rows = []
    for v in checkin.variants:
        runs = checkin.runs_of(v)
        regimes = sorted({", ".join(f"{k}={r.regime.get(k, 'unknown')}" for k in checkin.regime_keys) for r in runs})
        status = sorted({r.status for r in runs})
        rows.append({
            "name": names(v), "incumbent": v == checkin.incumbent, "n_runs": len(runs),
            "seeds": ", ".join(str(r.seed) for r in runs),
            "regime": "; ".join(regimes) or "--", "status": ", ".join(status),
            "params": [f"{k} = {params_of[v][k]}" for k in differing if k in params_of[v]],
        })
    return rows


def _mission(checkin: Checkin) -> dict[str, Any]:
    """What every run shares: the mission id(s) its metadata names and the ``mission.*``
    parameters with one value across the runs."""
    ids = sorted({r.mission_id for r in checkin.runs if r.mission_id})
    shared: dict[str, Any] | None = None
    for run in checkin.runs:
        mission = {k: v for k, v in run.params.items() if k.startswith("mission.")}
        shared = mission if shared is None else {k: v for k, v in shared.items() if mission.get(k) == v}
    return {"ids": ids, "params": [f"{k.removeprefix('mission.')} = {v}" for k, v in sorted((shared or {}).items())]}


def _metric_order(checkin: Checkin) -> list[str]:
    """The template's summary metrics (manifest ``summary_metrics``) first, then the rest."""
    names = checkin.metric_names
    summary = [m for m in checkin.manifest.summary_metrics if m in names]
    return summary + [m for m in names if m not in summary]


def _coloured_change(value: float | None, ref: float | None, direction: str | None,
                     change: Interval | None = None) -> TexSafe:
    """The change against the incumbent with its interval's half-width (``-73.5 % +-1.9``),
    green when it goes the better way, red when not; coloured only when its interval
    (``change``) excludes no change: a change within the run-to-run noise, or resting on one
    run a side, stays black."""
    text = tex_change_interval(value, ref, None if change is None else change.half_width)
    if value is None or ref is None or direction is None or value == ref or change is None or change.low <= 0 <= change.high:
        return text
    better = (value < ref) == (direction == "lower")
    return TexSafe(f"\\textcolor{{{'better' if better else 'worse'}}}{{{text}}}")


def _two_digits(x: float) -> str:
    """``x`` (>= 0, a percentage) to two significant digits, never in exponent form (``130``,
    ``6.8``, ``0.031``); below 0.01 ``<0.01`` (a spread of a hundredth of a percent is none)."""
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    if x < 0.01:
        return "$<$0.01"
    x = float(f"{x:.2g}")  # rounded first: 0.0996 is 0.10, not 0.100
    decimals = 1 - math.floor(math.log10(x))
    return f"{x:.{max(0, decimals)}f}"


def _spread(value: float | None, interval: Interval | None) -> TexSafe | None:
    """A value's interval half-width in percent of the value (``$\\pm$1.5\\%``; absolute for a 0)."""
    if value is None or interval is None:
        return None
    if value == 0:
        return TexSafe(f"$\\pm${tex_num(interval.half_width, 2)}")
    return TexSafe(f"$\\pm${_two_digits(interval.half_width / abs(value) * 100)}\\%")


def _headline(checkin: Checkin, verdicts: Sequence[Verdict], names: Names) -> dict[str, Any]:
    """Page 1's table: a row per variant (the incumbent first), a column per summary metric:
    the value (one notation per column) with the half-width of its 95 % interval over the
    variant's runs and, below it, the change against the incumbent with its interval's
    (paired by seed when the two flew the same seeds). Past :data:`HEADLINE_COLUMNS` metrics
    the columns come in blocks (``blocks``: each its columns and its rows' cells)."""
    metrics = [m for m in checkin.manifest.summary_metrics if m in checkin.metric_names] or checkin.metric_names[:8]
    inc = checkin.incumbent
    dirs = better_directions(checkin, verdicts)
    columns: list[dict[str, Any]] = []
    heads: list[Headline] = []
    for m in metrics:
        mine = [checkin.headline(v, m) for v in checkin.variants]
        heads += mine
        values = [h.value for h in mine]
        ref = checkin.headline(inc, m).value
        spreads = [h.interval() for h in mine]
        columns.append({"metric": m, "unit": checkin.unit(m), "direction": dirs.get(m),
                        "values": tex_column(values), "marks": [h.mark for h in mine],
                        "spreads": [_spread(h.value, iv) for h, iv in zip(mine, spreads, strict=True)],
                        "changes": [None if v == inc else _coloured_change(x, ref, dirs.get(m), checkin.change(v, m))
                                    for v, x in zip(checkin.variants, values, strict=True)]})
    counts = {len(checkin.runs_of(v)) for v in checkin.variants}
    runs_each = counts.pop() if len(counts) == 1 else None
    rows = []
    for i, v in enumerate(checkin.variants):
        runs = checkin.runs_of(v)
        regime = sorted({", ".join(f"{k}={r.regime.get(k, 'unknown')}" for k in checkin.regime_keys) for r in runs})
        # a mark every value of the row carries (a damaged run: left out of all) is said once, by the name
        marks = {c["marks"][i] for c in columns}
        row_mark = marks.pop() if len(marks) == 1 else ""
        rows.append({"name": names(v), "incumbent": v == inc, "n": None if runs_each else len(runs),
                     "regime": "; ".join(regime), "mark": row_mark})
    # blocks of at most HEADLINE_COLUMNS columns, as even as they come (10 metrics: 5 + 5, not 8 + 2)
    n_blocks = max(1, math.ceil(len(columns) / HEADLINE_COLUMNS))
    size = math.ceil(len(columns) / n_blocks) if columns else 0
    blocks = []
    for start in range(0, max(len(columns), 1), max(size, 1)):
        cols = columns[start:start + size]
        # the value columns share what the variant column leaves, their padding (2 \tabcolsep each,
        # the outer ones dropped by @{}) taken from it: the table is exactly the text width
        width = TexSafe(f"\\dimexpr {1 - HEADLINE_NAME_WIDTH:.3f}\\linewidth/{max(1, len(cols))} - 2\\tabcolsep\\relax")
        blocks.append({"columns": cols, "width": width, "first": start == 0,
                       "rows": [{**r, "cells": [{"value": c["values"][i], "spread": c["spreads"][i], "change": c["changes"][i],
                                                 "mark": "" if r["mark"] else c["marks"][i]} for c in cols]}
                                for i, r in enumerate(rows)]})
    return {"columns": columns, "blocks": blocks, "excluded": exclusion_note(heads, names), "legend": MARK_LEGEND,
            "name_width": TexSafe(f"{HEADLINE_NAME_WIDTH:.3f}\\linewidth"), "runs_each": runs_each}


def _appendix(checkin: Checkin, names: Names) -> list[dict[str, Any]]:
    """The full metrics, a row per variant and a column per metric (one notation per column,
    the standard deviation over the runs below the mean), in blocks of :data:`APPENDIX_COLUMNS`
    metrics: variants grow down the pages, never across."""
    order = _metric_order(checkin)
    blocks = []
    for start in range(0, len(order), APPENDIX_COLUMNS):
        chunk = order[start:start + APPENDIX_COLUMNS]
        cols = []
        for m in chunk:
            heads = [checkin.headline(v, m) for v in checkin.variants]
            means = [h.value for h in heads]
            sds = [statistics.stdev(h.values) if len(h.values) > 1 else None for h in heads]
            form = number_form(means)
            cols.append({"metric": m, "unit": checkin.unit(m), "values": tex_column(means),
                         "marks": [h.mark for h in heads],
                         "sds": [None if x is None else tex_number(x, form, 2) for x in sds]})
        rows = [{"name": names(v), "incumbent": v == checkin.incumbent, "n": len(checkin.runs_of(v)),
                 "cells": [{"value": c["values"][i], "mark": c["marks"][i], "sd": c["sds"][i]} for c in cols]}
                for i, v in enumerate(checkin.variants)]
        blocks.append({"columns": cols, "rows": rows})
    return blocks


def _fmt_bound(gate: GateResult) -> TexSafe:
    if gate.relative is not None:
        base = tex_num(gate.incumbent)
        return TexSafe(f"{tex_num(gate.relative)}\\,$\\times$ incumbent ({base}) $=$ {tex_num(gate.threshold)}")
    return tex_num(gate.threshold)


def _one_line(text: str, limit: int = REASON_CHARS) -> str:
    flat = " ".join(text.split())
    return flat if len(flat) <= limit else flat[:limit - 1].rstrip() + "\u2026"


#: an improvement's status as the claim's table prints it
STATUS_TEXT = {"too_few_runs": "too few runs"}


def _improvement_rows(improvements: Sequence[ImprovementResult]) -> list[dict[str, Any]]:
    rows = []
    for i in improvements:
        ci = i.ci
        if i.method is None:
            basis = "one run a side" if i.status == "too_few_runs" else ""
        else:
            basis = f"{i.method}, {i.n_candidate} seeds" if i.paired else f"{i.method}, {i.n_candidate} vs {i.n_incumbent} runs"
        bar = i.min_effect_text
        if i.min_effect is not None and i.min_effect_text.endswith("%"):
            bar = f"{i.min_effect_text} = {tex_num(i.min_effect)}"
        rows.append({**i.to_dict(), "incumbent_tex": tex_num(i.incumbent), "candidate_tex": tex_num(i.candidate),
                     "improvement_tex": tex_num(i.improvement),
                     "change_tex": tex_change(i.candidate, i.incumbent),
                     "ci_tex": TexSafe(f"[{tex_num(ci[0])}, {tex_num(ci[1])}]") if ci else TexSafe("--"),
                     "basis": basis, "min_effect_tex": TexSafe(bar.replace("%", "\\,\\%")) if bar else TexSafe("--"),
                     "status_text": STATUS_TEXT.get(i.status, i.status)})
    return rows


def _gate_rows(gates: Sequence[GateResult]) -> list[dict[str, Any]]:
    return [{**g.to_dict(), "bound": _fmt_bound(g), "value_tex": tex_num(g.value)} for g in gates]


def _claims(verdicts: Sequence[Verdict], names: Names) -> list[dict[str, Any]]:
    out = []
    for v in verdicts:
        needed = runs_needed_text(v)
        proxy = None
        if v.proxy is not None:
            p = v.proxy
            proxy = {"not_used": p.not_used, "regime_text": ", ".join(f"{k}={val}" for k, val in p.regime.items()),
                     "n_candidate": len(p.candidate_runs), "n_incumbent": len(p.incumbent_runs),
                     "lenses": [x.to_dict() for x in p.lenses], "improvements": _improvement_rows(p.improvements),
                     "gates": _gate_rows(p.gates)}
        out.append({**v.to_dict(), "gates": _gate_rows(v.gates), "improvements": _improvement_rows(v.improvements),
                    "id_short": names(v.claim_id),
                    "candidate_short": names(v.candidate), "incumbent_short": names(v.incumbent),
                    "regime_text": ", ".join(f"{k}={val}" for k, val in v.regime.items()),
                    "deciding": _one_line(v.reasons[0], REASON_CHARS - len(needed) - 2 if needed else REASON_CHARS)
                    if v.reasons else "", "needed": needed,
                    "n_candidate": len(v.candidate_runs), "n_incumbent": len(v.incumbent_runs), "proxy": proxy,
                    "verdict_tex": TexSafe(VERDICT_MACROS.get(v.verdict, "\\INCONCLUSIVE"))})
    return out


def _witness_text(wc: WitnessSummary | None) -> str:
    """The witness check of one run in a few words (logged vs Pinocchio-recomputed witnesses)."""
    if wc is None:
        return "not checked"
    text = ("disagree: " + ", ".join(wc.flagged)) if wc.flagged else "agree"
    if wc.collapse_together:
        text += f"; s_min_J and {wc.partner} collapse together"
    return text


@dataclass(frozen=True)
class Placed:
    """The figure files of a report (beside report.tex): each overlay by name, the headline,
    each claim's distribution figure and zooms by claim id."""

    overlays: list[tuple[str, str]]          # (figure name, file)
    distributions: dict[str, str]            # claim id -> file
    zooms: dict[str, list[str]]              # claim id -> zoom figure names


def _figure_entry(checkin: Checkin, name: str, file: str) -> dict[str, Any]:
    fig = checkin.figure(name)
    title = fig.title if fig else name
    return {"name": name, "file": TexSafe(file), "caption": (fig.description if fig and fig.description else title),
            "title": title}


def _label(name: str) -> TexSafe:
    """A LaTeX label for a figure of the check-in (its name is a plain file name)."""
    return TexSafe("fig:" + re.sub(r"[^A-Za-z0-9-]", "-", name))


def build_context(checkin: Checkin, verdicts: Sequence[Verdict], recorded: bool, placed: Placed, *,
                  project: Path | None = None) -> dict[str, Any]:
    """Everything ``report.tex.j2`` prints, as plain data."""
    m = checkin.manifest
    names = Names(checkin.variants, [v.claim_id for v in verdicts])
    files = dict(placed.overlays)
    entries = [_figure_entry(checkin, n, f) for n, f in placed.overlays]
    overlays = [x for x in entries if not ((fig := checkin.figure(x["name"]) or _NOFIG).zoom_of or fig.headline)]
    headline = next((x for x in entries if (checkin.figure(x["name"]) or _NOFIG).headline), None)
    claims = _claims(verdicts, names)
    # a zoom is drawn once, in the first claim's section that shows it; its caption names every
    # claim it is shown for (the later ones refer to it), not only the first
    users: dict[str, list[str]] = {}
    for c in claims:
        for z in placed.zooms.get(c["claim_id"], []):
            users.setdefault(z, []).append(c["id_short"])
    shown: set[str] = set()
    for c in claims:
        cid = c["claim_id"]
        c["distribution"] = TexSafe(placed.distributions[cid]) if cid in placed.distributions else None
        c["dist_label"] = _label(f"dist-{len(shown)}-{cid}")
        wanted = [z for z in placed.zooms.get(cid, []) if z in files]
        c["zooms"] = [{**_figure_entry(checkin, z, files[z]), "label": _label(z), "claims": users.get(z, []),
                       "window": (checkin.figure(z) or _NOFIG).window or ""} for z in wanted if z not in shown]
        c["zoom_refs"] = [_label(z) for z in wanted if z in shown]
        shown.update(wanted)
    headline_table = _headline(checkin, verdicts, names)
    context: dict[str, Any] = {
        "experiment": checkin.experiment, "checkin_id": checkin.checkin_id, "day": m.date,
        "incumbent": names(checkin.incumbent), "started": m.started, "finished": m.finished,
        "title": bounded(m.title or checkin.experiment, TITLE_TEXT_LIMIT), "description": m.description, "mission": _mission(checkin),
        "variants": _variant_rows(checkin, names), "headline": headline_table,
        "appendix": _appendix(checkin, names), "figures": overlays, "headline_figure": headline,
        "claims": claims, "claims_recorded": recorded,
        "runs": [{"run": r.run, "variant": names(r.variant), "status": r.status, "reasons": "; ".join(r.reasons),
                  "samples": r.samples, "witnesses": _witness_text(r.witness_check)}
                 for r in checkin.runs],
        "logs": [{**x.to_dict(), "variant": names(x.variant)} for x in m.logs], "template": m.template.to_dict(),
        "figure_hashes": [f.to_dict() for f in m.figures],
        "checkin_tool_version": m.tool_version, "checkin_git_commit": m.git_commit,
        "report": stamp(checkin.commit(project)), "schema_version": m.schema_version,
    }
    context["names"] = names.listing()  # last: every name above has been printed
    return context


@dataclass(frozen=True)
class _NoFigure:
    zoom_of: str | None = None
    window: str | None = None
    headline: bool = False


_NOFIG = _NoFigure()


# --- compile --------------------------------------------------------------------------

#: a TeX error line: ``!`` at the start, or after the page numbers TeX printed on that line
#: (``[9]! Unable to read an entire line---bufsize=200000.``, on pdflatex's terminal only)
_BANG = re.compile(r"^(?:\s*\[[^\]]*\]|\s*\([^()]*\)?)*\s*(! .*|!$)")


def first_error(log_text: str) -> str:
    """The first ``!`` line of a TeX log (or terminal output), with the ``l.<n>`` line that
    locates it when present."""
    lines = log_text.splitlines()
    for i, line in enumerate(lines):
        m = _BANG.match(line)
        if m:
            where = next((x.strip() for x in lines[i + 1:i + 12] if re.match(r"^l\.\d+ ", x)), "")
            bang = m.group(1).strip()
            return f"{bang} ({where[:60]})" if where else bang
    return "no '!' line in the log"


def _compile_reason(log_text: str, output: str) -> str:
    """The first ``!`` line of the log or of latexmk's output; else how the engine ended
    (pdflatex killed mid-write, e.g. by SIGXFSZ under a file-size limit, logs no ``!`` line)."""
    for text in (log_text, output):
        why = first_error(text)
        if not why.startswith("no '!' line"):
            return why
    codes = [int(c) for c in re.findall(r"gave return code (\d+)", output)]
    if not codes:
        return first_error(log_text)
    code = codes[-1]
    try:
        died = f", killed by {signal.Signals(code - 128).name}" if code > 128 else ""
    except ValueError:
        died = ""
    return f"pdflatex ended with return code {code}{died} and no '!' line in the log"


def compile_pdf(tex_path: Path, assets: list[Path], *, timeout_s: float = COMPILE_TIMEOUT_S,
                tex: str | None = None) -> Path:
    """Compile ``tex_path`` with latexmk in a temp folder beside it; move the PDF in.

    Args:
        tex: the source to compile instead of ``tex_path``'s bytes; it is written to
            ``tex_path`` only once the PDF compiled, so a failed compile (or a full disk)
            leaves the previous report.tex and report.pdf as a matching pair.

    Returns:
        The path of the new ``report.pdf`` beside ``tex_path``.

    Raises:
        ReportError: latexmk is missing, times out, or fails (quoting the log's first ``!``
            line), or the folder cannot be written; the previous PDF, if any, is left untouched.
    """
    exe = shutil.which("latexmk")
    if exe is None:
        raise ReportError(f"{tex_path}: no TeX engine (latexmk) on PATH")
    out_pdf = tex_path.with_suffix(".pdf")
    try:
        work = Path(tempfile.mkdtemp(prefix=".compile-", dir=tex_path.parent))
    except OSError as err:
        raise ReportError(f"{tex_path.parent}: cannot compile here: {err.strerror or err}; report.pdf not updated") from err
    try:
        try:
            if tex is None:
                shutil.copyfile(tex_path, work / "report.tex")
            else:
                (work / "report.tex").write_text(tex, encoding="utf-8")
            for asset in assets:
                shutil.copyfile(asset, work / asset.name)
        except OSError as err:
            raise ReportError(f"{tex_path}: cannot prepare the compile: {err.strerror or err}; report.pdf not updated") from err
        env = {**os.environ, "openin_any": "p", "openout_any": "p", "shell_escape": "f",
               "TEXMFOUTPUT": str(work)}
        # own session, so a timeout ends latexmk and the pdflatex it started, not only latexmk
        proc = subprocess.Popen([exe, *LATEXMK[1:]], cwd=work, env=env, stdin=subprocess.DEVNULL,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
        try:
            output, _ = proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            raise ReportError(f"{tex_path}: latexmk did not finish within {timeout_s:.0f} s; report.pdf not updated") from None
        log = work / "report.log"
        log_text = log.read_text(errors="replace") if log.exists() else output
        pdf = work / "report.pdf"
        if proc.returncode != 0 or not pdf.is_file():
            kept = tex_path.with_suffix(".log")
            failed = tex_path.with_name("report.failed.tex") if tex is not None else tex_path
            with contextlib.suppress(OSError):
                atomic_write_text(kept, log_text)
                if tex is not None:  # the source the log's line numbers refer to
                    atomic_write_text(failed, tex)
            raise CompileError(f"{tex_path}: PDF compile failed: {_compile_reason(log_text, output)} (log: {kept}); "
                               "report.pdf not updated", failed, kept)
        if tex is not None:
            atomic_write_text(tex_path, tex)
        try:
            os.replace(pdf, out_pdf)
        except OSError as err:
            raise ReportError(f"{out_pdf}: cannot move the compiled PDF in: {err.strerror or err}") from err
        return out_pdf
    finally:
        shutil.rmtree(work, ignore_errors=True)


# --- entry points ---------------------------------------------------------------------

def _figure_file(index: int, name: str) -> str:
    # graphicx treats dots as the extension; keep the stem to [A-Za-z0-9-]
    return f"fig{index:02d}-{re.sub(r'[^A-Za-z0-9-]', '-', name)}.pdf"


def _clear_stale_compiles(out_dir: Path) -> None:
    """Remove compile folders and temp files a killed report left (called under the folder's lock)."""
    for p in out_dir.glob(".compile-*"):
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)
    for p in out_dir.glob(".*.tmp"):  # every file here is written under this lock
        with contextlib.suppress(OSError):
            if p.is_file() and not p.is_symlink():
                p.unlink()


def _clear_abandoned_compiles(out_dir: Path) -> None:
    """The same for the other report folders of the run (killed reports of other check-ins),
    each only while its report lock is ours: a live compile elsewhere keeps its folder."""
    if out_dir.parent.name != "reports":
        return
    for sibling in out_dir.parent.glob("run_*"):
        if sibling == out_dir or not sibling.is_dir() or sibling.is_symlink() or not any(sibling.glob(".compile-*")):
            continue
        with try_lock(sibling / REPORT_LOCK) as ours:
            if ours:
                _clear_stale_compiles(sibling)


def write_report(checkin_dir: Path, *, pdf: bool = True, project: Path | None = None) -> ReportResult:
    """Write ``report.tex`` (and compile ``report.pdf``) for a check-in.

    Uses ``verdicts.json`` when the claims were adjudicated, else adjudicates in memory
    (nothing is appended to CLAIMS.md; the report says so). Claims that cannot be read do
    not stop the report: it says why in the claims section.

    Args:
        checkin_dir: the folder holding the check-in's manifest.json.
        pdf: compile the PDF (when latexmk is installed).
        project: the project root, whose git commit the report's provenance names (default:
            the commit the check-in recorded).

    Returns:
        :class:`ReportResult`: the .tex, the PDF (None when skipped) and why it was skipped.

    Raises:
        CheckinError: (subclasses) a bad check-in folder, a template error, a failed compile.
    """
    checkin = load_checkin(checkin_dir)
    recorded = checkin.adjudication is not None
    claims_error = None
    verdicts: Sequence[Verdict]
    if checkin.adjudication is not None:
        verdicts = checkin.adjudication.verdicts
    else:
        try:
            verdicts = evaluate(checkin)
        except CheckinError as err:  # the report still shows the metrics and figures
            verdicts, claims_error = [], str(err)
    out_dir = report_dir(checkin)
    # one report of a folder at a time: a killed compile's .compile-* folder is then stale
    with file_lock(out_dir / REPORT_LOCK):
        _clear_stale_compiles(out_dir)
        _clear_abandoned_compiles(out_dir)
        figure_files: list[tuple[str, str]] = []
        assets: list[Path] = []
        for i, fig in enumerate(checkin.figures, start=1):
            if fig.pdf is None:
                continue
            dest = out_dir / _figure_file(i, fig.name)
            atomic_write_bytes(dest, fig.pdf.read_bytes())
            figure_files.append((fig.name, dest.name))
            assets.append(dest)
        placed = Placed(figure_files, {}, {})
        for i, verdict in enumerate(verdicts, start=1):
            placed.zooms[verdict.claim_id] = zooms(checkin, verdict)
            spec = distribution_figure(checkin, verdict, short_names(checkin.variants))
            if spec is None:
                continue
            name = f"dist{i:02d}-{re.sub(r'[^A-Za-z0-9-]', '-', verdict.claim_id)[:40]}"
            (dest,) = save(draw_distribution(spec), out_dir, name, ("pdf",))
            placed.distributions[verdict.claim_id] = dest.name
            assets.append(dest)
        context = build_context(checkin, verdicts, recorded, placed, project=project)
        context["claims_error"] = claims_error
        context["history"] = history_view.tex_context(checkin)  # page 1: report_history.tex.j2 (issue 14)
        tex = render(tex_environment(), "report.tex.j2", **context)
        tex_path = out_dir / "report.tex"
        if not pdf:
            return ReportResult(atomic_write_text(tex_path, tex), None, "--no-pdf: PDF not requested")
        if shutil.which("latexmk") is None:
            return ReportResult(atomic_write_text(tex_path, tex), None, "no TeX engine (latexmk) installed: wrote report.tex only")
        # report.tex is replaced only after its PDF compiled: the two stay a pair
        return ReportResult(tex_path, compile_pdf(tex_path, assets, tex=tex), None)


__all__ = ["CompileError", "ReportError", "ReportResult", "compile_pdf", "first_error", "report_dir", "write_report"]
