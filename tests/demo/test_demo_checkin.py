"""The report of the demo check-in compiles with exactly the TeX packages scripts/bootstrap.sh
installs. (The demo check-in's metrics against the old simulator's are
tests/checkin/test_contract_equivalence.py.)"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign
from analysis.provenance import REPO_ROOT
from analysis.resources import DEMO_TEMPLATE

PACKAGES = REPO_ROOT / "scripts" / "debian-packages.txt"


@pytest.fixture(scope="module")
def checkin_25hz(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from analysis.checkin.orchestrator import run_checkin

    tmp = tmp_path_factory.mktemp("demo_checkin")
    simulate_campaign(DEFAULT_CAMPAIGN, tmp / "logs", rate=25.0, seeds=1, progress=False)
    return run_checkin(DEMO_TEMPLATE, logs=tmp / "logs", out=tmp / "checkin", cache_dir=False, progress=False).checkin_dir


# --- the report's TeX ------------------------------------------------------------------------

def listed_packages(test: bool = False) -> list[str]:
    """The bootstrap's Debian packages (without the test-only ones unless ``test``)."""
    out = []
    for line in PACKAGES.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line.startswith("test:"):
            if test:
                out += line.removeprefix("test:").split()
        elif line:
            out += line.split()
    return out


def _names(field: str) -> set[str]:
    """Package names of a Depends-style field: alternatives, versions and arch qualifiers dropped."""
    out = set()
    for part in field.replace("|", ",").split(","):
        name = re.sub(r"\(.*?\)|\[.*?\]|<.*?>", "", part).strip().split(":")[0]
        if name:
            out.add(name)
    return out


def dependency_closure(roots: list[str]) -> set[str]:
    """The installed packages ``roots`` pull in through Depends and Pre-Depends (every installed
    alternative; virtual packages through what Provides them)."""
    text = subprocess.run(["dpkg-query", "-W", "-f", "${Package}\t${Status}\t${Depends}, ${Pre-Depends}\t${Provides}\n"],
                          capture_output=True, text=True, check=True).stdout
    deps: dict[str, set[str]] = {}
    providers: dict[str, set[str]] = {}
    for line in text.splitlines():
        name, status, depends, provides = (line.split("\t") + ["", "", ""])[:4]
        if not status.endswith("installed") or "not-installed" in status:
            continue
        deps[name] = _names(depends)
        for virtual in _names(provides):
            providers.setdefault(virtual, set()).add(name)
    seen: set[str] = set()
    todo = list(roots)
    while todo:
        p = todo.pop()
        for real in ({p} if p in deps else providers.get(p, set())):
            if real not in seen:
                seen.add(real)
                todo.extend(deps[real])
    return seen


def owners(paths: list[str]) -> dict[str, str | None]:
    """path -> the Debian package that installed it (None: no package, e.g. a generated format)."""
    real = {p: os.path.realpath(p) for p in paths}
    proc = subprocess.run(["dpkg", "-S", *sorted(set(real.values()))], capture_output=True, text=True)
    owner: dict[str, str] = {}
    for line in proc.stdout.splitlines():
        pkgs, _, path = line.partition(": ")
        owner[path] = pkgs.split(",")[0].split(":")[0].strip()
    return {p: owner.get(r) for p, r in real.items()}


def _kpse_var(name: str) -> str:
    return subprocess.run(["kpsewhich", f"-var-value={name}"], capture_output=True, text=True).stdout.strip() or "/nonexistent"


HAVE_DPKG = shutil.which("dpkg") is not None and shutil.which("dpkg-query") is not None
needs_tex = pytest.mark.skipif(not (HAVE_DPKG and shutil.which("latexmk")), reason="needs latexmk and dpkg")


def test_the_package_list_is_what_bootstrap_installs():
    """bootstrap.sh reads the same file, the same way (a change to one is a change to both)."""
    script = (REPO_ROOT / "scripts" / "bootstrap.sh").read_text()
    assert "scripts/debian-packages.txt" in script and "test:*)" in script
    assert listed_packages() == ["latexmk", "texlive-latex-base", "texlive-latex-recommended"]
    assert listed_packages(test=True) == [*listed_packages(), "poppler-utils", "chromium", "chromium-driver"]


@pytest.mark.tex
@needs_tex
def test_every_package_the_template_uses_comes_from_the_list():
    """Each \\documentclass / \\usepackage of templates/report.tex.j2, found by kpsewhich, is a
    file of a listed package or of one it depends on."""
    template = (REPO_ROOT / "templates" / "report.tex.j2").read_text()
    names = [f"{c}.cls" for c in re.findall(r"\\documentclass(?:\[[^\]]*\])?\{([^}]+)\}", template)]
    for group in re.findall(r"\\usepackage(?:\[[^\]]*\])?\{([^}]+)\}", template):
        names += [f"{p.strip()}.sty" for p in group.split(",")]
    assert "booktabs.sty" in names and "hyperref.sty" in names
    found = {n: subprocess.run(["kpsewhich", n], capture_output=True, text=True).stdout.strip() for n in names}
    assert all(found.values()), {n: p for n, p in found.items() if not p}
    closure = dependency_closure(listed_packages())
    by = owners(list(found.values()))
    assert {n: by[p] for n, p in found.items() if by[p] not in closure} == {}


@pytest.mark.tex
@needs_tex
def test_the_report_compiles_with_exactly_the_listed_packages(checkin_25hz, tmp_path):
    """A real report of the demo check-in, compiled as the report stage compiles it (its latexmk
    command, with -recorder): every file TeX read comes from the listed packages or their
    dependencies, or was generated by their tools (formats, font maps, ls-R, mktexpk fonts)."""
    from analysis.report.latex import LATEXMK, write_report

    res = write_report(checkin_25hz, pdf=False)
    work = tmp_path / "compile"
    work.mkdir()
    for f in res.tex_path.parent.iterdir():
        if f.suffix in (".tex", ".pdf", ".png"):
            shutil.copyfile(f, work / f.name)
    proc = subprocess.run([shutil.which("latexmk") or "latexmk", *LATEXMK[1:-1], "-recorder", LATEXMK[-1]], cwd=work,
                          capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=300)
    assert proc.returncode == 0 and (work / "report.pdf").is_file(), proc.stdout[-2000:]
    inputs = sorted({line.split(" ", 1)[1] for line in (work / "report.fls").read_text().splitlines()
                     if line.startswith("INPUT ")})
    system = [p for p in inputs if os.path.isabs(p) and not p.startswith(str(work))]
    assert any(p.endswith("booktabs.sty") for p in system) and any(p.endswith(".pfb") for p in system)
    by = owners(system)
    # generated by the packages' own tools: formats, maps, ls-R, and fonts mktexpk renders from
    # METAFONT sources (the report has a TS1 glyph, tcrm, with no Type1 font in these packages)
    generated = tuple(f"{_kpse_var(v).rstrip('/')}/" for v in ("TEXMFSYSVAR", "TEXMFVAR", "TEXMFSYSCONFIG"))
    unowned = [p for p, o in by.items() if o is None]
    assert all(p.startswith(("/var/lib/texmf/", "/etc/texmf/", *generated)) for p in unowned), unowned
    closure = dependency_closure(listed_packages())
    outside = {p: o for p, o in by.items() if o is not None and o not in closure}
    assert outside == {}, f"the report reads files of packages the bootstrap does not install: {outside}"


# --- page 1 of the demo report ---------------------------------------------------------------

def _fixed(value: float) -> str:
    """3 significant digits in fixed notation (the report's rule for a column of values
    between 1e-3 and 1e5), formatted here from the value alone."""
    import math

    if value == 0:
        return "0"
    return f"{value:.{max(0, 2 - math.floor(math.log10(abs(value))))}f}"


@pytest.mark.tex
@pytest.mark.skipif(not (shutil.which("latexmk") and shutil.which("pdftotext")), reason="needs latexmk and pdftotext")
def test_page_one_holds_every_verdict_and_the_headline_table(checkin_25hz):
    """``pdftotext -f 1 -l 1``: each claim with its verdict, each variant, each summary metric
    and its value for every variant (the mean of metrics.json, formatted here)."""
    import json

    import pandas as pd

    from analysis.contract.folder import load_checkin
    from analysis.report.claims import evaluate
    from analysis.report.latex import write_report

    res = write_report(checkin_25hz)
    page1 = subprocess.run(["pdftotext", "-f", "1", "-l", "1", "-layout", str(res.pdf_path), "-"], capture_output=True,
                           text=True, check=True).stdout
    lines = page1.splitlines()
    verdicts = evaluate(load_checkin(checkin_25hz))
    assert len(verdicts) == 3
    for v in verdicts:  # the claim's row holds its verdict
        row = next(line for line in lines if line.lstrip().startswith(v.claim_id))
        assert v.verdict in row, (v.claim_id, row)
    manifest = json.loads((checkin_25hz / "manifest.json").read_text())
    records = pd.DataFrame(json.loads((checkin_25hz / "metrics.json").read_text())["records"])
    means = records.groupby(["variant", "metric"])["value"].mean()
    summary = manifest["summary_metrics"]
    raw = subprocess.run(["pdftotext", "-f", "1", "-l", "1", "-raw", str(res.pdf_path), "-"], capture_output=True,
                         text=True, check=True).stdout
    header = "".join(raw.split())  # in content order a header cell's wrapped lines follow each other
    for metric in summary:
        assert metric in header, metric
    # the headline table ("variant, 5 runs each" when every variant flew as many)
    table = next(i for i, line in enumerate(lines) if line.split()[:1] in (["variant"], ["variant,"]))
    for variant in records["variant"].unique():
        # a long name is broken after an underscore: its values are on its first line
        row = next(i for i, line in enumerate(lines) if i > table and line.split()
                   and (line.split()[0].rstrip("†") == variant
                        or (line.split()[0].endswith("_") and i + 1 < len(lines) and lines[i + 1].split()
                            and line.split()[0] + lines[i + 1].split()[0] == variant)))
        shown = lines[row].split()[1:]
        for metric in ("pe_p99", "pe_median", "reach_p99", "coverage"):
            values = means.xs(metric, level="metric")
            if values.abs().replace(0, 1).min() >= 1e-3:  # the column is in fixed notation
                assert _fixed(float(means[(variant, metric)])) in shown, (variant, metric, shown)
