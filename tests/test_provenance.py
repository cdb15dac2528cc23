"""Provenance of an installed tool (issue 23): the project's git commit when the project folder
is a git repository, the tool checkout's when it runs from one, else "unknown"."""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from analysis import provenance

GIT = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false"]


def _repo(path: Path) -> str:
    path.mkdir(parents=True)
    subprocess.run(["git", "init", "-q", str(path)], check=True)
    (path / "checkin.yaml").write_text("version: 1\n")
    subprocess.run([*GIT, "-C", str(path), "add", "checkin.yaml"], check=True)
    subprocess.run([*GIT, "-C", str(path), "commit", "-q", "-m", "t"], check=True)
    return subprocess.run(["git", "-C", str(path), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()


@pytest.fixture
def installed(tmp_path: Path, monkeypatch) -> None:
    """The tool as a wheel installs it: its folder is no git checkout."""
    site = tmp_path / "site-packages"
    site.mkdir()
    monkeypatch.setattr(provenance, "REPO_ROOT", site)
    provenance._commit_at.cache_clear()


def test_an_installed_tool_records_the_projects_commit(tmp_path: Path, installed, monkeypatch) -> None:
    sha = _repo(tmp_path / "project")
    assert provenance.tool_checkout() is None
    assert provenance.git_commit(tmp_path / "project") == sha
    (tmp_path / "project" / "sub").mkdir()
    monkeypatch.chdir(tmp_path / "project" / "sub")
    assert provenance.git_commit() == sha  # from anywhere inside it
    (tmp_path / "project" / "checkin.yaml").write_text("version: 2\n")
    provenance._commit_at.cache_clear()
    assert provenance.git_commit(tmp_path / "project") == sha + "+dirty"


def test_outside_git_an_installed_tool_says_unknown(tmp_path: Path, installed) -> None:
    (tmp_path / "plain").mkdir()
    assert provenance.git_commit(tmp_path / "plain") == "unknown"


def test_a_tool_run_from_its_checkout_falls_back_to_the_checkouts_commit(tmp_path: Path, monkeypatch) -> None:
    checkout = tmp_path / "tool"
    sha = _repo(checkout)
    (checkout / "pyproject.toml").write_text("[project]\nname='x'\n")
    monkeypatch.setattr(provenance, "REPO_ROOT", checkout)
    provenance._commit_at.cache_clear()
    (tmp_path / "plain").mkdir()
    assert provenance.git_commit(tmp_path / "plain") == sha  # (pyproject.toml untracked: not dirty)


def test_a_checkin_manifest_carries_the_projects_commit(tmp_path: Path, installed, monkeypatch, capsys) -> None:
    from analysis.cli import main
    from tests.ros2_std import write_log

    sha = _repo(tmp_path / "project")
    monkeypatch.chdir(tmp_path)  # not inside the project: the manifest names the project's commit anyway
    logs = tmp_path / "project" / "runs"
    logs.mkdir()
    write_log(logs / "a.mcap", {"/x": "std_msgs/msg/Float64"}, [("/x", k * 10_000_000, {"data": k * 0.5}) for k in range(50)])
    assert main(["init", str(logs), "--out", str(tmp_path / "project" / "checkin.yaml"), "--force"]) == 0
    assert main(["run", str(tmp_path / "project" / "checkin.yaml"), "--no-cache", "--jobs", "1",
                 "--out", str(tmp_path / "project" / "out" / "c")]) == 0
    import json

    m = json.loads((tmp_path / "project" / "out" / "c" / "manifest.json").read_text())
    assert m["git_commit"].removesuffix("+dirty") == sha and m["tool_version"] == provenance.tool_version()
    capsys.readouterr()
