"""Heavy: random strings through tex_escape, a real pdflatex compile and pdftotext."""
from __future__ import annotations

import random
import re
import shutil
import subprocess
import unicodedata
from pathlib import Path

import pytest

from analysis.report.render import TEMPLATES_DIR, tex_escape

#: printed as themselves under pdflatex: Latin-1 letters, accented Latin (OT1 accents), Greek,
#: arrows, relations and common symbols (NFKC: the micro sign is read back as mu)
SUPPORTED = "éüßÅø" + "čőžŝĞİ" + "ΔΩαβγλμπσω" + "→←≤≥≈∞±×÷·°µ"
ALPHABET = [chr(c) for c in range(32, 127)] + list("\t\n" + SUPPORTED) + ["漢", "😀", "ł", "\u200b", "\x07"]


def _visible(s: str) -> str:
    """What a reader should see: ASCII and Latin-1 letters as is, other code points as [U+XXXX]."""
    out = []
    for ch in s:
        if " " <= ch <= "~" or ch in SUPPORTED:
            out.append(ch)
        elif ch in "\t\n\u200b\x07":
            out.append(" ")
        else:
            out.append(f"[U+{ord(ch):04X}]")
    return "".join("".join(out).split())


@pytest.mark.heavy
@pytest.mark.tex
@pytest.mark.skipif(shutil.which("pdflatex") is None or shutil.which("pdftotext") is None, reason="no TeX")
def test_random_strings_print_literally(tmp_path: Path) -> None:
    rng = random.Random(20261214)
    strings = ["".join(rng.choice(ALPHABET) for _ in range(rng.randint(1, 60))) for _ in range(150)]
    template = (TEMPLATES_DIR / "report.tex.j2").read_text()
    brevechar = next(line for line in template.splitlines() if line.startswith("\\DeclareRobustCommand{\\brevechar}"))
    unicode_map = "\n".join(line for line in template.splitlines() if line.startswith(("\\input{glyphtounicode}",
                                                                                      "\\pdfgentounicode", "\\pdfglyphtounicode")))
    body = "\n\n".join(f"S{i}S {tex_escape(s)} E{i}E" for i, s in enumerate(strings))
    (tmp_path / "f.tex").write_text(
        "\\documentclass{article}\\usepackage[utf8]{inputenc}\\usepackage[margin=2cm]{geometry}\n"
        f"{unicode_map}\n"
        f"{brevechar}\n\\begin{{document}}\n\\raggedright\n{body}\n\\end{{document}}\n")
    run = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "-no-shell-escape", "f.tex"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120,
                         env={"PATH": "/usr/bin:/bin", "openin_any": "p", "openout_any": "p"})
    assert run.returncode == 0, run.stdout[-2000:]
    text = subprocess.run(["pdftotext", "-raw", "f.pdf", "-"], cwd=tmp_path, capture_output=True, text=True).stdout
    flat = unicodedata.normalize("NFKC", "".join(text.split()))  # accents may come out decomposed
    for i, s in enumerate(strings):
        m = re.search(rf"S{i}S(.*?)E{i}E", flat, re.S)
        assert m, f"string {i} missing"
        assert m.group(1) == unicodedata.normalize("NFKC", _visible(s)), (i, s)
