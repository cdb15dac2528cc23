"""Bad templates and claims files: a clear one-line error or a valid run, never a traceback.

The demo template (and its claims, as a claims file) is mutated: keys dropped, renamed and
retyped, units made odd, numbers made huge or non-finite, YAML anchors/aliases/merges (valid
and broken), YAML bombs, non-UTF-8 bytes and other hostile bytes. Every case must end in a
:class:`~analysis.errors.CheckinError` whose single-line message names the file, or load and
then check in a demo log without raising; loading is bounded (wall clock per case, and a
tracemalloc peak for the hostile-bytes cases). A sample goes through the CLI
(``checkin run`` and ``checkin adjudicate --claims``): exit 2 with one stderr line naming the
file, or exit 0 and a valid check-in.
"""
from __future__ import annotations

import contextlib
import copy
import io
import json
import random
import time
import tracemalloc
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml

from analysis.checkin.runwork import process_run
from analysis.cli import main as cli_main
from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign
from analysis.errors import CheckinError
from analysis.provenance import sha256_file
from analysis.resources import DEMO_TEMPLATE
from analysis.schema.template import Template, load_claims, load_template

DEMO_TEXT = DEMO_TEMPLATE.read_text()
DEMO = yaml.safe_load(DEMO_TEXT)
#: a template or claims file loads (or is refused) within this much CPU time, even a bomb (the
#: demo: ~60 ms). CPU, not wall time: on a loaded shared machine the wall clock measures the others.
MAX_LOAD_S = 2.0
#: ... and with at most this much Python memory allocated at the peak
MAX_PEAK_BYTES = 64 << 20
VARIANTS = ("incumbent", "low_onset")


# --- mutations -------------------------------------------------------------------------

def key_paths(data: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix] if prefix else []
    if isinstance(data, dict):
        for k, v in data.items():
            out += key_paths(v, prefix + (k,))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += key_paths(v, prefix + (i,))
    return out


def _parent(data: Any, path: tuple) -> Any:
    for k in path[:-1]:
        data = data[k]
    return data


#: values of another type for any key
JUNK: list[Any] = [None, True, False, 0, -1, 7, 1.5, "", "x", "on", "1e3", [], {}, [1, "a"], {"a": 1}, {"floor": None}]
#: odd units: empty, made up, non-ASCII, bidi control, very long, not a string
UNITS: list[Any] = ["", "furlong/fortnight", "\u00b5m", "m\u202es", "x" * 5000, 12, None, ["m"], "m/s^2 % $\\frac{1}{0}$"]
#: numbers at and past the edges of float64 and int64
HUGE: list[Any] = [1e308, -1e308, float("inf"), float("-inf"), float("nan"), 10**400, -(10**400), 2**63, 2**64, 1e-320, 0, -0.0]


def mutate_data(data: dict, rng: random.Random) -> tuple[str, dict]:
    """One structural mutation of the template data: (kind, new data)."""
    d = copy.deepcopy(data)
    paths = key_paths(d)
    kind = rng.choice(["drop", "rename", "retype", "units", "huge"])
    if kind == "units":
        paths = [p for p in paths if p[-1] == "unit"] or paths
    elif kind == "huge":
        paths = [p for p in paths if isinstance(_parent(d, p)[p[-1]], (int, float))] or paths
    elif kind in ("drop", "rename"):
        paths = [p for p in paths if isinstance(_parent(d, p), dict)]
    path = rng.choice(paths)
    parent = _parent(d, path)
    key = path[-1]
    if kind == "drop":
        del parent[key]
    elif kind == "rename":
        k = str(key)
        new = rng.choice([k + "s", k[:-1], k.upper(), k.replace("_", "-"), k[1:] + k[0], " " + k])
        parent[new if new not in parent else new + "_"] = parent.pop(key)
    elif kind == "retype":
        parent[key] = copy.deepcopy(rng.choice(JUNK))
    elif kind == "units":
        parent[key] = rng.choice(UNITS)
    else:
        parent[key] = rng.choice(HUGE)
    return f"{kind}:{'.'.join(map(str, path))}", d


def dump(data: Any) -> bytes:
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=10_000).encode()


def billion_laughs(levels: int = 9, width: int = 10) -> bytes:
    lines = ['a0: &a0 "lol"']
    for i in range(1, levels + 1):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return ("\n".join(lines) + "\n").encode()


def hostile_texts(text: str, rng: random.Random) -> Iterator[tuple[str, bytes]]:
    """Byte- and YAML-level cases (anchors, aliases, merges, bombs, encodings, oddities)."""
    raw = text.encode()
    # anchors and aliases used the way a person would: valid, must load
    yield "anchor-valid", text.replace("  p_c:          {topic: /breve/com, field: p_c, unit: m}",
                                       "  p_c: &com {topic: /breve/com, field: p_c, unit: m}\n  p_c_copy: *com", 1).encode()
    yield "merge-valid", text.replace("  pe_p99:              {reducer: p99, signal: pe, window: operational,",
                                      "  pe_base: &pe {reducer: p99, signal: pe, window: operational}\n"
                                      "  pe_p99b: {<<: *pe, reducer: p95}\n"
                                      "  pe_p99:              {reducer: p99, signal: pe, window: operational,", 1).encode()
    yield "alias-undefined", text.replace("  method: previous ", "  method: *nowhere ", 1).encode()
    yield "alias-recursive", (text + "\nloop: &loop [1, *loop]\n").encode()
    yield "alias-as-key", (text + "\nk: &k kk\n*k : 1\n").encode()
    yield "merge-non-mapping", text.replace("  whole: {}", "  whole: {<<: [1, 2]}", 1).encode()
    # bombs: exponential and quadratic alias expansion, deep nesting
    yield "bomb-billion-laughs", raw + b"\n" + billion_laughs()
    yield "bomb-in-a-signal", text.replace("signals:\n", "signals:\n" + billion_laughs().decode().replace("\n", "\n  ").rstrip() + "\n", 1).encode()
    big = "x" * 300_000  # one 300 kB string aliased 100 000 times: 30 GB if each alias were a copy
    yield "bomb-quadratic", (f'big: &big "{big}"\n' + "many: [" + ", ".join(["*big"] * 100_000) + "]\n").encode()
    yield "nested-deep-list", b"version: " + b"[" * 20_000 + b"]" * 20_000 + b"\n"
    yield "nested-deep-map", b"version: " + b"{a: " * 5_000 + b"1" + b"}" * 5_000 + b"\n"
    yield "too-large", raw + b"# " + b"z" * (1 << 20) + b"\n"
    # encodings
    at = rng.randrange(len(raw))
    yield "byte-ff", raw[:at] + b"\xff" + raw[at:]
    yield "latin1-micro", text.replace('unit: m/s}', 'unit: "\u00b5m/s"}', 1).encode("latin-1")
    yield "utf16-bom", text.encode("utf-16")
    yield "utf8-bom", b"\xef\xbb\xbf" + raw
    yield "nul-byte", raw[:at] + b"\x00" + raw[at:]
    yield "truncated-utf8", text.replace('unit: m/s}', 'unit: "\u00b5m/s"}', 1).encode()[: raw.find(b"\xc2") + 1] \
        if b"\xc2" in text.replace('unit: m/s}', 'unit: "\u00b5m/s"}', 1).encode() else raw[:-1] + b"\xc2"
    # other oddities
    yield "empty", b""
    yield "only-comments", b"# nothing here\n# at all\n"
    yield "top-level-list", b"- version: 1\n"
    yield "top-level-scalar", b"checkin\n"
    yield "tabs", raw.replace(b"\n  path:", b"\n\tpath:", 1)
    yield "duplicate-key", raw.replace(b"\nexperiment: demo_inspection\n", b"\nexperiment: demo_inspection\nexperiment: twice\n", 1)
    yield "two-documents", raw + b"\n---\nversion: 2\n"
    yield "python-tag", raw.replace(b"version: 1", b"version: !!python/object/apply:os.system ['true']", 1)
    yield "binary-tag", raw.replace(b"title: ", b"title: !!binary ", 1)
    yield "random-bytes", bytes(rng.randrange(256) for _ in range(4000))
    cut = rng.randrange(len(raw))
    yield "cut", raw[:cut]
    a, b = sorted(rng.sample(range(len(raw)), 2))
    yield "swapped-lines", raw[:a] + raw[b:] + raw[a:b]


# --- outcome of one case ---------------------------------------------------------------

@dataclass
class Outcome:
    label: str
    error: str | None
    template: Template | None
    seconds: float
    peak: int | None


def load_case(path: Path, label: str, loader: Callable[[Path], Any], *, trace: bool) -> Outcome:
    """Load one case; a clear error or a value, bounded in time (and memory when ``trace``)."""
    if trace:
        tracemalloc.start()
    t0 = time.process_time()
    try:
        value, error = loader(path), None
    except CheckinError as err:
        value, error = None, str(err)
    finally:
        seconds = time.process_time() - t0
        peak = tracemalloc.get_traced_memory()[1] if trace else None
        if trace:
            tracemalloc.stop()
    assert seconds < MAX_LOAD_S, f"{label}: {seconds:.2f} s of CPU to load"
    if peak is not None:
        assert peak < MAX_PEAK_BYTES, f"{label}: {peak / 2**20:.1f} MiB peak to load"
    if error is not None:
        assert "\n" not in error and "Traceback" not in error, f"{label}: {error!r}"
        assert str(path) in error, f"{label}: the error does not name the file: {error}"
        assert len(error) < 2000, f"{label}: a {len(error)}-character message"
    return Outcome(label, error, value if isinstance(value, Template) else None, seconds, peak)


def template_cases(seed: int, n_data: int) -> Iterator[tuple[str, bytes]]:
    rng = random.Random(seed)
    for _ in range(n_data):
        kind, data = mutate_data(DEMO, rng)
        yield kind, dump(data)
    yield from hostile_texts(DEMO_TEXT, rng)


@pytest.fixture(scope="module")
def demo_logs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("bad_templates_logs")
    simulate_campaign(DEFAULT_CAMPAIGN, out, rate=25.0, seeds=1, variants=list(VARIANTS), jobs=1, progress=False)
    return out


def _sweep_templates(tmp_path: Path, demo_logs: Path, seed: int, n_data: int, run_every: int) -> Counter:
    """Every case loads or fails clearly; every ``run_every``-th template that loads checks in
    a demo log without raising (process_run marks what it cannot compute)."""
    seen: Counter = Counter()
    loaded = 0
    for i, (label, data) in enumerate(template_cases(seed, n_data)):
        path = tmp_path / f"case{i}.yaml"
        path.write_bytes(data)
        hostile = label.split(":")[0] not in ("drop", "rename", "retype", "units", "huge")
        out = load_case(path, label, load_template, trace=hostile)
        seen[(label.split(":")[0], "error" if out.error else "loaded")] += 1
        if out.template is not None:
            loaded += 1
            if loaded % run_every == 1 or run_every == 1:
                res = process_run(str(demo_logs / "incumbent.mcap"), template_path=str(path)).to_dict()
                assert res["run"]["status"] in ("ok", "damaged", "failed"), label
                assert all("\n" not in r for r in res["run"]["reasons"]), label
                assert {r["metric"] for r in res["records"]} >= set(out.template.metrics), label
    return seen


def test_mutated_templates_fail_clearly_or_load(tmp_path: Path, demo_logs: Path) -> None:
    seen = _sweep_templates(tmp_path, demo_logs, seed=6, n_data=150, run_every=4)
    kinds = {k for k, _ in seen}
    assert {"drop", "rename", "retype", "units", "huge"} <= kinds
    # both outcomes occur, and the valid anchor / merge cases load
    assert seen[("anchor-valid", "loaded")] == 1 and seen[("merge-valid", "loaded")] == 1
    for k in ("bomb-billion-laughs", "bomb-in-a-signal", "bomb-quadratic", "nested-deep-list", "nested-deep-map",
              "too-large", "byte-ff", "latin1-micro", "utf16-bom", "nul-byte", "alias-undefined", "alias-recursive",
              "empty", "duplicate-key", "python-tag", "random-bytes"):
        assert seen[(k, "error")] == 1, (k, seen)
    assert sum(n for (k, o), n in seen.items() if o == "loaded") >= 20


@pytest.mark.heavy
def test_mutated_templates_sweep_heavy(tmp_path: Path, demo_logs: Path) -> None:
    for seed in range(10):
        _sweep_templates(tmp_path, demo_logs, seed=100 + seed, n_data=200, run_every=1)


@pytest.mark.parametrize("label,edit,message", [
    ("tolerance 1e300", ("  method: previous ", "  tolerance_s: 1.0e+300\n  method: previous "),
     "alignment.tolerance_s: must be at most 1e+09 s"),
    ("floor as a 400-digit integer", ("floor: 0.025, description: \"fraction", "floor: " + "9" * 400 + ", description: \"fraction"),
     "is too large for a number"),
    ("window equals 1e400 written as digits", ("operational: {signal: phase, equals: 1}", "operational: {signal: phase, equals: 1" + "0" * 400 + "}"),
     "windows.operational.equals:"),
    ("floor .nan", ("floor: 0.025, description: \"fraction", "floor: .nan, description: \"fraction"), "must be a number, got nan"),
    ("min_effect as a 400-digit integer", ("evidence: {min_samples: 500}", "evidence: {min_samples: 500, min_effect: " + "9" * 400 + "}"),
     "claims[0].evidence.min_effect: expected a number >= 0"),
])
def test_numbers_that_used_to_crash_the_check_in(tmp_path: Path, label: str, edit: tuple[str, str], message: str) -> None:
    """Regressions found by the sweep: each validated, then raised OverflowError (a
    traceback) in the check-in, compared false everywhere (NaN), or asked for 16 GB."""
    assert edit[0] in DEMO_TEXT, label
    path = tmp_path / "t.yaml"
    path.write_text(DEMO_TEXT.replace(edit[0], edit[1], 1))
    with pytest.raises(CheckinError) as err:
        load_template(path)
    assert str(err.value).startswith(f"{path}:") and message in str(err.value), str(err.value)
    assert "\n" not in str(err.value)


# --- through the CLI -------------------------------------------------------------------

def _cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli_main(argv)
    return code, out.getvalue(), err.getvalue()


def _stderr_lines(err: str) -> list[str]:
    """stderr without the progress bar's carriage-return updates."""
    return [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip() and not ln.startswith("check-in:")]


def test_cli_run_a_sample_of_mutated_templates(tmp_path: Path, demo_logs: Path) -> None:
    """Errors: exit 2 and one stderr line naming the file. Valid: exit 0 and a check-in."""
    rng = random.Random(61)
    cases = [("anchor-valid", c) for k, c in hostile_texts(DEMO_TEXT, rng) if k == "anchor-valid"]
    cases += [(k, c) for k, c in hostile_texts(DEMO_TEXT, random.Random(62))
              if k in ("bomb-billion-laughs", "utf16-bom", "nested-deep-list", "alias-recursive", "duplicate-key")]
    data = copy.deepcopy(DEMO)
    data["signals"]["p_c"]["unit"] = "furlong \u00b5m %$_{x}"   # odd units go through to the report
    data["metrics"]["pe_p99"]["unit"] = "\u00b5m"
    cases.append(("units-odd", dump(data)))
    for i in range(6):
        cases.append(mutate_data(DEMO, random.Random(700 + i)))
        cases[-1] = (cases[-1][0], dump(cases[-1][1]))
    outcomes = Counter()
    for i, (label, content) in enumerate(cases):
        path = tmp_path / f"t{i}.yaml"
        path.write_bytes(content)
        out_dir = tmp_path / f"out{i}"
        code, stdout, stderr = _cli(["run", str(path), "--logs", str(demo_logs), "--out", str(out_dir),
                                     "--no-cache", "--jobs", "1"])
        lines = _stderr_lines(stderr)
        if code == 2:
            assert len(lines) == 1 and lines[0].startswith(f"checkin run: error: {path}"), (label, lines)
            assert not out_dir.exists(), label
            outcomes["error"] += 1
        else:
            assert code == 0, (label, code, stderr[-500:])
            manifest = json.loads((out_dir / "manifest.json").read_text())
            runs = json.loads((out_dir / "runs.json").read_text())["runs"]
            assert len(runs) == len(VARIANTS) and manifest["template"]["path"] == str(path)
            assert all(r["status"] in ("ok", "damaged", "failed") for r in runs)
            assert (out_dir / "template.yaml").read_bytes() == content
            outcomes["valid"] += 1
            if label == "units-odd":
                recs = json.loads((out_dir / "metrics.json").read_text())["records"]
                assert {r["unit"] for r in recs if r["metric"] == "pe_p99"} == {"\u00b5m"}
                assert {r["unit"] for r in recs if r["metric"] == "p_c_err_p99"} == {"furlong \u00b5m %$_{x}"}
                from analysis.report.latex import write_report

                tex = write_report(out_dir, pdf=False).tex_path.read_text()
                assert "furlong" in tex and "\\ensuremath{\\mu}m" in tex
    assert outcomes["error"] >= 5 and outcomes["valid"] >= 2, outcomes


# --- claims files ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def checkin_dir(demo_logs: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One check-in of the demo template over the two demo logs (claims read from a file)."""
    base = tmp_path_factory.mktemp("bad_claims")
    data = copy.deepcopy(DEMO)
    claims = data.pop("claims")
    data["claims_file"] = "claims.yaml"
    data["outputs"]["root"] = str(base / "logs")
    (base / "claims.yaml").write_bytes(dump({"version": 1, "claims": claims}))
    (base / "checkin.yaml").write_bytes(dump(data))
    code, _, err = _cli(["run", str(base / "checkin.yaml"), "--logs", str(demo_logs), "--out",
                         str(base / "logs" / "logs_Dec14_26" / "demo_inspection" / "run" / "checkin_AM0100"),
                         "--no-cache", "--jobs", "1", "--date", "2026-12-14"])
    assert code == 0, err[-1000:]
    return base / "logs" / "logs_Dec14_26" / "demo_inspection" / "run" / "checkin_AM0100"


def claims_cases(seed: int, n_data: int, variants: tuple[str, ...] | None = None) -> Iterator[tuple[str, bytes]]:
    """Mutations of the demo's claims file (with ``variants``: only its claims on those variants,
    the others would name no run of a check-in of them)."""
    rng = random.Random(seed)
    claims = [c for c in DEMO["claims"] if variants is None
              or {c["candidate"], c.get("incumbent", DEMO["runs"]["incumbent"])} <= set(variants)]
    doc = {"version": 1, "claims": claims}
    for _ in range(n_data):
        kind, data = mutate_data(doc, rng)
        yield kind, dump(data)
    text = dump(doc).decode()
    for label, content in hostile_texts(text, rng):
        if not label.endswith("-valid"):
            yield label, content
    yield "claims-list", dump(claims)
    yield "claims-anchor", text.replace("  candidate: low_onset\n", "  candidate: &cand low_onset\n", 1).encode()


def test_mutated_claims_files_fail_clearly_or_load(tmp_path: Path) -> None:
    template = load_template(DEMO_TEMPLATE)
    seen: Counter = Counter()
    for i, (label, data) in enumerate(claims_cases(seed=7, n_data=120)):
        path = tmp_path / f"claims{i}.yaml"
        path.write_bytes(data)
        hostile = label.split(":")[0] not in ("drop", "rename", "retype", "units", "huge")
        out = load_case(path, label, lambda p: load_claims(p, template.claim_scope), trace=hostile)
        seen["error" if out.error else "loaded"] += 1
    assert seen["error"] >= 60 and seen["loaded"] >= 10, seen


def test_cli_adjudicate_a_sample_of_claims_files(tmp_path: Path, checkin_dir: Path) -> None:
    """``checkin adjudicate DIR --claims FILE``: exit 2 and one line naming the file, or exit 0
    and one verdict line per claim; CLAIMS.md only grows."""
    ledger = checkin_dir.parents[2] / "CLAIMS.md"
    cases = [(k, c) for k, c in claims_cases(seed=8, n_data=8, variants=VARIANTS)]
    keep = [c for c in cases if c[0].split(":")[0] in ("drop", "rename", "retype", "huge", "units")][:8]
    keep += [c for c in cases if c[0] in ("bomb-billion-laughs", "byte-ff", "claims-list", "claims-anchor", "empty")]
    outcomes = Counter()
    before = ledger.read_bytes() if ledger.exists() else b""
    for i, (label, content) in enumerate(keep):
        path = tmp_path / f"c{i}.yaml"
        path.write_bytes(content)
        code, stdout, stderr = _cli(["adjudicate", str(checkin_dir), "--claims", str(path)])
        lines = _stderr_lines(stderr)
        if code == 2:
            assert len(lines) == 1 and lines[0].startswith("checkin adjudicate: error: ") and str(path) in lines[0], (label, lines)
            outcomes["error"] += 1
        else:
            assert code == 0 and lines == [f"checkin adjudicate: claims: {path} (sha256 {sha256_file(path)[:12]})"], \
                (label, code, lines)
            verdicts = json.loads((checkin_dir / "verdicts.json").read_text())["verdicts"]
            claims = load_claims(path, load_template(checkin_dir / "template.yaml", claims_file=checkin_dir / "claims.yaml").claim_scope)
            assert [v["claim_id"] for v in verdicts] == [c.id for c in claims], label
            assert len([ln for ln in stdout.splitlines() if ln.split(":")[0] in {c.id for c in claims}]) == len(claims)
            outcomes["valid"] += 1
        now = ledger.read_bytes() if ledger.exists() else b""
        assert now.startswith(before), f"{label}: CLAIMS.md was rewritten"
        before = now
    assert outcomes["error"] >= 3 and outcomes["valid"] >= 2, outcomes
