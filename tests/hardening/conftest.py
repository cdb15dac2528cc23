"""Fixtures of the fault and path tests: the world (see hardening_world.py), built once per
session at a fixed path and restored from a copy before each test that asks for it."""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

import faultkit
from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign
from analysis.provenance import REPO_ROOT
from hardening_world import DATE, OLD_VARIANTS, World, _must, demo_template, restore, wiki_from_head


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


@pytest.fixture
def world(world_proto: tuple[World, Path]) -> World:
    w, proto = world_proto
    restore(w, proto)
    return w
