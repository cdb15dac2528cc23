"""Names shortened apart: what every output (the terminal's table, the report's tables, the
figures' legends) prints for a check-in's names, never two alike."""
from __future__ import annotations

import random

from analysis.plots.text import ELLIPSIS, short_name, short_names


def test_names_that_fit_or_differ_at_their_ends_are_short_name_s() -> None:
    names = ["incumbent", "a" * 40 + "X", "a" * 40 + "Y"]
    assert short_names(names) == {n: short_name(n) for n in names}


def test_names_that_differ_in_the_middle_keep_where_they_differ() -> None:
    a, b = "floor_0p010_damping_1em3_gain_0p5_targeting_on", "floor_0p010_damping_1em3_gain_0p7_targeting_on"
    assert short_name(a) == short_name(b)
    got = short_names([b, a])
    assert got == {a: "floor_0p01\u2026ain_0p5_targeting_on", b: "floor_0p01\u2026ain_0p7_targeting_on"}
    # past the ends short_name keeps: the start, the stretch from just before they differ, the end
    c, d = "p" * 30 + "1" + "q" * 40, "p" * 30 + "2" + "q" * 40
    assert short_name(c) == short_name(d)
    assert short_names([c, d]) == {c: "p" * 10 + ELLIPSIS + "ppp1" + "q" * 10 + ELLIPSIS + "q" * 6,
                                   d: "p" * 10 + ELLIPSIS + "ppp2" + "q" * 10 + ELLIPSIS + "q" * 6}


def test_names_alike_in_every_stretch_shown_are_numbered() -> None:
    """Three names first differing at one place (X / Y) and two of them again where no stretch
    shown reaches (B / C): those two are numbered in sorted order."""
    a, b, c = ("s" * 30 + x + "m" * 20 + y + "e" * 10 for x, y in (("X", "B"), ("X", "C"), ("Y", "B")))
    assert short_name(a) == short_name(b) == short_name(c)
    got = short_names([c, b, a])
    assert len(set(got.values())) == 3 and got[b] == got[a][:-2] + "#2" and "Y" in got[c], got
    assert all(len(f) <= 32 for f in got.values())


def test_random_sweeps_never_shorten_alike_and_stay_in_their_bound() -> None:
    rng = random.Random(7)
    for _ in range(300):
        limit = rng.choice([12, 20, 28, 32])
        stem = "".join(rng.choice("ab_01") for _ in range(rng.randint(20, 60)))
        names = {stem[: rng.randint(0, len(stem))] + "".join(rng.choice("ab_01") for _ in range(rng.randint(0, 8)))
                 + stem[rng.randint(0, len(stem)):] for _ in range(rng.randint(2, 12))}
        got = short_names(names, limit)
        assert len(set(got.values())) == len(names), names
        assert all(len(f) <= limit for f in got.values())
        assert all(got[n] == n for n in names if len(n) <= limit)


def test_the_reports_names_and_the_figures_legends_tell_a_sweeps_variants_apart() -> None:
    from analysis.plots.overlay import LEGEND_NAME
    from analysis.report.latex import Names

    a, b = "floor_0p010_damping_1em3_gain_0p5_targeting_on", "floor_0p010_damping_1em3_gain_0p7_targeting_on"
    names = Names(["incumbent", a, b], ["claim"])
    assert names(a) != names(b) and names("incumbent") == "incumbent"
    assert {x["short"] for x in names.listing()} == {names(a), names(b)}
    legend = short_names(["incumbent", a, b], LEGEND_NAME)
    assert legend[a] != legend[b] and all(len(f) <= LEGEND_NAME for f in legend.values())
