"""FMUs are checked and extracted once per content into a cache processes share; where it cannot be written, per process."""
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from cosim import fmu_cache, fmu_loader
from cosim.checkpoint import file_digest
from cosim.errors import CosimError
from cosim.scratch import process_folder
from cosim.simulation import simulate


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache, and no FMU known to this process."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(fmu_loader, "_LOADED", {})
    return tmp_path / "cache" / "tethered-pointing" / "master" / "fmus"


def test_a_checked_fmu_is_cached_and_a_later_process_does_not_check_it_again(cache, fmu_paths, monkeypatch):
    description, folder, unpacked = fmu_loader.load_fmu(fmu_paths["StepperTable"])
    assert os.path.dirname(folder) == str(cache) and os.path.isfile(os.path.join(folder, fmu_cache.MARKER))
    monkeypatch.setattr(fmu_loader, "_LOADED", {})  # as a new process

    def never(*arguments):
        raise AssertionError("checked again")

    monkeypatch.setattr(fmu_loader, "_check_archive", never)
    again, same_folder, same_size = fmu_loader.load_fmu(fmu_paths["StepperTable"])
    assert (same_folder, same_size) == (folder, unpacked) and again.guid == description.guid
    with pytest.raises(CosimError, match="more than the"):  # the size allowance holds for a cached FMU too
        fmu_loader.load_fmu(fmu_paths["StepperTable"], allowance=unpacked - 1)


def test_a_changed_fmu_is_checked_whatever_the_cache_holds(cache, fmu_paths, tmp_path):
    fmu_loader.load_fmu(fmu_paths["Autocollimator"])
    changed = tmp_path / "Autocollimator.fmu"
    changed.write_bytes(fmu_paths["Autocollimator"].read_bytes()[:-30] + b"\0" * 30)  # another archive
    with pytest.raises(CosimError, match="Autocollimator.fmu"):
        fmu_loader.load_fmu(changed)
    assert len(list(cache.iterdir())) == 1


@pytest.mark.slow
def test_runs_from_a_cold_and_a_warm_cache_and_without_one_are_the_same(ssp_path, cache, tmp_path, monkeypatch):
    cold = simulate(ssp_path, stop_time=5.0).data
    monkeypatch.setattr(fmu_loader, "_LOADED", {})
    warm = simulate(ssp_path, stop_time=5.0).data
    (tmp_path / "not a folder").write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "not a folder"))  # the cache cannot be created
    monkeypatch.setattr(fmu_loader, "_LOADED", {})
    uncached = simulate(ssp_path, stop_time=5.0)
    assert all(entry[1].startswith(str(process_folder())) for entry in fmu_loader._LOADED.values())
    for data in (warm, uncached.data):
        assert all(np.array_equal(cold[name], data[name]) for name in cold.dtype.names)


def test_a_second_copy_added_at_the_same_time_keeps_the_first(cache, fmu_paths):
    path = fmu_paths["StepperTable"]
    digest = file_digest(path)
    folder = fmu_cache.add(path, digest, 1, None)
    first = (folder / fmu_cache.MARKER).stat().st_ino
    assert fmu_cache.add(path, digest, 1, None) == folder
    assert (folder / fmu_cache.MARKER).stat().st_ino == first
    assert [p.name for p in cache.iterdir()] == [folder.name]  # no partial folder left behind


def test_a_folder_without_its_marker_is_replaced(cache, fmu_paths):
    path = fmu_paths["StepperTable"]
    digest = file_digest(path)
    folder = fmu_cache.add(path, digest, 7, None)
    (folder / fmu_cache.MARKER).write_text("not a size\n")  # cut short, or from another version
    assert fmu_cache.cached(digest) is None
    assert fmu_cache.add(path, digest, 7, None) == folder and fmu_cache.cached(digest) == (folder, 7)


def test_folders_unused_for_30_days_go_when_one_is_added(cache, fmu_paths):
    old = fmu_cache.add(fmu_paths["StepperTable"], "a" * 64, 1, None)
    fmu_cache.add(fmu_paths["StepperTable"], "b" * 64, 1, None)
    month = time.time() - 31 * 86400
    os.utime(old / fmu_cache.MARKER, (month, month))
    fmu_cache.add(fmu_paths["Autocollimator"], "c" * 64, 1, None)
    assert sorted(path.name for path in cache.iterdir()) == ["b" * 32, "c" * 32]


@pytest.mark.slow
def test_a_fresh_process_runs_from_the_cache_the_tests_filled(ssp_path):
    # the session's cache (tests/conftest.py) already holds the FMUs: a child process uses it as it is
    code = ("from cosim.simulation import simulate; from cosim import fmu_cache, fmu_loader; "
            f"simulate({str(ssp_path)!r}, stop_time=1.0); "
            "print(all(e[1].startswith(str(fmu_cache.cache_root())) for e in fmu_loader._LOADED.values()))")
    completed = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert completed.stdout.strip() == "True", completed.stderr
