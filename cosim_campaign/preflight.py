"""Before the first run: the campaign's values through the FMUs' own checks, on its time grid."""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

from cosim import interruption, ssp
from cosim.algorithm import ALGORITHMS, step_ratios
from cosim.errors import CosimError, CosimWarning
from cosim.options import RunOptions, value_text
from cosim.replacement import replace_components
from cosim.simulation import time_grid
from cosim.system import build_system

from .metrics import SAMPLE_PERIOD
from .seeds import RunSpec
from .spec import Campaign

__all__ = ["configurations", "preflight"]


def configurations(campaign: Campaign, specs: Sequence[RunSpec]) -> List[Tuple[str, RunOptions]]:
    """(label, options) of the runs :func:`preflight` tries: few, and between them every value.

    Every grid point with the first replicate's draws and seeds; then each
    drawn parameter at the lowest and the highest value drawn over all the
    replicates (every value of a choice), at the first grid point.
    """
    chosen = [(", ".join(f"{n}={value_text(v)}" for n, v in spec.values if n not in campaign.seed_parameters)
               or "the run", spec.options) for spec in specs if spec.replicate == 0]
    first = [spec for spec in specs if spec.point == 0]
    for distribution in campaign.distributions:
        name = distribution.parameter
        drawn = sorted({dict(spec.values)[name] for spec in first})
        if distribution.kind != "choice":
            drawn = sorted({drawn[0], drawn[-1]})
        for value in drawn:
            options = first[0].options
            chosen.append((f"the draw {name}={value_text(value)}",
                           replace(options, parameters={**dict(options.parameters), name: value})))
    return chosen


def preflight(campaign: Campaign, ssp_path, specs: Optional[Sequence[RunSpec]] = None) -> Campaign:
    """Refuse, before any run, a campaign that some of its runs would refuse (naming the file and the values).

    Each configuration of :func:`configurations` is built and initialized (the
    FMUs check their parameters in fmi2ExitInitializationMode) and steps once
    (an FMU refuses a step it cannot take); the campaign's time grid must stay
    within :data:`cosim.limits.MAX_STEPS` and the controller's sample period be a
    whole multiple of its step.  ``campaign`` comes from
    :func:`~cosim_campaign.check_parameters`; ``specs`` default to every run of it.
    """
    from .seeds import run_specs

    where = campaign.source.name
    specs = list(specs) if specs is not None else run_specs(campaign, "preflight")
    loaded = ssp.load(ssp_path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CosimWarning)  # check_parameters showed what the replacements lack
            structure, _ = replace_components(loaded, campaign.replace, campaign.parameter_set,
                                              campaign.replace_missing)
        step, stop, start_tick, _ = time_grid(structure, campaign.stop_time, campaign.step_size)
        checked: Dict[RunOptions, str] = {}
        with interruption.deferred(), warnings.catch_warnings():
            for label, options in configurations(campaign, specs):
                if options in checked:
                    continue
                checked[options] = label
                try:
                    _try(structure, campaign, options, step, stop, start_tick)
                except CosimError as error:
                    raise CosimError(f"{where}: {label}: {error}") from None
                warnings.simplefilter("ignore", CosimWarning)  # the system's warnings once, not per configuration
    except CosimError as error:
        if not str(error).startswith(where):
            raise CosimError(f"{where}: {error}") from None
        raise
    finally:
        loaded.close()
    return campaign


def _try(structure, campaign: Campaign, options: RunOptions, step: float, stop: float, start_tick: int) -> None:
    system = build_system(structure, options.parameter_set, options.parameters, structure.start_time, stop)
    try:
        component, _, variable = SAMPLE_PERIOD.partition(".")
        if component in system.slaves and variable in system.slaves[component].variables:
            period = system.slaves[component].get_value(variable)
            ratio = period / step
            if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
                raise CosimError(f"{SAMPLE_PERIOD} = {period!r} s is not a whole multiple of the step {step!r} s "
                                 f"({Path(campaign.source).name} step_size, or the SSD's)")
        ALGORITHMS[options.algorithm](system, step, step_ratios(system, step, {})).step(start_tick)
    finally:
        system.terminate()
