"""Envelope robustness of the design-point controller on the full linear models
(``casgla robustness``; issue 14 part 3).

The controller designed on the ROM at the design point (speed, density, mass case) is put,
unchanged, in the loop of the full-order linear (descriptor) model of other points of the
envelope: off-design speeds and mass cases (:class:`casgla.sweep.MassCase`). At each point:

* **stability** of the closed loop: the finite eigenvalues of the loop's descriptor pencil
  ``(A_a, E_a)`` (:func:`casgla.gla.linear.descriptor_loop`), each against its own
  round-off bound (:func:`casgla.diagnostics.equilibrium_stability`); free flight: an
  unstable lateral mode the symmetric loop cannot affect is reported as such by the
  open-loop check but still counts in the closed loop's maximum real part;
* **γ**: the closed-loop H∞ norm of the design's performance channel, scalar gust (the
  design's strip weights, each strip with its *exact* arrival delay) to
  ``z = [C_perf dx; K_c δ̈]``, recomputed from the full loop's frequency response
  (:func:`frequency_peak`: a log grid, then bounded Brent around the largest grid
  values); the delays make the loop irrational, so a Hamiltonian test does not apply. The
  evaluator is checked against the Hamiltonian bisection (:func:`casgla.control.hinf_norm`)
  on rational loops in the tests;
* **gust response**: the peaks of the full linear loop for a grid of CS-25 1-cos gusts
  (:func:`casgla.sweep.gust_batch.linear_gust_peaks`), open and closed loop;
* **disk margin at the flap input** (Seiler, Packard & Gahinet 2020, balanced skew
  σ = 0 by default): the loop broken at the flap-acceleration command ``u = δ̈``,
  ``L = -K G`` in the negative-feedback convention (the controller is positive feedback,
  ``u = K y``), ``α = 1 / sup_ω |S + (σ - 1)/2|``, ``S = 1/(1 + L)``; the disk-based gain
  margin ``[(1 - α(1-σ)/2) / (1 + α(1+σ)/2), (1 + α(1-σ)/2) / (1 - α(1+σ)/2)]`` and phase
  margin. A margin is only meaningful for a stable nominal loop (it is reported as 0
  otherwise).

No structured-singular-value bound is computed here.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["DiskMargin", "EnvelopePoint", "EnvelopeResult", "LoopStability",
           "closed_loop_stability", "disk_margin", "envelope", "evaluate_point",
           "flap_loop_response", "frequency_peak", "performance_response"]

#: Default frequency grid of the margins and norms [rad/s].
DEFAULT_OMEGA = (1e-2, 1e3, 800)


# --------------------------------------------------------------------------------------
# frequency-domain tools
# --------------------------------------------------------------------------------------
def _omega(omega) -> np.ndarray:
    if omega is None:
        lo, hi, n = DEFAULT_OMEGA
        return np.logspace(np.log10(lo), np.log10(hi), n)
    w = np.asarray(omega, dtype=float).ravel()
    if w.size < 3 or np.any(w <= 0) or np.any(np.diff(w) <= 0) or not np.all(np.isfinite(w)):
        raise ValueError("omega [rad/s]: need >= 3 increasing, finite frequencies > 0")
    return w


def frequency_peak(f: Callable[[float], float], omega: np.ndarray, *, n_refine: int = 3,
                   xtol: float = 1e-7) -> tuple[float, float]:
    """``(sup f, argmax)`` of a scalar frequency function ``f(ω)`` [rad/s]: the grid
    maximum, then bounded Brent in ``log ω`` between the grid neighbours of the
    ``n_refine`` largest local grid maxima (never below the grid value)."""
    from scipy.optimize import minimize_scalar

    w = _omega(omega)
    v = np.array([f(float(x)) for x in w])
    if not np.all(np.isfinite(v)):
        raise ValueError("frequency_peak: the frequency function is not finite on the grid "
                         "(a pole on the imaginary axis?)")
    loc = [i for i in range(w.size) if (i == 0 or v[i] >= v[i - 1])
           and (i == w.size - 1 or v[i] >= v[i + 1])]
    loc = sorted(loc, key=lambda i: -v[i])[:n_refine]
    best, wbest = float(v.max()), float(w[int(np.argmax(v))])
    for i in loc:
        lo, hi = np.log(w[max(i - 1, 0)]), np.log(w[min(i + 1, w.size - 1)])
        if hi <= lo:
            continue
        r = minimize_scalar(lambda s: -f(float(np.exp(s))), bounds=(lo, hi), method="bounded",
                            options={"xatol": xtol})
        if np.isfinite(r.fun) and -r.fun > best:
            best, wbest = float(-r.fun), float(np.exp(r.x))
    return best, wbest


@dataclass(frozen=True)
class DiskMargin:
    """Disk margin of a SISO loop (see the module docstring).

    Attributes
    ----------
    alpha : float
        Disk size α [-] (0: no margin; inf: the loop is never destabilised by a disk
        perturbation).
    gain_margin : (float, float)
        Disk-based gain margin: the loop gain may vary in ``[lower, upper]`` [-] (upper
        inf when α (1 + σ)/2 >= 1).
    phase_margin : float
        Disk-based phase margin [deg].
    frequency : float
        Frequency of the smallest disk [rad/s].
    skew : float
        σ [-].
    """

    alpha: float
    gain_margin: tuple[float, float]
    phase_margin: float
    frequency: float
    skew: float = 0.0

    @property
    def gain_margin_db(self) -> tuple[float, float]:
        lo, hi = self.gain_margin
        return (20 * math.log10(lo) if lo > 0 else -math.inf,
                20 * math.log10(hi) if math.isfinite(hi) else math.inf)


def _disk(alpha: float, skew: float, freq: float) -> DiskMargin:
    a, s = float(alpha), float(skew)
    if not math.isfinite(a):
        return DiskMargin(math.inf, (0.0, math.inf), 180.0, freq, s)
    # the gains f = (1 + (1-s)/2 d) / (1 - (1+s)/2 d), |d| <= a, fill a disk (or, when the
    # pole d = 2/(1+s) is inside, the outside of one) through lo and hi on the real axis
    lo = (1 - a * (1 - s) / 2) / (1 + a * (1 + s) / 2)
    den = 1 - a * (1 + s) / 2
    if abs(den) < 1e-14:  # a half-plane Re f >= lo
        pm = math.degrees(math.acos(max(-1.0, min(1.0, lo))))
        hi = math.inf
    else:
        hi = (1 + a * (1 - s) / 2) / den
        c, r = (lo + hi) / 2, abs(hi - lo) / 2
        # unit-modulus gains e^{j phi} in the region: cos(phi) >= (1 + c^2 - r^2) / (2 c)
        # (the same bound inside a disk, c > 0, and outside one, c < 0)
        pm = 180.0 if c == 0 else math.degrees(math.acos(max(-1.0, min(1.0, (1 + c * c - r * r)
                                                                     / (2 * c)))))
        if den < 0:
            hi = math.inf
    return DiskMargin(a, (max(lo, 0.0), hi), pm, freq, s)


def disk_margin(L: Callable[[float], complex], omega=None, *, skew: float = 0.0,
                refine: bool = True) -> DiskMargin:
    """Disk margin of the SISO loop ``L(jω)`` (negative-feedback convention: the closed
    loop is ``1/(1 + L)``), from its frequency response.

    Parameters
    ----------
    L : callable
        ``L(ω)`` [rad/s] -> complex.
    omega : ndarray, optional
        Frequency grid [rad/s] (default :data:`DEFAULT_OMEGA`); the smallest disk is
        refined between grid points with ``refine``.
    skew : float
        σ in [-1, 1]: 0 balanced (``(S - T)/2``), 1 the sensitivity, -1 the complementary
        sensitivity.

    The nominal closed loop must be stable (not checked here: see
    :func:`closed_loop_stability`).
    """
    s = float(skew)
    if not (math.isfinite(s) and -1.0 <= s <= 1.0):
        raise ValueError(f"skew [-]: must be in [-1, 1], got {skew!r}")
    w = _omega(omega)

    def inv_alpha(x: float) -> float:
        lx = complex(L(x))
        return abs(1.0 / (1.0 + lx) + (s - 1) / 2)

    if refine:
        m, wm = frequency_peak(inv_alpha, w)
    else:
        v = np.array([inv_alpha(float(x)) for x in w])
        m, wm = float(v.max()), float(w[int(np.argmax(v))])
    alpha = math.inf if m == 0 else 1.0 / m
    return _disk(alpha, s, wm)


# --------------------------------------------------------------------------------------
# the loops of a design on a full linear model
# --------------------------------------------------------------------------------------
def _controller_frf(design, w: float) -> complex:
    Ak, Bk, Ck, Dk = design.matrices()
    if Ak.shape[0] == 0:
        return complex(Dk[0, 0])
    s = 1j * w
    return complex((Ck @ np.linalg.solve(s * np.eye(Ak.shape[0]) - Ak, Bk))[0, 0] + Dk[0, 0])


def flap_loop_response(design, lin) -> Callable[[float], complex]:
    """``L(ω)`` of the full-order loop broken at the flap-acceleration command, in the
    negative-feedback convention: ``L = -K G``, ``G(s) = c_y (s E - A)^-1 (B_c + s B_c1 +
    s^2 B_c2) / s^2`` (the actuator's double integrator), ``K`` the controller."""
    from casgla.gla.linear import _row

    j = design.surface
    E, A = sp.csc_matrix(lin.E, dtype=complex), sp.csc_matrix(lin.A, dtype=complex)
    bc, bc1, bc2 = (np.asarray(sp.csc_matrix(b)[:, j].todense()).ravel()
                    for b in (lin.Bc, lin.Bc1, lin.Bc2))
    cy = _row(lin.output_names, lin.C, design.measurement, "measurement")

    def L(w: float) -> complex:
        s = 1j * w
        x = spla.spsolve((s * E - A).tocsc(), (bc + s * bc1 + s * s * bc2).astype(complex))
        g = complex(cy @ x) / (s * s)
        return -_controller_frf(design, w) * g

    return L


def performance_response(design, lin, delays: np.ndarray, *, closed: bool = True
                         ) -> Callable[[float], float]:
    """``|T_zw(jω)|`` of the full-order loop (Euclidean norm over the outputs): scalar
    gust ``w`` (strip weights ``design.gust_shape``, strip ``i`` delayed by
    ``delays[i]`` [s]) to ``z = [C_perf dx; K_c δ̈]`` (the design's performance)."""
    from casgla.gla.linear import _row, descriptor_loop

    Ea, Aa, Ba, cy, (Ck, dk), k = descriptor_loop(design, lin, closed=closed)
    Ea, Aa = Ea.astype(complex), Aa.astype(complex)
    rows = [np.concatenate([_row(lin.output_names, lin.C, p, "performance"),
                            np.zeros(2 + k)]) for p in design.performance]
    # delta_ddot = dk c_y dx + C_K x_K
    rows.append(design.Kc * np.concatenate([dk * cy, np.zeros(2), np.asarray(Ck)[0]]))
    Cz = np.vstack(rows)
    g = np.asarray(design.gust_shape, dtype=float)
    tau = np.asarray(delays, dtype=float).ravel()
    if tau.shape != g.shape:
        raise ValueError(f"delays [s]: need {g.size} (one per strip), got {tau.size}")
    Ba = sp.csc_matrix(Ba)

    def T(w: float) -> float:
        s = 1j * w
        b = Ba @ (g * np.exp(-s * tau))
        x = spla.spsolve((s * Ea - Aa).tocsc(), b.astype(complex))
        return float(np.linalg.norm(Cz @ x))

    return T


@dataclass(frozen=True)
class LoopStability:
    """Stability of a (closed) loop from its pencil's finite eigenvalues.

    Attributes
    ----------
    stable : bool
        No eigenvalue right of its round-off bound.
    max_real : float
        Largest real part of the finite eigenvalues resolved beyond round-off [1/s].
    n_unstable : int
        Eigenvalues to the right of their own round-off bound (one per conjugate pair).
    unstable : tuple of complex
        Those eigenvalues [1/s] (at most 10, the largest real parts first).
    lateral : tuple of complex
        Free flight: the unstable eigenvalues whose modes are lateral (side velocity, roll
        and yaw rate dominate; :func:`casgla.gla.pipeline._lateral`) and are eigenvalues of
        the open loop too: the symmetric flap loop neither excites nor changes them.
    method : str
    """

    stable: bool
    max_real: float
    n_unstable: int
    unstable: tuple[complex, ...]
    lateral: tuple[complex, ...]
    method: str

    @property
    def symmetric_stable(self) -> bool:
        """Stable but for the lateral modes the symmetric loop does not affect."""
        return self.n_unstable == len(self.lateral)


def _pencil_check(Ea, Aa, what: str):
    from casgla.diagnostics import equilibrium_stability

    class _Pencil:
        A, E, n = Aa, Ea, Aa.shape[0]

    chk = equilibrium_stability(_Pencil, what=what)
    return chk, sorted((complex(v) for v in chk.unstable), key=lambda v: -v.real)


def closed_loop_stability(design, lin, *, closed: bool = True, system=None) -> LoopStability:
    """Stability of the full-order loop ``E_a X' = A_a X`` (see the module docstring);
    ``closed=False``: of the linear model itself (``E dx' = A dx``, the flap held at trim).

    ``system`` (free flight): classify the unstable modes that are lateral open-loop
    modes (:attr:`LoopStability.lateral`)."""
    from casgla.gla.linear import descriptor_loop

    ol_chk, ol_un = _pencil_check(sp.csc_matrix(lin.E), sp.csc_matrix(lin.A), "the open loop")
    if closed:
        Ea, Aa, *_ = descriptor_loop(design, lin, closed=True)
        chk, un = _pencil_check(Ea, Aa, "the closed loop")
    else:
        chk, un = ol_chk, ol_un
    lateral: list[complex] = []
    if un and system is not None and system.family == "flight":
        from casgla.gla.pipeline import _lateral

        for lam in un:
            # the same eigenvalue in open loop (to round-off of the two pencils)
            twin = [mu for mu in ol_un if abs(mu - lam) <= 1e-6 * max(1.0, abs(lam))]
            if twin and _lateral(system, lin, twin[0]):
                lateral.append(lam)
    return LoopStability(len(un) == 0, float(chk.max_real), len(un), tuple(un[:10]),
                         tuple(lateral), chk.method)


# --------------------------------------------------------------------------------------
# envelope points
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class EnvelopePoint:
    """The design-point controller at one point of the envelope (full linear model).

    Attributes
    ----------
    label : str
    speed, rho : float
        Flight condition [m/s, kg/m^3].
    mass : str
        Mass case name.
    open_loop : LoopStability
    closed_loop : LoopStability
    gamma : float or None
        Closed-loop H∞ norm of the performance channel (None: the loop is unstable).
    gamma_frequency : float or None
        Its frequency [rad/s].
    gamma_open : float
        The same norm in open loop (flap at trim); None if unstable.
    disk : DiskMargin or None
        At the flap input (None: unstable loop).
    peaks : Mapping[str, Mapping[str, float]]
        ``peaks[loop][output]``: the largest peak over the gust grid (``tip_z`` [m],
        ``root_moment`` [N m], ``delta`` [rad], ``delta_dot`` [rad/s]) and its H
        (``H_<output>`` [m]).
    wall_time : float
    warnings : tuple of str
    """

    label: str
    speed: float
    rho: float
    mass: str
    open_loop: LoopStability
    closed_loop: LoopStability
    gamma: float | None
    gamma_frequency: float | None
    gamma_open: float | None
    disk: DiskMargin | None
    peaks: Any
    wall_time: float
    warnings: tuple[str, ...] = ()


def evaluate_point(design, setup, *, label: str = "", gradients=None, amplitude="cs25",
                   omega=None, dt: float = 0.01, t_after: float = 4.0) -> EnvelopePoint:
    """The controller ``design`` on the full linear model of ``setup``
    (:class:`casgla.gla.pipeline.GLASetup`; its ``lin_r``): stability, γ, disk margin and
    the peaks of the full linear loop for the 1-cos gusts ``gradients`` [m] (default 21
    from 9 to 107 m; amplitude as :func:`casgla.sweep.worst_case.amplitude_rule`)."""
    from casgla.sweep.gust_batch import GustFamily, OpenLoop, linear_gust_peaks
    from casgla.sweep.worst_case import amplitude_rule

    t0 = time.perf_counter()
    lin = setup.lin_rom
    warns: list[str] = []
    if design.surface != setup.surface_index:
        raise ValueError(f"design: drives surface {design.surface}, the model's GLA surface "
                         f"is {setup.surface_index}")
    if design.gust_model.get("weight", "none") not in ("none", None):
        warns.append("the design's gust weight is not applied in gamma (unweighted gust)")
    w = _omega(omega)
    ol = closed_loop_stability(design, lin, closed=False, system=setup.system)
    cl = closed_loop_stability(design, lin, closed=True, system=setup.system)
    for nm, chk in (("open", ol), ("closed", cl)):
        if chk.lateral:
            warns.append(f"{nm} loop: {len(chk.lateral)} unstable lateral mode(s) (largest "
                         f"{chk.lateral[0].real:.4g} {chk.lateral[0].imag:+.4g}i 1/s), not "
                         f"excited or changed by the symmetric gust and flap loop")
    delays = setup.gust_delays
    gamma = wg = gamma_o = None
    disk = None
    if ol.symmetric_stable:
        gamma_o, _ = frequency_peak(performance_response(design, lin, delays, closed=False), w)
    else:
        warns.append("open loop unstable (not lateral): " + ", ".join(
            f"{v.real:.4g} {v.imag:+.4g}i (time to double {math.log(2) / v.real:.3g} s)"
            for v in [u for u in ol.unstable if u not in ol.lateral][:4]))
    if cl.symmetric_stable:
        gamma, wg = frequency_peak(performance_response(design, lin, delays), w)
        disk = disk_margin(flap_loop_response(design, lin), w)
        for what, x in (("gamma", wg), ("the smallest disk", disk.frequency)):
            if x <= w[0] * (1 + 1e-9) or x >= w[-1] * (1 - 1e-9):
                warns.append(f"{what} is attained at the end of the frequency grid "
                             f"({x:.4g} rad/s; grid {w[0]:.3g}-{w[-1]:.3g} rad/s): widen it")
    else:
        sym = [v for v in cl.unstable if v not in cl.lateral]
        warns.append(f"closed loop UNSTABLE: {cl.n_unstable} eigenvalue(s) in the right "
                     f"half-plane, max Re {cl.max_real:.4g} 1/s; not lateral: " + ", ".join(
                         f"{v.real:.4g} {v.imag:+.4g}i (time to double "
                         f"{math.log(2) / v.real:.3g} s)" for v in sym[:4]))
    H = np.linspace(9.0, 107.0, 21) if gradients is None else np.asarray(gradients, float)
    rule = amplitude_rule(amplitude, rho=setup.eq.rho)
    fam = GustFamily(H, rule(H), setup.eq.speed, setup.system.strip_le_x, dt=dt,
                     t_after=t_after)
    peaks: dict[str, dict[str, float]] = {}
    for lp, ctrl, closed in (("open", OpenLoop(design.surface, design.measurement), False),
                             ("closed", design, True)):
        if not (cl if closed else ol).symmetric_stable:
            continue
        p = linear_gust_peaks(ctrl, lin, fam, closed=closed)
        peaks[lp] = {}
        for nm, v in p.peaks.items():
            i = int(np.argmax(v))
            peaks[lp][nm] = float(v[i])
            peaks[lp][f"H_{nm}"] = float(H[i])
    return EnvelopePoint(label, float(setup.eq.speed), float(setup.eq.rho),
                         str(setup.condition.get("mass") or "nominal"), ol, cl, gamma, wg,
                         gamma_o, disk, MappingProxyType(peaks), time.perf_counter() - t0,
                         tuple(warns))


def _flag(chk: LoopStability) -> str:
    """``yes`` stable, ``lat`` stable but for lateral modes the loop does not affect,
    ``NO`` unstable."""
    return "yes" if chk.stable else ("lat" if chk.symmetric_stable else "NO")


_FLAG_WORD = {"yes": "stable", "lat": "stable but for lateral mode(s)", "NO": "UNSTABLE"}


def _stab_dict(chk: LoopStability) -> dict[str, Any]:
    def c(v):
        return [float(np.real(v)), float(np.imag(v))]

    return {"stable": chk.stable, "symmetric_stable": chk.symmetric_stable,
            "max_real": chk.max_real, "n_unstable": chk.n_unstable,
            "unstable": [c(v) for v in chk.unstable], "lateral": [c(v) for v in chk.lateral],
            "method": chk.method}


@dataclass(frozen=True)
class EnvelopeResult:
    """The envelope study: the design point and every evaluated point.

    Attributes
    ----------
    model : str
    design_condition : Mapping
        Design point (speed, rho, mass, method, Kc, ROM γ, order).
    points : tuple of EnvelopePoint
    omega : (float, float, int)
        Frequency grid of γ and the margins: first, last [rad/s], number of points.
    timings : Mapping[str, float]
    warnings : tuple of str
    """

    model: str
    design_condition: Any
    points: tuple[EnvelopePoint, ...]
    omega: tuple[float, float, int] = DEFAULT_OMEGA
    timings: Any = field(default_factory=dict)
    warnings: tuple[str, ...] = ()

    def table(self) -> str:
        head = (f"{'point':<18} {'U':>5} {'mass':<10} {'OL':>4} {'CL':>4} {'max Re CL':>10} "
                f"{'gamma OL':>9} {'gamma CL':>9} {'at w':>7} {'DM alpha':>8} {'DGM [dB]':>15} "
                f"{'DPM':>6} {'tip OL':>7} {'tip CL':>7} {'red.%':>6} {'M CL':>9}")
        lines = [head]
        for p in self.points:
            d = p.disk
            gm = "-" if d is None else f"{d.gain_margin_db[0]:.1f}/{d.gain_margin_db[1]:.1f}"
            po, pc = p.peaks.get("open", {}), p.peaks.get("closed", {})
            red = (100 * (1 - pc["tip_z"] / po["tip_z"])) if po and pc else float("nan")

            def f(v, fmt):
                return "-" if v is None else format(v, fmt)

            lines.append(
                f"{p.label:<18} {p.speed:5.1f} {p.mass:<10} "
                f"{_flag(p.open_loop):>4} {_flag(p.closed_loop):>4} "
                f"{p.closed_loop.max_real:10.3g} "
                f"{f(p.gamma_open, '9.4f')} {f(p.gamma, '9.4f')} "
                f"{f(p.gamma_frequency, '7.3g')} "
                f"{f(None if d is None else d.alpha, '8.3f')} {gm:>15} "
                f"{f(None if d is None else d.phase_margin, '6.1f')} "
                f"{f(po.get('tip_z'), '7.3f')} {f(pc.get('tip_z'), '7.3f')} {red:6.1f} "
                f"{f(pc.get('root_moment'), '9.4g')}")
        return "\n".join(lines)

    def summary(self) -> dict[str, Any]:
        pts = []
        for p in self.points:
            d = p.disk
            pts.append({
                "label": p.label, "speed": p.speed, "rho": p.rho, "mass": p.mass,
                "open_loop": _stab_dict(p.open_loop), "closed_loop": _stab_dict(p.closed_loop),
                "gamma": p.gamma, "gamma_frequency": p.gamma_frequency,
                "gamma_open": p.gamma_open,
                "disk_margin": None if d is None else {
                    "alpha": d.alpha, "gain_margin": list(d.gain_margin),
                    "gain_margin_db": list(d.gain_margin_db), "phase_margin_deg":
                    d.phase_margin, "frequency": d.frequency, "skew": d.skew},
                "peaks": {k: dict(v) for k, v in p.peaks.items()},
                "wall_time": p.wall_time, "warnings": list(p.warnings)})
        return {"model": self.model, "design_condition": dict(self.design_condition),
                "omega": list(self.omega),
                "points": pts, "timings": dict(self.timings), "warnings": list(self.warnings)}


def envelope(model: str = "uav", *, speeds: Sequence[float] | None = None,
             masses: Sequence[Any] = (), elements_scale: float = 1.0,
             method: str = "riccati", Kc: float = 1.0, n_structural: int | None = None,
             gradients=None, omega=None, log: Callable[[str], None] = print
             ) -> EnvelopeResult:
    """The design-point controller (:func:`casgla.sweep.worst_case.design_point` at the
    model's ``[flight]`` condition, nominal mass) at each speed of ``speeds`` [m/s]
    (nominal mass; default 0.85, 1 and 1.19 of the design speed) and at the design speed
    with each :class:`casgla.sweep.MassCase` of ``masses``."""
    from casgla.gla.pipeline import GLACase, prepare
    from casgla.sweep.worst_case import _condition_of, design_point

    t0 = time.perf_counter()
    setup0, d = design_point(model, elements_scale=elements_scale, method=method, Kc=Kc,
                             n_structural=n_structural, log=log)
    U0 = setup0.eq.speed
    speeds = [0.85 * U0, U0, 1.19 * U0] if speeds is None else [float(u) for u in speeds]
    for u in speeds:
        if not (math.isfinite(u) and u > 0):
            raise ValueError(f"speeds [m/s]: must be finite and > 0, got {u!r}")
    times = {"design": time.perf_counter() - t0}
    points: list[EnvelopePoint] = []
    warns: list[str] = list(setup0.warnings)
    plan = [(f"U={u:g}", u, None) for u in speeds] + [(f"mass={m.name}", U0, m)
                                                     for m in masses]
    for label, u, m in plan:
        t1 = time.perf_counter()
        if m is None and abs(u - U0) <= 1e-12 * U0:
            st = setup0
        else:
            case = GLACase(model=model, elements_scale=elements_scale, speed=u, Kc=Kc,
                           n_structural=n_structural, methods=(method,))
            st = prepare(case, mass=m, log=log)
        p = evaluate_point(d, st, label=label, gradients=gradients, omega=omega)
        times[label] = time.perf_counter() - t1
        points.append(p)
        dm = p.disk
        log(f"  {label}: closed loop {_FLAG_WORD[_flag(p.closed_loop)]} "
            f"(max Re {p.closed_loop.max_real:.4g} 1/s), gamma "
            f"{'-' if p.gamma is None else f'{p.gamma:.4f}'}, disk margin "
            f"{'-' if dm is None else f'{dm.alpha:.3f} ({dm.phase_margin:.1f} deg)'} "
            f"({times[label]:.1f} s)")
        warns += [f"{label}: {w}" for w in (*st.warnings, *p.warnings)]
    w = _omega(omega)
    return EnvelopeResult(model, MappingProxyType(_condition_of(setup0, d, method)),
                          tuple(points), (float(w[0]), float(w[-1]), int(w.size)),
                          MappingProxyType(times), tuple(dict.fromkeys(warns)))
