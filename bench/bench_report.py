"""Report-stage benchmark: the claims' intervals, adjudication, report render/compile, wiki placement.

    .venv/bin/python bench/bench_report.py [--checkin DIR] [--repeats 7]

Without --checkin, a real demo check-in is made first under bench/out/report/ (`checkin
simulate` of four demo variants for 20 s, then `checkin run`). In one run:

  compare             analysis.inference.compare (the interval of a claimed improvement: paired t
                      over 5 seeds, Welch t over 50 vs 50 runs); baseline: scipy.stats'
                      ttest_rel / ttest_ind(equal_var=False).confidence_interval, which agree
  evaluate            every claim of the check-in (load + four lenses), no file written
  adjudicate          evaluate + CLAIMS.md / claims.jsonl appends + verdicts.json
  render .tex         write_report(pdf=False)
  compile PDF         write_report(pdf=True) (the report's own figures, latexmk, 1-3 pdflatex passes)
  latexmk only        compile_pdf of the written report.tex (the TeX engine alone)
  place (first)       into an empty copy of the repository wiki (writes pages, assets, sidecars)
  place (again)       the same check-in again: reads and compares, writes nothing
  wiki-check          check_wiki on the placed wiki

Prints medians and the ratios against the baseline, and a markdown block for BENCHMARKS.md.
"""
from __future__ import annotations

import argparse
import random
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchutil import median_time as median_s  # noqa: E402

from analysis.contract.folder import load_checkin  # noqa: E402
from analysis.inference import compare  # noqa: E402
from analysis.report.claims import adjudicate, evaluate  # noqa: E402
from analysis.report.latex import compile_pdf, write_report  # noqa: E402
from analysis.report.placer import place  # noqa: E402
from analysis.report.wiki_check import check_wiki  # noqa: E402

CHECKIN = ROOT / "bench" / "out" / "report"




def make_checkin() -> Path:
    out = CHECKIN
    if (found := sorted(out.glob("logs/logs_*/*/run/checkin_*/manifest.json"))):
        return found[-1].parent
    shutil.rmtree(out, ignore_errors=True)
    exe = ROOT / ".venv" / "bin" / "checkin"
    subprocess.run([str(exe), "simulate", str(ROOT / "analysis_YAMLs/campaigns/demo.yaml"), "--out", str(out / "mcap"),
                    "--duration", "20", "--variants", "incumbent", "low_onset", "incumbent_off", "low_onset_off",
                    "--jobs", "1"], check=True, capture_output=True)
    folder = out / "logs" / "logs_Dec14_26" / "demo_inspection" / "run" / "checkin_PM0130"
    subprocess.run([str(exe), "run", str(ROOT / "analysis_YAMLs/templates/checkin.yaml"), "--logs", str(out / "mcap"),
                    "--out", str(folder), "--jobs", "1", "--no-cache"], check=True, capture_output=True)
    return folder


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkin", type=Path)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--compile-repeats", type=int, default=3, help="repeats of the PDF compile (median)")
    args = ap.parse_args()
    folder = args.checkin or make_checkin()
    rows: list[tuple[str, float, str, str]] = []

    from scipy import stats

    rng = random.Random(0)
    for n, paired in ((5, True), (50, False)):
        cand = [0.17 + rng.gauss(0, 0.01) for _ in range(n)]
        inc = [0.178 + rng.gauss(0, 0.01) for _ in range(n)]
        seeds = list(range(n))
        other = seeds if paired else [s + n for s in seeds]
        ours = median_s(lambda: compare(cand, inc, seeds, other), args.repeats)
        test = (lambda: stats.ttest_rel(cand, inc)) if paired else (lambda: stats.ttest_ind(cand, inc, equal_var=False))
        base = median_s(lambda: test().confidence_interval(0.95), args.repeats)
        interval, _ = compare(cand, inc, seeds, other)
        ref = test().confidence_interval(0.95)
        assert abs(interval.low - ref.low) < 1e-12 and abs(interval.high - ref.high) < 1e-12, "scipy disagrees"
        rows.append((f"compare {n} vs {n} runs ({interval.method})", ours * 1e3, "scipy.stats", f"{base / ours:.1f}"))

    checkin = load_checkin(folder)
    rows.append(("evaluate (all claims)", median_s(lambda: evaluate(checkin), args.repeats) * 1e3, "-", "-"))
    with tempfile.TemporaryDirectory() as tmp:
        # adjudicate appends to the day's ledgers: run it on a copy of the day folder
        day = Path(tmp) / "logs" / checkin.ledger_dir.name
        shutil.copytree(checkin.ledger_dir, day)
        copy = day / folder.resolve().relative_to(checkin.ledger_dir.resolve())
        rows.append(("adjudicate (+ ledgers, verdicts.json)", median_s(lambda: adjudicate(copy), args.repeats) * 1e3, "-", "-"))
        rows.append(("render report.tex", median_s(lambda: write_report(copy, pdf=False), args.repeats) * 1e3, "-", "-"))
        if shutil.which("latexmk"):
            rows.append(("write + compile report.pdf (write_report)", median_s(lambda: write_report(copy, pdf=True), args.compile_repeats) * 1e3, "-", "-"))
            tex = write_report(copy, pdf=False).tex_path
            assets = sorted(p for p in tex.parent.glob("*.pdf") if p.name != "report.pdf")
            rows.append(("latexmk only (compile_pdf of report.tex)", median_s(lambda: compile_pdf(tex, assets), args.compile_repeats) * 1e3, "-", "-"))
        wiki = Path(tmp) / "wiki"

        def fresh_place() -> None:
            shutil.rmtree(wiki, ignore_errors=True)
            shutil.copytree(ROOT / "wiki", wiki, ignore=shutil.ignore_patterns("*.png", "*.png.json", ".lock"))
            place(copy, wiki_dir=wiki)

        rows.append(("place (first, empty wiki)", median_s(fresh_place, args.repeats) * 1e3, "-", "-"))
        again = median_s(lambda: place(copy, wiki_dir=wiki), args.repeats)
        assert place(copy, wiki_dir=wiki).changed == []
        rows.append(("place (again, no byte changes)", again * 1e3, "-", "-"))
        rows.append(("wiki-check", median_s(lambda: check_wiki(wiki), args.repeats) * 1e3, "-", "-"))

    print(f"check-in {folder}: {len(checkin.runs)} runs, {len(checkin.metrics)} metric records, "
          f"{len(checkin.figures)} figures; repeats = {args.repeats}")
    print()
    print("| what | median (ms) | baseline | baseline time / ours |")
    print("|---|---:|---|---:|")
    for what, ms, base, ratio in rows:
        print(f"| {what} | {ms:.2f} | {base} | {ratio} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
