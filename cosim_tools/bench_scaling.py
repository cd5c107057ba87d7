"""How the wall time grows with the simulated duration and with the control loops in one SSP, ours beside Ecos, fitted.

Both are timed whole (loading, initialization, stepping) on one core,
alternating, and each series is fitted with a straight line by least
squares: ``seconds = fixed + slope * x``, with the largest relative residual
saying how straight it is.
"""
from __future__ import annotations

import statistics
import tempfile
import time
import zipfile
from pathlib import Path
from typing import Dict, Sequence
from xml.etree import ElementTree as ET

import numpy as np

from cosim import ssp as ssp_reader
from cosim.simulation import simulate

from .bench_peers import pinned
from .ecos_master import EcosChild

__all__ = ["fit_line", "replicated_ssp", "scaling"]


def replicated_ssp(ssp_path, copies: int, destination: Path) -> Path:
    """An SSP with ``copies`` independent control loops (copy k's components get the suffix _k)."""
    ns = {"ssd": ssp_reader.NS["ssd"]}
    for prefix, uri in ssp_reader.NS.items():
        ET.register_namespace(prefix, uri)
    with zipfile.ZipFile(ssp_path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    root = ET.fromstring(members["SystemStructure.ssd"])
    system = root.find("ssd:System", ns)
    elements = system.find("ssd:Elements", ns)
    connections = system.find("ssd:Connections", ns)
    originals = list(elements)
    original_connections = list(connections)
    for copy in range(2, copies + 1):
        for component in originals:
            duplicate = ET.fromstring(ET.tostring(component))
            duplicate.set("name", f"{component.get('name')}_{copy}")
            elements.append(duplicate)
        for connection in original_connections:
            duplicate = ET.fromstring(ET.tostring(connection))
            for attribute in ("startElement", "endElement"):
                duplicate.set(attribute, f"{connection.get(attribute)}_{copy}")
            connections.append(duplicate)
    members["SystemStructure.ssd"] = ET.tostring(root, xml_declaration=True, encoding="UTF-8")
    destination = Path(destination)
    with zipfile.ZipFile(destination, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return destination


def fit_line(x: Sequence[float], seconds: Sequence[float]) -> Dict[str, float]:
    """Least-squares ``seconds = fixed + slope * x`` and its largest residual relative to the measurement."""
    slope, fixed = np.polyfit(np.asarray(x, float), np.asarray(seconds, float), 1)
    fitted = fixed + slope * np.asarray(x, float)
    return {"fixed": float(fixed), "slope": float(slope),
            "max_relative_residual": float(np.max(np.abs(fitted - seconds) / np.asarray(seconds)))}


def _series(runners: Dict[str, callable], points: Sequence, repetitions: int) -> Dict[str, Dict[str, float]]:
    """Median seconds of ``runners[who](point)`` for every point, the runners alternating."""
    times: Dict[str, Dict[str, list]] = {who: {str(p): [] for p in points} for who in runners}
    for point in points:
        for repetition in range(repetitions + 1):  # the first, untimed, warms up
            for who, run in runners.items():
                started = time.perf_counter()
                reply = run(point)
                elapsed = reply["whole"] if isinstance(reply, dict) else time.perf_counter() - started
                if repetition:
                    times[who][str(point)].append(elapsed)
    return {who: {point: statistics.median(values) for point, values in by_point.items()}
            for who, by_point in times.items()}


def scaling(ssp_path, repetitions: int, cpu: int, durations: Sequence[float], loops: Sequence[int],
            loop_stop_time: float, step_size: float = 0.05) -> dict:
    """Seconds against simulated duration and against control loops, ours and Ecos's one-core run, with fits.

    ``loops`` must hold 1: the durations run on the one-loop SSP.
    """
    results: Dict[str, object] = {"repetitions": repetitions}
    with tempfile.TemporaryDirectory(prefix="cosim_bench_loops_") as folder, pinned([cpu]):
        paths = {count: replicated_ssp(ssp_path, count, Path(folder) / f"loops_{count}.ssp") for count in loops}
        children = {count: EcosChild(paths[count], step_size, [cpu]) for count in loops}
        try:
            one = children[1]
            by_duration = {"ours": lambda d: simulate(paths[1], stop_time=d, step_size=step_size)}
            by_loops = {"ours": lambda n: simulate(paths[n], stop_time=loop_stop_time, step_size=step_size)}
            if one.unavailable:
                results["ecos_skipped"] = one.unavailable
            else:
                by_duration["ecos"] = lambda d: one.time(d)
                by_loops["ecos"] = lambda n: children[n].time(loop_stop_time)
            results["seconds_by_duration"] = _series(by_duration, durations, repetitions)
            results["seconds_by_loops"] = _series(by_loops, loops, repetitions)
        finally:
            for child in children.values():
                child.close()
    for series in ("seconds_by_duration", "seconds_by_loops"):
        results[series.replace("seconds", "fit")] = {
            who: fit_line([float(p) for p in values], list(values.values()))
            for who, values in results[series].items()}
    return results
