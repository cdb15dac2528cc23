"""Hostile and unlucky URDFs (issue 25): every count a URDF declares is bounded before Pinocchio
sizes its work by it, and links that do not form one tree are refused naming what breaks it.

Each ``test_finding_*`` fails on the code before the fix (checked against 1c1e135). The peak RSS
and time at each bound (and of the issue's files at full size) are measured by the heavy
``test_urdf_bounds_at_full_size`` (RELIABILITY.md, "Robot models").
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from analysis.robot import RobotError, RobotModel, batch_witnesses
from analysis.robot.urdf import MAX_URDF_DOF, MAX_URDF_LINKS

REPO = Path(__file__).resolve().parents[2]
INERTIAL = '<inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>'


def chain_urdf(revolute: int, fixed: int = 0, star: bool = True, extra: str = "") -> str:
    """A base, a chain of ``revolute`` joints (links l0 ...), then ``fixed`` fixed links: all on
    the base (``star``) or each on the one before (a chain as deep as the file is long)."""
    out = [f'<?xml version="1.0"?>\n<robot name="r">\n<link name="base">{INERTIAL}</link>\n']
    prev = "base"
    for i in range(revolute):
        out.append(f'<link name="l{i}">{INERTIAL}</link>\n<joint name="j{i}" type="revolute"><parent link="{prev}"/>'
                   f'<child link="l{i}"/><origin xyz="0 0 0.1"/><axis xyz="0 {i % 2} {1 - i % 2}"/>'
                   '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>\n')
        prev = f"l{i}"
    for i in range(fixed):
        parent = "base" if star else ("base" if i == 0 else f"f{i - 1}")
        out.append(f'<link name="f{i}"/>\n<joint name="fj{i}" type="fixed"><parent link="{parent}"/><child link="f{i}"/>'
                   '<origin xyz="0 0 0.01"/></joint>\n')
    out.append(extra + "</robot>\n")
    return "".join(out)


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_finding_a_chain_of_extra_revolute_joints_is_refused_before_pinocchio_sizes_its_data(tmp_path: Path) -> None:
    """Finding: a URDF with a chain of extra revolute joints: ``createData`` grows ~nv^3 and nothing
    bounded the joint count (400 joints 4.6 GiB, 600 14.7 GiB, 3,000 a MemoryError, 10,000 a SIGSEGV
    with nothing written). The degrees of freedom are bounded (``MAX_URDF_DOF``, 128: humanoids and
    mobile manipulators have ~50-100): one past it is one line naming the file and the bound, at once."""
    over = _write(tmp_path, "long.urdf", chain_urdf(MAX_URDF_DOF + 1))
    t0 = time.perf_counter()
    with pytest.raises(RobotError) as ei:
        RobotModel(over, "fixed", "l0")
    assert time.perf_counter() - t0 < 1.0
    assert str(ei.value) == (f"{over}: {MAX_URDF_DOF + 1} degrees of freedom in its movable joints, more than the "
                             f"{MAX_URDF_DOF} a robot model may have (analysis.robot.urdf.MAX_URDF_DOF)")
    # at the bound it loads, with a free flyer on top, and its witnesses are finite
    robot = RobotModel(_write(tmp_path, "ok.urdf", chain_urdf(MAX_URDF_DOF)), "free_flyer", f"l{MAX_URDF_DOF - 1}")
    assert (robot.nv, len(robot.joints)) == (MAX_URDF_DOF + 6, MAX_URDF_DOF)
    rng = np.random.default_rng(3)
    w = batch_witnesses(robot, np.stack([robot.random_configuration(rng) for _ in range(20)]))
    assert np.isfinite(w["s_min_J"]).all() and np.isfinite(w["s_min_G"]).all()


def test_finding_many_fixed_links_are_refused_before_the_quadratic_load(tmp_path: Path) -> None:
    """Finding: 10^5 fixed links (10.7 MB, under the 32 MiB file bound) loaded in quadratic time:
    a 2-log check-in took 256 s. The links are bounded (``MAX_URDF_LINKS``, 1,000); a chain of
    them as deep as the bound loads (a deeper one segfaulted in urdfdom's recursion)."""
    over = _write(tmp_path, "links.urdf", chain_urdf(7, MAX_URDF_LINKS - 7))  # base + 7 + 993 = 1001
    t0 = time.perf_counter()
    with pytest.raises(RobotError, match=rf"{MAX_URDF_LINKS + 1} links, more than the {MAX_URDF_LINKS} a robot model "
                                         r"may have \(analysis.robot.urdf.MAX_URDF_LINKS\)"):
        RobotModel(over, "fixed", "l6")
    assert time.perf_counter() - t0 < 1.0
    deep = _write(tmp_path, "deep.urdf", chain_urdf(7, MAX_URDF_LINKS - 8, star=False))
    assert len(RobotModel(deep, "fixed", "l6").joints) == 7


@pytest.mark.parametrize("extra, says", [
    ('<link name="x"/><joint name="jx" type="revolute"><parent link="x"/><child link="x"/><axis xyz="0 0 1"/>'
     '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>',
     "joint 'jx': its parent and child are the same link 'x'"),
    ('<link name="a"/><link name="b"/><link name="c"/><joint name="ja" type="fixed"><parent link="a"/><child link="b"/>'
     '</joint><joint name="jb" type="fixed"><parent link="b"/><child link="c"/></joint><joint name="jc" type="fixed">'
     '<parent link="c"/><child link="a"/></joint>',
     "joints 'ja' -> 'jb' -> 'jc' form a cycle (links 'a' -> 'b' -> 'c' -> 'a'); a URDF is a tree"),
    ('<joint name="back" type="fixed"><parent link="l2"/><child link="l0"/></joint>',
     "link 'l0' is the child of two joints, 'j0' and 'back' (a URDF is a tree: one parent joint per link)"),
    ('<link name="a"/><link name="b"/><joint name="ja" type="fixed"><parent link="a"/><child link="b"/></joint>',
     "2 root links ('base', 'a'); a URDF is one tree with one root link"),
    ('<joint name="ja" type="fixed"><parent link="l0"/><child link="zz"/></joint>',
     "joint 'ja': its child link 'zz' is not a link of the URDF"),
    ('<link name="l0"/>', "two links are named 'l0' (a link name must be unique)"),
], ids=["self-loop", "cycle", "back-edge", "two-roots", "unknown-link", "duplicate-link"])
def test_finding_a_cyclic_urdf_is_refused_naming_the_cycle(tmp_path: Path, capfd, extra: str, says: str) -> None:
    """Finding: a cyclic URDF was refused with urdfdom's own stderr lines and a message that did not
    name the cycle, and a joint whose parent is its child (or a detached cycle, or a link with two
    parents) was accepted silently. The tree is checked before urdfdom: one line naming the joints
    and links, nothing on stderr."""
    p = _write(tmp_path, "bad.urdf", chain_urdf(3, extra=extra))
    with pytest.raises(RobotError) as ei:
        RobotModel(p, "fixed", "l2")
    assert str(ei.value) == f"{p}: {says}"
    assert capfd.readouterr().err == ""


def test_transmission_joints_are_not_counted_as_joints(tmp_path: Path) -> None:
    """``<transmission>`` elements hold ``<joint name=...>`` too: only the robot's own joints count."""
    extra = "".join(f'<transmission name="t{i}"><joint name="j{i}"/></transmission>' for i in range(3))
    assert len(RobotModel(_write(tmp_path, "t.urdf", chain_urdf(3, extra=extra)), "fixed", "l2").joints) == 3


# --- the measurement (RELIABILITY.md) ---------------------------------------------------------

_MEASURED = """
import sys, time
t0 = time.perf_counter()
import numpy as np
from analysis.robot import RobotError, RobotModel, batch_witnesses
path, root, ee, n = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
try:
    robot = RobotModel(path, root, ee)
    if n:
        rng = np.random.default_rng(1)
        batch_witnesses(robot, np.stack([robot.random_configuration(rng) for _ in range(n)]))
    print("OK", robot.nv)
except RobotError as err:
    print("REFUSED", err)
hwm = [int(x.split()[1]) for x in open("/proc/self/status") if x.startswith("VmHWM:")][0]
print(f"VMHWM_KB {hwm} WALL {time.perf_counter() - t0:.3f}")
"""


@pytest.mark.heavy
def test_urdf_bounds_at_full_size(tmp_path: Path, capsys) -> None:
    """Each bound at its limit (a model load, and the witnesses of 20,000 samples for the DoF) and
    the issue's files at full size, in a fresh process: refused in one line, or loaded; peak RSS
    < 1 GiB, wall < 20 s."""
    cases = {
        f"{MAX_URDF_DOF} revolute joints + free flyer, 20,000 samples' witnesses (at MAX_URDF_DOF)":
            (chain_urdf(MAX_URDF_DOF), "free_flyer", f"l{MAX_URDF_DOF - 1}", 20000, True),
        f"{MAX_URDF_LINKS} links, 992 fixed on the base (at MAX_URDF_LINKS)":
            (chain_urdf(7, MAX_URDF_LINKS - 8), "fixed", "l6", 0, True),
        f"{MAX_URDF_LINKS} links in one chain (at MAX_URDF_LINKS)":
            (chain_urdf(7, MAX_URDF_LINKS - 8, star=False), "fixed", "l6", 0, True),
        "400 revolute joints (issue: 4.6 GiB)": (chain_urdf(400), "fixed", "l399", 0, False),
        "10,000 revolute joints (issue: SIGSEGV)": (chain_urdf(10000), "fixed", "l9999", 0, False),
        "10^5 fixed links, 10.7 MB (issue: quadratic, 256 s a check-in)": (chain_urdf(7, 100_000), "fixed", "l6", 0, False),
    }
    rows = []
    for i, (name, (text, root, ee, n, loads)) in enumerate(cases.items()):
        p = _write(tmp_path, f"u{i}.urdf", text)
        proc = subprocess.run([sys.executable, "-c", _MEASURED, str(p), root, ee, str(n)], capture_output=True,
                              text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(REPO)})
        assert proc.returncode == 0, (name, proc.stderr)
        first, last = proc.stdout.splitlines()[0], proc.stdout.splitlines()[-1].split()
        assert first.startswith("OK" if loads else "REFUSED"), (name, proc.stdout)
        rows.append((name, p.stat().st_size, int(last[1]) / 1024, float(last[3]), first[:90]))
    with capsys.disabled():
        print("\n| URDF | size | peak RSS MiB | wall s | outcome |")
        for name, size, rss, wall, first in rows:
            print(f"| {name} | {size:,} | {rss:.0f} | {wall:.2f} | {first} |")
    for name, _, rss, wall, _ in rows:
        assert rss < 1024 and wall < 20.0, (name, rss, wall)
