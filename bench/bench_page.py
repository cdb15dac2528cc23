"""The check-in page (issue 24): its weight and render time in headless Chromium, and the plotting
library chosen by measurement (uPlot, the shipped one, against Plotly's basic bundle).

    .venv/bin/python bench/bench_page.py [--repeats 5] [--campaign] [--lines]

Cases (each a real check-in, its page written by ``analysis.publish``):

  demo        the demo campaign as the nightly flies it, 9 variants x 5 seeds x 60 s at 50 Hz
              (bench/data/checkin/demo_9x5x60, simulated once)
  campaign    9 variants x 20 seeds x 240 s at 50 Hz (bench/data/checkin/campaign_9x20x240, 180
              logs, 1.3 GB; generated once, ~3 min): ``--campaign``
  lines       the campaign with every figure's ``seeds: lines`` (a line per run: 180 traces a
              figure instead of 9 bands), the stress case for the libraries: ``--lines``

For each case the same figure data is drawn by two pages: the shipped one (uPlot 1.6.32) and a
Plotly page built here from the shipped page's own data (plotly.js-basic-dist-min 4.2.0, taken
with ``npm pack`` into bench/data/page/ once; its bands as Plotly's fill-between, legend groups,
the windows as shapes, the reference lines, a hover template naming the variant). Render time is
navigation start to every plot drawn (the page's ``ready``, after one animation frame), median of
``--repeats`` fresh loads from file:// in one headless Chromium started as the tests start it.
Prints a Markdown table for BENCHMARKS.md.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from bench_checkin import logs_for  # noqa: E402

from analysis.checkin.orchestrator import run_checkin  # noqa: E402
from analysis.publish.page import write_page  # noqa: E402
from analysis.resources import DEMO_TEMPLATE  # noqa: E402

OUT = HERE / "data" / "page"
PLOTLY = ("plotly.js-basic-dist-min", "4.2.0", "plotly-basic.min.js")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--window-size=1280,900")


def checkin(name: str, logs: Path, *, lines: bool = False) -> Path:
    """A check-in of ``logs`` (the demo template; ``lines``: every figure a line per run) with its page."""
    template = DEMO_TEMPLATE
    if lines:
        text = DEMO_TEMPLATE.read_text().replace("    kind: overlay\n", "    kind: overlay\n    seeds: lines\n")
        template = OUT / "lines.yaml"
        template.parent.mkdir(parents=True, exist_ok=True)
        template.write_text(text)
        # the template's relative paths (the robot) still resolve: the robots are found by file name
    folder = OUT / name / "logs_Dec14_26" / "demo_inspection" / "run" / "checkin_PM0100"
    t = time.perf_counter()
    run_checkin(template, logs=logs, out=folder, cache_dir=OUT / "cache", progress=False)
    t_checkin = time.perf_counter() - t
    t = time.perf_counter()
    write_page(folder)
    print(f"  {name}: check-in {t_checkin:.1f} s, page written in {time.perf_counter() - t:.2f} s", flush=True)
    return folder


def plotly_js() -> str:
    """plotly.js-basic-dist-min from the npm registry (npm pack), once."""
    package, version, file = PLOTLY
    where = OUT / "vendor" / f"{package}-{version}"
    if not (where / "package" / file).is_file():
        where.mkdir(parents=True, exist_ok=True)
        subprocess.run(["npm", "pack", f"{package}@{version}", "--pack-destination", str(where)], check=True,
                       capture_output=True)
        (tgz,) = where.glob("*.tgz")
        subprocess.run(["tar", "xzf", str(tgz), "-C", str(where)], check=True)
    return (where / "package" / file).read_text()


PLOTLY_PAGE = """<!DOCTYPE html><html><head><meta charset="utf-8"><title>plotly</title></head><body>
<div id="plots"></div>
<script type="application/json" id="checkin-data">%(data)s</script>
<script>%(lib)s</script>
<script>
(function () {
  const page = window.checkinPage = {ready: false};
  const data = JSON.parse(document.getElementById('checkin-data').textContent);
  function floats(b64, log) { const s = atob(b64); const u = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    return Array.from(new Float32Array(u.buffer), v => Number.isFinite(v) && (!log || v > 0) ? v : null); }
  const done = [];
  for (const fig of data.figures) {
    const div = document.createElement('div'); document.getElementById('plots').appendChild(div);
    const log = fig.yscale === 'log', n = fig.cells, step = (fig.t1 - fig.t0) / n;
    const x = Array.from({length: n}, (_, i) => fig.t0 + (i + 0.5) * step);
    const traces = [];
    for (const b of fig.bands) {
      const fill = b.colour + '40';
      traces.push({x, y: floats(b.hi, log), mode: 'lines', line: {width: 0}, legendgroup: b.variant, showlegend: false,
                   hoverinfo: 'skip', type: 'scatter'});
      traces.push({x, y: floats(b.lo, log), mode: 'lines', line: {width: 0}, fill: 'tonexty', fillcolor: fill,
                   legendgroup: b.variant, showlegend: false, hoverinfo: 'skip', type: 'scatter'});
      traces.push({x, y: floats(b.mid, log), mode: 'lines', name: b.variant, legendgroup: b.variant, type: 'scatter',
                   line: {color: b.colour, width: b.width, dash: b.dash ? 'dash' : 'solid'},
                   hovertemplate: b.variant + '<br>t=%%{x:.2f} s<br>%%{y:.4g}<extra></extra>'});
    }
    const shapes = fig.spans.map(s => ({type: 'rect', xref: 'x', yref: 'paper', x0: s[0], x1: s[1], y0: 0, y1: 1,
                                        fillcolor: 'rgba(150,150,150,0.18)', line: {width: 0}, layer: 'below'}))
      .concat(fig.lines.map(l => ({type: 'line', xref: 'paper', x0: 0, x1: 1, y0: l.y, y1: l.y,
                                    line: {color: l.kind === 'gate' ? '#C00000' : '#444444', dash: 'dot'}})));
    done.push(Plotly.newPlot(div, traces, {height: 340, width: 1200, yaxis: {type: log ? 'log' : 'linear'},
                                           shapes, dragmode: 'zoom', hovermode: 'closest'}, {responsive: false}));
  }
  Promise.all(done).then(() => requestAnimationFrame(() => { page.readyAt = performance.now(); page.ready = true; }));
})();
</script></body></html>"""


def plotly_page(page: Path, out: Path) -> Path:
    """The same figure data as ``page`` drawn by Plotly."""
    text = page.read_text(encoding="utf-8")
    data = re.search(r'<script type="application/json" id="checkin-data">(.*?)</script>', text, re.S).group(1)
    out.write_text(PLOTLY_PAGE % {"data": data, "lib": plotly_js()}, encoding="utf-8")
    return out


def driver():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    for flag in (*FLAGS, f"--user-data-dir={tempfile.mkdtemp(prefix='bench_page_')}"):
        opts.add_argument(flag)
    return webdriver.Chrome(service=Service(shutil.which("chromedriver") or "/usr/bin/chromedriver"), options=opts)


def render_ms(d, page: Path, repeats: int) -> list[float]:
    """Navigation start to every plot drawn, ``repeats`` fresh loads (about:blank between)."""
    out = []
    for _ in range(repeats):
        d.get("about:blank")
        d.get(page.resolve().as_uri())
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            ready = d.execute_script("return window.checkinPage && window.checkinPage.ready ? "
                                     "window.checkinPage.readyAt : null")
            if ready is not None:
                out.append(float(ready))
                break
            time.sleep(0.02)
        else:
            raise RuntimeError(f"{page}: not drawn within 60 s")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--campaign", action="store_true", help="also 9 variants x 20 seeds x 240 s at 50 Hz")
    ap.add_argument("--lines", action="store_true", help="also the campaign with a line per run (with --campaign)")
    args = ap.parse_args()
    cases = {"demo, 9 x 5 x 60 s": checkin("demo", logs_for("demo_9x5x60", seeds=5))}
    if args.campaign:
        logs = logs_for("campaign_9x20x240", duration=240.0, seeds=20)
        cases["campaign, 9 x 20 x 240 s"] = checkin("campaign", logs)
        if args.lines:
            cases["campaign, seeds as lines (180 traces a figure)"] = checkin("lines", logs, lines=True)
    d = driver()
    rows = []
    try:
        for label, folder in cases.items():
            ours = folder / "index.html"
            theirs = plotly_page(ours, folder / "plotly.html")
            for lib, page in (("uPlot 1.6.32 (shipped)", ours), ("Plotly basic 4.2.0", theirs)):
                times = render_ms(d, page, args.repeats)
                rows.append((label, lib, page.stat().st_size, statistics.median(times), min(times), max(times)))
                print(f"  {label} / {lib}: {page.stat().st_size / 1e6:.2f} MB, median {statistics.median(times):.0f} ms",
                      flush=True)
    finally:
        d.quit()
    load = os.getloadavg()
    print(f"\nload average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}; {args.repeats} loads each\n")
    print("| case | library | page (MB) | render, median (ms) | min - max (ms) |")
    print("|---|---|---:|---:|---|")
    for label, lib, size, med, lo, hi in rows:
        print(f"| {label} | {lib} | {size / 1e6:.2f} | {med:.0f} | {lo:.0f} - {hi:.0f} |")
    print("\n" + json.dumps([dict(zip(("case", "library", "bytes", "median_ms", "min_ms", "max_ms"), r, strict=True))
                             for r in rows]))


if __name__ == "__main__":
    main()
