"""A run is compared with the paper's experiment only when it is that experiment (issue 23, item 3).

Its system, its parameter set and no override of what the experiment fixes (a seed is free); otherwise the
terminal and the figure name the nearest experiment and what differs, and show none of the paper's values.
"""
from pathlib import Path

import pytest

from cosim_build import builder as build
from cosim_cli import main as cli
from cosim_cli.comparison import run_name
from cosim_experiments import cases, paper, plots


@pytest.mark.parametrize("system, parameter_set, overrides, fixed, figure, differences", [
    ("TetheredPointing", "fine_pointing", {}, {}, "Fig. 9", []),
    ("TetheredPointing", "fine_pointing", {"sensor.seed": 3}, {"sensor.seed": 1}, "Fig. 9", []),  # a seed is free
    ("TetheredPointing", "fine_pointing", {"controller.noise_ratio": 0.5}, {"controller.noise_ratio": 0.5}, "Fig. 9",
     []),  # the set's own value
    ("TetheredPointing", "fine_pointing", {"vehicle.cm_offset": 1.0}, {"vehicle.cm_offset": 0.0006}, "Fig. 9",
     ["vehicle.cm_offset = 1.0 (the parameter set gives 0.0006)"]),
    ("TetheredPointing", "fine_pointing", {"controller.weight_rate": 2.0}, {}, "Fig. 9",
     ["controller.weight_rate = 2.0 (the parameter set gives the FMU's start value)"]),
    ("TetheredPointing", "no_cm_estimation", {}, {}, "Fig. 10", []),
    ("TetheredPointing", "no_cm_estimation", {"controller.estimate_cm": True}, {"controller.estimate_cm": False},
     "Fig. 10", ["controller.estimate_cm = true (the parameter set gives false)"]),
    ("TetheredPointing", "lag_model_table", {}, {}, "Fig. 9",
     ["the parameter set is lag_model_table, the experiment's fine_pointing"]),
    ("KiteOrbit", "local_vertical", {}, {}, "Fig. 9",
     ["the system is kite_orbit, the experiment's tethered_pointing",
      "the parameter set is local_vertical, the experiment's fine_pointing"]),
    ("KiteOrbit", "no_cm_estimation", {}, {}, "Fig. 10",
     ["the system is kite_orbit, the experiment's tethered_pointing"]),
    # every digit: a value one ulp from the set's is a difference, and reads as one
    ("TetheredPointing", "fine_pointing", {"vehicle.cm_offset": 0.0006000000000000001}, {"vehicle.cm_offset": 0.0006},
     "Fig. 9", ["vehicle.cm_offset = 0.0006000000000000001 (the parameter set gives 0.0006)"]),
])
def test_a_run_is_the_experiment_only_with_its_system_its_set_and_no_override_of_it(
        system, parameter_set, overrides, fixed, figure, differences):
    match = cases.match(system, parameter_set, overrides, fixed, name="kite_orbit" if system == "KiteOrbit" else None)
    assert match.experiment.figure == figure
    assert list(match.differences) == differences and match.exact == (not differences)


def test_results_are_named_after_the_system_and_the_parameter_set():
    assert run_name("ssp/tethered_pointing.ssp", "fine_pointing") == "tethered_pointing-fine_pointing"
    assert run_name("kite_orbit.ssp", "inertial") == "kite_orbit-inertial"


def _run(capsys, *arguments):
    assert cli.main(["run", *map(str, arguments)]) == 0
    return capsys.readouterr().out


def test_the_kite_system_is_not_compared_with_fig_9_and_says_what_differs(ssp_path, tmp_path, capsys):
    printed = _run(capsys, build.kite_ssp_path(ssp_path), "--stop-time", "1", "--no-plot", "--out", tmp_path)
    assert "against the paper" not in printed and "quantity" not in printed
    assert ("kite_orbit-local_vertical: not an experiment of the paper, so not compared with one; the nearest is "
            "Fig. 9") in printed
    assert "  - the system is kite_orbit, the experiment's tethered_pointing\n" in printed
    assert (tmp_path / "kite_orbit-local_vertical.csv").is_file()


def test_an_override_of_what_the_experiment_fixes_ends_the_comparison(ssp_path, tmp_path, capsys):
    printed = _run(capsys, ssp_path, "--stop-time", "1", "--no-plot", "--out", tmp_path,
                   "--set", "vehicle.cm_offset=1", "--set", "sensor.seed=3")
    assert "against the paper" not in printed and "ratio" not in printed
    assert "  - vehicle.cm_offset = 1.0 (the parameter set gives 0.0006)\n" in printed
    assert "sensor.seed" not in printed  # a seed does not change the experiment
    printed = _run(capsys, ssp_path, "--stop-time", "1", "--no-plot", "--out", tmp_path, "--set", "sensor.seed=3")
    assert "tethered_pointing-fine_pointing against the paper's Fig. 9 (fine pointing from 80 arcsec)" in printed


def test_the_step_and_the_algorithm_are_part_of_the_experiment(ssp_path, tmp_path, capsys):
    # the paper's runs are the system's default communication step and Gauss-Seidel, as vehicle.max_step is the set's
    match = cases.match("TetheredPointing", "fine_pointing", {}, {}, step_size=0.1, default_step=0.05)
    assert match.differences == ("the communication step is 0.1 s, the system's default 0.05 s",)
    assert cases.match("TetheredPointing", "fine_pointing", {}, {}, step_size=0.05, default_step=0.05).exact
    match = cases.match("TetheredPointing", "fine_pointing", {}, {}, algorithm="jacobi")
    assert match.differences == ("the algorithm is jacobi, the experiment's gauss-seidel",)
    printed = _run(capsys, ssp_path, "--stop-time", "1", "--no-plot", "--out", tmp_path, "--step", "0.1",
                   "--algorithm", "jacobi")
    assert "against the paper" not in printed and "ratio" not in printed
    assert "  - the algorithm is jacobi, the experiment's gauss-seidel\n" in printed
    assert "  - the communication step is 0.1 s, the system's default 0.05 s\n" in printed


def test_no_cm_estimation_is_compared_with_fig_10_alone(ssp_path, tmp_path, capsys):
    printed = _run(capsys, ssp_path, "--params", "no_cm_estimation", "--no-plot", "--out", tmp_path)
    assert "tethered_pointing-no_cm_estimation against the paper's Fig. 10" in printed and "Fig. 9" not in printed
    assert "-2.05" in printed and "q_bar mean 200-500 s" in printed and "left out" not in printed
    assert (tmp_path / "tethered_pointing-no_cm_estimation.csv").is_file()


def _drawn(monkeypatch):
    """The figures plots saves, kept open: each as its lines' (y values, style, label) of every axis."""
    saved = []

    def keep(figure, path):
        saved.append([[(tuple(line.get_ydata()), line.get_color(), line.get_linestyle(), line.get_label())
                       for line in axis.get_lines()] for axis in figure.axes])
        return path
    monkeypatch.setattr(plots, "_save", keep)
    return saved


def _paper_lines(axes):
    return [line for lines in axes for line in lines if line[1] == plots.PAPER["color"]]


@pytest.mark.slow
def test_a_figure_draws_the_papers_values_only_for_its_experiment(ssp_path, tmp_path, capsys, monkeypatch):
    saved = _drawn(monkeypatch)
    _run(capsys, ssp_path, "--stop-time", "250", "--out", tmp_path / "fig9")
    _run(capsys, build.kite_ssp_path(ssp_path), "--params", "inertial", "--stop-time", "250", "--out", tmp_path / "i")
    _run(capsys, ssp_path, "--stop-time", "250", "--set", "vehicle.cm_offset=1e-3", "--out", tmp_path / "cm")
    _run(capsys, ssp_path, "--params", "no_cm_estimation", "--stop-time", "250", "--out", tmp_path / "fig10")
    fig9, inertial, offset, fig10 = saved
    assert any(line[0] == (paper.FINE_POINTING["qbar_rms_20_500"],) * 2 for line in _paper_lines(fig9))
    assert _paper_lines(inertial) == [] and _paper_lines(offset) == []
    # Fig. 10's own values, and no line of Fig. 9 (its rms, its steady attach point)
    levels = {line[0][0] for line in _paper_lines(fig10)}
    assert paper.NO_CM_ESTIMATION["qbar_mean"] in levels and paper.NO_CM_ESTIMATION["m_rms"] in levels
    assert not levels & {paper.FINE_POINTING["qbar_rms_20_500"], paper.FINE_POINTING["attach_point_steady"]}
    # the simulation's band is centred on its biased mean (about -3.3 arcsec), not on 0
    (mean,) = [line[0][0] for line in fig10[1] if line[3].startswith("simulation: mean")]
    assert mean == pytest.approx(-3.26, abs=0.2)


def _biased_run(m_bias):
    """500 s at 0.05 s whose m(n) sits at ``m_bias`` arcsec with 1 arcsec of noise and q_bar at minus it."""
    import numpy as np

    time = np.arange(10001) * 0.05
    noise = np.random.default_rng(1).normal(0.0, 1.0, len(time))
    columns = {"time": time, "controller.attitude_prior": -(m_bias + 0.5 * noise) * plots.ARCSEC,
               "controller.innovation": (m_bias + noise) * plots.ARCSEC, "vehicle.attitude": 0.0 * time,
               "table.position": -0.4e-3 + 0.0 * time, "controller.command": 0.0 * time,
               "controller.cm_estimate": 0.0 * time}
    data = np.zeros(len(time), dtype=[(name, float) for name in columns])
    for name, values in columns.items():
        data[name] = values
    return data


def _panel(monkeypatch, data, reference, letter):
    import matplotlib.pyplot as plt

    kept = []
    monkeypatch.setattr(plots, "_save", lambda figure, path: kept.append(figure))
    plots.fine_pointing_figure(data, "unused.png", reference=reference)
    (axis,) = [axis for axis in kept[0].axes if axis.get_title().startswith(f"{letter})")]
    lines = {line.get_label(): line for line in axis.get_lines()}
    levels = sorted({float(line.get_ydata()[0]) for line in axis.get_lines()[1:]})
    ylabel = axis.get_ylabel()
    plt.close(kept[0])
    return lines, levels, ylabel


def test_fig_10s_panels_draw_the_paper_and_the_run_as_one_statistic_named_in_the_axis_label(monkeypatch):
    # panel e drew the paper's m as ±rms about 0 and the run's as mean ± sd about its bias, with nothing saying so
    import numpy as np

    data = _biased_run(3.26)
    samples = plots.controller_samples(data, 0.5)
    late = (samples.time >= 200.0) & (samples.time <= 500.0)
    m = samples.innovation[late] / plots.ARCSEC
    lines, levels, ylabel = _panel(monkeypatch, data, "Fig. 10", "e")
    assert ylabel == "m(n) [arcsec]; lines: ±rms"
    run, printed = float(np.sqrt(np.mean(m ** 2))), paper.NO_CM_ESTIMATION["m_rms"]
    assert levels == pytest.approx([-run, -printed, printed, run])  # both centred on 0, the rms the paper prints
    assert f"paper: ±{printed:g} rms, 200-500 s" in lines and f"simulation: ±{run:.2f} rms (this run)" in lines
    # q_bar: the paper prints its mean and rms; both drawn as mean ± sd, the paper's sd sqrt(rms² - mean²)
    lines, levels, ylabel = _panel(monkeypatch, data, "Fig. 10", "b")
    assert ylabel == "q_bar(n) [arcsec]; lines: mean, ±1 sd"
    mean, level = paper.NO_CM_ESTIMATION["qbar_mean"], paper.NO_CM_ESTIMATION["qbar_rms"]
    deviation = np.sqrt(level ** 2 - mean ** 2)
    q = samples.attitude_prior[late] / plots.ARCSEC
    assert levels == pytest.approx(sorted([mean - deviation, mean, mean + deviation,
                                           q.mean() - q.std(), q.mean(), q.mean() + q.std()]))
    # Fig. 9 prints rms alone for both; a run that is no experiment gets its mean ± sd, and no paper line
    started = (Path(__file__).resolve().parent.parent / "docs" / "getting-started.rst").read_text(encoding="utf-8")
    assert "the six panels of Fig. 9 (q̄ at the start and\n  in the steady state, the attach point likewise, m(n) " \
           "and the PSD of q̄)" in started
    assert {_panel(monkeypatch, data, "Fig. 9", letter)[2].split(" [")[0] for letter in "abcdef"} == {
        "q_bar(n)", "attach point", "m(n)", "PSD of q_bar"}  # six panels: q_bar twice, the attach point twice, m, PSD
    assert _panel(monkeypatch, data, "Fig. 9", "b")[2] == "q_bar(n) [arcsec]; lines: ±rms"
    lines, levels, ylabel = _panel(monkeypatch, data, None, "e")
    assert ylabel == "m(n) [arcsec]; lines: mean, ±1 sd" and not any(label.startswith("paper") for label in lines)
    assert levels == pytest.approx([m.mean() - m.std(), m.mean(), m.mean() + m.std()])
