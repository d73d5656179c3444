"""Plot conventions: every shipped scenario's figure reads at a glance (issue 19, item 2).

Tier 1 checks the pure rules of ``twodof.plotting.style``; tier 4 draws the figure of every
file in ``scenarios/`` (runs shared with ``test_scenarios`` through ``scenario_run``) and
checks what a reader needs: a unit on every axis, legends outside the data, a title that
fits, diverged runs clipped and marked.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from twodof.plotting.style import coinciding, convert, families

ROOT = Path(__file__).resolve().parent.parent
SCENARIO_FILES = sorted((ROOT / "scenarios").glob("*.toml"))
UNIT = re.compile(r"\[[^\]]+\]\s*$")


# -- tier 1: the rules ------------------------------------------------------------------------


def test_families_give_a_variant_only_when_it_repeats_beside_its_base() -> None:
    cases = ["cnf", "linear", "pd", "pd_retuned", "cnf_1khz", "linear_1khz", "pd_1khz",
             "pd_retuned_1khz"]
    split = families(cases)
    assert split["cnf_1khz"] == ("cnf", "1khz")
    assert split["pd_retuned_1khz"] == ("pd_retuned", "1khz")
    # "retuned" ends one name only: pd_retuned is a controller of its own, not a variant
    assert split["pd_retuned"] == ("pd_retuned", None)
    assert split["cnf"] == ("cnf", None)
    assert families(["psi_10", "psi_32"]) == {"psi_10": ("psi_10", None),
                                              "psi_32": ("psi_32", None)}


def test_display_units_convert_only_from_their_own_unit() -> None:
    unit, factor = convert("rad/s", "rpm")
    assert unit == "rpm" and factor == pytest.approx(60 / (2 * math.pi), rel=1e-15)
    assert convert("rad", None) == ("rad", 1.0)
    assert convert(None, "m") == ("m", 1.0)  # the scenario names an undeclared unit
    with pytest.raises(ValueError, match="converts from 'rad/s', the signal is in 'V'"):
        convert("V", "rpm")
    with pytest.raises(ValueError, match="unknown display unit 'furlong'"):
        convert("m", "furlong")


def test_coinciding_groups_curves_within_the_fraction_of_the_range() -> None:
    t = np.linspace(0, 1, 101)
    curves = {"a": np.sin(t), "b": np.sin(t) + 1e-4, "c": np.cos(t), "d": np.sin(t)[:50]}
    # range of all curves ≈ 1: b is 1e-4 from a (< 5e-3), c is far, d is shorter
    assert coinciding(curves) == [["a", "b"]]
    assert coinciding({"a": t, "b": t + 0.01}) == []


@pytest.mark.fmu
def test_fig14_names_sdof_hidden_under_reference_feedforward(scenario_run) -> None:
    result, _ = scenario_run("belt_fig14")
    fig = result.plot()
    caption = fig._supxlabel.get_text()  # type: ignore[attr-defined]
    # after the load step the two differ by at most one encoder count: one curve hides
    # the other in the 4.9–5.6 s window, and the caption says so for speed and current
    assert "plant.omega: sdof = reference_feedforward" in caption
    assert "plant.i_applied: sdof = reference_feedforward" in caption


# -- tier 4: every shipped figure ---------------------------------------------------------------


@pytest.mark.fmu
@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.stem)
def test_every_shipped_plot_has_units_outside_legends_and_a_title_that_fits(
        path: Path, scenario_run) -> None:
    result, _ = scenario_run(path.stem)
    if not any(c.metrics is not None for c in result.cases):
        pytest.skip(f"{path.stem} has no [metrics]: it draws no time-response figure")
    fig = result.plot()
    canvas = FigureCanvasAgg(fig)  # pyplot has released the figure: give it a canvas
    canvas.draw()
    renderer = canvas.get_renderer()
    axes = [a for a in fig.axes if a.get_visible()]
    for ax in axes:
        label = ax.get_ylabel()
        assert UNIT.search(label), f"{path.stem}: y axis {label!r} names no unit"
        legend = ax.get_legend()
        if legend is not None:  # outside the data: left edge right of the axes
            assert legend.get_window_extent(renderer).x0 >= \
                ax.get_window_extent(renderer).x1 - 1, f"{path.stem}: legend covers data"
    assert axes[-1].get_xlabel() == "time [s]"
    title = fig.get_suptitle()
    assert title
    box = fig._suptitle.get_window_extent(renderer)  # type: ignore[attr-defined]
    width = fig.get_figwidth() * fig.dpi
    assert box.x0 >= 0 and box.x1 <= width + 1, f"{path.stem}: title cut off"
    diverged = [c.name for c in result.cases
                if result.metric_values.get(f"{c.name}.status") == "diverged"]
    if diverged:  # the others set the scale: the diverged effort leaves the effort panel
        effort = next(c.metrics.effort for c in result.cases if c.metrics is not None)
        label = result.signal_quantities[effort].label()
        (panel,) = [a for a in axes if a.get_ylabel() == label]
        worst = max(result.frames[c][effort].abs().max() for c in diverged)
        assert worst > max(abs(v) for v in panel.get_ylim())
        texts = [t.get_text() for t in axes[0].get_legend().get_texts()]
        assert all(any(t.startswith(f"{c} (diverged at") for t in texts) for c in diverged)


@pytest.mark.fmu
def test_the_printed_settling_times_are_marked_beside_ours(scenario_run) -> None:
    result, _ = scenario_run("qube_table2")
    fig = result.plot()
    ax = fig.axes[0]
    hollow = [ln for ln in ax.get_lines() if ln.get_marker() == "v"
              and ln.get_markerfacecolor() == "none" and len(ln.get_xdata())]
    filled = [ln for ln in ax.get_lines() if ln.get_marker() == "v"
              and ln.get_markerfacecolor() != "none" and len(ln.get_xdata())]
    m = result.metric_values
    cases = [c.name for c in result.cases]
    # one ▽ per case at its printed T_s, one ▼ at ours (the step is at t = 0)
    assert sorted(float(ln.get_xdata()[0]) for ln in hollow) == pytest.approx(
        sorted(m[f"{c}.settling_time.paper"] for c in cases))
    assert sorted(float(ln.get_xdata()[0]) for ln in filled) == pytest.approx(
        sorted(m[f"{c}.settling_time"] for c in cases))
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "settling time printed in the paper" in labels


def test_the_design_figures_have_units_and_the_papers_values_drawn() -> None:
    from twodof.studies.belt.design_figures import OMEGA_R_PRINTED, belt_design_figures

    figures = dict(belt_design_figures())
    assert len(figures) == 5
    for caption, fig in figures.items():
        for ax in fig.axes:
            assert UNIT.search(ax.get_ylabel()), (caption, ax.get_ylabel())
            assert UNIT.search(ax.get_xlabel()), (caption, ax.get_xlabel())
    fig8 = next(f for c, f in figures.items() if c.startswith("Fig. 8"))
    labels = [t.get_text() for t in fig8.axes[0].get_legend().get_texts()]
    assert f"ω_R = {OMEGA_R_PRINTED} rad/s (paper)" in labels  # the printed value drawn


def test_omega_psi_sweep_rises_from_reference_feedforward_to_double_loop() -> None:
    from twodof.studies.belt.hinf_design import design_belt
    from twodof.studies.belt.loop_analysis import belt_metrics, robust_stability_vs_omega_psi

    design = design_belt()
    m = belt_metrics(design)
    values = robust_stability_vs_omega_psi(design, [1e-3, 10.0, 32.0, 100.0, 300.0, 1e5])
    # Fig. 15's "degradation in robust stability": monotone in ω_ψ between the limits
    # (measured 0.240, 0.324, 0.459, 0.688, 0.841, 0.896; Ω_K 0.240, Ω_CK 0.895)
    assert np.all(np.diff(values) > 0)
    assert values[0] == pytest.approx(m["hinf_Wu_Omega_K"], rel=1e-3)
    assert values[2] == pytest.approx(m["hinf_Wu_Omega_DS"], rel=1e-9)  # ω_ψ = 32
    assert values[-1] == pytest.approx(m["hinf_Wu_Omega_CK"], rel=5e-3)
    assert values[-1] < 1.0  # every breakpoint is robustly stable


@pytest.mark.fmu
def test_plot_units_that_do_not_convert_are_refused_before_the_run(fmu_dir: Path,
                                                                   tmp_path: Path) -> None:
    from twodof.errors import ConfigError
    from twodof.scenario.loading import load_scenario
    from twodof.scenario.resolve import resolve_scenario
    from twodof.scenario.runner import check_scenario

    text = (ROOT / "scenarios" / "qube_pd_step.toml").read_text()
    for units, message in (('{ "plant.theta" = "rpm" }',
                            "plot.units.plant.theta = 'rpm': display unit 'rpm' converts "
                            "from 'rad/s', the signal is in 'rad'"),
                           ('{ "plant.nothing" = "deg" }', "plot.units = 'plant.nothing': "
                            "not a recorded signal")):
        path = tmp_path / "units.toml"
        path.write_text(text.replace("[simulation]", f"plot = {{ units = {units} }}\n\n"
                                                     "[simulation]", 1))
        with pytest.raises(ConfigError) as caught:
            check_scenario(resolve_scenario(load_scenario(path, fmu_dir)))
        assert message in str(caught.value)


@pytest.mark.parametrize(("plot", "message"), [
    ("{ error_band = 0.002 }", "plot.error_band = 0.002: draws on the tracking-error panel: "
                               "set plot.error = true too"),
    ("{ error = true, error_band = 2.0 }", "plot.error_band = 2.0: must be a fraction of the "
                                           "final reference between 0 and 1"),
    ("{ error = true, error_band = nan }", "plot.error_band = nan: must be a number"),
])
def test_a_printed_error_band_needs_the_error_panel_and_a_fraction(
        tmp_path: Path, plot: str, message: str) -> None:
    from twodof.errors import ConfigError
    from twodof.scenario.loading import load_scenario

    text = (ROOT / "scenarios" / "qube_pd_step.toml").read_text()
    path = tmp_path / "band.toml"
    path.write_text(text.replace("[simulation]", f"plot = {plot}\n\n[simulation]", 1))
    with pytest.raises(ConfigError) as caught:
        load_scenario(path, tmp_path)
    assert message in str(caught.value)


@pytest.mark.fmu
def test_fig12_draws_the_papers_0_2_percent_band_on_the_error_panel(scenario_run) -> None:
    result, _ = scenario_run("belt_fig12")
    fig = result.plot()
    (panel,) = [a for a in fig.axes if a.get_ylabel().startswith("tracking error")]
    texts = [t.get_text() for t in panel.get_legend().get_texts()]
    assert texts == ["±0.2 % of the final reference (paper)"]
    (band,) = panel.patches
    low, high = band.get_extents().transformed(panel.transData.inverted()).intervaly
    # ±0.2 % of 1000 rpm, drawn in rpm as the panel is
    assert (low, high) == pytest.approx((-2.0, 2.0), rel=1e-6)
