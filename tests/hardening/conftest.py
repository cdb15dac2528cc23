"""Fixtures of the fault and path tests: the world (see hardening_world.py), built once per
session at a fixed path and restored from a copy before each test that asks for it."""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
from hardening_world import DATE, NEW_VARIANTS, OLD_VARIANTS, World, demo_template, restore, wiki_from_head

from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign
from analysis.provenance import REPO_ROOT


@pytest.fixture(scope="session")
def world_proto(tmp_path_factory: pytest.TempPathFactory) -> tuple[World, Path]:
    """Build the world in this process (the stages' own functions), then keep a copy of it."""
    from analysis.checkin.orchestrator import run_checkin
    from analysis.report.claims import adjudicate
    from analysis.report.latex import write_report
    from analysis.report.placer import place

    base = tmp_path_factory.mktemp("hardening")
    logs_full = base / "logs_full"
    simulate_campaign(DEFAULT_CAMPAIGN, logs_full, rate=25.0, seeds=1, variants=list(NEW_VARIANTS), jobs=2, progress=False)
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

    def checkin(logs: Path, out: Path) -> Path:
        return run_checkin(template, logs=logs, out=out, cache_dir=w.cache, jobs=2, date=DATE, progress=False).checkin_dir

    w.new_metrics = json.loads((checkin(logs_full, w.new_checkin) / "metrics.json").read_text())  # also warms the cache
    adjudicate(w.new_checkin)
    w.old_metrics = json.loads((checkin(logs_old, w.checkin) / "metrics.json").read_text())
    write_report(w.checkin)
    adjudicate(w.checkin)
    place(w.checkin, wiki_dir=w.wiki)
    assert w.old_metrics != w.new_metrics
    proto = base / "proto"
    shutil.copytree(root, proto, symlinks=True)
    return w, proto


@pytest.fixture
def world(world_proto: tuple[World, Path]) -> World:
    w, proto = world_proto
    restore(w, proto)
    return w
