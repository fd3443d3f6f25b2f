"""Worst-case 1-cos gust over the CS-25 gust gradients (``casgla worst-gust``).

The search, for the open loop and the design-point controller's closed loop:

1. **ROM sweep**: the peak tip displacement and root bending moment of the reduced loop
   for every gust gradient H of a grid (CS 25.341(a): 9-107 m), all gusts in one batched
   simulation (:mod:`casgla.sweep.gust_batch`);
2. **ranking** by the peak of each metric (``rank_by``); the grid maximum is refined
   between its neighbours on the ROM (bounded Brent, :func:`refine_maximum`);
3. **full linear sweep** (optional, all H, batched BDF2): the full-order linear worst H;
4. **confirmation** of the ROM's worst ``confirm`` gradients of each metric on the full
   nonlinear model (:class:`casgla.gla.nonlinear.NonlinearLoop`, built once per loop); if
   the nonlinear maximum falls on the edge of the confirmed set, its grid neighbours are
   confirmed too (at most ``max_extra``), so the reported nonlinear worst H is a local
   maximum of the nonlinear peaks on the grid (``bracketed``) or says that it is not;
5. the **check**: is the ROM's worst H within one grid step of the full-order worst H
   (``|i_rom - i_full| <= 1``)?

**Gust amplitude.** ``amplitude="cs25"`` (default): the design gust velocity of
CS 25.341(a), ``U_ds = U_ref F_g (H/107)^(1/6)`` EAS, converted to TAS at the flight
density, with the altitude the ISA altitude of that density (:func:`isa_altitude`) and
``F_g = fg`` (default 1: the value at the maximum operating altitude, the conservative
one); above 18 288 m (60 000 ft, where the CS-25 table ends) U_ref keeps its 18 288 m value
(6.36 m/s EAS) and the result records it. A number: one peak gust velocity [m/s TAS] for
every H.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from casgla.sweep.gust_batch import (
    PEAK_OUTPUTS,
    GustFamily,
    GustPeaks,
    OpenLoop,
    RomLoop,
    linear_gust_peaks,
)

__all__ = ["AmplitudeRule", "LOOPS", "RANK_METRICS", "WorstCase", "WorstGustResult",
           "amplitude_rule", "grid_maximum", "isa_altitude", "isa_density", "refine_maximum",
           "design_point", "search", "worst_gust"]

#: Loops searched: the flap held at trim, the design-point controller in the loop.
LOOPS = ("open", "closed")
#: Metrics a search can rank by.
RANK_METRICS = ("tip_z", "root_moment")
#: Default gradient grid: 81 H from 9 to 107 m (step 1.225 m).
DEFAULT_GRADIENTS = (9.0, 107.0, 81)

# --------------------------------------------------------------------------------------
# ISA and the CS-25 amplitude
# --------------------------------------------------------------------------------------
_G0, _R = 9.80665, 287.05287           # m/s^2, J/(kg K)
_RHO0 = 1.225                           # kg/m^3
# ISA layers to 32 km: base altitude [m], base temperature [K], lapse rate [K/m]
_LAYERS = ((0.0, 288.15, -0.0065), (11000.0, 216.65, 0.0), (20000.0, 216.65, 0.001))
_ISA_TOP = 32000.0


def isa_density(altitude: float) -> float:
    """ISA density [kg/m^3] at a geopotential ``altitude`` [m] in 0...32 000 m."""
    h = float(altitude)
    if not (np.isfinite(h) and 0.0 <= h <= _ISA_TOP):
        raise ValueError(f"altitude [m]: must be in [0, {_ISA_TOP:g}], got {altitude!r}")
    rho = _RHO0
    for i, (hb, Tb, lapse) in enumerate(_LAYERS):
        top = _LAYERS[i + 1][0] if i + 1 < len(_LAYERS) else _ISA_TOP
        dh = min(h, top) - hb
        if lapse == 0.0:
            r = rho * math.exp(-_G0 * dh / (_R * Tb))
        else:
            r = rho * ((Tb + lapse * dh) / Tb) ** (-_G0 / (_R * lapse) - 1.0)
        if h <= top:
            return r
        rho = r
    return rho  # pragma: no cover  (h <= _ISA_TOP)


def isa_altitude(rho: float) -> float:
    """ISA altitude [m] of a density ``rho`` [kg/m^3] (0...32 000 m: 1.225...0.0132)."""
    from scipy.optimize import brentq

    r = float(rho)
    lo, hi = isa_density(_ISA_TOP), _RHO0
    if not (np.isfinite(r) and lo <= r <= hi):
        raise ValueError(f"rho [kg/m^3]: the ISA altitude needs a density in [{lo:.4g}, "
                         f"{hi:g}] (0-32 km), got {rho!r}")
    return float(brentq(lambda h: math.log(isa_density(h)) - math.log(r), 0.0, _ISA_TOP,
                        xtol=1e-6))


@dataclass(frozen=True)
class AmplitudeRule:
    """How the peak gust velocity follows from H (see the module docstring).

    Attributes
    ----------
    kind : {"cs25", "fixed"}
    value : float or None
        The fixed peak [m/s TAS] (``"fixed"``).
    fg : float or None
        Flight profile alleviation factor F_g [-] (``"cs25"``).
    rho : float or None
        Flight density [kg/m^3] (``"cs25"``).
    altitude : float or None
        ISA altitude of ``rho`` [m] (``"cs25"``).
    altitude_used : float or None
        Altitude of the reference gust velocity: ``altitude`` clamped to the CS-25 table
        (<= 18 288 m) [m].
    """

    kind: str
    value: float | None = None
    fg: float | None = None
    rho: float | None = None
    altitude: float | None = None
    altitude_used: float | None = None

    def __call__(self, gradient: np.ndarray) -> np.ndarray:
        """Peak gust velocity [m/s TAS] of each gradient H [m]."""
        from casgla.gust import OneMinusCosine

        H = np.atleast_1d(np.asarray(gradient, dtype=float))
        if self.kind == "fixed":
            return np.full(H.shape, float(self.value))
        return np.array([OneMinusCosine.cs25(gradient=h, altitude=self.altitude_used,
                                             fg=self.fg, density_ratio=self.rho / _RHO0
                                             ).amplitude for h in H])

    @property
    def note(self) -> str:
        if self.kind == "fixed":
            return f"fixed peak gust velocity {self.value:g} m/s TAS for every H"
        s = (f"CS 25.341(a) U_ds = U_ref F_g (H/107)^(1/6) EAS -> TAS at rho = {self.rho:g} "
             f"kg/m^3 (ISA {self.altitude:.0f} m), F_g = {self.fg:g}")
        if self.altitude_used < self.altitude:
            s += (f"; above the CS-25 table (18288 m) U_ref is taken at {self.altitude_used:g}"
                  f" m (6.36 m/s EAS)")
        return s


def amplitude_rule(amplitude: str | float, *, rho: float, fg: float = 1.0) -> AmplitudeRule:
    """The :class:`AmplitudeRule` of ``amplitude`` (``"cs25"`` or a peak [m/s TAS]) at the
    flight density ``rho`` [kg/m^3]."""
    from casgla.gust import CS25_ALTITUDE_RANGE

    if isinstance(amplitude, str):
        if amplitude != "cs25":
            raise ValueError(f"amplitude: 'cs25' or a peak gust velocity [m/s], got "
                             f"{amplitude!r}")
        if not (isinstance(fg, int | float) and 0.0 < fg <= 1.0):
            raise ValueError(f"fg [-]: the flight profile alleviation factor must be in "
                             f"(0, 1], got {fg!r}")
        alt = isa_altitude(rho)
        return AmplitudeRule("cs25", fg=float(fg), rho=float(rho), altitude=alt,
                             altitude_used=min(alt, CS25_ALTITUDE_RANGE[1]))
    v = float(amplitude)
    if not (np.isfinite(v) and v != 0.0):
        raise ValueError(f"amplitude [m/s]: a finite, non-zero peak gust velocity, got "
                         f"{amplitude!r}")
    return AmplitudeRule("fixed", value=v)


# --------------------------------------------------------------------------------------
# the search on a grid
# --------------------------------------------------------------------------------------
def grid_maximum(values: np.ndarray) -> int:
    """Index of the largest finite value (ValueError if a value is not finite)."""
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)):
        raise ValueError("values: need a 1-D array of finite values")
    return int(np.argmax(v))


def refine_maximum(f: Callable[[float], float], grid: np.ndarray, i: int, *,
                   xtol: float | None = None) -> tuple[float, float]:
    """Refine the grid maximum ``grid[i]`` of ``f`` between its neighbours.

    Bounded Brent on ``[grid[i-1], grid[i+1]]`` (one side at an end of the grid). Returns
    ``(x, f(x))``, never worse than ``(grid[i], f(grid[i]))``. ``xtol`` [unit of x]:
    default 1e-3 of the local grid step.
    """
    from scipy.optimize import minimize_scalar

    g = np.asarray(grid, dtype=float)
    if not 0 <= i < g.size:
        raise ValueError(f"i: index in 0..{g.size - 1}, got {i}")
    lo, hi = g[max(i - 1, 0)], g[min(i + 1, g.size - 1)]
    fi = float(f(float(g[i])))
    if hi <= lo:
        return float(g[i]), fi
    tol = 1e-3 * (hi - lo) / 2 if xtol is None else float(xtol)
    res = minimize_scalar(lambda x: -float(f(float(x))), bounds=(lo, hi), method="bounded",
                          options={"xatol": tol})
    if res.success and -res.fun > fi:
        return float(res.x), float(-res.fun)
    return float(g[i]), fi


@dataclass(frozen=True)
class WorstCase:
    """The worst gust of one loop by one metric, by each model.

    Attributes
    ----------
    loop : {"open", "closed"}
    metric : {"tip_z", "root_moment"}
    unit : str
    rom_index : int
        Grid index of the ROM's largest peak.
    rom_gradient, rom_peak : float
        Its H [m] and peak [unit].
    rom_refined_gradient, rom_refined_peak : float
        The ROM's maximum refined between the grid neighbours.
    linear_index, linear_gradient, linear_peak : int, float, float or None
        The full-order linear model's worst gust on the grid (None: not computed).
    nonlinear_index, nonlinear_gradient, nonlinear_peak : int, float, float or None
        The full nonlinear model's worst among the confirmed gusts.
    nonlinear_bracketed : bool or None
        Both grid neighbours of the nonlinear worst were confirmed (or it is at an end of
        the grid): it is a local maximum of the nonlinear peaks on the grid.
    within_one_step_linear, within_one_step_nonlinear : bool or None
        ``|rom_index - full_index| <= 1``.
    rom_at_nonlinear_worst : float or None
        The ROM's peak at the nonlinear worst H [unit] (its error there).
    """

    loop: str
    metric: str
    unit: str
    rom_index: int
    rom_gradient: float
    rom_peak: float
    rom_refined_gradient: float
    rom_refined_peak: float
    linear_index: int | None = None
    linear_gradient: float | None = None
    linear_peak: float | None = None
    nonlinear_index: int | None = None
    nonlinear_gradient: float | None = None
    nonlinear_peak: float | None = None
    nonlinear_bracketed: bool | None = None
    within_one_step_linear: bool | None = None
    within_one_step_nonlinear: bool | None = None
    rom_at_nonlinear_worst: float | None = None


@dataclass(frozen=True)
class WorstGustResult:
    """Everything a worst-gust search produced.

    Attributes
    ----------
    model : str
    family : str
        ``"wing"`` or ``"flight"``.
    condition : Mapping
        Speed, density, gravity, angle of attack, surface, design (method, Kc, γ).
    amplitude : AmplitudeRule
    gradients, amplitudes : ndarray (n_g,)
        The grid [m] and the peak gust velocity of each H [m/s TAS].
    sweeps : Mapping[tuple[str, str], GustPeaks]
        Key ``(model, loop)``, model ``"rom" | "linear" | "nonlinear"``; the nonlinear
        entries hold the confirmed gusts only (``confirmed``).
    confirmed : Mapping[str, ndarray]
        Grid indices confirmed on the nonlinear model, per loop.
    worst : tuple of WorstCase
    timings : Mapping[str, float]
        Wall times [s]: ``setup`` (model, equilibrium, ROM, design), ``rom_sweep`` (both
        loops, every H), ``rom_refine``, ``linear_sweep``, ``nonlinear`` (confirmation).
    warnings : tuple of str
    """

    model: str
    family: str
    condition: Any
    amplitude: AmplitudeRule
    gradients: np.ndarray
    amplitudes: np.ndarray
    sweeps: Any
    confirmed: Any
    worst: tuple[WorstCase, ...]
    timings: Any = field(default_factory=dict)
    warnings: tuple[str, ...] = ()

    def case(self, loop: str = "open", metric: str = "tip_z") -> WorstCase:
        for w in self.worst:
            if w.loop == loop and w.metric == metric:
                return w
        raise ValueError(f"loop, metric: no worst case for {loop!r}, {metric!r}; searched "
                         f"{[(w.loop, w.metric) for w in self.worst]}")

    def gla_gust(self, loop: str = "open", metric: str = "tip_z") -> dict[str, float]:
        """The worst gust as :class:`casgla.gla.pipeline.GLACase` arguments
        (``duration = 2H/U`` [s], ``amplitude`` [m/s]): the full-order worst H when it was
        confirmed, else the ROM's."""
        w = self.case(loop, metric)
        H = w.nonlinear_gradient if w.nonlinear_gradient is not None else (
            w.linear_gradient if w.linear_gradient is not None else w.rom_gradient)
        amp = float(self.amplitude(np.array([H]))[0])
        return {"duration": 2.0 * H / float(self.condition["speed"]), "amplitude": amp,
                "gradient": H}

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary (peaks per H, worst cases, timings, warnings)."""
        sweeps = {}
        for (m, lp), p in self.sweeps.items():
            sweeps[f"{m}/{lp}"] = {
                "gradients": p.gradients, "amplitudes": p.amplitudes,
                "peaks": dict(p.peaks), "peak_times": dict(p.peak_times),
                "t_end": p.t_end, "wall_time": p.wall_time, "info": dict(p.info),
                **({"indices": self.confirmed[lp]} if m == "nonlinear" else {})}
        return {"model": self.model, "family": self.family, "condition": dict(self.condition),
                "amplitude": {**{k: getattr(self.amplitude, k) for k in (
                    "kind", "value", "fg", "rho", "altitude", "altitude_used")},
                    "note": self.amplitude.note},
                "gradients": self.gradients, "amplitudes": self.amplitudes,
                "grid_step": float(np.max(np.diff(self.gradients))) if self.gradients.size > 1
                else None,
                "sweeps": sweeps, "confirmed": {k: v for k, v in self.confirmed.items()},
                "worst": [w.__dict__ for w in self.worst],
                "gla_gust": {f"{w.loop}/{w.metric}": self.gla_gust(w.loop, w.metric)
                             for w in self.worst},
                "timings": dict(self.timings), "warnings": list(self.warnings)}


_UNITS = {"tip_z": "m", "root_moment": "N m"}


def _confirm(run_one: Callable[[int], dict[str, float]], ranked: Sequence[np.ndarray],
             n_grid: int, confirm: int, max_extra: int, metrics: Sequence[str]
             ) -> tuple[list[int], dict[int, dict[str, float]]]:
    """Confirm the ``confirm`` best of each ranking, then the grid neighbours of each
    metric's nonlinear maximum while it sits on the edge of the confirmed set."""
    done: dict[int, dict[str, float]] = {}
    order: list[int] = []

    def ensure(i: int) -> None:
        if i not in done:
            done[i] = run_one(i)
            order.append(i)

    for r in ranked:
        for i in r[:confirm]:
            ensure(int(i))
    extra = 0
    for m in metrics:
        while extra < max_extra:
            best = max(done, key=lambda i: done[i][m])
            todo = [j for j in (best - 1, best + 1) if 0 <= j < n_grid and j not in done]
            if not todo:
                break
            for j in todo[:max_extra - extra]:
                ensure(j)
                extra += 1
    return order, done


def search(system, eq, rom, lin, design, *, gradients: np.ndarray,
           amplitude: AmplitudeRule, loops: Sequence[str] = LOOPS,
           rank_by: Sequence[str] = RANK_METRICS, confirm: int = 5, max_extra: int = 4,
           linear: bool = True, nonlinear: bool = True, refine: bool = True,
           t_before: float = 0.5, t_after: float = 4.0, dt: float = 0.01,
           substeps: int = 2, rtol: float = 1e-5, atol: float = 1e-6,
           model_name: str = "", condition: dict | None = None,
           log: Callable[[str], None] = print) -> WorstGustResult:
    """The worst-gust search on built stages (see the module docstring).

    Parameters
    ----------
    system : AeroelasticSystem
    eq : Equilibrium
    rom : ReducedModel
    lin : LinearModel
        The full linear model the ROM was projected from (free flight: without the inertial
        position, the second value of :func:`casgla.gla.pipeline.rom_for`).
    design : GLADesign
        The design-point controller (closed loop); its surface and measurement also set
        the open loop's held flap.
    gradients : ndarray (n_g,)
        Increasing gust gradients H [m].
    amplitude : AmplitudeRule
    loops : subset of :data:`LOOPS`
    rank_by : subset of :data:`RANK_METRICS`
        Metrics ranked; the worst ``confirm`` of each are confirmed (their union).
    confirm : int
        Gusts confirmed on the nonlinear model per metric and loop (>= 1).
    max_extra : int
        Further neighbours confirmed per loop to bracket the nonlinear maximum (>= 0).
    linear, nonlinear, refine : bool
        Run the full linear sweep, the nonlinear confirmation, the ROM refinement.
    t_before, t_after, dt : float
        Record: time before the gust, after it, sample time [s].
    substeps : int
        BDF2 steps per sample of the full linear sweep.
    rtol, atol : float
        IDAS tolerances of the nonlinear confirmation.
    """
    from casgla.gla.nonlinear import NonlinearLoop
    from casgla.gust import GustField, OneMinusCosine

    H = np.asarray(gradients, dtype=float).ravel()
    if H.size < 2 or np.any(np.diff(H) <= 0):
        raise ValueError("gradients [m]: need >= 2 strictly increasing gust gradients")
    bad = [lp for lp in loops if lp not in LOOPS]
    if bad or not loops:
        raise ValueError(f"loops: a non-empty subset of {LOOPS}, got {list(loops)}")
    bad = [m for m in rank_by if m not in RANK_METRICS]
    if bad or not rank_by:
        raise ValueError(f"rank_by: a non-empty subset of {RANK_METRICS}, got {list(rank_by)}")
    if not (isinstance(confirm, int) and confirm >= 1):
        raise ValueError(f"confirm [-]: gusts confirmed per metric, an integer >= 1, got "
                         f"{confirm!r}")
    if not (isinstance(max_extra, int) and max_extra >= 0):
        raise ValueError(f"max_extra [-]: an integer >= 0, got {max_extra!r}")
    amps = amplitude(H)
    x_le = np.asarray(system.strip_le_x, dtype=float)
    fam = GustFamily(H, amps, eq.speed, x_le, t_before, t_after, dt)
    times: dict[str, float] = {"rom_sweep": 0.0, "rom_refine": 0.0, "linear_sweep": 0.0,
                               "nonlinear": 0.0}
    warns: list[str] = []
    sweeps: dict[tuple[str, str], GustPeaks] = {}
    confirmed: dict[str, np.ndarray] = {}
    worst: list[WorstCase] = []
    open_ctrl = OpenLoop(design.surface, design.measurement)
    x_ref = float(x_le.min())
    loop_nl = None
    for lp in loops:
        closed = lp == "closed"
        ctrl = design if closed else open_ctrl
        t0 = time.perf_counter()
        rl = RomLoop(ctrl, rom, dt=dt, closed=closed)
        if rl.max_real > 1e-9 * max(1.0, abs(rl.max_real)):
            warns.append(f"{lp} loop: the reduced loop is unstable (max Re lambda = "
                         f"{rl.max_real:.4g} 1/s); its peaks grow with the record length")
        pr = rl.peaks(fam)
        times["rom_sweep"] += time.perf_counter() - t0
        sweeps["rom", lp] = pr
        log(f"  {lp} loop, ROM: {H.size} gusts in {time.perf_counter() - t0:.2f} s")
        if linear:
            t0 = time.perf_counter()
            pl = linear_gust_peaks(ctrl, lin, fam, closed=closed, substeps=substeps)
            times["linear_sweep"] += time.perf_counter() - t0
            sweeps["linear", lp] = pl
            log(f"  {lp} loop, full linear: {H.size} gusts in {time.perf_counter() - t0:.1f} s")
        # nonlinear confirmation of the ROM's worst
        done: dict[int, dict[str, float]] = {}
        if nonlinear:
            t0 = time.perf_counter()
            if loop_nl is None:
                loop_nl = NonlinearLoop(system, eq, order=design.controller.order,
                                        measurement=design.measurement, surface=design.surface,
                                        gust="one_minus_cosine", rtol=rtol, atol=atol)

            def run_one(j: int, closed=closed, lp=lp, loop_nl=loop_nl) -> dict[str, float]:
                g = GustField(OneMinusCosine(gradient=float(H[j]), amplitude=float(amps[j])),
                              eq.speed, x_le, t0=t_before, x_ref=x_ref)
                tj = fam.grid(j)
                r = loop_nl.run(tj, design if closed else None, gust=g)
                vals = {"tip_z": r.tip_z, "root_moment": r.root_moment, "delta": r.delta,
                        "delta_dot": r.delta_dot}
                out = {k: float(np.max(np.abs(v))) for k, v in vals.items()}
                out.update({f"t_{k}": float(tj[int(np.argmax(np.abs(v)))])
                            for k, v in vals.items()})
                out["wall"] = r.wall_time
                log(f"  {lp} loop, nonlinear H = {H[j]:.2f} m: tip {out['tip_z']:.4g} m, "
                    f"root moment {out['root_moment']:.4g} N m ({r.wall_time:.1f} s)")
                return out

            ranked = [np.argsort(-pr.peaks[m], kind="stable") for m in rank_by]
            order, done = _confirm(run_one, ranked, H.size, confirm, max_extra, rank_by)
            idx = np.array(sorted(order))
            confirmed[lp] = idx
            sweeps["nonlinear", lp] = GustPeaks(
                "nonlinear", closed, H[idx], amps[idx],
                {k: [done[i][k] for i in idx] for k in PEAK_OUTPUTS},
                {k: [done[i][f"t_{k}"] for i in idx] for k in PEAK_OUTPUTS}, fam.t_end[idx],
                float(sum(done[i]["wall"] for i in idx)), {"rtol": rtol, "atol": atol})
            times["nonlinear"] += time.perf_counter() - t0
        for m in rank_by:
            i_r = grid_maximum(pr.peaks[m])
            hr, vr = float(H[i_r]), float(pr.peaks[m][i_r])
            if refine:
                t0 = time.perf_counter()

                def f(h: float, m=m, rl=rl) -> float:
                    sub = GustFamily(np.array([h]), amplitude(np.array([h])), eq.speed, x_le,
                                     t_before, t_after, dt)
                    return float(rl.peaks(sub).peaks[m][0])

                hr, vr = refine_maximum(f, H, i_r)
                times["rom_refine"] += time.perf_counter() - t0
            kw: dict[str, Any] = {}
            if linear:
                pl = sweeps["linear", lp]
                i_l = grid_maximum(pl.peaks[m])
                kw.update(linear_index=i_l, linear_gradient=float(H[i_l]),
                          linear_peak=float(pl.peaks[m][i_l]),
                          within_one_step_linear=bool(abs(i_l - i_r) <= 1))
            if done:
                i_n = max(done, key=lambda i: done[i][m])
                br = all(j in done for j in (i_n - 1, i_n + 1) if 0 <= j < H.size)
                kw.update(nonlinear_index=int(i_n), nonlinear_gradient=float(H[i_n]),
                          nonlinear_peak=float(done[i_n][m]), nonlinear_bracketed=br,
                          within_one_step_nonlinear=bool(abs(i_n - i_r) <= 1),
                          rom_at_nonlinear_worst=float(pr.peaks[m][i_n]))
                if not br:
                    warns.append(f"{lp} loop, {m}: the nonlinear maximum (H = {H[i_n]:.2f} m) "
                                 f"is on the edge of the confirmed gusts after {max_extra} "
                                 f"extra runs: the nonlinear worst H may lie further out")
            wc = WorstCase(lp, m, _UNITS[m], int(i_r), float(H[i_r]), float(pr.peaks[m][i_r]),
                           hr, vr, **kw)
            worst.append(wc)
            for what, ok, hf in (("full linear", wc.within_one_step_linear, wc.linear_gradient),
                                 ("nonlinear", wc.within_one_step_nonlinear,
                                  wc.nonlinear_gradient)):
                if ok is False:
                    warns.append(f"{lp} loop, {m}: the ROM's worst H ({wc.rom_gradient:.2f} m) "
                                 f"is more than one grid step from the {what} worst H "
                                 f"({hf:.2f} m)")
        for (mdl, lpp), p in sweeps.items():
            if lpp != lp:
                continue
            for m in rank_by:
                late = p.late_peaks[m]
                if late.size:
                    warns.append(f"{lp} loop, {mdl}, {m}: {late.size} peak(s) at the end of "
                                 f"their record (H = {p.gradients[late[0]]:.2f} m ...): "
                                 f"lengthen t_after")
    return WorstGustResult(model_name, system.family, MappingProxyType(dict(condition or {})),
                           amplitude, H, amps, MappingProxyType(sweeps),
                           MappingProxyType(confirmed), tuple(worst),
                           MappingProxyType(times), tuple(dict.fromkeys(warns)))


def design_point(model: str, *, elements_scale: float = 1.0, speed: float | None = None,
                 rho: float | None = None, mass=None, method: str = "riccati",
                 Kc: float = 1.0, n_structural: int | None = None,
                 log: Callable[[str], None] = print):
    """The GLA pipeline's stages and design-point controller
    (:func:`casgla.gla.pipeline.prepare` and :func:`~casgla.gla.pipeline.make_designs`:
    the ROM, gust delays and regularised Riccati or exact LMI of ``casgla gla``).

    Returns ``(setup, design)``.
    """
    from casgla.gla.pipeline import GLACase, make_designs, prepare

    if method not in ("riccati", "lmi"):
        raise ValueError(f"method: 'riccati' or 'lmi', got {method!r}")
    case = GLACase(model=model, elements_scale=elements_scale, speed=speed, rho=rho, Kc=Kc,
                   n_structural=n_structural, methods=(method,))
    setup = prepare(case, mass=mass, log=log)
    d = make_designs(setup, log=log)[method]
    return setup, d


def _condition_of(setup, d, method: str) -> dict[str, Any]:
    c = setup.condition
    return {"speed": setup.eq.speed, "rho": setup.eq.rho, "gravity": setup.eq.gravity,
            "aoa": setup.eq.aoa, "surface": c["surface"], "mass": c.get("mass"),
            "method": method, "Kc": float(setup.case.Kc), "gamma": float(d.gamma),
            "controller_order": int(d.controller.order), "rom_m": int(setup.rom.m),
            "n_full": int(setup.lin.n), "elements_scale": float(setup.case.elements_scale),
            "rom_frf_tip_gust_max_rel_error": setup.rom_info["frf_tip_gust_max_rel_error"]}


def worst_gust(model: str = "uav", *, elements_scale: float = 1.0,
               gradients: np.ndarray | None = None, amplitude: str | float = "cs25",
               fg: float = 1.0, method: str = "riccati", Kc: float = 1.0,
               n_structural: int | None = None, log: Callable[[str], None] = print,
               **kw: Any) -> WorstGustResult:
    """Worst-gust search of an embedded model (or model file) at its ``[flight]``
    condition: :func:`design_point` then :func:`search` (whose keywords ``kw`` takes).

    ``gradients`` default: :data:`DEFAULT_GRADIENTS` (81 H, 9-107 m).
    """
    t0 = time.perf_counter()
    setup, d = design_point(model, elements_scale=elements_scale, method=method, Kc=Kc,
                            n_structural=n_structural, log=log)
    setup_time = time.perf_counter() - t0
    H = np.linspace(DEFAULT_GRADIENTS[0], DEFAULT_GRADIENTS[1], DEFAULT_GRADIENTS[2]) \
        if gradients is None else np.asarray(gradients, dtype=float)
    rule = amplitude_rule(amplitude, rho=setup.eq.rho, fg=fg)
    log(f"  gust amplitude: {rule.note}")
    res = search(setup.system, setup.eq, setup.rom, setup.lin_rom, d, gradients=H,
                 amplitude=rule, model_name=model, condition=_condition_of(setup, d, method),
                 log=log, **kw)
    warns = tuple(dict.fromkeys((*setup.warnings, *res.warnings)))
    return dataclasses.replace(res, timings=MappingProxyType({"setup": setup_time,
                                                              **res.timings}),
                               warnings=warns)
