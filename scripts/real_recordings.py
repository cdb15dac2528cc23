"""Place or check the recordings of other projects that the real-recording tests read.

    python scripts/real_recordings.py place --mirror DIR   # DIR holds bare git mirrors: owner+name[/repo]
    python scripts/real_recordings.py check

The manifest (tests/data/real_recordings.toml) names each file's source repository, commit, path,
licence, conversion and the sha256 of the result; no byte of the recordings is in this repository.
`place` takes each file out of the mirror at its commit, converts the ROS 1 / SQLite bags to MCAP
with rosbags, checks every sha256 and only then replaces the folder
($BREVE_SHARED_TESTDATA/real-recordings, or --dest), with a README.md and SHA256SUMS beside them.
"""
from __future__ import annotations

import argparse
import hashlib
import importlib.metadata
import os
import shutil
import subprocess
import sys
import tempfile
import tomllib
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MANIFEST = REPO / "tests" / "data" / "real_recordings.toml"
DEST = Path(os.environ.get("BREVE_SHARED_TESTDATA", REPO.parent / "shared" / "testdata")) / "real-recordings"


class RecordingsError(Exception):
    """A mirror, a file or a hash that is not what the manifest says."""


@dataclass(frozen=True)
class Recording:
    name: str  # <project>/<file>.mcap under real-recordings/
    repo: str  # owner/name on GitHub
    commit: str
    path: str  # the file, or a rosbag2 folder, in the repository
    licence: str
    convert: str | None  # "rosbags" or None (copied as it is)
    sha256: str
    notes: str


@dataclass(frozen=True)
class Rosbags:
    version: str  # the hashes are of this version's output
    args: list[str]  # after --src <source> --dst <stem>


def load(manifest: Path = MANIFEST) -> tuple[Rosbags, list[Recording]]:
    """How the bags are converted, and the recordings."""
    data = tomllib.loads(manifest.read_text())
    repos = data["repos"]
    return Rosbags(data["rosbags"], list(data["rosbags_args"])), [Recording(name, f["repo"], repos[f["repo"]]["commit"], f["path"], repos[f["repo"]]["licence"],
                                       f.get("convert"), f["sha256"], f.get("notes", ""))
                             for name, f in sorted(data["files"].items())]


def conversion(rec: Recording, rosbags: Rosbags) -> str:
    src, stem = Path(rec.path).name, Path(rec.name).stem
    if rec.convert is None:
        return "none (copied as it is)"
    return (f"`python -m rosbags.convert --src {src} --dst {stem} {' '.join(rosbags.args)}` (rosbags {rosbags.version}), "
            f"then `{stem}/{stem}.mcap`")


def _git(git_dir: Path, *args: str) -> bytes:
    done = subprocess.run(["git", "--git-dir", str(git_dir), *args], capture_output=True)
    if done.returncode:
        raise RecordingsError(f"git {' '.join(args)} in {git_dir}: {done.stderr.decode(errors='replace').strip()}")
    return done.stdout


def git_dir(mirror: Path, repo: str) -> Path:
    base = mirror / repo.replace("/", "+")
    for cand in (base / "repo", base, base.with_name(base.name + ".git")):
        if (cand / "HEAD").is_file() and (cand / "objects").is_dir():
            return cand
    raise RecordingsError(f"no git mirror of {repo} at {base} (a bare clone: git clone --bare https://github.com/{repo} {base})")


def extract(git: Path, rec: Recording, into: Path) -> Path:
    """The file or folder ``rec.path`` at ``rec.commit``, written under ``into``."""
    listing = _git(git, "ls-tree", "-r", "-z", rec.commit, "--", rec.path).split(b"\0")
    blobs = [(e.split(b"\t", 1)[1].decode(), e.split()[2].decode()) for e in listing if e]
    if not blobs:
        raise RecordingsError(f"{rec.repo} has no {rec.path} at {rec.commit}")
    top = into / Path(rec.path).name  # a file, or a folder holding the folder's files
    for path, blob in blobs:
        out = top if path == rec.path else top / Path(path).relative_to(rec.path)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(_git(git, "cat-file", "blob", blob))
    return top


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _needs_rosbags(version: str) -> None:
    try:
        have = importlib.metadata.version("rosbags")
    except importlib.metadata.PackageNotFoundError:
        raise RecordingsError(f"rosbags is not installed for {sys.executable}: the bags are converted with it (the "
                              f"project's .venv has it; else python -m venv /tmp/rosbags-venv && /tmp/rosbags-venv/bin/pip "
                              f"install rosbags=={version}, then run this script with /tmp/rosbags-venv/bin/python)") from None
    if have != version:
        raise RecordingsError(f"rosbags {have} is installed, the manifest's hashes are of rosbags {version} (its MCAP "
                              f"header names the version): pip install rosbags=={version} in a venv and run this script with it")


def build(rec: Recording, rosbags: Rosbags, mirror: Path, work: Path) -> Path:
    """The recording, taken out of the mirror and converted, in ``work``; its sha256 checked."""
    work.mkdir(parents=True)
    src = extract(git_dir(mirror, rec.repo), rec, work / "src")
    out = src
    if rec.convert == "rosbags":
        stem = Path(rec.name).stem
        done = subprocess.run([sys.executable, "-m", "rosbags.convert", "--src", str(src), "--dst", stem, *rosbags.args],
                              cwd=work, capture_output=True, text=True)
        out = work / stem / f"{stem}.mcap"
        if done.returncode or not out.is_file():
            raise RecordingsError(f"{rec.name}: rosbags.convert failed: {(done.stderr or done.stdout).strip()[-500:]}")
    elif rec.convert is not None:
        raise RecordingsError(f"{rec.name}: unknown conversion {rec.convert!r} in {MANIFEST.name}")
    got = sha256(out)
    if got != rec.sha256:
        raise RecordingsError(f"{rec.name}: sha256 {got}, the manifest says {rec.sha256}")
    return out


def readme(rosbags: Rosbags, recs: list[Recording]) -> str:
    lines = ["# Recordings of other projects", "",
             "Placed by breve-checkin's `python scripts/real_recordings.py place --mirror DIR` from the manifest",
             "`tests/data/real_recordings.toml` (`check` verifies their sha256 against it); read by",
             "tests/checkin/test_real_recordings.py, tests/checkin/test_weak_numbers.py and bench/bench_info.py.",
             "Each is a file of its source repository at the commit named, converted where said; test input only.", ""]
    for r in recs:
        lines += [f"## `{r.name}`", "",
                  f"- source: https://github.com/{r.repo}, commit `{r.commit}`, `{r.path}`",
                  f"- licence: {r.licence}", f"- conversion: {conversion(r, rosbags)}",
                  f"- sha256: `{r.sha256}`", f"- in it: {r.notes}", ""]
    return "\n".join(lines)


def place(mirror: Path, dest: Path) -> None:
    rosbags, recs = load()
    if any(r.convert == "rosbags" for r in recs):
        _needs_rosbags(rosbags.version)
    for repo in sorted({r.repo for r in recs}):
        git_dir(mirror, repo)  # every mirror there before anything is written
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=dest.parent, prefix=".real-recordings.") as tmp:
        staged = Path(tmp) / "real-recordings"
        for i, rec in enumerate(recs):
            out = build(rec, rosbags, mirror, Path(tmp) / f"work{i}")
            (staged / rec.name).parent.mkdir(parents=True, exist_ok=True)
            shutil.move(out, staged / rec.name)
            print(f"{rec.name}: {rec.sha256[:16]} ok")
        (staged / "README.md").write_text(readme(rosbags, recs))
        (staged / "SHA256SUMS").write_text("".join(f"{r.sha256}  {r.name}\n" for r in recs))
        old = Path(tmp) / "old"
        if dest.exists():
            dest.rename(old)
        staged.rename(dest)
    print(f"placed {len(recs)} recordings in {dest}")


def check(dest: Path) -> list[str]:
    """What is wrong with the folder (nothing: an empty list)."""
    _, recs = load()
    if not dest.is_dir():
        return [f"{dest} does not exist: place it with python scripts/real_recordings.py place --mirror DIR"]
    problems = [f"{n}: missing" for n in ("README.md", "SHA256SUMS") if not (dest / n).is_file()]
    for rec in recs:
        path = dest / rec.name
        if not path.is_file():
            problems.append(f"{rec.name}: missing")
        elif (got := sha256(path)) != rec.sha256:
            problems.append(f"{rec.name}: sha256 {got}, the manifest says {rec.sha256}")
    extra = sorted(str(p.relative_to(dest)) for p in dest.glob("*/*.mcap"))
    problems += [f"{n}: not in the manifest" for n in extra if n not in {r.name for r in recs}]
    return problems


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("place", help="take the recordings out of local git mirrors, convert and check them")
    p.add_argument("--mirror", type=Path, required=True, help="folder of bare git mirrors named owner+name")
    c = sub.add_parser("check", help="check an existing folder against the manifest's sha256")
    for s in (p, c):
        s.add_argument("--dest", type=Path, default=DEST, help=f"the folder (default: {DEST})")
    args = ap.parse_args(argv)
    try:
        if args.command == "place":
            place(args.mirror, args.dest)
            return 0
        problems = check(args.dest)
    except RecordingsError as e:
        print(f"real_recordings: {e}", file=sys.stderr)
        return 1
    for line in problems:
        print(f"real_recordings: {line}", file=sys.stderr)
    if not problems:
        print(f"{args.dest}: {len(load()[1])} recordings, every sha256 as the manifest says")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
