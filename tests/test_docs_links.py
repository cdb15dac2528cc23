"""The repository's documents link only inside it, and every relative link resolves (issue 23:
the README linked a design document beside the repository, ../shared/DESIGN.md)."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

from tests.conftest import REPO

#: markdown links and images: [text](target) / ![alt](target)
_LINK = re.compile(r"\]\(([^)\s]+)\)")


def _documents() -> list[Path]:
    tracked = subprocess.run(["git", "ls-files", "*.md"], cwd=REPO, capture_output=True, text=True).stdout.split()
    return [REPO / p for p in tracked if not p.startswith(("logs/", "wiki/"))] or sorted(REPO.glob("*.md"))


def test_no_document_links_outside_the_repository_and_every_link_resolves() -> None:
    problems = []
    docs = _documents()
    assert any(p.name == "README.md" for p in docs)
    for doc in docs:
        text = doc.read_text(encoding="utf-8")
        if "../shared/" in text:
            problems.append(f"{doc.relative_to(REPO)}: names ../shared/ (outside the repository)")
        for target in _LINK.findall(text):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue  # a URL or an anchor of the page itself
            path = (doc.parent / target.split("#", 1)[0]).resolve()
            if REPO.resolve() not in (path, *path.parents):
                problems.append(f"{doc.relative_to(REPO)}: {target} points outside the repository")
            elif not path.exists():
                problems.append(f"{doc.relative_to(REPO)}: {target} does not exist")
    assert problems == []
