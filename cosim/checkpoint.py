"""Checkpoints of a run: enough to resume it and get the same results bit for bit.

A checkpoint is a NumPy ``.npz`` archive (read without pickle) holding

* ``configuration``: the run's configuration as JSON (the SSP's SHA-256, the
  parameter set, the overrides, stop time, step, algorithm, component steps),
  so that a resume with anything else is refused;
* ``tick``: the communication point it was taken at;
* ``state.N``: each slave's serialized FMU state, in stepping order, with the
  slaves' names in the configuration;
* ``rows.N``: the recorder's rows so far (ticks, then one raw block per
  output array).

The FMU states are opaque bytes that each FMU deserializes and checks itself
(pythonfmu FMUs use JSON, and this project's models refuse a state that is
not theirs); the master reads the file without pickle.
"""
from __future__ import annotations

import hashlib
import json
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List

import numpy as np

from .errors import CosimError

FORMAT = "cosim checkpoint 1"


@dataclass
class Checkpoint:
    configuration: dict
    tick: int
    states: Dict[str, bytes]  # in stepping order
    rows: List[np.ndarray]


def file_digest(path) -> str:
    """SHA-256 of a file, hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for chunk in iter(lambda: stream.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def save(path, checkpoint: Checkpoint) -> Path:
    """Write ``checkpoint`` to ``path`` atomically (a temporary file renamed into place)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = dict(checkpoint.configuration, format=FORMAT, slaves=list(checkpoint.states))
    arrays = {"configuration": np.frombuffer(json.dumps(header, sort_keys=True).encode(), dtype=np.uint8),
              "tick": np.array(checkpoint.tick, dtype=np.int64)}
    for index, serialized in enumerate(checkpoint.states.values()):
        arrays[f"state.{index}"] = np.frombuffer(serialized, dtype=np.uint8)
    for index, block in enumerate(checkpoint.rows):
        arrays[f"rows.{index}"] = block
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(temporary, "wb") as stream:
        np.savez(stream, **arrays)
    temporary.replace(path)
    return path


def load(path) -> Checkpoint:
    """Read a checkpoint written by :func:`save`; anything else is a :class:`CosimError`."""
    path = Path(path)
    if not path.is_file():
        raise CosimError(f"{path}: no such checkpoint file")
    try:
        with np.load(path, allow_pickle=False) as archive:
            header = json.loads(archive["configuration"].tobytes().decode())
            if not isinstance(header, dict) or header.get("format") != FORMAT:
                raise CosimError(f"{path.name}: not a {FORMAT} file")
            names = header.pop("slaves")
            header.pop("format")
            states = {name: archive[f"state.{index}"].tobytes() for index, name in enumerate(names)}
            count = sum(1 for key in archive.files if key.startswith("rows."))
            rows = [archive[f"rows.{index}"] for index in range(count)]
            tick = int(archive["tick"])
    except CosimError:
        raise
    except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, UnicodeDecodeError) as error:
        raise CosimError(f"{path.name}: not a readable checkpoint ({type(error).__name__}: {error})") from None
    return Checkpoint(header, tick, states, rows)


def check_configuration(path, saved: dict, current: dict) -> None:
    """Refuse to resume a run whose configuration differs from the checkpoint's."""
    for key in sorted(set(saved) | set(current)):
        if saved.get(key) != current.get(key):
            raise CosimError(f"{Path(path).name}: the checkpoint was taken with {key} = {saved.get(key)!r}, "
                             f"this run has {current.get(key)!r}")
