"""A sequence of nights of the demo campaign: the same variants flown each night with that
night's seeds, and controller parameters changed from a given night on.

What a team's nightly job produces over weeks, in seconds: the history's tests and the
README's trend figure fly it (short missions, few variants). Night ``i`` flies seeds
``100 * i + s`` (``s`` < ``seeds``), so each night differs from the last as real nights do;
``changes`` maps a night to ``{variant: {dotted.key: value}}`` overrides that hold from that
night on.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from analysis.demo.campaign import DEFAULT_CAMPAIGN, check_run, run_batch, tasks
from analysis.demo.config import CampaignError, load_campaign


def simulate_nights(out: Path, nights: Sequence[str], *, variants: Sequence[str], seeds: int = 2,
                    duration: float | None = None, rate: float | None = None,
                    changes: Mapping[str, Mapping[str, Mapping[str, Any]]] | None = None,
                    campaign: str | Path = DEFAULT_CAMPAIGN) -> dict[str, Path]:
    """Fly ``variants`` on each of ``nights`` into ``out/<night>/<variant>_s<seed>.mcap``.

    Returns:
        night -> its log folder.

    Raises:
        CampaignError: an unknown variant or parameter, a night in ``changes`` not in ``nights``.
    """
    camp = load_campaign(campaign)
    specs = camp.runs(seeds=1, variants=list(variants), duration=duration, rate=rate)
    unknown = sorted(set(changes or {}) - set(nights))
    if unknown:
        raise CampaignError(f"{camp.path}: changes on nights that are not flown: {', '.join(unknown)}")
    held: dict[str, dict[str, Any]] = {v: {} for v in variants}
    runs = []
    folders = {}
    for i, night in enumerate(nights):
        for variant, overrides in (changes or {}).get(night, {}).items():
            for key in overrides:
                if key not in camp.base:
                    raise CampaignError(f"{camp.path}: night {night}: no parameter '{key}'")
            held[variant].update(overrides)
        folder = Path(out) / night
        folder.mkdir(parents=True, exist_ok=True)
        folders[night] = folder
        for spec in specs:
            tonight = dataclasses.replace(spec, params={**spec.params, **held[spec.variant]})
            check_run(camp.path, tonight)
            for s in range(seeds):
                runs.append((dataclasses.replace(tonight, seed=100 * i + s), folder / f"{spec.variant}_s{s}.mcap"))
    for batch in tasks(runs, 1):
        run_batch(batch)
    return folders
