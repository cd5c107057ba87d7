"""Sampled pointing controller of a tethered subsatellite.

Kline-Schoder & Powell, "Precision Attitude Control for Tethered Satellites":
an LQR with integral action on the pitch attitude, acting through the tether
attach point, and a Kalman current estimator of attitude, rate and mass-center
offset.  :mod:`controller_fmu.design` computes the gains once, at FMU
initialization; :mod:`controller_fmu.controller` runs the controller every
sample.  Both use only the Python standard library (see ``README.md``).
"""
