"""Helpers of the publish tests: the hostile names, the browser's flags, opening a page and
reading its console, screenshots (see conftest.py for the fixtures)."""
from __future__ import annotations

import json
import os
import re
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")
#: How the browser starts here (the machine's notes): no sandbox as root, no GPU, no QUIC, no
#: first-run, background-networking, component-update or sync traffic.
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--window-size=1280,900", "--hide-scrollbars")
WAIT_S = 20.0

#: Names from logs and templates that must show literally and never run
XSS = "<img src=x onerror=\"window.__xss=1;alert(1)\">"
HOSTILE_NAMES = [
    XSS,
    "</script><script>window.__xss=2</script>",
    "a & b \"quoted\" 'single' <b>bold</b> --> <!-- c",
    "ctl\x01\x07\x1b[31m tab\tline\nbreak \\x01 end",  # a literal backslash too (U+2028 would fold in the claims YAML)
    "L" + "ong-name-" * 555 + "end!",  # 5,000 characters
]
HOSTILE_TITLE = "Night <script>window.__xss=3</script> & \"title\" \x02"
#: How the page shows the control-character name and the title (hand-written: every control
#: character as its ASCII escape, the name's own backslash doubled; never a box, never run)
SHOWN_CONTROL_NAME = r"ctl\x01\x07\x1b[31m tab\tline\nbreak \\x01 end"
SHOWN_TITLE = r'Night <script>window.__xss=3</script> & "title" \x02'


@dataclass(frozen=True)
class DemoWorld:
    project: Path
    checkin: Path
    page: Path
    history_index: Path
    junit: Path
    summary: Path


@dataclass(frozen=True)
class Opened:
    console: list[dict[str, Any]]     # the console's entries while the page loaded and drew
    ready: bool


def open_page(driver: Any, page: Path, timeout_s: float = WAIT_S) -> Opened:
    """Load ``page`` from ``file://`` and wait until its script says every plot drew (or it failed)."""
    driver.get_log("browser")  # drop what an earlier page said
    driver.get(page.resolve().as_uri())
    deadline = time.monotonic() + timeout_s
    ready = False
    while time.monotonic() < deadline:
        state = driver.execute_script("return window.checkinPage ? [window.checkinPage.ready, "
                                      "window.checkinPage.errors.length] : null")
        if state and (state[0] or state[1]):
            ready = bool(state[0])
            break
        time.sleep(0.05)
    return Opened(driver.get_log("browser"), ready)


def page_data(page: Path) -> dict[str, Any]:
    """The JSON a page draws its plots from (``#checkin-data``)."""
    text = page.read_text(encoding="utf-8")
    m = re.search(r'<script type="application/json" id="checkin-data">(.*?)</script>', text, re.S)
    assert m is not None
    data: dict[str, Any] = json.loads(m.group(1))
    return data


def problems(console: list[dict[str, Any]]) -> list[str]:
    """The console entries that are errors (a failed script, a blocked resource, a CSP violation)."""
    return [e["message"] for e in console if e.get("level") in ("SEVERE", "ERROR")]


def screenshot(driver: Any, name: str, tmp: Path, height: int | None = None) -> Path:
    """A screenshot of the current page (the whole page when ``height`` is None); also copied
    to ``$BREVE_PAGE_SCREENSHOTS`` when set (how docs/images/page-*.png were made)."""
    full = driver.execute_script("return document.documentElement.scrollHeight")
    driver.set_window_size(1280, min(height or full, 16000))
    time.sleep(0.2)
    out = tmp / f"{name}.png"
    driver.save_screenshot(str(out))
    driver.set_window_size(1280, 900)
    where = os.environ.get("BREVE_PAGE_SCREENSHOTS")
    if where:
        Path(where).mkdir(parents=True, exist_ok=True)
        shutil.copyfile(out, Path(where) / f"{name}.png")
    return out
