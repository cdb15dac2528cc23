"""The check-in contract: every record survives JSON, a bad file is one line naming the key path,
and a folder from before the contract names its schema version."""
from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest

from analysis.cli import main as cli_main
from analysis.contract.folder import (
    distributions_document,
    flat_row,
    load_checkin,
    metrics_document,
    parse_distributions,
    parse_metrics,
    parse_runs,
)
from analysis.contract.headline import headline
from analysis.contract.layout import CHECKIN_ID_RE, in_dated_layout, ledger_dir, new_checkin_dir, report_dir
from analysis.contract.records import (
    QUANTILE_LEVELS,
    SCHEMA_VERSION,
    Adjudication,
    CacheUse,
    ContractError,
    DamageRecord,
    DistributionRecord,
    FigureRecord,
    FileRef,
    GateResult,
    ImprovementResult,
    Lens,
    LogEntry,
    Manifest,
    MetricInfo,
    MetricRecord,
    RunRecord,
    SpecNote,
    Verdict,
    WitnessSummary,
)
from analysis.schema.template import RECORD_COLUMNS

WITNESS = WitnessSummary(n=10, max_dev={"s_min_J": 2e-9, "p_c": math.nan}, tolerance={"s_min_J": 1e-6, "p_c": 1e-6},
                         flagged=("p_c (max deviation nan > 1e-06)",), collapse_together=True, rank_correlation=0.93)
RUN = RunRecord(run="r1", variant="v", seed=3, regime={"targeting": "on"}, params={"a.b": 1.5, "c": [1, 2]},
                mission_id="m", log="/x/r1.mcap", sha256="ab" * 32, status="damaged", reasons=("one", "two"),
                damage=(DamageRecord("chunk", 10, "bad CRC", ("/t",), 1, 2, 7),), spec_notes=(SpecNote("summary", "n"),),
                witness_check=WITNESS, samples=100, identity="file name")
METRIC = MetricRecord(run="r1", variant="v", seed=3, regime={"targeting": "on"}, metric="frac", value=0.25, unit="1",
                      reducer="frac_below", params={"floor": 0.025}, signal="s", window="op", n=100, n_nonfinite=2,
                      status="2 non-finite samples")
VERDICT = Verdict(claim_id="c", verdict="REJECT", candidate="v", incumbent="i", regime={"targeting": "on"},
                  reasons=("gate fails",), lenses=(Lens("safety", "fail", ("gate fails",)),),
                  gates=(GateResult("frac", "<=", 0.05, 0.25, None, None, False, "gate fails"),),
                  improvements=(ImprovementResult("pe", "lower", 0.1, 0.2, 0.1, 0.5, (0.05, 0.15), "improved", "ok"),),
                  candidate_runs=("r1",), incumbent_runs=("r0",), description="d")


DIST = DistributionRecord(run="r1", variant="v", seed=3, regime={"targeting": "on"}, signal="s", window="op", unit="1",
                          n=98, n_nonfinite=2, quantiles=tuple(0.5 * lv for lv in QUANTILE_LEVELS))


def _manifest(**kw: object) -> Manifest:
    base = dict(checkin_id="checkin_PM0130", experiment="e", title="t", incumbent="i", regime_keys=("targeting",),
                template=FileRef("t.yaml", "00" * 32), claims_file=None,
                logs=(LogEntry("/x/r1.mcap", "ab" * 32, "r1", "v", "ok"),),
                figures=(FigureRecord("f", "figures/f.png", "figures/f.pdf", "F", "s", "1" * 64, "2" * 64, ("v",)),),
                summary_metrics=("frac",), witness_check=True, date="2026-12-16",
                cache=CacheUse(1, 2), started="a", finished="b", tool_version="0.1.0", git_commit="abc",
                description="what the mission is", metrics=(MetricInfo("frac", "below the floor", "lower"),))
    base.update(kw)
    return Manifest(**base)  # type: ignore[arg-type]


@pytest.mark.parametrize("record", [RUN, METRIC, VERDICT, _manifest(), DIST,
                                    Adjudication("id1", "t", "checkin_PM0130", "e", "x", "s", "v", "g", "rule", (VERDICT,))],
                         ids=["run", "metric", "verdict", "manifest", "distribution", "adjudication"])
def test_records_round_trip_through_json(record: object) -> None:
    data = json.loads(json.dumps(record.to_dict()))  # type: ignore[attr-defined]
    again = type(record).from_dict(data)  # type: ignore[attr-defined]
    if isinstance(record, RunRecord):  # NaN is stored as null and read back as NaN
        assert again.witness_check is not None and math.isnan(again.witness_check.max_dev["p_c"])
        assert again.to_dict() == record.to_dict()
    else:
        assert again == record


def test_non_finite_numbers_become_null() -> None:
    rec = MetricRecord(**{**METRIC.__dict__, "value": math.inf})
    assert rec.to_dict()["value"] is None and not rec.usable
    assert json.dumps(RUN.to_dict()).count("NaN") == 0


def test_a_missing_or_mistyped_key_names_the_file_and_the_key_path(tmp_path: Path) -> None:
    path = tmp_path / "metrics.json"
    doc = metrics_document([METRIC], ["targeting"])
    del doc["records"][0]["unit"]
    with pytest.raises(ContractError, match=r"metrics.json: records\[0\]: missing key 'unit'$"):
        parse_metrics(doc, path)
    doc = metrics_document([METRIC], ["targeting"])
    doc["records"][0]["n"] = "many"
    with pytest.raises(ContractError, match=r"records\[0\]\.n: expected an integer, got str"):
        parse_metrics(doc, path)
    doc = {"schema_version": SCHEMA_VERSION, "runs": [{**RUN.to_dict(), "status": "fine"}]}
    with pytest.raises(ContractError, match=r"runs\[0\]\.status: 'fine' is not one of ok, damaged, failed"):
        parse_runs(doc, tmp_path / "runs.json")


def test_flat_rows_put_each_regime_key_in_a_column_next_to_the_seed() -> None:
    row = flat_row(METRIC, ["targeting"])
    assert list(row)[:4] == ["run", "variant", "seed", "targeting"] and row["targeting"] == "on"
    assert row["params"] == '{"floor": 0.025}' and "regime" not in row
    # a regime key can never shadow a record's own column
    assert set(RECORD_COLUMNS) == set(METRIC.to_dict()) - {"regime"}


def test_a_checkin_from_before_the_contract_is_one_line_naming_its_version(tmp_path: Path, capsys) -> None:
    folder = tmp_path / "logs_Dec14_26" / "e" / "run" / "checkin_PM0130"
    folder.mkdir(parents=True)
    (folder / "manifest.json").write_text(json.dumps({"checkin_id": "checkin_PM0130", "experiment": "e"}))
    (folder / "metrics.json").write_text("[]")
    (folder / "runs.json").write_text("[]")
    with pytest.raises(ContractError, match="check-in schema version 1 .written before the typed check-in contract."):
        load_checkin(folder)
    for command in (["report", str(folder), "--no-pdf"], ["adjudicate", str(folder)]):
        assert cli_main(command) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "schema version 1" in err and str(folder) in err, err


def test_layout_names_checkins_reports_and_ledgers(tmp_path: Path) -> None:
    from datetime import datetime

    run = tmp_path / "logs_Dec16_26" / "e" / "run"
    when = datetime(2026, 12, 16, 13, 30)
    first = new_checkin_dir(run, when)
    assert first.name == "checkin_PM0130"
    first.mkdir(parents=True)
    second = new_checkin_dir(run, when)
    assert second.name == "checkin_PM0130-2" and CHECKIN_ID_RE.match(second.name)
    assert report_dir(second, second.name) == run / "reports" / "run_PM0130-2"
    assert in_dated_layout(second) and ledger_dir(second) == tmp_path / "logs_Dec16_26"
    assert not in_dated_layout(tmp_path / "elsewhere") and ledger_dir(tmp_path / "x" / "elsewhere") == tmp_path / "x"


def test_a_copied_checkin_reads_the_same_records_and_is_judged_where_it_now_is(tmp_path: Path) -> None:
    """The reader needs nothing but the folder; its ledgers follow its place, never a ledger it left."""
    src = tmp_path / "logs_Dec14_26" / "e" / "run" / "checkin_PM0130"
    (src / "figures").mkdir(parents=True)
    (src / "metrics.json").write_text(json.dumps(metrics_document([METRIC], ["targeting"])))
    (src / "runs.json").write_text(json.dumps({"schema_version": SCHEMA_VERSION, "runs": [RUN.to_dict()]}))
    (src / "manifest.json").write_text(json.dumps(_manifest(figures=()).to_dict()))
    (src / "distributions.json").write_text(json.dumps(distributions_document([DIST])))
    dst = tmp_path / "elsewhere" / "copy"
    shutil.copytree(src, dst)
    a, b = load_checkin(src), load_checkin(dst)
    assert a.metrics == b.metrics and a.runs == b.runs and a.manifest == b.manifest
    assert a.distributions == b.distributions == (DIST,) and a.distribution("v", "s", "op") == [DIST]
    assert a.ledger_dir == tmp_path / "logs_Dec14_26" and b.ledger_dir == tmp_path / "elsewhere"


def test_a_version_2_checkin_reads_without_distributions_and_version_1_is_refused(tmp_path: Path) -> None:
    """Version 2 (before distributions.json) still reads, as having none; version 1 does not."""
    src = tmp_path / "logs_Dec14_26" / "e" / "run" / "checkin_PM0130"
    (src / "figures").mkdir(parents=True)
    old = {"schema_version": 2}
    (src / "metrics.json").write_text(json.dumps({**metrics_document([METRIC], ["targeting"]), **old}))
    (src / "runs.json").write_text(json.dumps({"schema_version": 2, "runs": [RUN.to_dict()]}))
    manifest = _manifest(figures=()).to_dict()
    for key in ("description", "metrics"):  # what version 2 did not write
        manifest.pop(key)
    (src / "manifest.json").write_text(json.dumps({**manifest, **old}))
    checkin = load_checkin(src)
    assert checkin.distributions == () and checkin.distribution("v", "s", "op") == []
    assert checkin.manifest.description == "" and checkin.manifest.metric_info("frac").direction is None
    (src / "runs.json").write_text(json.dumps([RUN.to_dict()]))
    with pytest.raises(ContractError, match=r"runs.json: check-in schema version 1 .*reads versions 2 and 3"):
        load_checkin(src)


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["records"][0].update(quantiles=[0.2, 0.1] + [0.3] * (len(QUANTILE_LEVELS) - 2)), "not in increasing order"),
    (lambda d: d["records"][0].update(quantiles=[0.1, 0.2]), f"2 values for {len(QUANTILE_LEVELS)} levels"),
    (lambda d: d["records"][0].update(quantiles=[None] * len(QUANTILE_LEVELS)), "expected finite numbers"),
    (lambda d: d["records"][0].update(quantiles=[True] * len(QUANTILE_LEVELS)), "expected finite numbers"),
    (lambda d: d["records"][0].update(quantiles=["0.1"] * len(QUANTILE_LEVELS)), "expected finite numbers"),
    (lambda d: d["records"][0].update(quantiles=[0.1] * (len(QUANTILE_LEVELS) - 1) + [float("nan")]), "expected finite numbers"),
    (lambda d: d["records"][0].update(quantiles=[0.1] * (len(QUANTILE_LEVELS) - 1) + [0.05]), "not in increasing order"),
    (lambda d: d.update(levels=[0.5, 0.1]), "levels: expected increasing probabilities"),
    (lambda d: d["records"][0].pop("signal"), "missing key 'signal'"),
])
def test_malformed_distributions_are_one_clear_error(tmp_path: Path, edit, message: str) -> None:
    doc = json.loads(json.dumps(distributions_document([DIST])))
    edit(doc)
    with pytest.raises(ContractError, match=message) as err:
        parse_distributions(doc, tmp_path / "distributions.json")
    assert "distributions.json" in str(err.value) and "\n" not in str(err.value)


def test_better_directions_the_metric_then_the_first_improving_claim_then_the_first_gate() -> None:
    """One rule for the report's colours and the history's steps (analysis.contract.folder)."""
    from types import SimpleNamespace as NS

    from analysis.contract.folder import better_directions

    metrics = (NS(name="own", direction="higher"), NS(name="free", direction=None))
    checkin = NS(manifest=NS(metrics=metrics), verdicts=None)
    first = NS(improvements=(NS(metric="pe", direction="lower"), NS(metric="own", direction="lower")),
               gates=(NS(op=">=", metric="pe", value=0.1), NS(op="<=", metric="frac", value=0.05),
                      NS(op="==", metric="odd", value=1)))
    second = NS(improvements=(NS(metric="pe", direction="higher"),), gates=(NS(op=">", metric="frac", value=0),))
    got = better_directions(checkin, [first, second])  # type: ignore[arg-type]
    assert got == {"own": "higher", "pe": "lower", "frac": "lower"}  # the metric's own beats any claim
    assert better_directions(checkin) == {"own": "higher"}  # no verdicts recorded: the metrics alone
    checkin.verdicts = (second,)
    assert better_directions(checkin) == {"own": "higher", "pe": "higher", "frac": "higher"}  # the recorded ones


def test_a_headline_value_is_the_mean_of_the_usable_runs_and_says_what_it_rests_on() -> None:
    def rec(run: str, value: float | None, variant: str = "v", metric: str = "frac") -> MetricRecord:
        return MetricRecord(**{**METRIC.__dict__, "run": run, "variant": variant, "metric": metric, "value": value})

    records = [rec("r1", 0.1), rec("r2", None), rec("r3", 0.7), rec("r4", 0.3), rec("o1", 9.0, variant="w"),
               rec("r1", 5.0, metric="other")]
    h = headline(records, "v", "frac")
    assert h.value == pytest.approx((0.1 + 0.7 + 0.3) / 3) and h.n == 3 and h.n_runs == 4
    assert h.values == (0.1, 0.7, 0.3) and h.runs == ("r1", "r3", "r4")
    only = headline(records, "v", "frac", only=["r2", "r4"])
    assert only.value == 0.3 and only.runs == ("r4",) and only.n_runs == 2
    none = headline(records, "v", "missing")
    assert none.value is None and none.n == 0 and none.n_runs == 0
