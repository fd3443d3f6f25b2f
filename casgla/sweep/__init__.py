"""Sweeps of GLA gust responses on Dask (``casgla sweep``; docs/sweep.md).

A study is a list of :class:`Case` objects (gust gradient and amplitude, flight
condition, mass case, ``Kc``, simulation model, open or closed loop), usually the grid of
a :class:`SweepSpec` (API or TOML file). :func:`run_sweep` runs them on a Dask cluster
(a local one by default), writes each result atomically as it finishes, retries failures
once and resumes an interrupted sweep::

    from casgla.sweep import SweepSpec, run_sweep

    spec = SweepSpec(aircraft="patil_wing", gust_gradient=(5.0, 10.0, 20.0),
                     gust_amplitude=0.2, Kc=(1.0, 10.0), n_structural=3)
    res = run_sweep(spec, "sweep-out")
    res.table()           # one row per case: metrics and reductions
"""

from casgla.sweep.engine import (
    SweepResult,
    SweepSession,
    SweepStalledError,
    load_sweep,
    run_sweep,
)
from casgla.sweep.mass import AddedMass, MassCase
from casgla.sweep.runners import CaseMetrics, CaseResult, clear_cache, execute, run_case
from casgla.sweep.spec import Case, DesignPoint, SweepSpec, load_spec
from casgla.sweep.store import TABLE_COLUMNS, SweepStore, table_rows, write_csv

__all__ = ["TABLE_COLUMNS", "AddedMass", "Case", "CaseMetrics", "CaseResult", "DesignPoint",
           "MassCase",
           "SweepResult", "SweepSession", "SweepSpec", "SweepStalledError", "SweepStore",
           "clear_cache", "execute", "load_spec", "load_sweep", "run_case", "run_sweep",
           "table_rows", "write_csv"]
