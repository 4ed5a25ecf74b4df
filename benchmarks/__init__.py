"""fcsim benchmarks: ``python -m benchmarks`` runs every figure and writes ``benchmarks/results.json``.

Each figure runs in its own child process (so its peak RSS is its own) and is
reported with the baseline measured beside it in the same command (the
RotorPy reference, the pre-optimisation reference path, or the raw library
cost) and the ratio between them.  Timing lives here and in
``fcsim/pacing.py`` only: the simulator itself never reads the wall clock.
"""
