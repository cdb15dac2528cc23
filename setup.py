"""Build step of the wheel: the files the tool ships (the demo's templates, campaigns and robots,
the report's jinja2 templates, the demo's wiki pages) are copied into ``analysis/_shipped/``,
where :mod:`analysis.resources` finds them in an installed wheel. In a checkout (and an
editable install) they are read where they are."""
from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

#: top-level folder -> the file patterns shipped from it
SHIPPED = {"analysis_YAMLs": ("*.yaml", "*.urdf"),
           # the HTML page inlines its script, its style and the vendored plotting library (with its licence)
           "templates": ("*.j2", "*.js", "*.css", "LICENSE", "README.md"), "wiki": ("*.md",)}


class BuildPyWithShipped(build_py):
    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        here = Path(__file__).resolve().parent
        dest = Path(self.build_lib) / "analysis" / "_shipped"
        for folder, patterns in SHIPPED.items():
            for pattern in patterns:
                for src in (here / folder).rglob(pattern):
                    rel = src.relative_to(here)
                    if "assets" in rel.parts:  # generated evidence, placed by a nightly
                        continue
                    (dest / rel).parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(src, dest / rel)


setup(cmdclass={"build_py": BuildPyWithShipped})
