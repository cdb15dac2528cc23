"""An experiment's nights from the store: one check-in per night, each metric per variant.

**The check-in of a night** is the last one to finish that night (the manifest's ``date``) of
the experiment that is not partial; a check-in can be *pinned* (the nightly pins the one it
just wrote, partial or not). **A variant's level on a night** is its headline value, the
definition of :mod:`analysis.contract.headline` (here as DuckDB's compensated sum over the
count of the records that rule keeps: the store holds why each other one is left out), with
the number of runs it rests on, the variant's runs that night, and their sample variance (the
seed spread) beside it.
"""
from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import date

import numpy as np

from analysis.history.store import HistoryError, Store
from analysis.yamlio import suggest


@dataclass(frozen=True)
class Night:
    """The check-in that stands for one night of an experiment."""

    key: str
    checkin_id: str
    night: str
    manifest_sha256: str
    template_sha256: str
    git_commit: str
    incumbent: str
    summary_metrics: tuple[str, ...]
    better: dict[str, str]
    partial: bool


@dataclass
class History:
    """Levels of each (variant, metric) per night, aligned with ``nights`` (NaN: no usable value)."""

    experiment: str
    nights: list[Night]
    metrics: list[str]
    variants: list[str]
    units: dict[str, str]
    levels: dict[tuple[str, str], np.ndarray] = field(default_factory=dict)
    counts: dict[tuple[str, str], np.ndarray] = field(default_factory=dict)      # runs the level rests on
    variances: dict[tuple[str, str], np.ndarray] = field(default_factory=dict)
    runs: dict[tuple[str, str], np.ndarray] = field(default_factory=dict)        # the variant's runs that night

    @property
    def latest(self) -> Night:
        return self.nights[-1]

    @property
    def incumbent(self) -> str:
        return self.latest.incumbent

    @property
    def better(self) -> dict[str, str]:
        """Better directions from the claims of the latest night."""
        return self.latest.better


def experiments(store: Store) -> list[str]:
    return [r[0] for r in store.query("SELECT DISTINCT experiment FROM checkins ORDER BY experiment")]


def _day(text: str | None, what: str) -> date | None:
    if text is None:
        return None
    try:
        return date.fromisoformat(text)
    except ValueError:
        raise HistoryError(f"{what} {text!r}: expected YYYY-MM-DD") from None


#: The check-in standing for each night of an experiment (parameters: pin, experiment, pin,
#: since, since, until, until), numbered ``idx`` from 0 in night order.
CHOSEN = """WITH chosen AS (
    SELECT checkin_key, checkin_id, night, manifest_sha256, template_sha256, git_commit, incumbent, summary_metrics,
           better, partial, row_number() OVER (ORDER BY night) - 1 AS idx
    FROM (SELECT *, row_number() OVER (PARTITION BY night ORDER BY (checkin_key = ?) DESC, finished DESC,
                                       checkin_key DESC) AS pick
          FROM checkins WHERE experiment = ? AND (NOT partial OR checkin_key = ?))
    WHERE pick = 1 AND (CAST(? AS DATE) IS NULL OR night >= CAST(? AS DATE))
                   AND (CAST(? AS DATE) IS NULL OR night <= CAST(? AS DATE)))
"""


def _chosen_params(experiment: str, since: str | None, until: str | None, pin: str | None) -> list[object]:
    lo, hi = _day(since, "--since"), _day(until, "until")
    return [pin or "", experiment, pin or "", lo, lo, hi, hi]


def nights(store: Store, experiment: str, *, since: str | None = None, until: str | None = None,
           pin: str | None = None) -> list[Night]:
    """The check-in of each night of ``experiment`` (oldest first), ``since`` <= night <= ``until``."""
    rows = store.query(CHOSEN + """SELECT checkin_key, checkin_id, CAST(night AS VARCHAR), manifest_sha256,
                                          template_sha256, git_commit, incumbent, summary_metrics, better, partial
                                   FROM chosen ORDER BY idx""", _chosen_params(experiment, since, until, pin))
    return [Night(key=r[0], checkin_id=r[1], night=r[2], manifest_sha256=r[3], template_sha256=r[4], git_commit=r[5],
                  incumbent=r[6], summary_metrics=tuple(json.loads(r[7])), better=dict(json.loads(r[8])), partial=r[9])
            for r in rows]


def _marks(values: Sequence[str]) -> str:
    """``?, ?, ?``: one placeholder per value (an IN list scans faster than list_contains)."""
    return ", ".join("?" * len(values)) or "NULL"


def _check_names(asked: Sequence[str], have: Sequence[str], what: str, experiment: str) -> None:
    for name in asked:
        if name not in have:
            raise HistoryError(f"{what} '{name}' is not in the history of {experiment}{suggest(name, have)}; "
                               f"{what}s: {', '.join(have) or 'none'}")


def load(store: Store, experiment: str, *, metrics: Sequence[str] | None = None, variants: Sequence[str] | None = None,
         since: str | None = None, until: str | None = None, pin: str | None = None) -> History:
    """The levels of ``experiment`` per night.

    Args:
        metrics: the metrics (default: the latest night's summary metrics).
        variants: the variants (default: every one, the incumbent first, then in order of appearance).
        since, until: the first and last night (``YYYY-MM-DD``, inclusive).
        pin: the check-in key that stands for its night whatever else ran that night.

    Raises:
        HistoryError: no check-in of the experiment in that range, an unknown metric or variant.
    """
    have_exps = experiments(store)
    if experiment not in have_exps:
        raise HistoryError(f"{store.path}: no check-in of experiment '{experiment}' in the history"
                           f"{suggest(experiment, have_exps)}; experiments: {', '.join(have_exps) or 'none'}")
    chosen = nights(store, experiment, since=since, until=until, pin=pin)
    if not chosen:
        raise HistoryError(f"{store.path}: no complete check-in of '{experiment}'"
                           + (f" since {since}" if since else "") + (f" until {until}" if until else ""))
    params = _chosen_params(experiment, since, until, pin)
    # names and units from the latest night's records (a few thousand rows); all the nights' only
    # when a metric asked for is not among them; variants from the runs (a row per run, not per metric)
    names = store.query("""SELECT metric, any_value(unit) FROM metrics WHERE checkin_key = ?
                           GROUP BY metric ORDER BY min(rowid)""", [chosen[-1].key])
    if metrics and not set(metrics) <= {n for n, _ in names}:
        names = store.query(CHOSEN + """SELECT m.metric, any_value(m.unit) FROM metrics m JOIN chosen c USING (checkin_key)
                                        GROUP BY m.metric ORDER BY max(c.idx) DESC, min(m.rowid)""", params)
    all_metrics = [n for n, _ in names]
    units = {n: u or "" for n, u in names}
    seen = store.query(CHOSEN + """SELECT r.variant FROM runs r JOIN chosen c USING (checkin_key)
                                   GROUP BY r.variant ORDER BY min(c.idx), min(r.rowid)""", params)
    all_variants = [v for (v,) in seen]
    if metrics:
        _check_names(metrics, all_metrics, "metric", experiment)
        wanted_m = list(dict.fromkeys(metrics))
    else:
        wanted_m = [m for m in chosen[-1].summary_metrics if m in all_metrics] or all_metrics
    if variants:
        _check_names(variants, all_variants, "variant", experiment)
        wanted_v = list(dict.fromkeys(variants))
    else:
        inc = chosen[-1].incumbent
        wanted_v = ([inc] if inc in all_variants else []) + [v for v in all_variants if v != inc]
    cols = store.columns(
        CHOSEN + f"""SELECT c.idx, m.variant, m.metric, count(*) FILTER (WHERE m.excluded IS NULL) AS n,
                           coalesce(fsum(m.value) FILTER (WHERE m.excluded IS NULL)
                                    / nullif(count(*) FILTER (WHERE m.excluded IS NULL), 0), 'NaN'::DOUBLE) AS level,
                           coalesce(var_samp(m.value) FILTER (WHERE m.excluded IS NULL), 'NaN'::DOUBLE) AS var,
                           count(*) AS n_runs
                    FROM metrics m JOIN chosen c USING (checkin_key)
                    WHERE m.metric IN ({_marks(wanted_m)}) AND m.variant IN ({_marks(wanted_v)})
                    GROUP BY ALL""", [*params, *wanted_m, *wanted_v])
    hist = History(experiment=experiment, nights=chosen, metrics=wanted_m, variants=wanted_v,
                   units={m: units.get(m, "") for m in wanted_m})
    n = len(chosen)
    for v in wanted_v:
        for m in wanted_m:
            hist.levels[v, m] = np.full(n, np.nan)
            hist.counts[v, m] = np.zeros(n, dtype=np.int64)
            hist.variances[v, m] = np.full(n, np.nan)
            hist.runs[v, m] = np.zeros(n, dtype=np.int64)
    for i, v, m, k, level, var, k_all in zip(cols["idx"], cols["variant"], cols["metric"], cols["n"], cols["level"],
                                             cols["var"], cols["n_runs"], strict=True):
        hist.levels[v, m][i] = level
        hist.counts[v, m][i] = k
        hist.variances[v, m][i] = var
        hist.runs[v, m][i] = k_all
    return hist


def verdicts(store: Store, hist: History) -> dict[str, list[str | None]]:
    """Each claim's verdict per night of ``hist`` (None: not adjudicated that night), claims in
    order of first appearance."""
    keys = [n.key for n in hist.nights]
    if not keys:
        return {}
    rows = store.query(f"""SELECT checkin_key, claim_id, verdict FROM verdicts WHERE checkin_key IN ({_marks(keys)})
                           ORDER BY rowid""", keys)
    index = {k: i for i, k in enumerate(keys)}
    out: dict[str, list[str | None]] = {}
    for key, claim, verdict in sorted(rows, key=lambda r: index[r[0]]):
        out.setdefault(claim, [None] * len(keys))[index[key]] = verdict
    return out
