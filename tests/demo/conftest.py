"""Fixtures for the demo tests: the four regime runs of the demo campaign, simulated once.

A "short mission" here is the campaign's 60 s pass at 25 Hz (1500 steps a run, well under a
second each): the phases are fractions of the duration, so the geometry is the default
one, only sampled more coarsely.
"""
from __future__ import annotations

from pathlib import Path

import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from analysis.demo.campaign import DEFAULT_CAMPAIGN
from analysis.demo.config import Campaign, RunSpec, load_campaign
from analysis.demo.mcapio import write_run
from analysis.demo.simulate import RunResult, simulate_run

SHORT_RATE = 25.0
REGIME_VARIANTS = ("incumbent", "low_onset", "incumbent_off", "low_onset_off")


@pytest.fixture(scope="session")
def demo_campaign() -> Campaign:
    return load_campaign(DEFAULT_CAMPAIGN)


@pytest.fixture(scope="session")
def regime_runs(demo_campaign: Campaign, tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[RunSpec, RunResult, Path]]:
    """variant -> (spec, simulated arrays, its MCAP) for the four regime variants, seed 0."""
    out = tmp_path_factory.mktemp("demo_logs")
    runs = {}
    for spec in demo_campaign.runs(variants=list(REGIME_VARIANTS), rate=SHORT_RATE, seeds=1):
        result = simulate_run(spec.params, spec.seed)
        runs[spec.variant] = (spec, result, write_run(result, spec, out / f"{spec.variant}.mcap"))
    return runs


def typestore_from_schema(name: str, schema: str):
    """A rosbags typestore knowing ``name``, built from the concatenated ros2msg schema alone."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    parts = schema.split("\n" + "=" * 80 + "\n")
    types = get_types_from_msg(parts[0], name)
    for part in parts[1:]:
        header, _, body = part.partition("\n")
        dep = header.removeprefix("MSG: ").strip()
        if dep.count("/") == 1:
            dep = dep.replace("/", "/msg/")
        if dep not in store.fielddefs:
            types.update(get_types_from_msg(body, dep))
    store.register(types)
    return store


@pytest.fixture(scope="session")
def rosbags_store():
    """``rosbags_store(name, schema_text)`` -> a rosbags typestore built from the schema alone."""
    return typestore_from_schema
