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

The worst-case 1-cos search over the CS-25 gust gradients (:func:`worst_gust`,
:mod:`casgla.sweep.worst_case`, batched linear peaks in :mod:`casgla.sweep.gust_batch`) and
the envelope robustness of the design-point controller (:func:`envelope`,
:mod:`casgla.sweep.robustness`) run in one process::

    from casgla.sweep import envelope, worst_gust

    res = worst_gust("uav")                  # 81 H from 9 to 107 m, ROM -> full order
    res.case("closed", "tip_z").rom_gradient
    env = envelope("uav", speeds=[50.0, 59.0, 70.0])
    print(env.table())
"""

from casgla.sweep.engine import (
    SweepResult,
    SweepSession,
    SweepStalledError,
    load_sweep,
    run_sweep,
)
from casgla.sweep.gust_batch import GustFamily, GustPeaks, linear_gust_peaks, rom_gust_peaks
from casgla.sweep.mass import AddedMass, MassCase
from casgla.sweep.robustness import DiskMargin, EnvelopeResult, disk_margin, envelope
from casgla.sweep.runners import CaseMetrics, CaseResult, clear_cache, execute, run_case
from casgla.sweep.spec import Case, DesignPoint, SweepSpec, load_spec
from casgla.sweep.store import TABLE_COLUMNS, SweepStore, table_rows, write_csv
from casgla.sweep.worst_case import WorstGustResult, amplitude_rule, search, worst_gust

__all__ = ["TABLE_COLUMNS", "AddedMass", "Case", "CaseMetrics", "CaseResult", "DesignPoint",
           "DiskMargin", "EnvelopeResult", "GustFamily", "GustPeaks", "MassCase",
           "WorstGustResult", "amplitude_rule", "disk_margin", "envelope",
           "linear_gust_peaks", "rom_gust_peaks", "search", "worst_gust",
           "SweepResult", "SweepSession", "SweepSpec", "SweepStalledError", "SweepStore",
           "clear_cache", "execute", "load_spec", "load_sweep", "run_case", "run_sweep",
           "table_rows", "write_csv"]
