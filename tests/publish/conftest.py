"""Fixtures of the publish tests: real check-ins (the demo's, one with hostile names) and a real
browser (Debian's chromium through chromium-driver, driven by Selenium).

The browser starts as this machine needs it (headless, no sandbox as root, no GPU, nothing
fetched in the background, a fresh profile). Without chromium the browser tests are skipped,
except in CI (``CI`` set), where ``scripts/bootstrap.sh --test`` installs it: a skip there
would hide a page that no longer draws.
"""
from __future__ import annotations

import json
import os
import re
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from pagekit import CHROMEDRIVER, CHROMIUM, CHROMIUM_FLAGS, HOSTILE_NAMES, HOSTILE_TITLE, XSS, DemoWorld

from analysis import cli
from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign
from analysis.demo.config import load_campaign
from analysis.demo.mcapio import write_run
from analysis.demo.simulate import simulate_run
from analysis.resources import DEMO_TEMPLATE


@pytest.fixture(scope="session")
def demo_world(tmp_path_factory: pytest.TempPathFactory) -> DemoWorld:
    """The demo's nightly on its whole campaign (every variant, two seeds each, 60 s at 25 Hz),
    written with its page, history index, JUnit file and summary; no PDF (the TeX tests
    compile it), so the page has no PDF to link."""
    project = tmp_path_factory.mktemp("publish_demo")
    logs = project / "mcap"
    simulate_campaign(DEFAULT_CAMPAIGN, logs, rate=25.0, seeds=2, progress=False)
    junit, summary = project / "out" / "claims.xml", project / "out" / "summary.md"
    junit.parent.mkdir()
    code = cli.main(["nightly", "--logs", str(logs), "--project", str(project), "--no-pdf", "--date", "2026-12-14",
                     "--jobs", "1", "--junit", str(junit), "--summary", str(summary)])
    assert code in (0, 1)
    (checkin,) = (project / "logs").glob("logs_*/demo_inspection/run/checkin_*")
    return DemoWorld(project, checkin, checkin / "index.html",
                     project / "logs" / "history" / "demo_inspection" / "index.html", junit, summary)


def _hostile_template(tmp: Path, logs: Path) -> Path:
    text = DEMO_TEMPLATE.read_text()
    head = text.split("\nclaims:\n")[0]
    head = re.sub(r"(?m)^  path: .*$", f"  path: {logs}", head)
    head = re.sub(r"(?m)^  demo_campaign: .*$", "", head)
    head = re.sub(r"(?m)^  root: logs$", f"  root: {tmp / 'out'}", head)
    head = head.replace('title: "Demo inspection pass: nightly check-in"',
                        f"title: {json.dumps(HOSTILE_TITLE, ensure_ascii=False)}")
    head = head.replace('    title: "Singularity witness s_min(J_oplus), undamped"',
                        f"    title: {json.dumps('s_min ' + XSS, ensure_ascii=False)}")
    lines = ["claims:"]
    for i, name in enumerate(HOSTILE_NAMES):
        lines += [f"  - id: hostile_{i}",
                  f"    candidate: {json.dumps(name, ensure_ascii=False)}", '    regime: {targeting: "on"}',
                  "    improves: [{metric: pe_median, direction: lower}]",
                  '    gates: [{metric: s_min_J_min, op: ">=", value: 0.0025}]', "    evidence: {min_samples: 100}"]
    template = tmp / "checkin.yaml"
    template.write_text(head + "\n" + "\n".join(lines) + "\n")
    return template


@pytest.fixture(scope="session")
def hostile_checkin(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A check-in of real demo logs (the 60 s pass at 10 Hz, seed 0) whose variants, claims, title and a figure
    title are hostile; run, adjudicated, its page written by ``checkin report --html``."""
    tmp = tmp_path_factory.mktemp("publish_hostile")
    campaign = load_campaign(DEFAULT_CAMPAIGN)
    logs = tmp / "mcap"
    logs.mkdir()
    specs = {s.variant: s for s in campaign.runs(variants=["incumbent", "low_onset"], rate=10.0, seeds=1)}
    for variant, spec in specs.items():
        flight = simulate_run(spec.params, spec.seed)
        if variant == "incumbent":
            write_run(flight, spec, logs / "incumbent.mcap")
            continue
        for i, name in enumerate(HOSTILE_NAMES):
            write_run(flight, replace(spec, variant=name), logs / f"hostile_{i}.mcap")
    template = _hostile_template(tmp, logs)
    folder = tmp / "out" / "logs_Dec14_26" / "demo_inspection" / "run" / "checkin_PM0130"
    assert cli.main(["run", str(template), "--out", str(folder), "--no-cache", "--jobs", "1", "--project", str(tmp)]) == 0
    assert cli.main(["adjudicate", str(folder)]) in (0, 1)
    assert cli.main(["report", str(folder), "--no-pdf", "--html"]) == 0
    return folder


# --- the browser ---------------------------------------------------------------------------

@pytest.fixture(scope="session")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    if CHROMIUM is None or CHROMEDRIVER is None:
        if os.environ.get("CI"):
            pytest.fail("chromium and chromium-driver are not installed (scripts/bootstrap.sh --test installs them)")
        pytest.skip("chromium / chromium-driver not installed (scripts/bootstrap.sh --test installs them)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in (*CHROMIUM_FLAGS, f"--user-data-dir={tmp_path_factory.mktemp('chromium_profile')}"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    try:
        yield driver
    finally:
        driver.quit()


