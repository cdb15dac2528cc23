"""A world for the fault and path tests: demo logs, a template, a cache, a wiki, a day folder.

Built once per session at a fixed path (``<session tmp>/world``) and restored from a copy
before each test that asks for ``world``, so the absolute paths a check-in records (its
manifest's ``day_dir``, the wiki blocks' ``checkin=``) stay true after every restore.

The "old" state of the world is a complete nightly on seven of the nine demo variants:
check-in (``--out`` the fixed folder :data:`CHECKIN_REL`), report with PDF, adjudication into
the day's CLAIMS.md, placement into the wiki copy. The "new" state of each stage comes from
the full nine-variant log folder, so old and new metrics differ.
"""
from __future__ import annotations

import io
import json
import os
import re
import shutil
import subprocess
import tarfile
from dataclasses import dataclass, field
from pathlib import Path

import pytest

import faultkit
from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign
from analysis.provenance import REPO_ROOT

DATE = "2026-12-14"
DAY = "logs_Dec14_26"
CHECKIN_REL = f"logs/{DAY}/demo_inspection/run/checkin_AM0100"
#: the new night's check-in (all nine variants), adjudicated but not placed
NEW_CHECKIN_REL = f"logs/{DAY}/demo_inspection/run/checkin_AM0200"
#: variants of the old (smaller) night; the new night has all nine
OLD_VARIANTS = ("incumbent", "incumbent_off", "low_onset", "low_onset_off", "floor_0p030", "floor_0p070",
                "low_onset_damping_1em3")


@dataclass
class World:
    root: Path                # the fixed world folder (restored per test)
    template: Path            # demo template with runs.path / outputs.root inside the session
    logs_full: Path           # nine demo logs
    logs_old: Path            # seven of them (hard links)
    cache: Path               # warm per-run result cache
    new_metrics: list = field(default_factory=list)   # metrics.json of the full night
    old_metrics: list = field(default_factory=list)

    @property
    def out_root(self) -> Path:
        return self.root / "logs"

    @property
    def wiki(self) -> Path:
        return self.root / "wiki"

    @property
    def day(self) -> Path:
        return self.out_root / DAY

    @property
    def checkin(self) -> Path:
        return self.root / CHECKIN_REL

    @property
    def new_checkin(self) -> Path:
        return self.root / NEW_CHECKIN_REL

    def cli(self, *args: str, **kw) -> faultkit.Outcome:
        return faultkit.run(list(args), cwd=self.root, **kw)

    def checkin_args(self, logs: Path | None = None, out: Path | None = None) -> list[str]:
        return ["run", str(self.template), "--logs", str(logs or self.logs_full), "--out", str(out or self.checkin),
                "--cache", str(self.cache), "--jobs", "1", "--date", DATE]


def demo_template(text: str, logs: Path, out_root: Path) -> str:
    """The demo check-in template with its log folder and output root moved."""
    text, n1 = re.subn(r"(?m)^  path: .*$", f"  path: {logs}", text, count=1)
    text, n2 = re.subn(r"(?m)^  root: .*$", f"  root: {out_root}", text, count=1)
    assert n1 == n2 == 1, "the demo template's runs.path / outputs.root lines moved"
    return text


def wiki_from_head(dest: Path) -> None:
    """The committed wiki pages (not another engineer's edits in progress), no assets."""
    raw = subprocess.run(["git", "archive", "HEAD", "wiki"], cwd=REPO_ROOT, capture_output=True, check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(raw)) as tar:
        members = [m for m in tar.getmembers() if m.isfile() and m.name.endswith(".md")]
        tar.extractall(dest.parent / "_wiki_tar", members=members, filter="data")
    shutil.move(str(dest.parent / "_wiki_tar" / "wiki"), dest)
    shutil.rmtree(dest.parent / "_wiki_tar")


def _must(out: faultkit.Outcome, what: str) -> faultkit.Outcome:
    assert out.rc == 0, f"{what} failed ({out.rc}): {out.stderr[-2000:]}"
    return out


@pytest.fixture(scope="session")
def world_proto(tmp_path_factory: pytest.TempPathFactory) -> tuple[World, Path]:
    base = tmp_path_factory.mktemp("hardening")
    logs_full = base / "logs_full"
    simulate_campaign(DEFAULT_CAMPAIGN, logs_full, rate=25.0, jobs=2, progress=False)
    logs_old = base / "logs_old"
    logs_old.mkdir()
    for v in OLD_VARIANTS:
        os.link(logs_full / f"{v}.mcap", logs_old / f"{v}.mcap")
    root = base / "world"
    root.mkdir()
    template = base / "checkin.yaml"
    src = (REPO_ROOT / "analysis_YAMLs" / "templates" / "checkin.yaml").read_text()
    template.write_text(demo_template(src, logs_full, root / "logs"))
    w = World(root=root, template=template, logs_full=logs_full, logs_old=logs_old, cache=base / "cache")
    wiki_from_head(w.wiki)
    # warm the cache with all nine runs (a throwaway check-in), then the old night
    scratch = base / "scratch_checkin"
    _must(faultkit.run(w.checkin_args(out=scratch)[:-4] + ["--jobs", "2", "--date", DATE], cwd=root), "full check-in")
    w.new_metrics = json.loads((scratch / "metrics.json").read_text())
    shutil.rmtree(scratch)
    _must(w.cli(*w.checkin_args(logs=logs_old)), "old check-in")
    w.old_metrics = json.loads((w.checkin / "metrics.json").read_text())
    _must(w.cli("report", str(w.checkin)), "old report")
    _must(w.cli("adjudicate", str(w.checkin)), "old adjudication")
    _must(w.cli("place", str(w.checkin), "--wiki", str(w.wiki)), "old placement")
    _must(w.cli(*w.checkin_args(out=w.new_checkin)), "new check-in")
    _must(w.cli("adjudicate", str(w.new_checkin)), "new adjudication")
    proto = base / "proto"
    shutil.copytree(root, proto, symlinks=True)
    return w, proto


def restore(w: World, proto: Path) -> None:
    shutil.rmtree(w.root)
    shutil.copytree(proto, w.root, symlinks=True)


@pytest.fixture
def world(world_proto: tuple[World, Path]) -> World:
    w, proto = world_proto
    restore(w, proto)
    return w
