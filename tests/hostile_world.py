"""Real demo logs under hostile names, and the demo template rewritten around them: the world
the hostile-name tests of the report (tests/report/test_hostile_names.py) and of the page
(tests/publish/conftest.py) check in.

One simulated flight of the incumbent and one of the low onset; the low onset's is written
again under each hostile variant name (``hostile_<i>.mcap``), so the whole pipeline runs on
logs as the nightly reads them, and each name reaches every output through a log's metadata.
"""
from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from analysis.demo.campaign import DEFAULT_CAMPAIGN
from analysis.demo.config import load_campaign
from analysis.demo.mcapio import write_run
from analysis.demo.simulate import simulate_run
from analysis.resources import DEMO_TEMPLATE

#: the demo template's title and its s_min_J figure's title, as the shipped template writes them
_TITLE = 'title: "Demo inspection pass: nightly check-in"'
_FIGURE_TITLE = '    title: "Singularity witness s_min(J_oplus), undamped"'


def hostile_logs(logs: Path, names: Sequence[str], **runs: Any) -> Path:
    """``logs/incumbent.mcap`` and ``logs/hostile_<i>.mcap`` (the low onset's flight under
    ``names[i]``); ``runs``: the campaign's :meth:`runs` options (rate, duration, seeds)."""
    campaign = load_campaign(DEFAULT_CAMPAIGN)
    logs.mkdir(parents=True, exist_ok=True)
    specs = {s.variant: s for s in campaign.runs(variants=["incumbent", "low_onset"], **runs)}
    for variant, spec in specs.items():
        flight = simulate_run(spec.params, spec.seed)
        if variant == "incumbent":
            write_run(flight, spec, logs / "incumbent.mcap")
            continue
        for i, name in enumerate(names):
            write_run(flight, replace(spec, variant=name), logs / f"hostile_{i}.mcap")
    return logs


def claims_naming(names: Sequence[str], gate: str) -> str:
    """A ``claims:`` section: claim ``hostile_<i>`` of candidate ``names[i]`` (targeting on),
    improving pe_median, with ``gate`` (a flow mapping)."""
    lines = ["claims:"]
    for i, name in enumerate(names):
        lines += [f"  - id: hostile_{i}", f"    candidate: {json.dumps(name, ensure_ascii=False)}",
                  '    regime: {targeting: "on"}', "    improves: [{metric: pe_median, direction: lower}]",
                  f"    gates: [{gate}]", "    evidence: {min_samples: 100}"]
    return "\n".join(lines) + "\n"


def hostile_template(tmp: Path, logs: Path, claims: str, *, title: str, figure_title: str) -> Path:
    """``tmp/checkin.yaml``: the demo template reading ``logs`` (no campaign to generate them),
    writing under ``tmp/out``, with ``title``, the s_min_J figure's ``figure_title`` and
    ``claims`` instead of its own."""
    head = DEMO_TEMPLATE.read_text().split("\nclaims:\n")[0]
    head = re.sub(r"(?m)^  path: .*$", f"  path: {logs}", head)
    head = re.sub(r"(?m)^  demo_campaign: .*$", "", head)
    head = re.sub(r"(?m)^  root: logs$", f"  root: {tmp / 'out'}", head)
    assert _TITLE in head and _FIGURE_TITLE in head, "the demo template's titles moved: update tests/hostile_world.py"
    head = head.replace(_TITLE, f"title: {json.dumps(title, ensure_ascii=False)}")
    head = head.replace(_FIGURE_TITLE, f"    title: {json.dumps(figure_title, ensure_ascii=False)}")
    template = tmp / "checkin.yaml"
    template.write_text(head + "\n" + claims)
    return template
