"""The report's figure of KITE in orbit, from :func:`cosim_experiments.kite.run`."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from fmu_runtime.units import ARCSEC

from .kite_metrics import WINDOW
from .kite_window import REQUIREMENT

__all__ = ["figure"]


def figure(result, path) -> Path:
    """Four panels: attitude, the window rms against time, attach point, the design's loop at gain cos(psi)."""
    from .plots import _save, plt

    data = result["data"]
    n = result["numbers"]["orbital_rate"]
    analysis = result["analysis"]
    colours = {"lab": "black", "local_vertical": "tab:blue", "inertial": "tab:red", "inertial_arm": "tab:orange",
               "inertial_turntable": "tab:green"}
    fig, axes = plt.subplots(2, 2, figsize=(13, 9.5), constrained_layout=True)
    (a, b), (c, d) = axes
    order = [key for key in ("inertial_arm", "inertial", "inertial_turntable", "local_vertical", "lab")
             if key in data]
    for key in order:
        run = data[key]
        style = {"ls": "--", "lw": 0.6} if key == "lab" else {"lw": 0.7}
        a.plot(run["time"], run["vehicle.attitude"] / ARCSEC, color=colours[key], label=result["cases"][key].label,
               **style)
        c.plot(run["time"], run["table.position"] * 1e3, color=colours[key], label=result["cases"][key].label,
               **style)
    a.set(xlabel="time [s]", ylabel="true attitude [arcsec]", ylim=(-4, 4), xlim=(0, 1500),
          title="a) attitude from 80 arcsec, zoomed to ±4 arcsec\n(seed 1; the same noise: the curves overlap)")
    c.set_yscale("symlog", linthresh=1.0)
    ticks = [-50, -10, -1, 0, 1, 10, 50]
    c.set_yticks(ticks)
    c.set_yticklabels([f"{t:g}" for t in ticks])
    c.set(xlabel="time [s]", ylabel="attach point [mm]", ylim=(-60, 60), xlim=(0, 1500),
          title="c) attach point (seed 1)\nsymmetric log scale, linear within ±1 mm")
    for key, case in result["cases"].items():
        if key not in colours:  # the cases acquired at -psi_limit: ψ is not n t for them (the text has them)
            continue
        windows = np.array([[w[0], w[1]] for w in result["runs"][key][0]["windows"]])
        if len(windows):
            b.semilogy(windows[:, 0] + WINDOW / 2, windows[:, 1], "o-", ms=3, lw=0.8, color=colours[key],
                       label=case.label)
    b.axhline(REQUIREMENT, color="grey", ls="--", lw=0.8)
    b.set(xlabel="time [s]", ylabel=f"true attitude rms per {WINDOW:g} s [arcsec]", ylim=(0.1, 100),
          xlim=(0, 1500))
    b.set_title("b) the 1 arcsec window (seed 1)", pad=28)
    top = b.secondary_xaxis("top", functions=(lambda t: np.degrees(n * t), lambda deg: np.radians(deg) / n))
    top.set_xlabel("inertial pointing: line of action across the table, ψ = n t [deg]")
    angles = np.degrees(np.arccos(analysis["gains"]))
    finite = np.isfinite(analysis["true_rms"])
    d.semilogy(angles[finite], analysis["true_rms"][finite], "-", color="tab:red",
               label="design loop at gain cos ψ: true attitude rms")
    d.semilogy(angles[finite], analysis["qbar_rms"][finite], ":", color="tab:red", label="design loop: q_bar rms")
    if "inertial" in result["runs"]:
        for run in result["runs"]["inertial"]:
            windows = np.array([[w[0], w[1]] for w in run["windows"]])
            d.semilogy(np.degrees(n * (windows[:, 0] + WINDOW / 2)), windows[:, 1], ".", ms=3, color="grey")
        d.semilogy([], [], ".", color="grey", label="co-simulation, inertial pointing: 50 s windows, every seed")
    d.axhline(REQUIREMENT, color="grey", ls="--", lw=0.8)
    d.axvline(analysis["stability"]["angle_deg"], color="tab:purple", ls=":", lw=0.8,
              label=f"the design loop's stability limit, ψ = {analysis['stability']['angle_deg']:.0f}°")
    d.set(xlabel="ψ [deg] (loop gain cos ψ)", ylabel="attitude rms [arcsec]", ylim=(0.1, 100), xlim=(0, 90),
          title="d) why: the moment arm falls as cos ψ")
    for axis in (a, b, c, d):
        axis.grid(True, alpha=0.3)
    a.legend(fontsize=7, loc="upper right")
    b.legend(fontsize=7, loc="upper left")
    d.legend(fontsize=7, loc="upper left")
    fig.suptitle("KITE in orbit: the laboratory's table, sensor and controller FMUs, 2 km below a 250 km orbit")
    return _save(fig, path)
