"""Figures of a fine-pointing run: the four panels of the paper's Fig. 9."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no display on build machines
import matplotlib.pyplot as plt  # noqa: E402

from .pointing import ARCSEC, attitude_psd, controller_samples  # noqa: E402


def fine_pointing_figure(data, path, sample_period: float = 0.5, title: str = "Fine pointing") -> Path:
    """Write q_bar, the attach point, m and the PSD of q_bar as one PNG."""
    samples = controller_samples(data, sample_period)
    figure, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    (a, b), (c, d) = axes
    a.plot(samples.time, samples.attitude_prior / ARCSEC, lw=0.8)
    a.set(xlabel="time [s]", ylabel="q_bar(n) [arcsec]", title="a) attitude estimate before the measurement")
    b.plot(data["time"], data["table.position"] * 1000.0, lw=0.8)
    b.set(xlabel="time [s]", ylabel="attach point [mm]", title="b) attach point")
    c.plot(samples.time, samples.innovation / ARCSEC, lw=0.8)
    c.set(xlabel="time [s]", ylabel="m(n) [arcsec]", title="c) error of the time-update estimate")
    frequency, density = attitude_psd(samples)
    d.semilogy(frequency[1:], density[1:], lw=0.8)
    d.axvline(0.30, color="grey", ls=":", lw=0.8)
    d.set(xlabel="frequency [Hz]", ylabel="PSD of q_bar [arcsec^2/Hz]", title="d) power spectral density of q_bar")
    for axis in axes.flat:
        axis.grid(True, alpha=0.3)
    figure.suptitle(title)
    figure.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
