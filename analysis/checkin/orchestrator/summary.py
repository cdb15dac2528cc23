"""The terminal summary of a check-in: variants as rows, the summary metrics as columns."""
from __future__ import annotations

from collections.abc import Sequence

from analysis.contract.headline import MARK_LEGEND, Headline, exclusion_note, headline, with_mark
from analysis.contract.records import MetricRecord, RunRecord
from analysis.plots.text import FULL_NAME_LIMIT, Shortener, bounded, flat_name


def _fmt(x: float) -> str:
    if x == 0 or 1e-3 <= abs(x) < 1e4:
        return f"{x:.4g}"
    return f"{x:.3e}"


def _fmt_spread(x: float) -> str:
    """An interval's half-width: two significant digits (it is an uncertainty)."""
    return f"{x:.2g}"


def cell(h: Headline) -> str:
    """A headline value with its spread: ``mean ±h`` (h: the half-width of its 95 % t-interval
    over its runs; none with one run), and its mark ``(k/n)`` when it rests on k of the
    variant's n runs (:func:`analysis.contract.headline.with_mark`)."""
    if h.value is None:
        return with_mark("-", h.mark)
    text = _fmt(h.value)
    interval = h.interval()
    if interval is not None:
        text += f" ±{_fmt_spread(interval.half_width)}"
    return with_mark(text, h.mark)


def summary_table(runs: Sequence[RunRecord], records: Sequence[MetricRecord], metrics: Sequence[str],
                  incumbent: str) -> str:
    """Variants as rows (incumbent first, marked), ``metrics`` as columns: each variant's
    headline value (:mod:`analysis.contract.headline`) with its spread and its mark (:func:`cell`),
    the runs left out of a value listed below; a variant with a run that is not ``ok`` says so.
    A long name (variant, run) is shortened as the report's tables and the figures' legends
    shorten it (:class:`analysis.plots.text.Shortener`: never two alike) and listed once in
    full below, up to :data:`FULL_NAME_LIMIT` characters."""
    by_id = {r.run: r for r in runs}
    name = Shortener([r.run for r in runs], [r.variant for r in runs], whole=flat_name)

    variants = sorted(dict.fromkeys(r.variant for r in runs), key=lambda v: (v != incumbent, v))
    header = ["variant", "runs", *metrics]
    rows = []
    heads: list[Headline] = []
    for v in variants:
        mine = [r for r in runs if r.variant == v]
        bad = sorted({r.status for r in mine} - {"ok"})
        row = [("* " if v == incumbent else "  ") + name(v) + (f" [{','.join(bad)}]" if bad else ""), str(len(mine))]
        for m in metrics:
            h = headline(records, v, m, runs=by_id)
            heads.append(h)
            row.append(cell(h))
        rows.append(row)
    widths = [max(len(x) for x in col) for col in zip(header, *rows, strict=True)]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(x.ljust(w) if i == 0 else x.rjust(w) for i, (x, w) in enumerate(zip(cells, widths, strict=True)))

    out = [line(header), line(["-" * w for w in widths]), *(line(r) for r in rows),
           f"* incumbent ({name(incumbent)}); values are means over a variant's runs, ± the half-width of the "
           "95 % t-interval of the mean (none with one run)"]
    notes = exclusion_note(heads, name, run_name=name)
    if notes:
        out.append(MARK_LEGEND + ":")
        out += [f"  {n}" for n in notes]
    if name.long:
        out.append("names shortened above, in full:")
        out += [f"  {short}: {bounded(flat_name(full), FULL_NAME_LIMIT)}" for full, short in name.long.items()]
    return "\n".join(out)
