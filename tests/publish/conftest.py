"""Fixtures of the publish tests: real check-ins (the demo's, one with hostile names) and a real
browser (Debian's chromium through chromium-driver, driven by Selenium).

The browser starts as this machine needs it (headless, no sandbox as root, no GPU, nothing
fetched in the background, a fresh profile). Without chromium the browser tests are skipped,
except in CI (``CI`` set), where ``scripts/bootstrap.sh --test`` installs it: a skip there
would hide a page that no longer draws.
"""
from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from pagekit import CHROMEDRIVER, CHROMIUM, CHROMIUM_FLAGS, HOSTILE_NAMES, HOSTILE_TITLE, XSS, DemoWorld

from analysis import cli
from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign
from tests.hostile_world import claims_naming, hostile_logs, hostile_template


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


@pytest.fixture(scope="session")
def hostile_checkin(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A check-in of real demo logs (the 60 s pass at 10 Hz, seed 0) whose variants, claims, title and a figure
    title are hostile; run, adjudicated, its page written by ``checkin report --html``."""
    tmp = tmp_path_factory.mktemp("publish_hostile")
    logs = hostile_logs(tmp / "mcap", HOSTILE_NAMES, rate=10.0, seeds=1)
    claims = claims_naming(HOSTILE_NAMES, '{metric: s_min_J_min, op: ">=", value: 0.0025}')
    template = hostile_template(tmp, logs, claims, title=HOSTILE_TITLE, figure_title="s_min " + XSS)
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


