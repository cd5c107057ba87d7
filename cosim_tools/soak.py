"""The soak: the closed loop held for hours of simulated time, as a pointing-stability study runs it.

:func:`soak` steps the system of an SSP for ``hours`` without recording every
output (a day at 0.05 s would be 1.7 million rows), and at the end of each
segment measures what a long run must keep:

* memory: the process's resident set size, which must stay flat;
* time bookkeeping: the master's time is ``tick * h`` by construction, so the
  check is on the FMU side, that the sampled controller took exactly one
  sample per period ``T`` (its prior estimate changes at every sample and
  nowhere else) and refused no step;
* the attitude: its rms and largest magnitude, which must stay bounded.

The 24-hour run belongs in the benchmark; the tests run a shortened one.
"""
from __future__ import annotations

import math
import os
import time as wallclock
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import List, Mapping, Optional

from cosim import ssp
from cosim.algorithm import GaussSeidel, step_ratios
from cosim.errors import CosimError
from cosim.execution import Execution
from cosim.observers import Observer
from cosim.options import RunOptions, Value
from cosim.system import build_system


@dataclass
class SoakSegment:
    end_time: float  # s
    rss_bytes: int
    attitude_rms: float  # rad
    attitude_max: float  # rad, largest magnitude
    controller_samples: int
    expected_samples: int
    log_records: int  # the FMUs' log so far: it must not grow without bound


@dataclass
class SoakReport:
    hours: float
    step_size: float
    sample_period: float
    wall_time: float
    final_time: float
    segments: List[SoakSegment] = field(default_factory=list)

    @property
    def rss_growth_bytes(self) -> int:
        """Resident memory at the end minus after the first segment (the first one warms up)."""
        return self.segments[-1].rss_bytes - self.segments[0].rss_bytes

    @property
    def samples_missed(self) -> int:
        return sum(abs(s.controller_samples - s.expected_samples) for s in self.segments)


def resident_bytes() -> int:
    """Resident set size of this process (Linux /proc)."""
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


class SoakProbe(Observer):
    """The soak's measurements, read after every step and closed at the end of each segment."""

    def __init__(self, report: SoakReport, per_segment: int, settle_ticks: int):
        self.report, self.per_segment, self.settle_ticks = report, per_segment, settle_ticks
        self.samples_before = 0
        self._open_segment()

    def _open_segment(self) -> None:
        self.squares, self.count, self.largest, self.samples = 0.0, 0, 0.0, 0

    def initialized(self, system, tick: int) -> None:
        self.vehicle, self.controller = system.slaves["vehicle"], system.slaves["controller"]
        self.prior = self.controller.get_value("attitude_prior")

    def step_complete(self, system, tick: int) -> None:
        prior = self.controller.get_value("attitude_prior")
        self.samples += prior != self.prior
        self.prior = prior
        if tick > self.settle_ticks:
            attitude = self.vehicle.get_value("attitude")
            self.squares += attitude * attitude
            self.count += 1
            self.largest = max(self.largest, abs(attitude))
        if tick % self.per_segment == 0:
            report = self.report
            # samples at t = 0, T, 2T, ... strictly before the end of the segment; the one at t = 0
            # was taken in the first step, which starts at the sample instant
            expected = math.ceil(tick * report.step_size / report.sample_period - 1e-9) - self.samples_before
            self.samples_before += expected
            report.segments.append(SoakSegment(tick * report.step_size, resident_bytes(),
                                               math.sqrt(self.squares / self.count) if self.count else float("nan"),
                                               self.largest, self.samples, expected, len(system.log)))
            self._open_segment()


def soak(ssp_path, hours: float = 24.0, segments: int = 24, parameter_set: Optional[str] = None,
         parameters: Mapping[str, Value] = MappingProxyType({}), settle_time: float = 20.0) -> SoakReport:
    """Run the closed loop of ``ssp_path`` for ``hours`` and measure each of ``segments`` equal parts.

    Parameters
    ----------
    ssp_path : the ``.ssp`` of the tethered-pointing system
    hours : simulated duration
    segments : number of measurement segments (a day in 24 gives one per hour)
    parameter_set, parameters : as for :class:`cosim.options.RunOptions`
    settle_time : seconds left out of the attitude statistics at the start
        (the initial 80 arcsec transient)

    Raises
    ------
    CosimError
        For a mistake in the input or an FMU failure (a refused step included).
    """
    options = RunOptions(parameter_set=parameter_set, parameters=parameters)
    structure = ssp.load(ssp_path)
    try:
        step = structure.step_size
        stop = hours * 3600.0
        total_ticks = round(stop / step)
        if segments < 1 or total_ticks % segments:
            raise CosimError(f"soak: {hours!r} h is not {segments} whole segments of communication steps")
        started = wallclock.perf_counter()
        system = build_system(structure, options.parameter_set, options.parameters, structure.start_time, stop)
        try:
            sample_period = system.slaves["controller"].get_value("sample_period")
            report = SoakReport(hours, step, sample_period, 0.0, 0.0)
            probe = SoakProbe(report, total_ticks // segments, round(settle_time / step))
            algorithm = GaussSeidel(system, step, step_ratios(system, step, {}))
            Execution(system, algorithm, [probe]).run(0, total_ticks)
            report.final_time = total_ticks * step
        finally:
            system.terminate()
        report.wall_time = wallclock.perf_counter() - started
        return report
    finally:
        structure.close()
