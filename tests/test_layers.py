"""Packages point one way: every import inside ``analysis/`` follows the layers of
docs/architecture.md ("Layers"). Read from the source with ``ast``, so imports inside functions
and under ``TYPE_CHECKING`` count as much as those at the top of a file."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "analysis"

#: room -> the rooms it may import from (besides itself). A room is a subpackage of
#: ``analysis`` or one of the base modules; "base" is the modules every layer may use.
BASE = {"_version", "errors", "provenance", "fsutil", "yamlio", "resources", "project"}
ALLOWED: dict[str, set[str]] = {
    "base": {"base"},
    "ingest": {"base"},
    "robot": {"base"},
    "plots": {"base"},
    "schema": {"base"},
    "inference": {"base"},
    "contract": {"base", "inference"},
    "adjudication": {"base", "schema", "contract", "inference"},
    "checkin": {"base", "ingest", "robot", "plots", "schema", "contract", "inference"},
    "views": {"base", "plots", "schema", "contract", "inference"},
    "report": {"base", "plots", "schema", "contract", "inference", "adjudication", "views"},
    "publish": {"base", "plots", "schema", "contract", "inference", "views"},
    "history": {"base", "plots", "schema", "contract", "inference"},
    "demo": {"base", "robot"},
    "cli": {"base", "ingest", "robot", "plots", "schema", "contract", "inference", "adjudication", "views", "checkin",
            "report", "publish", "history", "demo"},
    "facade": {"base", "ingest"},  # analysis/__init__.py: open_log for users, nothing inside uses it
}


def _room(module: str) -> str:
    """``analysis.checkin.runwork`` -> ``checkin``; ``analysis.fsutil`` -> ``base``."""
    parts = module.split(".")
    if parts == ["analysis"]:
        return "facade"
    head = parts[1]
    if head in BASE:
        return "base"
    return head


def _module_of(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every import of an ``analysis`` module in ``path``."""
    module = _module_of(path)
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "analysis"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] == "analysis":
                out.append((node.lineno, target))
    return out


SOURCES = sorted(PACKAGE.rglob("*.py"))


def test_the_scan_sees_the_whole_package() -> None:
    rooms = {_room(_module_of(p)) for p in SOURCES}
    assert rooms == set(ALLOWED), rooms ^ set(ALLOWED)


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_follow_the_layers(path: Path) -> None:
    mine = _room(_module_of(path))
    wrong = []
    for line, target in _imports(path):
        if target == "analysis":
            wrong.append(f"line {line}: imports through the package root ('from analysis import ...')")
            continue
        theirs = _room(target)
        if theirs != mine and theirs not in ALLOWED[mine]:
            wrong.append(f"line {line}: {mine} -> {theirs} ({target})")
    assert not wrong, f"{path.relative_to(PACKAGE.parent)}: " + "; ".join(wrong)


def test_the_rule_catches_a_wrong_import(tmp_path: Path) -> None:
    """The checker itself: a report module importing the check-in stage is caught."""
    bad = PACKAGE / "report" / "_probe_wrong_import.py"
    try:
        bad.write_text("from analysis.checkin.runwork import process_run\nfrom analysis import open_log\n")
        with pytest.raises(AssertionError, match=r"report -> checkin .*package root"):
            test_imports_follow_the_layers(bad)
    finally:
        bad.unlink()
