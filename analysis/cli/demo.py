"""Setting up the built-in demo in a project: its campaign's logs and its wiki pages.

The demo check-in names its campaign (``runs.demo_campaign``); in a new project its
``runs.path`` holds no logs, so ``checkin run`` and ``checkin nightly`` simulate the campaign
there first, and ``checkin nightly`` copies the demo's wiki pages into a project without a wiki.
This lives in the command line, above the stages: the Orchestrator only checks in logs that
exist.
"""
from __future__ import annotations

import sys
from pathlib import Path

from analysis.checkin.orchestrator.logs import find_logs
from analysis.demo import campaign as inspection
from analysis.demo import pickplace
from analysis.errors import CheckinError
from analysis.fsutil import atomic_write_many
from analysis.project import Project
from analysis.report.evidence import cleared, parse_page, without_blocks
from analysis.report.wiki_check import is_local, page_links
from analysis.resources import DEMO_WIKI, shipped
from analysis.schema.template import Template
from analysis.yamlio import YamlError, load_yaml


class DemoError(CheckinError):
    """The demo could not be set up where the template asks."""


def simulator(campaign: Path) -> str:
    """Which shipped simulator flies ``campaign``: its ``simulator`` key (the space robot's
    inspection pass when there is none)."""
    try:
        data = load_yaml(campaign).data
    except YamlError as err:
        raise DemoError(str(err)) from None
    name = data.get("simulator", "inspection") if isinstance(data, dict) else "inspection"
    if name not in SIMULATORS:
        raise DemoError(f"{campaign}: simulator '{name}' is not one of {', '.join(SIMULATORS)}")
    return str(name)


#: the shipped simulators: the space robot's inspection pass, the arm's pick-and-place
SIMULATORS = ("inspection", "pickplace")


def simulate(campaign: Path, out: Path, *, progress: bool = False, duration: float | None = None,
             rate: float | None = None, seeds: int | None = None, variants: list[str] | None = None,
             jobs: int | None = None, first_seed: int = 0) -> list[Path]:
    """Simulate ``campaign`` into ``out`` with the simulator it names (``duration`` and ``rate``
    override the inspection pass's; the pick-and-place task sets its own)."""
    if simulator(campaign) == "pickplace":
        if duration is not None or rate is not None:
            raise DemoError(f"{campaign}: the pick-and-place simulator takes no --duration or --rate "
                            "(its task sets its own times)")
        return pickplace.simulate_campaign(campaign, out, seeds=seeds, variants=variants, jobs=jobs, first_seed=first_seed)
    return inspection.simulate_campaign(campaign, out, duration=duration, rate=rate, seeds=seeds, variants=variants,
                                        jobs=jobs, progress=progress, first_seed=first_seed)


def needs_logs(template: Template, logs: str | None, project: Project) -> bool:
    """No logs given, the template names a demo campaign, and its logs folder holds none."""
    return (logs is None and bool(template.runs.demo_campaign)
            and not find_logs(project.resolve(template.runs.path), template.runs.glob).logs)


def ensure_logs(template: Template, logs: str | None, project: Project, *, progress: bool = True) -> None:
    """Simulate ``template``'s demo campaign into its ``runs.path`` when :func:`needs_logs`."""
    if not needs_logs(template, logs, project):
        return
    campaign = shipped(str(template.runs.demo_campaign))
    out = project.resolve(template.runs.path)
    print(f"checkin: no logs in {out}; generating the demo campaign {campaign.name} there first", file=sys.stderr)
    simulate(campaign, out, progress=progress and sys.stderr.isatty())  # bars only on a terminal
    if not find_logs(out, template.runs.glob).logs:
        raise DemoError(f"{campaign}: the demo campaign wrote no logs into {out}")


def _linked(page: Path) -> list[Path]:
    """The wiki pages ``page`` links to (local ``.md`` targets that exist)."""
    out = []
    for _, target in page_links(page.read_text(encoding="utf-8")):
        rel = target.split("#", 1)[0]
        if is_local(target) and rel.endswith(".md") and (page.parent / rel).is_file():
            out.append((page.parent / rel).resolve())
    return out


def _seeded(experiment: str | None) -> dict[Path, str]:
    """The demo's pages a new wiki starts with, and their text: every page when no experiment is
    named; else the pages whose evidence blocks are all ``experiment``'s (or unrestricted) and
    the pages they link to, with the blocks of other experiments taken out (those would stay
    unplaced for good, failing every ``checkin wiki-check``); every block emptied."""
    shipped = [p.resolve() for p in sorted(DEMO_WIKI.rglob("*.md")) if "assets" not in p.relative_to(DEMO_WIKI).parts]
    texts = {p: p.read_text(encoding="utf-8") for p in shipped}
    mine = {p for p in shipped if all(b.experiment in (None, experiment) for b in parse_page(p, texts[p]))}
    chosen = set(shipped) if experiment is None else set(mine)
    todo = list(chosen)
    while todo:  # and what they link to, so no link of a seeded page is broken
        for target in _linked(todo.pop()):
            if target not in chosen:
                chosen.add(target)
                todo.append(target)
    out = {}
    for p in sorted(chosen):
        foreign = {b.begin for b in parse_page(p, texts[p]) if b.experiment not in (None, experiment)}
        text = without_blocks(p, texts[p], foreign) if experiment is not None and foreign else texts[p]
        out[p] = cleared(p, text)
    return out


def seed_wiki(wiki: Path, experiment: str | None = None) -> None:
    """Copy the demo's wiki pages into a missing ``wiki``, their evidence blocks emptied and no
    assets: the nightly places this project's own evidence into them. Given ``experiment`` (the
    check-in's), only the pages of that experiment and those they link to (:func:`_seeded`)."""
    pages = _seeded(experiment)
    print(f"checkin: no wiki at {wiki}; starting it with the demo's {len(pages)} pages"
          + (f" for {experiment}" if experiment else ""), file=sys.stderr)
    root = DEMO_WIKI.resolve()
    atomic_write_many({wiki / p.relative_to(root): text.encode() for p, text in pages.items()})
    (wiki / "assets").mkdir(exist_ok=True)
