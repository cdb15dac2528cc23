"""Provenance of an installed tool (issue 23): the project's git commit when the project folder
is a git repository, the tool checkout's when it runs from one, else "unknown"; every output of
a check-in names the project's commit whatever folder the command runs from, and a simulator's
logs name the tool's own commit (the code that flew the run)."""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from analysis import provenance

GIT = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false"]


def _repo(path: Path) -> str:
    path.mkdir(parents=True)
    subprocess.run(["git", "init", "-q", str(path)], check=True)
    (path / "checkin.yaml").write_text(f"version: 1\n# {path.name}\n")  # two repositories, two commits
    subprocess.run([*GIT, "-C", str(path), "add", "checkin.yaml"], check=True)
    subprocess.run([*GIT, "-C", str(path), "commit", "-q", "-m", "t"], check=True)
    return subprocess.run(["git", "-C", str(path), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()


@pytest.fixture
def installed(tmp_path: Path, monkeypatch) -> None:
    """The tool as a wheel installs it: its folder is no git checkout. (Only the checkout is
    replaced: patching ``REPO_ROOT`` itself moved the shipped templates too whenever this module
    was the first to import :mod:`analysis.resources`, so run alone its check-ins had no page.)"""
    monkeypatch.setattr(provenance, "tool_checkout", lambda: None)
    provenance._commit_at.cache_clear()


def test_an_installed_tool_records_the_projects_commit(tmp_path: Path, installed, monkeypatch) -> None:
    sha = _repo(tmp_path / "project")
    assert provenance.tool_checkout() is None
    assert provenance.git_commit(tmp_path / "project") == sha
    (tmp_path / "project" / "sub").mkdir()
    assert provenance.git_commit(tmp_path / "project" / "sub") == sha  # from anywhere inside it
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


def test_without_a_project_the_commit_is_the_tools_never_the_current_folders(tmp_path: Path, monkeypatch) -> None:
    """``git_commit()`` without a project named whatever repository the command ran in (a team's
    other checkout, a CI workspace); it now names the tool's own commit, "unknown" installed."""
    other = _repo(tmp_path / "elsewhere")
    monkeypatch.chdir(tmp_path / "elsewhere")
    checkout = tmp_path / "tool"
    tool = _repo(checkout)
    (checkout / "pyproject.toml").write_text("[project]\nname='x'\n")
    monkeypatch.setattr(provenance, "REPO_ROOT", checkout)
    provenance._commit_at.cache_clear()
    assert provenance.git_commit() == provenance.tool_commit() == tool != other
    monkeypatch.setattr(provenance, "tool_checkout", lambda: None)  # installed
    assert provenance.git_commit() == provenance.tool_commit() == "unknown"


def test_the_demo_logs_metadata_names_the_tools_commit(tmp_path: Path, monkeypatch) -> None:
    """The code that flew a simulated run is the tool's: its logs' metadata names the tool's
    checkout commit, not the repository the simulation was started in."""
    from analysis.demo.config import RunSpec
    from analysis.demo.mcapio import run_metadata

    other = _repo(tmp_path / "elsewhere")
    monkeypatch.chdir(tmp_path / "elsewhere")
    provenance._commit_at.cache_clear()
    spec = RunSpec("c", "m", "incumbent", 0, {"mission.targeting": True}, {})
    assert run_metadata(spec)["git_commit"] == provenance.tool_commit() != other
    assert provenance.tool_commit() == provenance._commit_at(provenance.REPO_ROOT)  # this checkout's


CLAIM = """
claims:
  - {id: b_beats_a, candidate: b, incumbent: a, improves: [{metric: METRIC, direction: lower}]}
"""


def _block(metric: str, experiment: str) -> str:
    return (f"# Nightly\n\n<!-- evidence:begin id=x metrics={metric} variants=a,b claims=b_beats_a "
            f"experiment={experiment} -->\n<!-- evidence:end -->\n")


def test_every_output_names_the_projects_commit_from_any_folder(tmp_path: Path, installed, monkeypatch,
                                                                 capsys) -> None:
    """The nightly, then adjudicate, report and history run alone, all from another git
    repository's folder, with an installed tool (no commit of its own): the manifest, the
    ledgers (CLAIMS.md, claims.jsonl), verdicts.json, history.json, the trend figures' provenance,
    the page, the history index, the report, the wiki's evidence and the CI outputs all name the
    project's commit. (Before: everything but the manifest and the wiki named the current
    folder's repository.)"""
    import json

    from analysis.cli import main
    from tests.ros2_std import write_log

    sha = _repo(tmp_path / "project")
    other = _repo(tmp_path / "elsewhere")
    project = tmp_path / "project"
    logs = project / "runs"
    logs.mkdir()
    for variant, gain in (("a", 0.5), ("b", 0.4)):
        write_log(logs / f"{variant}.mcap", {"/x": "std_msgs/msg/Float64"},
                  [("/x", k * 10_000_000, {"data": k * gain}) for k in range(50)])
    template = project / "checkin.yaml"
    assert main(["init", str(logs), "--out", str(template), "--force"]) == 0
    raw = template.read_text()
    metric = raw.split("summary: [")[1].split("]")[0].split(",")[0].strip()
    experiment = raw.split("experiment: ")[1].split()[0]
    template.write_text(raw + CLAIM.replace("METRIC", metric))
    (project / "wiki").mkdir()
    (project / "wiki" / "Nightly.md").write_text(_block(metric, experiment))
    monkeypatch.chdir(tmp_path / "elsewhere")  # not inside the project
    capsys.readouterr()
    junit, summary = tmp_path / "junit.xml", tmp_path / "summary.md"
    main(["nightly", "--template", str(template), "--no-pdf", "--jobs", "1", "--date", "2026-03-02",
          "--junit", str(junit), "--summary", str(summary)])
    out = capsys.readouterr().out
    (folder,) = list((project / "logs").glob(f"logs_*/{experiment}/run/checkin_*"))
    commit = json.loads((folder / "manifest.json").read_text())["git_commit"]
    assert commit.removesuffix("+dirty") == sha, out

    def recorded() -> dict[str, str]:
        day = folder.parent.parent.parent
        history = project / "logs" / "history" / experiment
        jsonl = [json.loads(line) for line in (day / "claims.jsonl").read_text().splitlines()]
        return {"verdicts.json": json.loads((folder / "verdicts.json").read_text())["git_commit"],
                "claims.jsonl": jsonl[-1]["git_commit"],
                "history.json": json.loads((folder / "history.json").read_text())["git_commit"],
                "trends.json": json.loads((history / "trends.json").read_text())["git_commit"]}

    def texts() -> dict[str, str]:
        day = folder.parent.parent.parent
        reports = list((folder.parent / "reports").glob("run_*/report.tex"))
        return {"CLAIMS.md": (day / "CLAIMS.md").read_text(), "index.html": (folder / "index.html").read_text(),
                "history index": (project / "logs" / "history" / experiment / "index.html").read_text(),
                "report.tex": reports[0].read_text(), "wiki": (project / "wiki" / "Nightly.md").read_text(),
                "junit": junit.read_text(), "summary": summary.read_text()}

    def check(what: str) -> None:
        assert recorded() == dict.fromkeys(recorded(), commit), what
        for name, text in texts().items():
            assert other[:12] not in text and "unknown" not in text.split("git")[-1][:40], (what, name)
            assert commit[:12] in text, (what, name)
        page = texts()["index.html"]
        assert page.count(commit) >= 2, what  # the check-in's row and this page's

    check("nightly")
    assert main(["adjudicate", str(folder), "--junit", str(junit), "--summary", str(summary)]) == 0
    assert main(["report", str(folder), "--no-pdf", "--html"]) == 0
    check("adjudicate and report run alone")
    for args in ([str(template)], ["--root", str(project / "logs")]):
        capsys.readouterr()
        assert main(["history", *args, "--json", "--no-figures"]) == 0
        assert json.loads(capsys.readouterr().out)["git_commit"] == commit, args
