"""The world of the fault and path tests: demo logs, a template, a cache, a wiki, a day folder.

Built once per session at a fixed path (``<session tmp>/world``) and restored from a copy
before each test that asks for ``world``, so the absolute paths a check-in records (its
manifest's ``day_dir``, the wiki blocks' ``checkin=``) stay true after every restore.

The "old" state of the world is a complete nightly on four demo variants: check-in (``--out``
the fixed folder :data:`CHECKIN_REL`), report with PDF, adjudication into the day's CLAIMS.md,
placement into the wiki copy. Beside it, the new night (five variants, :data:`NEW_CHECKIN_REL`)
is checked in and adjudicated but not placed. The "new" state of each stage comes from the
five-variant log folder, so old and new metrics differ.
"""
from __future__ import annotations

import io
import re
import shutil
import subprocess
import tarfile
from dataclasses import dataclass, field
from pathlib import Path

import faultkit

from analysis.provenance import REPO_ROOT

DATE = "2026-12-14"
DAY = "logs_Dec14_26"
CHECKIN_REL = f"logs/{DAY}/demo_inspection/run/checkin_AM0100"
#: the new night's check-in (five variants), adjudicated but not placed
NEW_CHECKIN_REL = f"logs/{DAY}/demo_inspection/run/checkin_AM0200"
#: variants of the old (smaller) night; the new night adds one. The claims and wiki blocks of
#: the demo template name only these four.
OLD_VARIANTS = ("incumbent", "incumbent_off", "low_onset", "low_onset_off")
NEW_VARIANTS = OLD_VARIANTS + ("floor_0p030",)


@dataclass
class World:
    root: Path                # the fixed world folder (restored per test)
    template: Path            # demo template with runs.path / outputs.root inside the session
    logs_full: Path           # the new night's five demo logs
    logs_old: Path            # the old night's four (hard links)
    cache: Path               # warm per-run result cache
    new_metrics: list = field(default_factory=list)   # metrics.json of the new night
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
    """The committed wiki pages of the demo experiment (not another engineer's edits in
    progress, not the second example's page, whose blocks no check-in here places), no assets."""
    raw = subprocess.run(["git", "archive", "HEAD", "wiki"], cwd=REPO_ROOT, capture_output=True, check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(raw)) as tar:
        members = [m for m in tar.getmembers() if m.isfile() and m.name.endswith(".md")
                   and m.name != "wiki/pickplace.md"]
        tar.extractall(dest.parent / "_wiki_tar", members=members, filter="data")
    shutil.move(str(dest.parent / "_wiki_tar" / "wiki"), dest)
    shutil.rmtree(dest.parent / "_wiki_tar")


def restore(w: World, proto: Path) -> None:
    shutil.rmtree(w.root)
    shutil.copytree(proto, w.root, symlinks=True)
