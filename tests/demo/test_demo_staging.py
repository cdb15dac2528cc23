"""A simulation killed midway never leaves a partial campaign in place (issue 16).

Before, ``simulate_campaign`` wrote each log straight into ``DIR``: a nightly killed while it
simulated the demo left a few of the nine logs there, and every later nightly checked in that
partial campaign (it only generates when ``DIR`` holds no log). Now the campaign is generated
into a hidden staging folder beside ``DIR`` and swapped in whole.

The kills are real SIGKILLs of a subprocess: at every filesystem mutation of a generation
(``tests/hardening/killhook.py``, deterministic), and at a moment chosen by watching the staging
folder while a process pool writes into it.
"""
from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign
from analysis.fsutil import OutputError
from analysis.provenance import REPO_ROOT

KILLHOOK_DIR = REPO_ROOT / "tests" / "hardening"
#: a small campaign in this process (jobs=1), so that every mutation is the killed process's own
SMALL = {"duration": 2.0, "rate": 10.0, "seeds": 2, "variants": ["incumbent", "low_onset"], "jobs": 1}
SMALL_NAMES = ["incumbent_s0.mcap", "incumbent_s1.mcap", "low_onset_s0.mcap", "low_onset_s1.mcap"]

_BOOT = """\
import os, sys
if os.environ.get("BREVE_KILL_AFTER"):
    sys.path.insert(0, os.environ["BREVE_KILLHOOK_DIR"])
    import killhook; killhook.install()
from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign
kw = eval(sys.argv[2])
simulate_campaign(DEFAULT_CAMPAIGN, sys.argv[1], progress=False, **kw)
"""


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("BREVE_KILL")}
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT), env.get("PYTHONPATH", "")])
    env.update(extra)
    return env


def _start(out: Path, kw: dict, **env: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", _BOOT, str(out), repr(kw)], cwd=REPO_ROOT, env=_env(**env),
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def _kill_group(p: subprocess.Popen) -> None:
    try:
        os.killpg(p.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    p.communicate()


def _listing(folder: Path) -> dict[str, str]:
    """name -> sha256 of every regular file in ``folder`` (an absent folder lists nothing)."""
    if not folder.exists():
        return {}
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())
            if p.is_file() and not p.is_symlink()}


def _leftovers(out: Path) -> list[str]:
    return sorted(p.name for p in out.parent.glob(f".{out.name}.staging-*"))


def _staged(out: Path) -> list[str]:
    """The logs already complete in a staging folder of ``out``."""
    return [q.name for s in out.parent.glob(f".{out.name}.staging-*") for q in s.glob("*.mcap")]


def _mutations(tmp: Path, kw: dict) -> int:
    """How many filesystem mutations one whole generation makes (killhook counting only)."""
    count = tmp / "count"
    p = _start(tmp / "count_run" / "logs", kw, BREVE_KILL_AFTER="0", BREVE_KILL_COUNT_FILE=str(count),
               BREVE_KILLHOOK_DIR=str(KILLHOOK_DIR))
    _, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    return int(count.read_text())


def _kill_at_mutations(tmp: Path, pick) -> None:
    """SIGKILL after chosen filesystem mutations of a first generation (DIR missing before) and
    of a regeneration over a complete campaign: DIR is then missing or the old campaign, byte
    for byte, never a mix; the next generation completes and removes what the killed ones left."""
    total = _mutations(tmp, SMALL)
    assert total > 2 * len(SMALL_NAMES)              # a temp file and a rename per log, and more
    out = tmp / "demo" / "logs"
    for regenerate in (False, True):
        if regenerate:
            simulate_campaign(DEFAULT_CAMPAIGN, out, progress=False, **SMALL)
        before = _listing(out)
        assert sorted(before) == (SMALL_NAMES if regenerate else [])
        for n in pick(total):                 # the last mutation before the swap is the total-1st
            p = _start(out, SMALL, BREVE_KILL_AFTER=str(n), BREVE_KILLHOOK_DIR=str(KILLHOOK_DIR))
            p.communicate(timeout=120)
            assert p.returncode == -signal.SIGKILL, (n, p.returncode)
            assert _listing(out) == before, f"killed after mutation {n} of {total}: {sorted(_listing(out))}"
        assert _leftovers(out)
        paths = simulate_campaign(DEFAULT_CAMPAIGN, out, progress=False, **SMALL)
        assert sorted(_listing(out)) == SMALL_NAMES == sorted(p.name for p in paths)
        assert _leftovers(out) == []


def test_a_generation_killed_midway_leaves_no_partial_campaign(tmp_path):
    """Killed once its staging folder exists, after the first and after the last log is in it
    (just before the swap)."""
    _kill_at_mutations(tmp_path, lambda total: [3, 5, total - 1])


@pytest.mark.heavy
def test_a_generation_killed_at_any_mutation_leaves_no_partial_campaign(tmp_path):
    _kill_at_mutations(tmp_path, lambda total: range(1, total))


def test_a_pool_killed_while_it_writes_the_campaign(tmp_path):
    """The default path (worker processes): the process group is killed as soon as the first
    log lands in the staging folder. Nothing is in place; the next generation completes."""
    kw = {"duration": 30.0, "rate": 25.0, "variants": ["incumbent", "low_onset", "incumbent_off", "low_onset_off"],
          "jobs": 2, "seeds": 1}
    out = tmp_path / "demo" / "logs"
    p = _start(out, kw)
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and p.poll() is None:
            if _staged(out):
                break
            time.sleep(0.001)
        assert p.poll() is None, f"the generation ended before the kill: {p.communicate()[1]}"
    finally:
        _kill_group(p)
    staged = _staged(out)
    assert 1 <= len(staged) < 4, staged              # killed midway
    assert not out.exists()                          # and nothing partial in place
    simulate_campaign(DEFAULT_CAMPAIGN, out, progress=False, **kw)
    assert sorted(_listing(out)) == ["incumbent.mcap", "incumbent_off.mcap", "low_onset.mcap", "low_onset_off.mcap"]
    assert _leftovers(out) == []


def test_regeneration_keeps_other_files_and_replaces_its_own(tmp_path):
    out = tmp_path / "logs"
    simulate_campaign(DEFAULT_CAMPAIGN, out, progress=False, **SMALL)
    old = _listing(out)
    (out / "mine.mcap").write_bytes(b"a log of the user's")
    (out / "notes").mkdir()
    (out / "notes" / "a.txt").write_text("kept")
    os.symlink("mine.mcap", out / "link.mcap")
    os.chmod(out, 0o750)
    simulate_campaign(DEFAULT_CAMPAIGN, out, progress=False, **SMALL)
    assert (out / "mine.mcap").read_bytes() == b"a log of the user's"
    assert (out / "notes" / "a.txt").read_text() == "kept"
    assert os.readlink(out / "link.mcap") == "mine.mcap"
    now = _listing(out)
    assert sorted(now) == sorted([*SMALL_NAMES, "mine.mcap"])
    # the logs are new files (the diagnostics carry wall-clock step times), whole and readable
    assert all(now[name] != old[name] for name in SMALL_NAMES)
    assert _leftovers(out) == []
    assert (out.stat().st_mode & 0o777) == (0o777 & ~_umask())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_out_dir_that_is_a_file_is_refused_before_simulating(tmp_path):
    out = tmp_path / "logs"
    out.write_text("not a folder")
    with pytest.raises(OutputError, match=r"logs: exists and is not a folder"):
        simulate_campaign(DEFAULT_CAMPAIGN, out, progress=False, **SMALL)
    assert out.read_text() == "not a folder"
    assert _leftovers(out) == []


def test_a_symlinked_out_dir_keeps_its_link(tmp_path):
    real = tmp_path / "disk" / "logs"
    real.mkdir(parents=True)
    link = tmp_path / "logs"
    link.symlink_to(real)
    paths = simulate_campaign(DEFAULT_CAMPAIGN, link, progress=False, **SMALL)
    assert link.is_symlink() and sorted(p.name for p in real.iterdir()) == SMALL_NAMES
    assert [p.parent for p in paths] == [link] * 4
