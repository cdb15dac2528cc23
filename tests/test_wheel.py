"""Installable as a tool: the wheel carries what it needs, and an installed ``checkin`` works in an
empty project folder, writing nothing outside it (not in the install location, not here).

The wheel is built from this checkout, installed into a fresh venv outside the repository (its
dependencies taken from the test's own environment through a .pth file, so nothing is
downloaded but the build backend); then, in an empty folder, ``checkin nightly`` runs the demo
(campaign generated, wiki started, report compiled when TeX is there) and ``checkin run`` checks
in a user's logs with a template of the user's.
"""
from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.heavy


#: what other processes (a concurrent test run, git) write in a checkout: not the tool's doing
_VOLATILE = {".git", ".hypothesis", ".pytest_cache", "__pycache__", ".mypy_cache", ".ruff_cache"}


def _listing(root: Path) -> dict[str, tuple[int, int]]:
    """path -> (size, mtime ns) of every file below ``root`` (what changed, if anything)."""
    out = {}
    for p in root.rglob("*"):
        if p.is_file() and not p.is_symlink() and not _VOLATILE & set(p.relative_to(root).parts):
            st = p.stat()
            out[str(p)] = (st.st_size, st.st_mtime_ns)
    return out


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("wheel")
    src = base / "src"
    subprocess.run(["git", "clone", "-q", str(REPO), str(src)], check=True)
    for rel in ("setup.py", "pyproject.toml"):  # the working tree's, committed or not
        shutil.copyfile(REPO / rel, src / rel)
    shutil.rmtree(src / "analysis")
    shutil.copytree(REPO / "analysis", src / "analysis", ignore=shutil.ignore_patterns("__pycache__"))
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(base / "dist"), str(src)],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr[-3000:]
    (wheel,) = (base / "dist").glob("breve_checkin-*.whl")
    venv = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    purelib = Path(subprocess.run([str(venv / "bin" / "python"), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                  capture_output=True, text=True, check=True).stdout.strip())
    deps = [p for p in site.getsitepackages() + [sysconfig.get_paths()["purelib"]] if Path(p).is_dir()]
    # addsitedir, not a bare path: the dependencies' own .pth files (cmeel's, for pinocchio) must run
    (purelib / "zz_test_dependencies.pth").write_text(
        "".join(f"import site; site.addsitedir({d!r})\n" for d in dict.fromkeys(deps)))
    subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
                   check=True, capture_output=True)
    where = subprocess.run([str(venv / "bin" / "python"), "-c", "import analysis; print(analysis.__file__)"],
                           capture_output=True, text=True, check=True, cwd=base).stdout.strip()
    assert where.startswith(str(purelib)), f"imports {where}, not the installed wheel"
    return venv


def _checkin(venv: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "HOME": str(cwd / ".home"), "TMPDIR": str(cwd / ".tmp"), "MPLCONFIGDIR": str(cwd / ".mpl"),
           "PYTHONDONTWRITEBYTECODE": "1"}
    (cwd / ".tmp").mkdir(exist_ok=True)
    return subprocess.run([str(venv / "bin" / "checkin"), *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=900)


def test_the_installed_tool_runs_the_demo_and_a_users_logs_in_an_empty_folder(installed: Path, tmp_path: Path) -> None:
    project = tmp_path / "project"
    project.mkdir()
    watched = {"repo": REPO, "venv": installed}
    before = {k: _listing(v) for k, v in watched.items()}

    pdf = shutil.which("latexmk") is not None
    night = _checkin(installed, project, "nightly", "--jobs", "2", *([] if pdf else ["--no-pdf"]))
    assert night.returncode == 0, night.stdout[-2000:] + night.stderr[-3000:]
    assert "REJECT       low_onset_beats_incumbent" in night.stdout and "wiki-check: OK" in night.stdout
    checkins = list(project.glob("logs/logs_*/demo_inspection/run/checkin_*/manifest.json"))
    assert len(checkins) == 1 and (project / "logs" / "demo" / "inspection").is_dir()
    assert (project / ".checkin" / "cache").is_dir() and list((project / "wiki" / "assets").glob("*.png"))
    if pdf:
        assert list(project.glob("logs/logs_*/demo_inspection/run/reports/run_*/report.pdf"))

    # a user's own logs and template, in a folder of their own
    user = tmp_path / "user"
    (user / "runs").mkdir(parents=True)
    flown = project / "logs" / "demo" / "inspection"
    for variant in ("incumbent", "low_onset", "incumbent_off", "low_onset_off"):
        seeds = sorted(flown.glob(f"{variant}_s*.mcap"))  # DIR/<variant>_s<seed>.mcap: the demo flies several seeds
        assert len(seeds) >= 3, sorted(p.name for p in flown.iterdir())
        for log in seeds:
            shutil.copyfile(log, user / "runs" / log.name)
    from analysis.resources import DEMO_TEMPLATE

    text = DEMO_TEMPLATE.read_text().replace("  path: logs/demo/inspection", "  path: runs")
    text = text.replace("  demo_campaign: analysis_YAMLs/campaigns/demo.yaml", "")
    text = text.replace("experiment: demo_inspection", "experiment: my_robot")
    (user / "checkin.yaml").write_text(text)
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false"]
    subprocess.run(["git", "init", "-q", str(user)], check=True)
    subprocess.run([*git, "-C", str(user), "add", "checkin.yaml"], check=True)
    subprocess.run([*git, "-C", str(user), "commit", "-q", "-m", "template"], check=True)
    sha = subprocess.run(["git", "-C", str(user), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    run = _checkin(installed, user, "run", "checkin.yaml", "--jobs", "1")
    assert run.returncode == 0, run.stderr[-3000:]
    (manifest,) = user.glob("logs/logs_*/my_robot/run/checkin_*/manifest.json")
    import json

    m = json.loads(manifest.read_text())
    assert m["git_commit"] == sha and m["tool_version"]  # the project's commit, not "unknown" (issue 23)
    # a starter of the user's logs through the installed tool, run as written
    init = _checkin(installed, user, "init", "runs", "--out", "starter.yaml")
    assert init.returncode == 0, init.stderr[-3000:]
    run = _checkin(installed, user, "run", "starter.yaml", "--jobs", "1")
    assert run.returncode == 0, run.stderr[-3000:]

    after = {k: _listing(v) for k, v in watched.items()}
    for name in watched:
        changed = sorted(set(after[name].items()) ^ set(before[name].items()))
        assert changed == [], f"written in the {name}: {changed[:5]}"
