"""What ships inside every FMU of this project: units, declared variables, the slave base, the native layer.

Nothing here imports the master (:mod:`cosim`) or the models.  :mod:`fmu_runtime.errors`
and :mod:`fmu_runtime.units` need only the standard library, so the plain-Python models
use them without pythonfmu; :mod:`fmu_runtime.model_slave` is the pythonfmu slave base
that the native layer (``fmi2_python.c``) drives.
"""
