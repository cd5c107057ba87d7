"""Reproducibility: the same SSP, parameters and seeds give the same results across runs, processes and workers."""
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from cosim.simulation import simulate

from cli_checks import _same


def _run_in_worker(ssp_path):
    return simulate(ssp_path, stop_time=10, parameters={"vehicle.disturbance_torque_psd": 1e-9}).data


def test_same_ssp_parameters_and_seeds_give_identical_results_across_runs_processes_and_workers(ssp_path, tmp_path):
    here = _run_in_worker(ssp_path)
    assert _same(here, _run_in_worker(ssp_path))
    for workers in (1, 2):
        with ProcessPoolExecutor(workers) as pool:
            for there in pool.map(_run_in_worker, [ssp_path] * 2):
                assert _same(here, there)
    changed = simulate(ssp_path, stop_time=10, parameters={"vehicle.disturbance_torque_psd": 1e-9, "vehicle.seed": 2})
    assert not np.array_equal(here["vehicle.attitude"], changed.data["vehicle.attitude"])
