"""Report-stage benchmark: bootstrap CI, adjudication, report render/compile, wiki placement.

    .venv/bin/python bench/bench_report.py [--checkin DIR] [--repeats 7] [--resamples 2000]

Without --checkin, a real demo check-in is made first under bench/out/report/ (`checkin
simulate` of four demo variants for 20 s, then `checkin run`). In one run:

  bootstrap_ci        analysis.report.claims.bootstrap_ci (numpy, vectorized) for 5 vs 1 and
                      50 vs 50 runs; baseline: the same percentile bootstrap as a plain Python
                      loop (random.choices + statistics.fmean), the textbook way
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
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchutil import median_time as median_s  # noqa: E402

from analysis.contract.folder import load_checkin  # noqa: E402
from analysis.report.claims import adjudicate, bootstrap_ci, evaluate  # noqa: E402
from analysis.report.latex import compile_pdf, write_report  # noqa: E402
from analysis.report.placer import place  # noqa: E402
from analysis.report.wiki_check import check_wiki  # noqa: E402

CHECKIN = ROOT / "bench" / "out" / "report"




def python_bootstrap(cand: list[float], inc: list[float], resamples: int, confidence: float) -> tuple[float, float]:
    rnd = random.Random(1)
    diffs = sorted(statistics.fmean(rnd.choices(inc, k=len(inc))) - statistics.fmean(rnd.choices(cand, k=len(cand)))
                   for _ in range(resamples))
    alpha = (1 - confidence) / 2
    return diffs[int(alpha * (resamples - 1))], diffs[int((1 - alpha) * (resamples - 1))]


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
    ap.add_argument("--resamples", type=int, default=2000)
    ap.add_argument("--compile-repeats", type=int, default=3, help="repeats of the PDF compile (median)")
    args = ap.parse_args()
    folder = args.checkin or make_checkin()
    rows: list[tuple[str, float, str, str]] = []

    rng = random.Random(0)
    for n_c, n_i in ((5, 1), (50, 50)):
        cand = [0.17 + rng.gauss(0, 0.01) for _ in range(n_c)]
        inc = [0.178 + rng.gauss(0, 0.01) for _ in range(n_i)]
        ours = median_s(lambda: bootstrap_ci(cand, inc, -1.0, confidence=0.95, resamples=args.resamples, seed=1), args.repeats)
        base = median_s(lambda: python_bootstrap(cand, inc, args.resamples, 0.95), args.repeats)
        lo_n, hi_n = bootstrap_ci(cand, inc, -1.0, confidence=0.95, resamples=20000, seed=1)
        lo_p, hi_p = python_bootstrap(cand, inc, 20000, 0.95)
        assert abs(lo_n - lo_p) < 2e-3 and abs(hi_n - hi_p) < 2e-3, "the two bootstraps disagree"
        rows.append((f"bootstrap_ci {n_c} vs {n_i} runs, B={args.resamples}", ours * 1e3, "python loop", f"{base / ours:.1f}"))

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
