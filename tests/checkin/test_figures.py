"""Overlay figures: one band per variant whatever its runs, stable colours, an incumbent that
stands out beneath the others, log axes, labels from the template, deterministic bytes."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import numpy as np

from analysis.plots import overlay as F
from analysis.plots.envelope import envelope


def _request(yscale: str = "log", seeds: int = 1, mode: str = "band") -> F.FigureRequest:
    t = np.linspace(0, 10, 500)
    series = tuple(
        F.Series(v, f"{v}_s{k}", envelope(t, np.exp(-t * (i + 1) / 5) * (1 + 0.1 * k) + 1e-4))
        for i, v in enumerate(["incumbent", "low_onset", "wide"]) for k in range(seeds)
    )
    return F.FigureRequest(name="s_min_G", kind="overlay", title="Singularity witness s_min(Gamma)",
                           ylabel="s_min [-]", yscale=yscale, series=series, shade=((2.0, 8.0),),
                           shade_label="operational window", hlines=((0.05, "floor"),), xlabel="mission time [s]",
                           seeds=mode)


def test_styles_are_stable_and_incumbent_stands_out_beneath_the_others() -> None:
    a = F.assign_styles(["wide", "incumbent", "low_onset", "low_onset_off"], "incumbent", {"low_onset_off": "off"})
    b = F.assign_styles(["low_onset_off", "low_onset", "incumbent", "wide"], "incumbent", {"low_onset_off": "off"})
    assert a == b
    assert a["incumbent"].colour == F.INCUMBENT_COLOUR
    assert a["incumbent"].linewidth > max(s.linewidth for k, s in a.items() if k != "incumbent")
    assert a["incumbent"].zorder < min(s.zorder for k, s in a.items() if k != "incumbent")  # never hides them
    assert a["low_onset_off"].linestyle == "--"
    others = [s.colour for k, s in a.items() if k != "incumbent"]
    assert len(set(others)) == len(others)  # distinct colours


def _data_lines(fig):
    return [ln for ln in fig.axes[0].get_lines() if len(ln.get_xdata()) > 2]


def test_overlay_has_one_line_per_variant_and_the_templates_labels() -> None:
    req = _request("log")
    styles = F.assign_styles([s.variant for s in req.series], "incumbent")
    fig = F.FIGURE_KINDS["overlay"](req, styles)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    lines = _data_lines(fig)
    assert len(lines) == 3
    inc = [ln for ln in lines if matplotlib.colors.to_hex(ln.get_color()) == F.INCUMBENT_COLOUR]
    assert len(inc) == 1
    assert ax.get_xlabel() == "mission time [s]" and ax.get_ylabel() == "s_min [-]"
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend[:3] == ["incumbent", "low_onset", "wide"] and "operational window" in legend and "floor" in legend
    matplotlib.pyplot.close(fig)


def test_seeds_are_one_median_line_and_band_or_a_line_each_on_request() -> None:
    req = _request("linear", seeds=4)
    styles = F.assign_styles(["incumbent", "low_onset", "wide"], "incumbent")
    fig = F.FIGURE_KINDS["overlay"](req, styles)
    lines = _data_lines(fig)
    assert len(lines) == 3  # one per variant, not per run
    low = next(ln for ln in lines if matplotlib.colors.to_hex(ln.get_color()) == styles["low_onset"].colour.lower())
    t = np.linspace(0, 10, 500)
    runs = np.vstack([np.exp(-t * 2 / 5) * (1 + 0.1 * k) + 1e-4 for k in range(4)])
    x = np.asarray(low.get_xdata())
    np.testing.assert_allclose(low.get_ydata(), np.median(np.vstack([np.interp(x, t, r) for r in runs]), axis=0),
                               rtol=1e-9)
    assert len(fig.axes[0].collections) >= 3  # a band per variant (its runs differ)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    # every variant has 4 runs: the legend's title says it once, each entry is the variant's name
    assert fig.legends[0].get_title().get_text() == "4 runs a variant"
    assert legend[:3] == ["incumbent", "low_onset", "wide"]
    matplotlib.pyplot.close(fig)
    uneven = F.FigureRequest(**{**req.__dict__, "series": tuple(s for s in req.series if s.run != "wide_s3")})
    fig = F.FIGURE_KINDS["overlay"](uneven, styles)  # one run of 'wide' missing: each entry says its own count
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend[:3] == ["incumbent (4 runs)", "low_onset (4 runs)", "wide (3 runs)"]
    assert fig.legends[0].get_title().get_text() == ""
    matplotlib.pyplot.close(fig)
    fig = F.FIGURE_KINDS["overlay"](_request("linear", seeds=4, mode="lines"), styles)
    assert len(_data_lines(fig)) == 12  # a thin line per run, on request
    matplotlib.pyplot.close(fig)


def test_a_zoom_shows_only_its_window_scaled_to_what_it_shows() -> None:
    req = _request("linear")
    styles = F.assign_styles(["incumbent", "low_onset", "wide"], "incumbent")
    from dataclasses import replace

    fig = F.FIGURE_KINDS["overlay"](replace(req, xlim=(6.0, 9.0)), styles)
    ax = fig.axes[0]
    assert ax.get_xlim() == (6.0, 9.0)
    lo, hi = ax.get_ylim()
    t = np.linspace(0, 10, 500)
    inside = (t >= 6) & (t <= 9)
    seen = np.concatenate([np.exp(-t[inside] * (i + 1) / 5) + 1e-4 for i in range(3)])
    assert lo <= seen.min() and hi >= seen.max() and hi < 0.5  # not the whole range's 1.0
    matplotlib.pyplot.close(fig)


def test_render_writes_png_and_pdf_deterministically(tmp_path) -> None:
    req = _request("linear")
    styles = F.assign_styles([s.variant for s in req.series], "incumbent")
    png, pdf = F.render(req, styles, tmp_path / "a")
    png2, pdf2 = F.render(req, styles, tmp_path / "b")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert pdf.read_bytes()[:5] == b"%PDF-"
    assert png.read_bytes() == png2.read_bytes()
    assert pdf.read_bytes() == pdf2.read_bytes()


def test_a_log_axis_of_under_two_decades_keeps_its_label_inside_the_figure() -> None:
    """Between 0.02 and 0.11 matplotlib labels the minor ticks; as 6 x 10^-2 they were wide
    enough to push the y label past the figure's fixed left margin (cut off in the PDF). They
    read 0.06 now, decades keep 10^k, and every text lies inside the figure."""
    t = np.linspace(0, 6, 300)
    series = tuple(F.Series(v, v, envelope(t, 0.065 + 0.04 * np.cos(t + i) * (1 + 0.05 * i))) for i, v in
                   enumerate(["incumbent", "low_onset"]))
    for compact in (False, True):
        req = F.FigureRequest(name="s_min_J", kind="overlay", title="" if compact else "s_min(J_oplus)",
                              ylabel="s_min(J_oplus) [-]", yscale="log", series=series, hlines=((0.025, "floor"),),
                              compact=compact)
        fig = F.FIGURE_KINDS["overlay"](req, F.assign_styles(["incumbent", "low_onset"], "incumbent"))
        fig.canvas.draw()  # the texts' places are known once drawn
        renderer = fig.canvas.get_renderer()
        minor = [x.get_text() for x in fig.axes[0].get_yticklabels(minor=True) if x.get_text()]
        assert "0.06" in minor and all("times" not in x for x in minor), minor
        width, height = fig.get_size_inches()
        drawn = fig.get_tightbbox(renderer)  # inches: every text drawn (ticks outside the view are not)
        assert drawn.x0 >= -0.01 and drawn.y0 >= -0.01 and drawn.x1 <= width + 0.01 and drawn.y1 <= height + 0.01, \
            (compact, drawn, width, height)
        label = fig.axes[0].yaxis.label.get_window_extent(renderer)
        assert label.x0 >= 0, (compact, label)
        F.pyplot().close(fig)


def test_the_first_pages_copy_gives_the_plot_the_height_with_its_legend_beside_it() -> None:
    """At the demo's nine variants and five runs each, the legend below a short plot was taller
    than the plot (two columns of six rows under 1.5 in); beside it, the plot spans the figure's
    height and the figure is lower, so page 1 holds it under the headline table."""
    t = np.linspace(0, 60, 600)
    names = ["incumbent", "floor_0p010", "floor_0p030", "floor_0p035", "floor_0p070", "incumbent_off", "low_onset",
             "low_onset_damping_1em3", "low_onset_off"]
    series = tuple(F.Series(v, f"{v}_s{k}", envelope(t, np.exp(-t * (i + 1) / 50) * (1 + 0.01 * k) + 1e-4))
                   for i, v in enumerate(names) for k in range(5))
    req = F.FigureRequest(name="s_min_J-page1", kind="overlay", title="", ylabel="s_min(J_oplus) [-]", yscale="log",
                          series=series, shade=((12.0, 48.0),), shade_label="operational window",
                          hlines=((0.025, "safety floor 0.025"),), compact=True)
    fig = F.FIGURE_KINDS["overlay"](req, F.assign_styles(names, "incumbent", {"incumbent_off", "low_onset_off"}))
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    width, height = fig.get_size_inches()
    axes = fig.axes[0].get_window_extent(renderer)
    legend = fig.legends[0].get_window_extent(renderer)
    assert legend.x0 >= axes.x1  # beside the plot, not under it
    assert axes.height / fig.dpi >= 0.7 * height  # the plot gets the figure's height
    assert height <= 2.4 and width == F.WIDTH_IN
    assert legend.y0 >= 0 and legend.y1 <= height * fig.dpi and legend.x1 <= width * fig.dpi  # inside the figure
    labels = [x.get_text() for x in fig.legends[0].get_texts()]
    assert labels[:2] == ["incumbent", "floor_0p010"] and fig.legends[0].get_title().get_text() == "5 runs a variant"
    F.pyplot().close(fig)


def test_a_sweeps_long_names_that_shorten_alike_are_told_apart_in_the_legend() -> None:
    """Two variants differing in the middle of their names each shortened to the same legend
    entry (``floor_0p010_damping_1em…eting_on`` twice): two lines the reader could not tell apart."""
    a, b = "floor_0p010_damping_1em3_gain_0p5_targeting_on", "floor_0p010_damping_1em3_gain_0p7_targeting_on"
    t = np.linspace(0, 10, 50)
    series = tuple(F.Series(v, f"{v}_s0", envelope(t, np.exp(-t * (i + 1) / 5) + 1e-4))
                   for i, v in enumerate(["incumbent", a, b]))
    req = F.FigureRequest(**{**_request().__dict__, "series": series})
    fig = F.FIGURE_KINDS["overlay"](req, F.assign_styles(["incumbent", a, b], "incumbent"))
    legend = [t.get_text() for t in fig.legends[0].get_texts()][:3]
    assert F.short_name(a, F.LEGEND_NAME) == F.short_name(b, F.LEGEND_NAME)
    assert legend[0] == "incumbent" and len(set(legend)) == 3 and "0p5" in legend[1] and "0p7" in legend[2], legend
    matplotlib.pyplot.close(fig)
