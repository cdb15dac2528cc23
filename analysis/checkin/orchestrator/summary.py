"""The terminal summary of a check-in: variants as rows, the summary metrics as columns."""
from __future__ import annotations

from collections.abc import Sequence

from analysis.contract.headline import MARK_LEGEND, Headline, exclusion_note, headline, with_mark
from analysis.contract.records import MetricRecord, RunRecord


def _fmt(x: float) -> str:
    if x == 0 or 1e-3 <= abs(x) < 1e4:
        return f"{x:.4g}"
    return f"{x:.3e}"


def summary_table(runs: Sequence[RunRecord], records: Sequence[MetricRecord], metrics: Sequence[str],
                  incumbent: str) -> str:
    """Variants as rows (incumbent first, marked), ``metrics`` as columns: each variant's
    headline value (:mod:`analysis.contract.headline`) with its mark (``2/3``) when it rests
    on fewer than the variant's runs, the runs left out listed below; a variant with a run
    that is not ``ok`` says so."""
    by_id = {r.run: r for r in runs}
    variants = sorted(dict.fromkeys(r.variant for r in runs), key=lambda v: (v != incumbent, v))
    header = ["variant", "runs", *metrics]
    rows = []
    heads: list[Headline] = []
    for v in variants:
        mine = [r for r in runs if r.variant == v]
        bad = sorted({r.status for r in mine} - {"ok"})
        row = [("* " if v == incumbent else "  ") + v + (f" [{','.join(bad)}]" if bad else ""), str(len(mine))]
        for m in metrics:
            h = headline(records, v, m, runs=by_id)
            heads.append(h)
            row.append(with_mark(_fmt(h.value) if h.value is not None else "-", h.mark))
        rows.append(row)
    widths = [max(len(x) for x in col) for col in zip(header, *rows, strict=True)]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(x.ljust(w) if i == 0 else x.rjust(w) for i, (x, w) in enumerate(zip(cells, widths, strict=True)))

    out = [line(header), line(["-" * w for w in widths]), *(line(r) for r in rows),
           f"* incumbent ({incumbent}); values are means over a variant's runs"]
    notes = exclusion_note(heads)
    if notes:
        out.append(MARK_LEGEND + ":")
        out += [f"  {n}" for n in notes]
    return "\n".join(out)
