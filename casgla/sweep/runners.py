"""Case runners: ``run_case(case) -> CaseResult``, dispatched on ``case.model``.

Each runner composes the clamped-wing GLA stages of :mod:`casgla.gla.pipeline`: model
build, static aeroelastic equilibrium, linearisation (the *condition*), eigenvector ROM,
H∞ design on the ROM, then one simulation under the case's 1-cos gust. The shared stages
are cached in the worker process, keyed by what they depend on (:class:`Condition`; plus
the ROM size; plus ``Kc``, method and measurement for a design), so 80 cases at one
condition trim and linearise once per worker. The caches are bounded (least recently
used out) and guarded by a lock: a worker running several threads builds a stage once.

The full nonlinear loop is reached through :func:`simulate_nonlinear_case` only (its
model interface will change with the unified clamped/free-flight loop).
"""

from __future__ import annotations

import os
import platform
import threading
import time
import traceback
from collections import OrderedDict
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

import numpy as np

from casgla.gla.response import GLAResponse
from casgla.sweep.spec import Case, Condition, model_digest

__all__ = ["Attempt", "CaseMetrics", "CaseResult", "Stages", "clear_cache", "design_key",
           "execute", "execute_batch", "run_case", "simulate_nonlinear_case", "warm"]


# --------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CaseMetrics:
    """Peak figures of one gust response (increments from the equilibrium).

    Attributes
    ----------
    tip_peak : float
        max |tip displacement| [m].
    tip_rms : float
        Time-weighted RMS of the tip displacement over the record [m].
    root_moment_peak : float
        max |root bending moment| [N m].
    delta_max, delta_dot_max, delta_ddot_max : float
        max |δ| [rad], |δ̇| [rad/s], |δ̈| [rad/s^2] (zero in open loop).
    gamma : float or None
        Verified H∞ norm of the design (closed loop) [-].
    controller_order : int or None
        Number of controller states (closed loop).
    """

    tip_peak: float
    tip_rms: float
    root_moment_peak: float
    delta_max: float
    delta_dot_max: float
    delta_ddot_max: float
    gamma: float | None = None
    controller_order: int | None = None

    @classmethod
    def from_response(cls, r: GLAResponse, *, gamma: float | None = None,
                      order: int | None = None) -> CaseMetrics:
        t = r.t
        rms = float(np.sqrt(np.trapezoid(r.tip_z ** 2, t) / float(t[-1] - t[0])))
        return cls(float(np.max(np.abs(r.tip_z))), rms, float(np.max(np.abs(r.root_moment))),
                   float(np.max(np.abs(r.delta))), float(np.max(np.abs(r.delta_dot))),
                   float(np.max(np.abs(r.delta_ddot))), gamma, order)


@dataclass(frozen=True)
class CaseResult:
    """What running one case gave: its metrics and time histories, or its error.

    Attributes
    ----------
    case : Case
    status : {"ok", "failed"}
    metrics : CaseMetrics or None
        None when failed.
    response : GLAResponse or None
        Time histories (not kept in memory by the engine once written).
    design : GLADesign or None
        The controller of a closed-loop case (written once per design by the store).
    error : str or None
        ``"<ExceptionType>: <message>"`` of a failure.
    traceback : str or None
        Formatted traceback of a failure (empty for a failure seen only by the client,
        such as a killed worker).
    attempt : int
        1-based attempt number over all runs of the sweep folder.
    previous_errors : tuple of str
        Errors of the earlier attempts.
    timings : Mapping[str, float]
        Wall times [s]: ``stages`` (built here, 0 when cached), ``rom``, ``design``,
        ``simulate``, ``total``.
    cached : tuple of str
        Shared stages taken from the worker's cache.
    worker : str
        ``host:pid`` (and the Dask address) that ran it.
    run_id : str
        Id of the sweep run that computed it.
    design_key : str or None
        Id of the shared design (closed loop), the folder name under ``designs/``.
    """

    case: Case
    status: str
    metrics: CaseMetrics | None = None
    response: GLAResponse | None = None
    design: Any = None
    error: str | None = None
    traceback: str | None = None
    attempt: int = 1
    previous_errors: tuple[str, ...] = ()
    timings: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    cached: tuple[str, ...] = ()
    worker: str = ""
    run_id: str = ""
    design_key: str | None = None

    def __post_init__(self) -> None:
        if self.status not in ("ok", "failed"):
            raise ValueError(f"status: 'ok' or 'failed', got {self.status!r}")
        if self.status == "ok" and self.metrics is None:
            raise ValueError("metrics: an ok result needs its metrics")
        if self.status == "failed" and not self.error:
            raise ValueError("error: a failed result needs its error")
        object.__setattr__(self, "timings", MappingProxyType(dict(self.timings)))

    @property
    def id(self) -> str:
        return self.case.id

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @classmethod
    def failure(cls, case: Case, exc: BaseException, *, tb: str | None = None,
                **kw: Any) -> CaseResult:
        """A failed result from an exception."""
        msg = " ".join(str(exc).split()) or repr(exc)
        return cls(case, "failed", error=f"{type(exc).__name__}: {msg}",
                   traceback=tb if tb is not None else "", **kw)


# --------------------------------------------------------------------------------------
# per-worker cache of shared stages
# --------------------------------------------------------------------------------------
class _Cache:
    """A small LRU map whose misses are built under a lock (one build per key)."""

    def __init__(self, name: str, maxsize: int):
        self.name, self.maxsize = name, maxsize
        self._data: OrderedDict[Hashable, Any] = OrderedDict()
        self._lock = threading.RLock()

    def get(self, key: Hashable, build: Callable[[], Any]) -> tuple[Any, float]:
        """``(value, seconds spent building it here)`` (0.0 when cached)."""
        with self._lock:
            if key in self._data:
                self._data.move_to_end(key)
                return self._data[key], 0.0
            t0 = time.perf_counter()
            value = build()
            self._data[key] = value
            while len(self._data) > self.maxsize:
                self._data.popitem(last=False)
            return value, time.perf_counter() - t0

    def clear(self) -> None:
        with self._lock:
            self._data.clear()


#: Bounds: conditions (model, trim, linear model), ROMs, designs kept per worker.
_STAGES = _Cache("stages", 4)
_ROMS = _Cache("rom", 8)
_DESIGNS = _Cache("design", 32)


def clear_cache() -> None:
    """Forget this process's shared stages (tests, memory)."""
    for c in (_STAGES, _ROMS, _DESIGNS):
        c.clear()


@dataclass(frozen=True)
class Stages:
    """The shared stages of one condition: the model family's system, its equilibrium, the
    full linear model and the one the ROM is projected from (positions dropped in free
    flight)."""

    aircraft: Any
    system: Any
    eq: Any
    lin: Any
    lin_rom: Any
    loops: dict = field(default_factory=dict, compare=False)

    @property
    def strip_le_x(self) -> np.ndarray:
        return self.system.strip_le_x


def _build_stages(cond: Condition) -> Stages:
    from casgla.aircraft import load_aircraft
    from casgla.system import build_system

    here = model_digest(cond.aircraft)
    if here != cond.aircraft_digest:
        raise ValueError(f"aircraft: the model file {cond.aircraft!r} on this worker has "
                         f"digest {here}, the case was made for {cond.aircraft_digest}; "
                         f"give the workers the same file")
    ac = cond.mass.apply(load_aircraft(cond.aircraft, elements_scale=cond.elements_scale))
    system = build_system(ac)
    kw = {"speed": cond.speed, "rho": cond.rho, "gravity": cond.gravity}
    if system.family == "wing":
        kw["aoa"] = cond.aoa
    eq = system.equilibrium(**kw)
    lin = system.linearise(eq)
    lin_rom = lin.without_states(lin.output_integrators()) if system.family == "flight" \
        else lin
    return Stages(ac, system, eq, lin, lin_rom)


def _rom(case: Case, st: Stages):
    from casgla.gla.pipeline import rom_for

    return rom_for(st.system, st.eq, st.lin, n_structural=case.n_structural,
                   n_gust=case.n_gust)[0]


def _design(case: Case, st: Stages, rom):
    from casgla.control import LMI, Riccati
    from casgla.gla.design import design
    from casgla.gla.pipeline import RICCATI_EPS

    method = Riccati(regularise=RICCATI_EPS) if case.method == "riccati" else LMI()
    return design(rom, surface=case.surface, Kc=case.Kc, method=method,
                  measurement=case.measurement, surface_names=st.system.surface_names)


def design_key(case: Case) -> str:
    """Id of the design a closed-loop case uses (shared by every case that differs only
    in gust, simulation model or time grid, or that is designed at this one's point)."""
    dp = case.design_point
    at = {} if dp is None else {"speed": dp.speed, "rho": dp.rho, "aoa": dp.aoa,
                                "gravity": dp.gravity, "mass": dp.mass, "design_point": None}
    twin = replace(case, model="rom", gust_gradient=1.0, gust_amplitude=1.0, dt=0.01,
                   t_before=0.0, t_after=1.0, **at)
    return f"d{twin.id}"


@dataclass(frozen=True)
class _OpenLoop:
    """A zero-order controller: what the linear loops need of a design in open loop."""

    surface: int
    measurement: str

    def matrices(self):
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.zeros((1, 1))


# --------------------------------------------------------------------------------------
# simulations
# --------------------------------------------------------------------------------------
def _gust(case: Case, st: Stages):
    from casgla.gust import GustField, OneMinusCosine

    g = OneMinusCosine(gradient=case.gust_gradient, amplitude=case.gust_amplitude)
    return GustField(g, case.speed, st.strip_le_x, t0=case.t_before,
                     x_ref=float(np.min(st.strip_le_x)))


def simulate_nonlinear_case(case: Case, st: Stages, ctrl, gust, t: np.ndarray
                            ) -> GLAResponse:
    """Full nonlinear gust response (the one place that knows the nonlinear loop's API)."""
    from casgla.gla.nonlinear import NonlinearLoop

    closed = case.loop == "closed"
    order = ctrl.controller.order if closed else 0
    key = (order, case.measurement, ctrl.surface, case.rtol, case.atol)
    if key not in st.loops:  # one loop (and IDAS build) per worker, order and tolerance
        st.loops[key] = NonlinearLoop(st.system, st.eq, order=order,
                                      measurement=case.measurement, surface=ctrl.surface,
                                      gust="one_minus_cosine", rtol=case.rtol, atol=case.atol)
    return st.loops[key].run(t, ctrl if closed else None, gust=gust)


def _simulate(case: Case, st: Stages, rom, ctrl, gust, t: np.ndarray) -> GLAResponse:
    from casgla.gla.linear import simulate_linear, simulate_rom

    closed = case.loop == "closed"
    if case.model == "rom":
        return simulate_rom(ctrl, rom, t, gust=gust, closed=closed)
    if case.model == "linear":
        return simulate_linear(ctrl, st.lin_rom, t, gust=gust, closed=closed,
                               substeps=case.substeps)
    return simulate_nonlinear_case(case, st, ctrl, gust, t)


def _shared(case: Case) -> tuple[Stages, Any, Any, dict[str, float], list[str]]:
    """The case's stages, ROM (or None) and design (or None) from the worker's cache,
    with the time spent building each here and the names of those that were cached."""
    times: dict[str, float] = {}
    cached: list[str] = []

    def get(cache: _Cache, key: Hashable, build: Callable[[], Any]) -> Any:
        value, dt = cache.get(key, build)
        times[cache.name] = times.get(cache.name, 0.0) + dt
        if dt == 0.0:
            cached.append(cache.name)
        return value

    def rom_at(cond: Condition, st: Stages) -> Any:
        return get(_ROMS, (cond, case.n_structural, case.n_gust), lambda: _rom(case, st))

    cond = case.condition
    st = get(_STAGES, cond, lambda: _build_stages(cond))
    rom = ctrl = None
    if case.loop == "closed" or case.model == "rom":
        rom = rom_at(cond, st)
    if case.loop == "closed":
        dcond = case.design_condition
        if dcond == cond:
            dst, drom = st, rom
        else:  # a controller designed elsewhere in the envelope
            dst = get(_STAGES, dcond, lambda: _build_stages(dcond))
            drom = rom_at(dcond, dst)
        ctrl = get(_DESIGNS, design_key(case), lambda: _design(case, dst, drom))
    return st, rom, ctrl, times, cached


def run_case(case: Case) -> CaseResult:
    """Run one case (raises on failure; :func:`execute` records it).

    Returns
    -------
    CaseResult
        Status ``"ok"`` with metrics, the response and (closed loop) the design.
    """
    t0 = time.perf_counter()
    st, rom, ctrl, times, cached = _shared(case)
    closed = case.loop == "closed"
    if not closed:
        from casgla.gla.design import surface_index

        names = st.aircraft.aero.surface_names
        ctrl = _OpenLoop(surface_index(case.surface, names, len(names)), case.measurement)
    t1 = time.perf_counter()
    resp = _simulate(case, st, rom, ctrl, _gust(case, st), case.time_grid)
    times["simulate"] = time.perf_counter() - t1
    times["total"] = time.perf_counter() - t0
    met = CaseMetrics.from_response(resp, gamma=ctrl.gamma if closed else None,
                                    order=ctrl.controller.order if closed else None)
    return CaseResult(case, "ok", metrics=met, response=resp,
                      design=ctrl if closed else None, timings=times, cached=tuple(cached),
                      design_key=design_key(case) if closed else None)


def _worker_name() -> str:
    name = f"{platform.node()}:{os.getpid()}"
    try:
        from distributed import get_worker

        name += f" {get_worker().address}"
    except (ImportError, ValueError):
        pass
    return name


def execute(runner: Callable[[Case], CaseResult], case: Case, attempt: int, run_id: str,
            previous_errors: tuple[str, ...] = (), *, keep_design: bool = True
            ) -> CaseResult:
    """Run ``runner(case)`` and return its result, or a failed result with the traceback
    (this is what the engine submits; nothing raised here reaches the scheduler).
    ``keep_design=False`` drops the design from the result (the store has it already)."""
    kw = {"attempt": attempt, "run_id": run_id, "previous_errors": previous_errors,
          "worker": _worker_name()}
    try:
        res = runner(case)
        if not isinstance(res, CaseResult) or res.case.id != case.id:
            raise TypeError(f"runner: must return the CaseResult of case {case.id}, got "
                            f"{type(res).__name__}")
    except Exception as exc:  # recorded, retried by the engine
        return CaseResult.failure(case, exc, tb=traceback.format_exc(), **kw)
    if not keep_design:
        kw["design"] = None
    return replace(res, **kw)


@dataclass(frozen=True)
class Attempt:
    """One case as submitted: its attempt number, the errors before it, and whether the
    result should carry the design (the store lacks it)."""

    case: Case
    attempt: int
    previous_errors: tuple[str, ...] = ()
    keep_design: bool = True


def execute_batch(runner: Callable[[Case], CaseResult], attempts: Sequence[Attempt],
                  run_id: str) -> list[CaseResult]:
    """:func:`execute` for several cases in one task (cheap cases: one scheduler round
    trip for the lot)."""
    return [execute(runner, a.case, a.attempt, run_id, a.previous_errors,
                    keep_design=a.keep_design) for a in attempts]


def warm(cases) -> dict[str, float]:
    """Build the shared stages of ``cases`` in this process; seconds spent per stage."""
    spent = {"stages": 0.0, "rom": 0.0, "design": 0.0}
    for case in cases:
        for k, v in _shared(case)[3].items():
            spent[k] += v
    return spent
