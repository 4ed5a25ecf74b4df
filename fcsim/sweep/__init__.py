"""``fcsim sweep SPEC.toml``: Monte Carlo and parameter sweeps on Dask.

:mod:`~fcsim.sweep.spec` reads the spec into cases, :mod:`~fcsim.sweep.cases`
runs one case (a lockstep flight or one log through identify) and returns a
row of metrics, :mod:`~fcsim.sweep.store` keeps the rows resumably (CSV while
running, Parquet at the end) and :mod:`~fcsim.sweep.run` farms the cases out
to a Dask cluster and draws the summary plot.
"""
