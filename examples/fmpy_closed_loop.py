"""The four FMUs of the tethered-pointing SSP in a closed loop, with fmpy alone (no import of this project).

    tethered-pointing build --out out
    python examples/fmpy_closed_loop.py out/ssp/tethered_pointing.ssp [STOP_TIME]

The same initialization and stepping order as ``tethered-pointing run`` (its Gauss-Seidel
algorithm), so the result equals the master's bit for bit:

1. parameters: each component's own ``.ssv`` (the SSD's component-level
   bindings), then the system-level ``.ssv``, set before initialization;
2. components in dependency order, a loop starting at its first component in
   the SSD: controller, table, vehicle, sensor;
3. each one: setupExperiment, enterInitializationMode, its inputs,
   exitInitializationMode, its outputs passed on along the connections, so
   the sensor's first measurement sees the vehicle's initial attitude;
4. every step k, at t = k*h (not a running sum): each component in that order
   gets its inputs, steps from t to t + h and passes its outputs on.
"""
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
ORDER = ("controller", "table", "vehicle", "sensor")
STEP = 0.05
SETTLED = 100.0  # s: the rms is taken after the initial transient
USAGE = "usage: python examples/fmpy_closed_loop.py SSP_FILE [STOP_TIME (s, > 100, default 500)]"


def _parameters(folder: Path, ssd: ET.Element) -> dict:
    """(component, variable) -> value, component-level bindings first, the system-level set last."""
    bindings = [(c.get("name") + ".", b.get("source")) for c in ssd.iter(SSD + "Component")
                for b in c.iter(SSD + "ParameterBinding")]
    bindings += [("", b.get("source")) for b in ssd.find(SSD + "System").findall(
        SSD + "ParameterBindings/" + SSD + "ParameterBinding")]
    values = {}
    for prefix, source in bindings:
        for parameter in ET.parse(folder / source).getroot().iter(SSV + "Parameter"):
            (typed,) = list(parameter)
            kind, text = typed.tag.replace(SSV, ""), typed.get("value")
            value = {"Real": float, "Integer": int, "Boolean": lambda t: t == "true"}[kind](text)
            values[tuple((prefix + parameter.get("name")).split(".", 1))] = value
    return values


class ClosedLoop:
    """The four FMUs of an SSP, instantiated, parameterized, connected and initialized."""

    def __init__(self, ssp_path, stop_time: float):
        self.folder = Path(tempfile.mkdtemp(prefix="fmpy_closed_loop_"))
        with zipfile.ZipFile(ssp_path) as archive:
            archive.extractall(self.folder)
        ssd = ET.parse(self.folder / "SystemStructure.ssd").getroot()
        sources = {c.get("name"): c.get("source") for c in ssd.iter(SSD + "Component")}
        self.connections = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
                             c.get("endConnector")) for c in ssd.iter(SSD + "Connection")]
        self.fmus, self.references = {}, {}
        for name in ORDER:
            fmu_path = str(self.folder / sources[name])
            description = read_model_description(fmu_path)
            self.references[name] = {v.name: v.valueReference for v in description.modelVariables}
            fmu = FMU2Slave(guid=description.guid, modelIdentifier=description.coSimulation.modelIdentifier,
                            unzipDirectory=extract(fmu_path, str(self.folder / name)), instanceName=name)
            fmu.instantiate()
            self.fmus[name] = fmu
        for (component, variable), value in _parameters(self.folder, ssd).items():
            setter = {bool: self.fmus[component].setBoolean, int: self.fmus[component].setInteger,
                      float: self.fmus[component].setReal}[type(value)]
            setter([self.references[component][variable]], [value])
        self.inputs = {name: {} for name in ORDER}  # the values each component's inputs get next
        for name in ORDER:
            fmu = self.fmus[name]
            fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
            fmu.enterInitializationMode()
            self._set_inputs(name)
            fmu.exitInitializationMode()
            self._pass_outputs(name)

    def _set_inputs(self, name):
        for variable, value in self.inputs[name].items():
            self.fmus[name].setReal([self.references[name][variable]], [value])

    def _pass_outputs(self, name):
        for start, output, end, target in self.connections:
            if start == name:
                self.inputs[end][target] = self.fmus[name].getReal([self.references[name][output]])[0]

    def get(self, component: str, variable: str) -> float:
        return self.fmus[component].getReal([self.references[component][variable]])[0]

    def step(self, k: int) -> None:
        """Communication step k: from t = k*h to (k + 1)*h."""
        for name in ORDER:
            self._set_inputs(name)
            self.fmus[name].doStep(currentCommunicationPoint=k * STEP, communicationStepSize=STEP)
            self._pass_outputs(name)

    def close(self):
        for fmu in self.fmus.values():
            fmu.terminate()
            fmu.freeInstance()


def run(ssp_path, stop_time: float = 500.0) -> np.ndarray:
    """The vehicle's attitude and the controller's command at every step, ``time`` first."""
    loop = ClosedLoop(ssp_path, stop_time)
    steps = round(stop_time / STEP)
    rows = [(0.0, loop.get("vehicle", "attitude"), loop.get("controller", "command"))]
    for k in range(steps):
        loop.step(k)
        rows.append(((k + 1) * STEP, loop.get("vehicle", "attitude"), loop.get("controller", "command")))
    loop.close()
    return np.array(rows, dtype=[("time", float), ("vehicle.attitude", float), ("controller.command", float)])


def main(argv) -> int:
    """The command line: the final attitude and the rms after SETTLED s, or a usage line and 2."""
    if len(argv) not in (1, 2):
        print(USAGE, file=sys.stderr)
        return 2
    try:
        stop_time = float(argv[1]) if len(argv) > 1 else 500.0
    except ValueError:
        print(f"{USAGE}\nSTOP_TIME must be a number of seconds, not {argv[1]!r}", file=sys.stderr)
        return 2
    if not stop_time > SETTLED:
        print(f"{USAGE}\nSTOP_TIME {stop_time:g} s is too short for the rms window, which starts at {SETTLED:g} s",
              file=sys.stderr)
        return 2
    result = run(argv[0], stop_time)
    settled = result["vehicle.attitude"][result["time"] > SETTLED]
    arcsec = np.pi / 648000
    print(f"attitude at {result['time'][-1]:g} s: {result['vehicle.attitude'][-1] / arcsec:.4f} arcsec; "
          f"true-attitude rms after {SETTLED:g} s: {np.sqrt(np.mean(settled ** 2)) / arcsec:.4f} arcsec")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
