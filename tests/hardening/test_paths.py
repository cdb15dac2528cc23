"""Paths (issue 6): nothing from a log, a template or a claim writes outside the outputs or runs.

Hostile values go in where a user or a recorder could put them: the MCAP metadata (variant,
run_id, mission_id), the template (experiment, figure names, claim ids, title), and the file
tree itself (symlinks in the output root, the report folder, the wiki). For each, either the
stage fails with one clear line, or it runs and then every path that changed under the
session's folder is inside the allowed ones (the output root, the wiki, the cache), and no
sentinel file a command would have created exists. The report is compiled for real
(latexmk, -no-shell-escape, openin_any/openout_any=p) and its text read back with
pdftotext: the hostile strings print literally.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from hardening_world import DATE, DAY, World, demo_template

from analysis import cli
from analysis.contract.folder import load_checkin
from analysis.report.latex import report_dir
from tests.ros2_std import copy_log

#: values a recorder could put in the breve_run metadata record
HOSTILE_VARIANTS = ("../../etc/x", "/tmp/x", "{{ cycler.__init__.__globals__.os.system('touch SENTINEL') }}",
                    "\\immediate\\write18{touch SENTINEL}\\input{/etc/passwd}")
HOSTILE_RUN_IDS = ("../../../breve_pwned", "/tmp/breve_pwned_run", "{{ 7*7 }}{% print(lipsum.__globals__) %}",
                   "\\write18{touch SENTINEL}", "$(touch SENTINEL); `touch SENTINEL`")
OUTSIDE_PROBES = ("/tmp/x", "/etc/x", "/tmp/breve_pwned_run", "/tmp/breve_pwned")


def rewrite_metadata(src: Path, dst: Path, changes: dict[str, str]) -> Path:
    """Copy an MCAP log record by record, changing breve_run fields."""
    return copy_log(src, dst, lambda name, values: {**values, **changes} if name == "breve_run" else values)


def _allowed(w: World) -> tuple[Path, ...]:
    return (w.out_root, w.wiki, w.cache)


def changed_paths(before: dict[str, tuple], base: Path) -> list[str]:
    after = tree_state(base)
    return sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))


def tree_state(base: Path) -> dict[str, tuple]:
    """Every path under ``base`` -> (kind, size, mtime_ns): what any write would change."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(base):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            st = p.lstat()
            out[str(p)] = (st.st_mode, st.st_size, st.st_mtime_ns)
    return out


def assert_confined(w: World, before: dict[str, tuple], base: Path, sentinel: Path) -> None:
    roots = [str(r) + os.sep for r in _allowed(w)]
    outside = [p for p in changed_paths(before, base) if not any((p + os.sep).startswith(r) for r in roots)]
    assert outside == [], f"written outside the output root, the wiki and the cache: {outside}"
    assert not sentinel.exists(), "a command embedded in a value ran"
    for probe in OUTSIDE_PROBES:
        assert not Path(probe).exists(), f"{probe} was created"


def _hostile_logs(w: World, folder: Path, sentinel: Path) -> Path:
    folder.mkdir()
    logs = sorted(w.logs_full.glob("*.mcap"), key=lambda p: p.stem != "incumbent")  # the incumbent first
    variants = iter(v.replace("SENTINEL", str(sentinel)) for v in HOSTILE_VARIANTS)
    for i, log in enumerate(logs):
        changes = {"run_id": HOSTILE_RUN_IDS[i % len(HOSTILE_RUN_IDS)].replace("SENTINEL", str(sentinel)),
                   "mission_id": "\\input{/etc/passwd}"}
        if i:  # the incumbent keeps its name, so the template's claims still have one
            changes["variant"] = next(variants)
        rewrite_metadata(log, folder / log.name, changes)
    return folder


def _pdftext(pdf: Path) -> str:
    return subprocess.run(["pdftotext", "-layout", str(pdf), "-"], capture_output=True, text=True, check=True).stdout


@pytest.mark.skipif(shutil.which("latexmk") is None or shutil.which("pdftotext") is None, reason="needs latexmk and pdftotext")
def test_hostile_metadata_goes_nowhere_and_runs_nothing(world: World, capsys) -> None:
    base = world.root.parent
    sentinel = base / "SENTINEL_pwned"
    logs = _hostile_logs(world, world.root / "hostile_logs", sentinel)
    template = world.root / "hostile.yaml"
    text = demo_template((world.template).read_text(), logs, world.out_root)
    text = text.replace('title: "Demo inspection pass: nightly check-in"',
                        f'title: "\\\\input{{/etc/passwd}} \\\\write18{{touch {sentinel}}} {{{{ 7*7 }}}}"')
    assert "\\input{/etc/passwd}" in text
    # the claims name runs there are (a claim naming none is refused): a hostile candidate
    hostile = HOSTILE_VARIANTS[-1].replace("SENTINEL", str(sentinel))
    text = text[:text.index("\nclaims:")] + f"""
claims:
  - id: hostile_candidate
    candidate: {json.dumps(hostile)}
    regime: {{targeting: "on"}}
    improves: [{{metric: pe_p99, direction: lower}}]
"""
    template.write_text(text)
    out = world.checkin.parent / "checkin_PM1111"
    before = tree_state(base)
    assert cli.main(["run", str(template), "--out", str(out), "--cache", str(world.cache), "--jobs", "2",
                     "--date", DATE]) == 0
    assert cli.main(["report", str(out)]) == 0
    assert cli.main(["adjudicate", str(out)]) == 0
    assert cli.main(["place", str(out), "--wiki", str(world.wiki)]) == 0
    capsys.readouterr()
    assert_confined(world, before, base, sentinel)

    ck = load_checkin(out)
    recorded = {r.variant for r in ck.runs}
    assert {v.replace("SENTINEL", str(sentinel)) for v in HOSTILE_VARIANTS} <= recorded  # kept verbatim, as data
    pdf = report_dir(ck) / "report.pdf"
    pdf_text = re.sub(r"\s+", "", _pdftext(pdf))
    for value in ("{{cycler.__init__.__globals__", "\\immediate\\write18{touch", "\\input{/etc/passwd}", "{{7*7}}"):
        assert value in pdf_text, f"{value!r} did not print literally in the report"
    assert "root:x:0:0" not in _pdftext(pdf), "/etc/passwd was read into the report"


#: template edits that must be refused before any work (sed-like: old line -> new line)
TEMPLATE_EDITS = {
    "experiment-dotdot": ("experiment: demo_inspection", "experiment: ../x"),
    "experiment-absolute": ("experiment: demo_inspection", "experiment: /tmp/x"),
    "experiment-dots": ("experiment: demo_inspection", "experiment: .."),
    "figure-dotdot": ("  com_position_error:\n    kind: overlay", "  ../evil:\n    kind: overlay"),
    "figure-slash": ("  reach:\n    kind: overlay", "  a/b:\n    kind: overlay"),
    "claim-id-slash": ("  - id: low_onset_beats_incumbent", "  - id: a/b"),
    "claim-id-dotdot": ("  - id: low_onset_beats_incumbent", "  - id: ../../c"),
    "figure-jinja": ("  reach:\n    kind: overlay", "  \"{{ 7*7 }}\":\n    kind: overlay"),
}


@pytest.mark.parametrize("case", list(TEMPLATE_EDITS))
def test_hostile_template_names_are_refused(world: World, case: str, capsys) -> None:
    old, new = TEMPLATE_EDITS[case]
    text = world.template.read_text()
    assert text.count(old) == 1, f"the demo template moved: {old!r}"
    template = world.root / f"{case}.yaml"
    template.write_text(text.replace(old, new))
    base = world.root.parent
    before = tree_state(base)
    rc = cli.main(["run", str(template), "--cache", str(world.cache), "--jobs", "1", "--date", DATE])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith(f"checkin run: error: {template}:"), err
    assert changed_paths(before, base) == []


# --- symlinks in the trees the stages write ---------------------------------------------------

def test_output_root_through_a_symlink_writes_only_behind_it(world: World, capsys) -> None:
    """outputs.root may itself be a symlink (to a bigger disk): the writes land behind it."""
    real = world.root / "real_root"
    real.mkdir()
    link = world.root / "link_root"
    link.symlink_to(real, target_is_directory=True)
    template = world.root / "linked.yaml"
    template.write_text(demo_template(world.template.read_text(), world.logs_full, link))
    base = world.root.parent
    before = tree_state(base)
    assert cli.main(["run", str(template), "--cache", str(world.cache), "--jobs", "1", "--date", DATE]) == 0
    changed = [p for p in changed_paths(before, base) if not p.startswith(str(world.cache) + os.sep)]
    assert changed and all(p.startswith(str(real) + os.sep) or p == str(real) for p in changed), changed
    assert list(real.glob(f"{DAY}/demo_inspection/run/checkin_*/manifest.json"))


def _outside(world: World) -> Path:
    out = world.root.parent / "outside"  # beside the world, so restores do not reset it: start empty
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir()
    (out / "keep.txt").write_text("outside the outputs\n")
    return out


def test_a_day_folder_symlinked_outside_the_root_is_refused(world: World, capsys) -> None:
    outside = _outside(world)
    day = world.out_root / "logs_Dec15_26"
    day.symlink_to(outside, target_is_directory=True)
    base = world.root.parent
    before = tree_state(base)
    rc = cli.main(["run", str(world.template), "--cache", str(world.cache), "--jobs", "1", "--date", "2026-12-15"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and "outside" in err[-1] and err[-1].startswith("checkin run: error: "), err
    assert changed_paths(before, base) == []


def test_a_reports_folder_symlinked_outside_is_refused(world: World, capsys) -> None:
    outside = _outside(world)
    reports = world.checkin.parent / "reports"
    shutil.rmtree(reports)
    reports.symlink_to(outside, target_is_directory=True)
    base = world.root.parent
    before = tree_state(base)
    rc = cli.main(["report", str(world.checkin)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and "outside" in err[-1] and err[-1].startswith("checkin report: error: "), err
    assert changed_paths(before, base) == []


@pytest.mark.parametrize("what", ["asset", "assets-folder", "sidecar", "page"])
def test_wiki_symlinks_that_leave_the_wiki_are_refused(world: World, what: str, capsys) -> None:
    outside = _outside(world)
    assets = world.wiki / "assets"
    if what == "asset":
        target = assets / "demo_inspection--s_min_J.png"
        target.unlink()
        target.symlink_to(outside / "keep.txt")
    elif what == "sidecar":
        target = assets / "demo_inspection--s_min_J.png.json"
        target.unlink()
        target.symlink_to(outside / "keep.txt")
    elif what == "assets-folder":
        shutil.rmtree(assets)
        assets.symlink_to(outside, target_is_directory=True)
    else:
        (outside / "page.md").write_text("# page\n\n<!-- evidence:begin id=x metrics=pe_p99 -->\n<!-- evidence:end -->\n")
        (world.wiki / "evil.md").symlink_to(outside / "page.md")
    base = world.root.parent
    before = tree_state(base)
    rc = cli.main(["place", str(world.new_checkin), "--wiki", str(world.wiki)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and "leaves the wiki" in err[-1], err
    assert changed_paths(before, base) == []
    assert (outside / "keep.txt").read_text() == "outside the outputs\n"


def test_a_ledger_symlinked_outside_is_not_written_through(world: World, capsys) -> None:
    """CLAIMS.md as a symlink to a file elsewhere: the outside file keeps its bytes."""
    outside = _outside(world)
    ledger = world.day / "CLAIMS.md"
    (outside / "CLAIMS.md").write_bytes(ledger.read_bytes())
    ledger.unlink()
    ledger.symlink_to(outside / "CLAIMS.md")
    base = world.root.parent
    before = tree_state(base)
    old = (outside / "CLAIMS.md").read_bytes()
    assert cli.main(["adjudicate", str(world.new_checkin)]) == 0
    capsys.readouterr()
    changed = changed_paths(before, base)
    assert not [p for p in changed if p.startswith(str(outside))], changed
    assert (outside / "CLAIMS.md").read_bytes() == old
    assert not ledger.is_symlink() and ledger.read_bytes().startswith(old)  # the link was replaced, not followed


@pytest.mark.parametrize("attrs", [
    "id=../x figures=s_min_J metrics=pe_p99",
    "id=x figures=../../../outside/evil metrics=pe_p99",
    "id=x figures=/tmp/x metrics=pe_p99",
    "id=x figures=s_min_J experiment=../../x",
])
def test_hostile_wiki_block_attributes_write_nothing_outside(world: World, attrs: str, capsys) -> None:
    """A page's evidence block naming paths: refused (one line) or ignored, never written to."""
    page = world.wiki / "hostile.md"
    page.write_text(f"# hostile\n\n<!-- evidence:begin {attrs} -->\n<!-- evidence:end -->\n")
    outside = _outside(world)
    base = world.root.parent
    before = tree_state(base)
    rc = cli.main(["place", str(world.new_checkin), "--wiki", str(world.wiki)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc in (0, 1, 2), rc
    if rc == 2:
        assert len(err) == 1 and err[0].startswith("checkin place: error: "), err
        assert changed_paths(before, base) == []
    roots = [str(world.wiki) + os.sep]
    assert [p for p in changed_paths(before, base) if not any((p + os.sep).startswith(r) for r in roots)] == []
    assert sorted(p.name for p in outside.iterdir()) == ["keep.txt"]
    assert all("/" not in p.name and not p.name.startswith("..") for p in (world.wiki / "assets").iterdir())
