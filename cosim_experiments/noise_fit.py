"""One effective sensor noise for Fig. 9: Brent's bounded minimisation of a misfit of q_bar and m, co-simulated.

The paper states 0.75 arcsec of sensor noise, and Fig. 9's q_bar rms (0.60)
and m rms (0.75) sit below what the design gives with it.  :func:`fit_noise`
finds the one white noise level :math:`\\sigma` (at the controller's 2 Hz
sample) that fits both numbers together, by minimising

.. math::

    J(\\sigma) = \\left(\\frac{\\bar q(\\sigma)}{0.60} - 1\\right)^2
               + \\left(\\frac{m(\\sigma)}{0.75} - 1\\right)^2

over :data:`BRACKET` (Brent's bounded method, :func:`scipy.optimize.minimize_scalar`),
with :math:`\\bar q(\\sigma)` (rms over 20-500 s) and :math:`m(\\sigma)` (rms over
200-500 s) the means over the campaign's seeds of the Fig. 9 case run
through the co-simulation master, carried from the stated noise to
:math:`\\sigma` by :func:`scaled_rms`: a linear loop's noise share is
proportional to the noise and adds in quadrature to the noise-free part
(each seed draws the same standard normal sequence at every
:math:`\\sigma`, the sensor scales one sequence).  The co-simulation at the
minimiser, over the same seeds, checks the carrying; the same carrying takes
every row of Table 1 and Fig. 11 to the fitted noise.  The co-simulation, not
the design's own loop, because the design loop's plant is the lag of the
design model, which gives more q_bar than the modelled stepper (F2 of the
report says how much).
"""
from __future__ import annotations

import math
import warnings
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
from scipy import optimize

from cosim.simulation import shared_session
from cosim_metrics import pointing
from . import paper
from .campaign_values import mean_of

__all__ = ["BRACKET", "TOLERANCE", "TARGETS", "misfit", "minimise_misfit", "noise_spread", "fit_noise", "scaled_rms",
           "at_fitted_noise"]

#: The interval of the search [rad]: from a third of the stated noise to the stated 0.75 arcsec.
BRACKET = (0.25 * pointing.ARCSEC, 0.75 * pointing.ARCSEC)
#: Brent's absolute tolerance on the noise [rad].
TOLERANCE = 0.001 * pointing.ARCSEC
#: Fig. 9's two numbers the noise must fit, by metric [arcsec].
TARGETS = {"qbar_rms_20_500": paper.FINE_POINTING["qbar_rms_20_500"], "m_rms_200_500": paper.FINE_POINTING["m_rms_200_500"]}
_RECORDED = ("qbar_rms_20_500", "m_rms_200_500", "true_attitude_rms_20_500", "prediction_error_rms_200_500",
             "noise_rms_200_500")


def misfit(values: Dict[str, float]) -> float:
    """``J``: the sum of the squared relative errors of q_bar and m against :data:`TARGETS`."""
    return sum((values[name] / target - 1.0) ** 2 for name, target in TARGETS.items())


def _metrics(data: np.ndarray, sample_period: float) -> Dict[str, float]:
    metrics = pointing.fine_pointing_metrics(data, sample_period)
    metrics.update(pointing.window_metrics(data, 20.0, 500.0, sample_period))
    metrics.update(pointing.window_metrics(data, 200.0, 500.0, sample_period))
    return {name: metrics[name] for name in _RECORDED}


def minimise_misfit(values_at: Callable[[float], Dict[str, float]],
                    bracket: Tuple[float, float] = BRACKET) -> Tuple[float, List[Tuple[float, ...]]]:
    """Brent's bounded minimisation of ``misfit(values_at(noise))`` over ``bracket`` [rad] to :data:`TOLERANCE`.

    Returns the minimiser [rad] and every evaluation ``(noise [arcsec], q_bar, m, J)`` in the order asked for.

    Raises
    ------
    ValueError
        If the minimum lies on the bracket's edge (the misfit would fall further outside it).
    """
    evaluations: List[Tuple[float, ...]] = []

    def objective(noise: float) -> float:
        values = values_at(float(noise))
        evaluations.append((float(noise) / pointing.ARCSEC, values["qbar_rms_20_500"], values["m_rms_200_500"],
                            misfit(values)))
        return evaluations[-1][-1]

    result = optimize.minimize_scalar(objective, bounds=bracket, method="bounded", options={"xatol": TOLERANCE})
    noise = float(result.x)
    if not bracket[0] + 2 * TOLERANCE < noise < bracket[1] - 2 * TOLERANCE:
        raise ValueError(f"the noise fit ends on its bracket's edge, {noise / pointing.ARCSEC:.4f} arcsec: widen "
                         f"the bracket {tuple(b / pointing.ARCSEC for b in bracket)} arcsec")
    return noise, evaluations


def noise_spread(values_at: Callable[[float], Dict[str, float]], noise: float, covariance: np.ndarray,
                 targets: Dict[str, float] = TARGETS) -> float:
    r"""The standard deviation [rad] of the minimiser ``noise`` of :func:`misfit` when the targets are one run each.

    The paper's q_bar and m are one run's, so each carries one run's spread;
    to first order the minimiser of :math:`J(\sigma; t)` moves by
    :math:`\delta\sigma^* = g^\top \delta t`,
    :math:`g_i = -\partial_{t_i} J'(\sigma^*) / J''(\sigma^*)` with
    :math:`\partial_{t_i} J' = -2 v_i' (2 v_i / t_i - 1) / t_i^2`, and
    :math:`\mathrm{sd}(\sigma^*) = \sqrt{g^\top C g}`, ``C`` the one-run
    covariance of ``targets``' metrics (in their order) at the minimiser.
    ``values_at`` gives the metrics at a noise [rad]; derivatives by central differences.
    """
    names, step = list(targets), 1e-3 * noise

    def objective(sigma):
        values = values_at(sigma)
        return sum((values[name] / target - 1.0) ** 2 for name, target in targets.items())

    curvature = (objective(noise + step) - 2 * objective(noise) + objective(noise - step)) / step ** 2
    here, up, down = values_at(noise), values_at(noise + step), values_at(noise - step)
    gradient = np.array([2 * (up[name] - down[name]) / (2 * step) * (2 * here[name] / targets[name] - 1.0)
                         / targets[name] ** 2 for name in names]) / curvature
    return float(math.sqrt(max(gradient @ np.asarray(covariance, dtype=float) @ gradient, 0.0)))


def fit_noise(ssp_path: str, seeds: Sequence[int], parameter_set: str = "fine_pointing",
              stop_time: float = 500.0) -> Dict[str, object]:
    """The noise [rad] that minimises :func:`misfit` of ``parameter_set``'s co-simulation over ``seeds``.

    ``parameter_set`` runs over ``seeds`` at its own noise :math:`\\sigma_0` and once without noise; between
    them :func:`scaled_rms` gives q_bar and m at every :math:`\\sigma` (a linear loop's noise share scales with
    the noise), and :func:`minimise_misfit` minimises their misfit; the co-simulation over the same seeds at the
    minimiser checks it.  Returns ``noise`` (the minimiser), ``values`` (the check's seed means of q_bar, m, the
    true attitude, the prediction error and the noise [arcsec]), ``misfit`` (of ``values``), ``noise_spread``
    (:func:`noise_spread` with the seeds' one-run covariance at the minimiser), ``scaled`` (q_bar and m at
    ``noise`` by the scaling), ``evaluations``, ``bracket`` [arcsec], ``seeds`` and ``runs`` (the
    co-simulations it took).
    """
    session = shared_session(ssp_path)

    def means(noise: Optional[float], chosen: Sequence[int]) -> Tuple[Dict[str, float], float, List[Dict[str, float]]]:
        runs, stated = [], math.nan
        for seed in chosen:
            parameters = {"sensor.seed": seed, **({} if noise is None else {"sensor.noise_rms": noise})}
            result = session.simulate(parameter_set=parameter_set, stop_time=stop_time, parameters=parameters)
            stated = float(result.parameters["sensor.noise_rms"])
            period = float(result.parameters.get("controller.sample_period", 0.5))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", pointing.ShortRunWarning)
                runs.append(_metrics(result.data, period))
        return {name: float(np.mean([run[name] for run in runs])) for name in _RECORDED}, stated, runs

    nominal, stated, _ = means(None, seeds)
    quiet, _, _ = means(0.0, seeds[:1])

    def values_at(noise: float) -> Dict[str, float]:
        return {name: scaled_rms(nominal[name], quiet[name], noise / stated) for name in TARGETS}

    noise, evaluations = minimise_misfit(values_at)
    values, _, runs = means(noise, seeds)
    # the one-run covariance of (q_bar, m) at the minimiser, over the seeds: the paper's numbers are one run each
    covariance = np.cov(np.array([[run[name] for name in TARGETS] for run in runs]).T) if len(runs) > 1 else None
    return {"noise": noise, "values": values, "misfit": misfit(values), "scaled": values_at(noise),
            "noise_spread": noise_spread(values_at, noise, covariance) if covariance is not None else math.nan,
            "evaluations": evaluations, "bracket": tuple(b / pointing.ARCSEC for b in BRACKET), "seeds": tuple(seeds),
            "runs": 2 * len(seeds) + 1}


def scaled_rms(rms: float, noise_free_rms: float, ratio: float) -> float:
    """The rms at ``ratio`` times the noise of a run whose rms is ``rms``, noise-free ``noise_free_rms``:

    .. math:: \\sqrt{A^2 + k^2 (R^2 - A^2)}

    (a linear loop's noise share is proportional to the noise, uncorrelated with its noise-free response).
    """
    return math.sqrt(max(noise_free_rms ** 2 + ratio ** 2 * (rms ** 2 - noise_free_rms ** 2), 0.0))


def at_fitted_noise(campaign) -> Dict[str, object]:
    """Table 1 and Fig. 11 carried to the fitted noise by :func:`scaled_rms`, and the check of the carrying.

    ``rows[key][metric]`` for each Table 1 row (``table1/R``: q_bar 20-500 s,
    m 200-500 s) and Fig. 11 row (``fig11.../c/R``: q_bar and m 200-500 s),
    from the row's seeds at the stated noise and its noise-free run
    (``noise_off/<key>``); ``check`` the Fig. 9 point carried the same way
    beside the fit's own co-simulation at the fitted noise; ``alone`` the
    noise each of Fig. 9's two numbers would need by itself; ``further`` the
    Table 1 rows' R/Q whose m the fitted noise takes further from the paper's
    than the stated noise's. {} without a fit.
    """
    fit = campaign.noise_fit
    if not fit:
        return {}
    ratio = fit["noise"] / float(campaign.parameters["sensor.noise_rms"])
    metrics = {"table1": ("qbar_rms_20_500", "m_rms_200_500"), "fig11": ("qbar_rms_200_500", "m_rms_200_500")}
    rows = {}
    for key in campaign.cases:
        kind = key.split("/", 1)[0].split("_")[0]
        if kind in metrics and f"noise_off/{key}" in campaign.cases:
            rows[key] = {metric: scaled_rms(mean_of(campaign, key, metric), mean_of(campaign, f"noise_off/{key}", metric),
                                            ratio) for metric in metrics[kind]}
    check = {metric: (rows.get("table1/0.5", {}).get(metric, math.nan), fit["values"][metric])
             for metric in TARGETS}
    alone = {}
    for metric, target in TARGETS.items():
        noisy, quiet = mean_of(campaign, "fig9", metric), mean_of(campaign, "fig9/noise_off", metric)
        alone[metric] = float(campaign.parameters["sensor.noise_rms"]) * math.sqrt(
            max(target ** 2 - quiet ** 2, 0.0) / (noisy ** 2 - quiet ** 2)) / pointing.ARCSEC
    further = [r for r in paper.TABLE1 if f"table1/{r:g}" in rows
               and abs(rows[f"table1/{r:g}"]["m_rms_200_500"] - paper.TABLE1[r][1])
               > abs(mean_of(campaign, f"table1/{r:g}", "m_rms_200_500") - paper.TABLE1[r][1])]
    return {"ratio": ratio, "rows": rows, "check": check, "alone": alone, "further": further}
