"""The master's fmpy classes derive the FMI functions' ctypes signatures once per process: the same as fmpy's own."""
import pytest
from fmpy import extract
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from cosim import instance
from tests.test_fmi3 import fmi3_paths  # noqa: F401 (the FMI 3.0 twins' fixture)


def _signatures(fmu):
    return {name: (function.argnames, function.argtypes, function.restype) for name, function in fmu._functions.items()}


@pytest.mark.parametrize("version", [2, 3])
def test_every_function_has_fmpys_signature_in_every_instance_of_the_cached_class(fmu_paths, fmi3_paths, tmp_path,
                                                                                  version):
    paths = fmu_paths if version == 2 else fmi3_paths
    plain, cached = (FMU2Slave, instance.FMU2CachedSlave) if version == 2 else (FMU3Slave, instance.FMU3CachedSlave)
    instance._SIGNATURES.pop(cached, None)
    for name, path in sorted(paths.items()):
        unzipped = extract(str(path), str(tmp_path / f"{name}{version}"))
        common = dict(unzipDirectory=unzipped, modelIdentifier=name, instanceName=name, guid="{unused}")
        reference = _signatures(plain(**common))
        first, second = cached(**common), cached(**common)  # the first derives them, the second reuses them
        assert _signatures(first) == reference == _signatures(second), name
        assert len(reference) > 30  # fmpy bound every FMI function of the version
        # each instance's functions are its own library's, not the first instance's objects
        assert all(second._functions[f] is not first._functions[f] or first.dll is second.dll for f in reference)
    assert cached in instance._SIGNATURES
