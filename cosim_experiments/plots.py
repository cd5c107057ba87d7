"""The report's figures: each beside the paper's values where it prints them, legends off the data."""
from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Optional

import matplotlib

matplotlib.use("Agg")  # files only: no display on build machines
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cosim_metrics.pointing import ARCSEC, attitude_psd, controller_samples, rms  # noqa: E402

from matplotlib.ticker import NullFormatter, ScalarFormatter  # noqa: E402

from . import paper  # noqa: E402
from .design_loop import pair_response  # noqa: E402
from .findings import TITLES  # noqa: E402

__all__ = ['fine_pointing_figure', 'run_figure', 'sweep_figure', 'history_figure', 'misalignment_figure', 'stepper_figure',
           'root_locus_figure', 'verification_figure']

PAPER = dict(color="black", ls="--", lw=1.2)  # the paper's values, on every figure
SIMULATED = dict(color="tab:red", ls="-.", lw=1.4)  # the campaign's statistic, where a figure shows one seed
_DATA = dict(lw=0.6, alpha=0.7)  # a seed's time history under reference lines
_STEADY = 20.0  # s: the start of the paper's Fig. 9 windows, where the zoomed panels begin
_LATE, _END = 200.0, 500.0  # s: the paper's window of m (Figs. 9 and 10) and of Fig. 10's q_bar
#: What the horizontal lines of a panel are, in its axis label: the paper's and the simulation's the same statistic
_RMS, _MEAN_SD = "lines: ±rms", "lines: mean, ±1 sd"


class _OwnRms:
    """A run's own rms where no statistic over seeds is given (``tethered-pointing run``)."""

    def __init__(self, mean: float):
        self.mean, self.count = mean, 1


def _seeds(statistic) -> str:
    return "this run" if statistic.count == 1 else f"{statistic.count} seeds"


def _finding(key: str) -> str:
    return f"F{list(TITLES).index(key) + 1}"


def _plain_log_ticks(axis, name: str):
    """Label a log axis with plain numbers at 1-2-5 steps inside its range (no crowded 10^x minor labels)."""
    low, high = axis.get_xlim() if name == "x" else axis.get_ylim()
    ticks = [m * 10.0 ** e for e in range(-3, 4) for m in (1, 2, 5) if low <= m * 10.0 ** e <= high]
    target = axis.xaxis if name == "x" else axis.yaxis
    target.set_major_formatter(ScalarFormatter())
    target.set_minor_formatter(NullFormatter())
    (axis.set_xticks if name == "x" else axis.set_yticks)(ticks)


def _figure(rows: int, columns: int, width: float, height: float):
    return plt.subplots(rows, columns, figsize=(width, height), layout="constrained", squeeze=False)


def _save(figure, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def _legend_below(axis, columns: int = 2):
    axis.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=columns, frameon=False)


def fine_pointing_figure(data, path, sample_period: float = 0.5, title: str = "Fig. 9: fine pointing from 80 arcsec",
                         design=None, mass_spring=None, qbar_rms=None, m_rms=None, label: str = "this run",
                         reference: Optional[str] = "Fig. 9") -> Path:
    """Fig. 9: the transient and the steady state of q_bar, the attach point, m and the PSD of q_bar.

    The left panels show the start (whole scale), the right the steady
    state from 20 s; the values of the paper's ``reference`` (``"Fig. 9"``,
    ``"Fig. 10"``, or None: none) are black dashed lines or stars.  Where a
    panel draws the paper's statistic, the simulation's is the same one, and
    the axis label says which: Fig. 9's q_bar and m, and Fig. 10's m (whose
    mean the paper does not print), as ±rms about 0 (a level of the
    magnitude); Fig. 10's q_bar as its mean and ±1 standard deviation about
    it, sqrt(rms² - mean²) for the paper (it is biased); a run that is no
    experiment as mean ± standard deviation.  m(n) = y(n) - q_bar(n), the
    paper's "q(n) - q_bar(n)" with q(n) its measured attitude: same sign.
    ``design`` (:func:`~cosim_experiments.analysis.design_analysis`)
    and ``mass_spring`` (:func:`~cosim_experiments.mass_spring.mass_spring_analysis`)
    add the design loop's response and the linear loop's PSD; ``qbar_rms``,
    ``m_rms`` are statistics over seeds (default: this run's own rms); ``label`` names the run.
    """
    samples = controller_samples(data, sample_period)
    end = float(data["time"][-1])
    if qbar_rms is None or m_rms is None:  # over the paper's windows, 20-500 s and 200-500 s
        steady, late = _within(samples.time, _STEADY), _within(samples.time, _LATE)
        qbar_rms = _OwnRms(rms(samples.attitude_prior[steady]) / ARCSEC)
        m_rms = _OwnRms(rms(samples.innovation[late]) / ARCSEC if np.any(late) else np.nan)
    figure, axes = _figure(3, 2, 12, 12)
    (a, b), (c, d), (e, f) = axes
    early, late = samples.time <= 60.0, samples.time >= _STEADY
    qbar = samples.attitude_prior / ARCSEC
    a.plot(samples.time[early], qbar[early], lw=1.0, label=label)
    if design:
        shown = design["response_time"] <= 60.0
        a.plot(design["response_time"][shown], design["response"][shown] / ARCSEC, "--", color="tab:green", lw=1.2,
               label="design loop (design model, no noise)")
        printed = max((z for z in paper.CLOSED_LOOP_ROOTS if isinstance(z, complex) and z.imag > 0), key=abs)
        time = np.linspace(0.0, 60.0, 601)
        a.plot(time, pair_response(printed, 2.0, qbar[0], time), ":", color="grey", lw=1.4,
               label="printed pair 0.76 ± 0.2j read with T = 2 s")
    fig9 = reference == "Fig. 9"
    if fig9:
        peak = -paper.FINE_POINTING["overshoot"] * qbar[0]
        a.plot([paper.FINE_POINTING["peak_time"]], [peak], "*", color="black", ms=11,
               label=f"paper: peak {paper.FINE_POINTING['peak_time']:g} s, {paper.FINE_POINTING['overshoot']:.0%}")
    a.set(xlabel="time [s]", ylabel="q_bar(n) [arcsec]", title="a) attitude estimate q_bar, start")
    _legend_below(a)
    b.plot(samples.time[late], qbar[late], **_DATA, label=label)
    if fig9:
        for sign in (1, -1):
            b.axhline(sign * paper.FINE_POINTING["qbar_rms_20_500"], **PAPER,
                      label=f"paper: ±{paper.FINE_POINTING['qbar_rms_20_500']:g} rms, 20-500 s" if sign > 0 else None)
            b.axhline(sign * qbar_rms.mean, **SIMULATED,
                      label=f"simulation: ±{qbar_rms.mean:.2f} rms ({_seeds(qbar_rms)})" if sign > 0 else None)
    else:
        start = _LATE if reference == "Fig. 10" else _STEADY
        if reference == "Fig. 10":
            mean, level = paper.NO_CM_ESTIMATION["qbar_mean"], paper.NO_CM_ESTIMATION["qbar_rms"]
            _band(b, mean, np.sqrt(level ** 2 - mean ** 2), PAPER,
                  f"paper: mean {mean:g} ± {np.sqrt(level ** 2 - mean ** 2):.2f} (rms {level:g}), 200-500 s")
        _simulated_band(b, samples.time, qbar, start, end)
    b.set(xlabel="time [s]", ylabel=f"q_bar(n) [arcsec]; {_RMS if fig9 else _MEAN_SD}",
          title="b) q_bar from 20 s (steady state)")
    _legend_below(b)
    position = data["table.position"] * 1000.0
    start = data["time"] <= 60.0
    c.plot(data["time"][start], position[start], lw=1.0, label=label)
    steady = paper.FINE_POINTING["attach_point_steady"]
    if fig9:
        c.axhline(steady, **PAPER, label=f"paper: steady {steady:g} mm")
    c.set(xlabel="time [s]", ylabel="attach point [mm]", title="c) attach point, start")
    _legend_below(c)
    after = data["time"] >= _STEADY
    d.plot(data["time"][after], position[after], **_DATA, label=label)
    if fig9:
        d.axhline(steady, **PAPER, label=f"paper: steady {steady:g} mm")
    d.set(xlabel="time [s]", ylabel="attach point [mm]", title="d) attach point from 20 s")
    _legend_below(d)
    innovation = samples.innovation / ARCSEC
    e.plot(samples.time, innovation, **_DATA, label=label)
    window = np.array([_LATE, min(_END, float(samples.time[-1]))])
    # the paper prints m's rms (Fig. 10: and no mean): the paper and the run both as ±rms, a level of |m|
    m_printed = {"Fig. 9": paper.FINE_POINTING["m_rms_200_500"], "Fig. 10": paper.NO_CM_ESTIMATION["m_rms"]}.get(
        reference)
    if m_printed is not None:
        for sign in (1, -1):
            e.plot(window, sign * m_printed * np.ones(2), **PAPER,
                   label=f"paper: ±{m_printed:g} rms, 200-500 s" if sign > 0 else None)
            e.plot(window, sign * m_rms.mean * np.ones(2), **SIMULATED,
                   label=f"simulation: ±{m_rms.mean:.2f} rms ({_seeds(m_rms)})" if sign > 0 else None)
    else:
        _simulated_band(e, samples.time, innovation, _LATE, end)
    e.set(xlabel="time [s]", ylabel=f"m(n) [arcsec]; {_MEAN_SD if m_printed is None else _RMS}",
          title="e) m(n) = y(n) - q_bar(n), the paper's q(n) - q_bar(n)")
    _legend_below(e)
    frequency, density = attitude_psd(samples)
    f.loglog(frequency[1:], density[1:], lw=0.9, label=f"{label} (Welch)")
    if mass_spring:
        shown = mass_spring["floor_frequency"] >= frequency[1]
        f.loglog(mass_spring["floor_frequency"][shown], mass_spring["floor_psd"][shown] / ARCSEC ** 2, "--",
                 color="tab:green", lw=1.2, label="linear loop, sensor noise only")
        f.plot([paper.FINE_POINTING["psd_spike"]], [mass_spring["prominence"] * mass_spring["floor"] / ARCSEC ** 2],
               "v", color="tab:red", ms=8,
               label=f"a spike {mass_spring['prominence']:g}x the floor ({_finding('mass_spring')})")
    if fig9:
        f.axvline(paper.FINE_POINTING["psd_spike"], **PAPER, label="paper: spike at 0.30 Hz (mass-spring mode)")
        f.axvline(paper.FINE_POINTING["bandwidth"], color="black", ls=":", lw=1.0, label="paper: bandwidth 0.03 Hz")
    f.set(xlabel="frequency [Hz]", ylabel="PSD of q_bar [arcsec²/Hz]", title="f) power spectral density of q_bar")
    _legend_below(f)
    for axis in axes.flat:
        axis.grid(True, alpha=0.3)
    figure.suptitle(title)
    return _save(figure, path)


def _within(time: np.ndarray, start: float) -> np.ndarray:
    """The instants from ``start`` to the end of the paper's windows, 500 s."""
    return (time >= start) & (time <= _END)


def _simulated_band(axis, time: np.ndarray, values: np.ndarray, start: float, end: float) -> None:
    """The run's mean and ±1 standard deviation of ``values`` from ``start`` to 500 s (or the run's ``end``)."""
    shown = _within(time, start)
    if np.any(shown):
        mean, deviation = float(np.mean(values[shown])), float(np.std(values[shown]))
        _band(axis, mean, deviation, SIMULATED, f"simulation: mean {mean:.2f} ± {deviation:.2f}, "
                                                f"{start:g}-{min(_END, end):g} s")


def _band(axis, mean: float, deviation: float, style: dict, label: str) -> None:
    """A mean and the band of one standard deviation around it, in one legend entry."""
    axis.axhline(mean, **style, label=label)
    for sign in (1, -1):
        axis.axhline(mean + sign * deviation, **dict(style, lw=style["lw"] * 0.6))


def run_figure(data, path, match, sample_period: float = 0.5, name: str = "this run") -> Path:
    """The figure of a ``tethered-pointing run``: the panels of Fig. 9, with the paper's values only when the run
    is the experiment (``match``, :func:`cosim_experiments.cases.match`); otherwise none, the title naming the
    nearest experiment and what differs."""
    experiment = match.experiment
    if match.exact:
        title, reference = f"{name}: the paper's {experiment.figure}, {experiment.title}", experiment.figure
    else:
        title = "\n".join([f"{name}: no experiment of the paper, none of its values drawn",
                           *textwrap.wrap(f"nearest: {experiment.figure} ({experiment.title}); this run differs: "
                                          + "; ".join(match.differences), 130)])
        reference = None
    return fine_pointing_figure(data, path, sample_period, title=title, label=name, reference=reference)


def sweep_figure(path, x, rows, xlabel: str, title: str) -> Path:
    """q_bar rms and m rms against a swept design parameter: simulation, paper and the design loop.

    ``rows`` maps ``"q_bar rms"`` and ``"m rms"`` to ``(curves, paper, design)``:
    ``curves`` maps a label to ``(mean, spread)`` lists in arcsec (NaN: the row
    diverged, no point), ``design`` is a list or None.
    """
    figure, axes = _figure(1, len(rows), 5.8 * len(rows), 4.6)
    for axis, (quantity, (curves, reference, design)) in zip(axes[0], rows.items()):
        for offset, (name, (mean, spread)) in enumerate(curves.items()):
            finite = np.isfinite(np.asarray(mean, float))
            axis.errorbar(np.asarray(x)[finite] * (1 + 0.04 * offset), np.asarray(mean)[finite],
                          yerr=np.nan_to_num(np.asarray(spread, float)[finite]), fmt="o-", capsize=3, label=name)
        axis.plot(x, reference, "s", ms=7, mfc="none", **PAPER, label="paper")
        if design is not None:
            axis.plot(x, design, "^:", color="tab:green", label="design loop, sensor noise only")
        axis.set_xscale("symlog", linthresh=min(v for v in x if v > 0))
        axis.set(xlabel=xlabel, ylabel=f"{quantity} [arcsec]", title=quantity)
        axis.grid(True, alpha=0.3)
        _legend_below(axis)
    diverged = any(not np.all(np.isfinite(np.asarray(mean, float)))
                   for curves, _, _ in rows.values() for mean, _ in curves.values())
    figure.suptitle(title + (" (a missing point: that design diverged)" if diverged else ""))
    return _save(figure, path)


def history_figure(path, data, sample_period: float, closed_form_bias) -> Path:
    """Fig. 10: q_bar(n) and m(n) without the mass-center estimator, whole run and the 200-500 s window."""
    samples = controller_samples(data, sample_period)
    figure, axes = _figure(2, 2, 12, 8)
    window = samples.time >= 150.0
    late = samples.time >= 200.0
    for row, (values, quantity, name) in enumerate(((samples.attitude_prior / ARCSEC, "q_bar(n)", "attitude estimate"),
                                                     (samples.innovation / ARCSEC, "m(n)", "m(n) = y(n) - q_bar(n)"))):
        whole, zoom = axes[row]
        whole.plot(samples.time, values, lw=0.6, label="co-simulation (seed 1)")
        whole.set(xlabel="time [s]", ylabel=f"{quantity} [arcsec]", title=f"{'ac'[row]}) {name}")
        zoom.plot(samples.time[window], values[window], **_DATA, label="co-simulation (seed 1)")
        zoom.plot([200, 500], [np.mean(values[late])] * 2, **SIMULATED,
                  label=f"simulation mean 200-500 s: {np.mean(values[late]):.2f}")
        if closed_form_bias is not None:
            sign = 1 if row == 0 else -1  # m settles at -q_bar's bias
            zoom.plot([200, 500], [sign * closed_form_bias] * 2, color="tab:green", ls=":", lw=2.2,
                      label=f"closed form ({_finding('bias')}): {sign * closed_form_bias:.2f}")
        if row == 0:
            zoom.plot([200, 500], [paper.NO_CM_ESTIMATION["qbar_mean"]] * 2, **PAPER,
                      label=f"paper: mean {paper.NO_CM_ESTIMATION['qbar_mean']}, rms {paper.NO_CM_ESTIMATION['qbar_rms']}")
        else:
            zoom.plot([], [], " ", label=f"paper: m rms {paper.NO_CM_ESTIMATION['m_rms']} (no mean printed)")
        zoom.set(xlabel="time [s]", ylabel=f"{quantity} [arcsec]", title=f"{'bd'[row]}) {quantity} from 150 s")
        for axis in (whole, zoom):
            axis.grid(True, alpha=0.3)
        _legend_below(zoom)
    figure.suptitle("Fig. 10: no mass-center estimation, c = 0.40 mm, R/Q = 5")
    return _save(figure, path)


def misalignment_figure(path, offsets_mm, ratios, means, rms_values, bias_rows, with_estimator=None) -> Path:
    """Fig. 11: |q_bar mean| against the mass-center error per ratio (with the closed form), q_bar rms against
    the ratio per error; ``means``, ``rms_values`` map ``(offset_mm, ratio)`` to a Statistic,
    ``with_estimator`` (optional) is the q_bar rms with the estimator at Fig. 10's ratio."""
    figure, axes = _figure(1, 2, 13, 5.2)
    a, b = axes[0]
    colors = plt.cm.viridis(np.linspace(0, 0.9, len(ratios)))
    line = np.array([0.5 * min(offsets_mm), 1.25 * max(offsets_mm)])
    for color, ratio in zip(colors, ratios):
        a.errorbar(offsets_mm, [abs(means[(o, ratio)].mean) for o in offsets_mm],
                   yerr=[means[(o, ratio)].spread for o in offsets_mm], fmt="o", color=color, capsize=3,
                   label=f"R/Q = {ratio:g}")
        if bias_rows:
            slope = abs(bias_rows[ratio][offsets_mm[-1] * 1e-3]) / offsets_mm[-1]
            a.plot(line, slope * line, ":", color=color, lw=1.0)
    a.plot([], [], ":", color="grey", label=f"closed form ({_finding('bias')}), ∝ c")
    a.plot([0.40], [abs(paper.NO_CM_ESTIMATION["qbar_mean"])], "*", color="black", ms=12, label="paper: Fig. 10")
    a.set_xscale("log")
    a.set(xlabel="mass-center error c [mm]", ylabel="|mean q_bar| 200-500 s [arcsec]", title="a) attitude bias",
          xlim=tuple(line))
    for offset in offsets_mm:
        b.errorbar(ratios, [rms_values[(offset, r)].mean for r in ratios],
                   yerr=[rms_values[(offset, r)].spread for r in ratios], fmt="o-", capsize=3, label=f"c = {offset:g} mm")
    if with_estimator is not None:
        b.errorbar([5.0], [with_estimator.mean], yerr=[with_estimator.spread], fmt="D", color="grey", capsize=3,
                   label="with the estimator, R/Q = 5")
    b.plot([5.0], [paper.NO_CM_ESTIMATION["qbar_rms"]], "*", color="black", ms=12, label="paper: Fig. 10 (c = 0.40 mm)")
    b.set_xscale("log")
    b.set(xlabel="noise ratio R/Q", ylabel="q_bar rms 200-500 s [arcsec]", title="b) attitude rms")
    for axis in (a, b):
        axis.set_yscale("log")
        _plain_log_ticks(axis, "y")
        axis.grid(True, alpha=0.3, which="both")
        axis.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    _plain_log_ticks(a, "x")
    figure.suptitle("Fig. 11: without mass-center estimation (G_d = [0 1 0])")
    return _save(figure, path)


def stepper_figure(path, runs, sample_period: float = 0.5) -> Path:
    """Fig. 12: the stepper's motion against the tau = 0.2 s lag, one panel per desired move.

    ``runs`` is a list of ``(move_inches, lag_model, data)`` with ``time`` and ``position`` [m].
    """
    moves = sorted({move for move, _, _ in runs}, reverse=True)
    figure, axes = _figure(2, 2, 10, 7.5)
    for axis, move in zip(axes.flat, moves):
        for lag in (False, True):
            data = next(d for m, l, d in runs if m == move and l == lag)
            axis.plot(data["time"], data["position"] / 0.0254, lw=1.2,
                      label="lag model, τ = 0.2 s" if lag else "stepper table")
        axis.axvline(sample_period, color="grey", ls=":", lw=0.8, label="one sample period")
        axis.set(xlabel="time [s]", ylabel="attach point [in]", title=f"desired move {move:g} in")
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=8, loc="lower right")
    figure.suptitle("Fig. 12: stepper table against its linear model")
    return _save(figure, path)


def root_locus_figure(path, locus, ratios, paper_estimator, paper_closed_loop, closed_loop) -> Path:
    """Fig. 5: the estimator roots as the noise ratio sweeps, with the nominal and closed-loop roots."""
    figure, axes = _figure(1, 1, 8.5, 6)
    axis = axes[0][0]
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 400))
    axis.plot(circle.real, circle.imag, color="grey", lw=0.6)
    scatter = axis.scatter(locus.real.ravel(), locus.imag.ravel(), c=np.repeat(np.log10(ratios), locus.shape[1]),
                           s=6, cmap="viridis")
    figure.colorbar(scatter, ax=axis, label="log10 R/Q")
    axis.plot([z.real for z in paper_estimator], [z.imag for z in paper_estimator], "k+", ms=12,
              label="paper: estimator at R/Q = 0.5")
    axis.plot([z.real for z in closed_loop], [z.imag for z in closed_loop], "rx", ms=8, label="design: regulator")
    axis.plot([complex(z).real for z in paper_closed_loop], [complex(z).imag for z in paper_closed_loop], "o",
              mfc="none", color="red", ms=10, label="paper: regulator")
    axis.set(xlabel="Re z", ylabel="Im z", title="Fig. 5: estimator root locus and closed-loop roots",
             xlim=(-0.2, 1.1), ylim=(-0.6, 0.6), aspect="equal")
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize=8, loc="lower left")
    return _save(figure, path)


def verification_figure(path, rows) -> Path:
    """Largest attitude difference from the monolithic reference against the communication step."""
    figure, axes = _figure(1, 1, 6.5, 4.5)
    axis = axes[0][0]
    for algorithm in ("gauss-seidel", "jacobi"):
        chosen = [r for r in rows if r["algorithm"] == algorithm and r["noise_rms"] == 0.0]
        axis.loglog([r["step"] for r in chosen], [r["attitude_max"] for r in chosen], "o-", label=algorithm)
    axis.set(xlabel="communication step [s]", ylabel="max |q - q_monolithic| [arcsec]",
             title="Co-simulation against the monolithic reference (no noise)")
    axis.grid(True, which="both", alpha=0.3)
    axis.legend()
    return _save(figure, path)

