"""One FMU alone with fmpy's simulate_fmu and an input signal (no import of this project).

    tethered-pointing build --out out
    python examples/fmpy_single_fmu.py out/fmus/AirBearingVehicle.fmu

The AirBearingVehicle, open loop from its start values (80 arcsec, mass center 0.6 mm off), with
its attach point stepped from 0 to 0.1 mm at t = 1 s: the tether tension F acts about the mass
center with the arm r + c (Eq. 6), so the torque grows by F * 0.1 mm and the attitude runs away.
"""
import sys
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

STEP = 1e-4  # m
DEFAULT_FMU = "out/fmus/AirBearingVehicle.fmu"
USAGE = f"usage: python examples/fmpy_single_fmu.py [FMU_FILE (default {DEFAULT_FMU})]"


def run(fmu_path, stop_time=20.0):
    signal = np.array([(0.0, 0.0), (1.0, 0.0), (1.0, STEP), (stop_time, STEP)],
                      dtype=[("time", float), ("attach_point", float)])
    return simulate_fmu(fmu_path, stop_time=stop_time, step_size=0.05, output_interval=0.05, input=signal,
                        output=["attitude", "torque", "tension"])


def main(argv) -> int:
    """The command line: the attitude, torque and tension every 2 s, or a usage line and 2."""
    path = argv[0] if len(argv) == 1 else DEFAULT_FMU if not argv else None
    if path is None or not Path(path).is_file():
        missing = "" if path is None else f"\nno such FMU: {path} (tethered-pointing build --out out writes it)"
        print(f"{USAGE}{missing}", file=sys.stderr)
        return 2
    result = run(path)
    for row in result[::40]:
        print(f"t = {row['time']:5.1f} s  attitude = {row['attitude'] * 648000 / np.pi:9.3f} arcsec  "
              f"torque = {row['torque']:.3e} N.m  tension = {row['tension']:.4f} N")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
