"""Validation of the unsteady section aerodynamics (``casgla.aero``).

Cases
-----
``aero.theodorsen_T``
    T1...T14 against the c = 0.5 values of REFERENCES.md section 3 and against an
    independent thin-aerofoil potential-flow evaluation of the integrals that define them.
``aero.theodorsen_Ck``
    The two-state (R.T. Jones) Wagner model against the exact C(k), 0 <= k <= 1.
``aero.wagner_step`` / ``aero.kussner_step``
    Indicial lift of a rigid section, integrated in time with the section function, after a
    step in angle of attack / a sharp-edged gust, against phi(s) / psi(s).

The potential-flow reference
----------------------------
A thin plate on -1 <= x <= 1 (semichords) whose surface has the upwash ``u(x)`` relative
to it (air through the plate, upward) carries the non-circulatory potential on its upper
side ``phi(x) = (b/pi) int u(xi) K(x, xi) dxi`` with
``K = ln |(1 - x xi + sqrt(1-x^2) sqrt(1-xi^2)) / (x - xi)|``. With x = cos(theta),
xi = cos(eta) the kernel is ``K = 2 sum_n sin(n theta) sin(n eta) / n``, so every load
integral becomes a series of products of sine moments, evaluated here exactly for
polynomial weights (truncation error of the flap terms ~ 1/N^2). Loads follow from the
linearised Bernoulli equation, ``Delta p = 2 rho (d phi/dt + Ut d phi/dX)``, plus the
quasi-steady bound-vortex loading ``2 rho Ut Q / sqrt(1 - x^2)`` with Theodorsen's Q
(Theodorsen 1935; Bisplinghoff, Ashley & Halfman 1955, ch. 5).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from casgla.aero import (
    KUSSNER,
    WAGNER,
    SectionData,
    jones_function,
    section_loads_function,
    t_functions,
    theodorsen_function,
)
from casgla.validation.report import Case, Record, record

__all__ = ["CASES", "REFERENCE_T_C05", "potential_flow_t_functions",
           "potential_flow_loads", "indicial_lift"]

# REFERENCES.md section 3, c = 0.5 (derived there, 6 decimals).
REFERENCE_T_C05 = {"T1": -0.125920, "T4": -0.614185, "T10": 1.913223, "T11": 1.299038,
                   "T12": 0.070668}
_SRC_T = "Theodorsen 1935 (NACA Rep. 496); REFERENCES.md s.3"

_N_TERMS = 20000  # sine-series terms: truncation error of the flap integrals ~ 1e-9
_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)


# ------------------------------------------------------------------------------------
# thin-aerofoil potential flow (independent of the closed forms)
# ------------------------------------------------------------------------------------
def _sine_coefficients(poly: tuple[float, ...]) -> np.ndarray:
    """s_k with ``p(cos t) sin t = sum_k s_k sin(k t)`` for p(x) = sum_m poly[m] x^m."""
    out = np.zeros(len(poly) + 2)
    cur = np.zeros(len(poly) + 2)
    cur[1] = 1.0  # sin t
    for coef in poly:
        out += coef * cur
        nxt = np.zeros_like(cur)  # multiply by cos t: sin kt cos t = (sin(k+1)t + sin(k-1)t)/2
        nxt[2:] += cur[1:-1] / 2
        nxt[1:-1] += cur[2:] / 2
        cur = nxt
    return out


def _sine_moments(poly: tuple[float, ...], t0: float, t1: float, n: np.ndarray) -> np.ndarray:
    """``int_t0^t1 p(cos t) sin t sin(n t) dt`` for every n (exact)."""
    res = np.zeros(n.shape)
    for k, s_k in enumerate(_sine_coefficients(poly)):
        if k == 0 or s_k == 0.0:
            continue
        same = n == k
        d = (k - n[~same]).astype(float)
        s = (k + n[~same]).astype(float)
        res[~same] += s_k * ((np.sin(d * t1) - np.sin(d * t0)) / (2 * d)
                             - (np.sin(s * t1) - np.sin(s * t0)) / (2 * s))
        res[same] += s_k * ((t1 - t0) / 2 - (np.sin(2 * k * t1) - np.sin(2 * k * t0)) / (4 * k))
    return res


def _theta_range(x0: float, x1: float) -> tuple[float, float]:
    return math.acos(x1), math.acos(x0)  # x = cos(theta) decreases with theta


def _phi_integral(upwash: tuple[float, ...], u_range: tuple[float, float],
                  weight: tuple[float, ...], w_range: tuple[float, float]) -> float:
    """``int_w_range weight(x) Phi(x) dx`` where ``Phi = (1/pi) int_u_range upwash K``."""
    n = np.arange(1, _N_TERMS + 1)
    w_n = _sine_moments(upwash, *_theta_range(*u_range), n)
    g_n = _sine_moments(weight, *_theta_range(*w_range), n)
    return float(2.0 / math.pi * np.sum(w_n * g_n / n))


def _downwash_34(upwash: tuple[float, ...], u_range: tuple[float, float]) -> float:
    """Theodorsen's Q per unit mode amplitude, ``(1/pi) int u sqrt((1+x)/(1-x)) dx``.

    With x = cos(eta) the integrand is u(cos eta) (1 + cos eta) d eta (smooth): Gauss.
    """
    t0, t1 = _theta_range(*u_range)
    eta = 0.5 * (t1 - t0) * _GL_X + 0.5 * (t1 + t0)
    val = np.polynomial.polynomial.polyval(np.cos(eta), upwash) * (1 + np.cos(eta))
    return float(0.5 * (t1 - t0) * np.sum(_GL_W * val) / math.pi)


def _quadrature(fun, x0: float, x1: float) -> float:
    """``int_x0^x1 fun(x) / sqrt(1 - x^2) dx`` (smooth in theta): Gauss."""
    t0, t1 = _theta_range(x0, x1)
    th = 0.5 * (t1 - t0) * _GL_X + 0.5 * (t1 + t0)
    return float(0.5 * (t1 - t0) * np.sum(_GL_W * fun(np.cos(th))))


def potential_flow_t_functions(c: float, a: float) -> dict[str, float]:
    """T1...T14 from the potential-flow integrals that define them (no closed forms).

    With F0, F1 the flap potentials per unit ``Ut delta`` and ``b delta_dot`` (upwash 1
    and x - c on c <= x <= 1) and P the potential of a rotation rate about the hinge over
    the whole chord (upwash x - c)::

        T4 = -2 int F0        T1 = -2 int F1          T10 = pi Q[F0]   T11 = 2 pi Q[F1]
        T5 = -2 pi int_c F0   T2 = -2 pi int_c F1     T6 = -2 pi int_c (x - c) F0
        T3 = -2 pi int_c (x - c) F1                   T8 = -2 int x F0 - c T4
        T7 = -2 int x F1 - c T1                       T9 = int (x - a) F0
        T13 = int (x - a) F1                          T14 = (1/pi) int (x - a) P
        T12 = T4 + 2 int_c (x - c) / sqrt(1 - x^2)

    (int: over the chord, int_c: over the flap, Q[.]: three-quarter-chord downwash).
    """
    full, flap = (-1.0, 1.0), (c, 1.0)
    f0, f1 = (1.0,), (-c, 1.0)
    t = {}
    t["T4"] = -2 * _phi_integral(f0, flap, (1.0,), full)
    t["T1"] = -2 * _phi_integral(f1, flap, (1.0,), full)
    t["T10"] = math.pi * _downwash_34(f0, flap)
    t["T11"] = 2 * math.pi * _downwash_34(f1, flap)
    t["T5"] = -2 * math.pi * _phi_integral(f0, flap, (1.0,), flap)
    t["T2"] = -2 * math.pi * _phi_integral(f1, flap, (1.0,), flap)
    t["T6"] = -2 * math.pi * _phi_integral(f0, flap, (-c, 1.0), flap)
    t["T3"] = -2 * math.pi * _phi_integral(f1, flap, (-c, 1.0), flap)
    t["T8"] = -2 * _phi_integral(f0, flap, (0.0, 1.0), full) - c * t["T4"]
    t["T7"] = -2 * _phi_integral(f1, flap, (0.0, 1.0), full) - c * t["T1"]
    t["T9"] = _phi_integral(f0, flap, (-a, 1.0), full)
    t["T13"] = _phi_integral(f1, flap, (-a, 1.0), full)
    t["T14"] = _phi_integral((-c, 1.0), full, (-a, 1.0), full) / math.pi
    t["T12"] = t["T4"] + 2 * _quadrature(lambda x: x - c, c, 1.0)
    return {f"T{i}": t[f"T{i}"] for i in range(1, 15)}


def potential_flow_loads(*, Ut: float, Ut_dot: float, Vn: float, Vn_dot: float, q: float,
                         q_dot: float, delta: float, delta_dot: float, delta_ddot: float,
                         b: float, a: float, c_h: float, rho: float
                         ) -> tuple[float, float, float]:
    """Quasi-steady thin-aerofoil loads (L, M about a, hinge moment) from potential flow.

    Same inputs and signs as :func:`casgla.aero.section_loads` (lift slope 2 pi, no gust,
    circulation at its quasi-steady value Gamma = 2 pi b Q). Returns [N/m, N m/m, N m/m].
    """
    full, flap = (-1.0, 1.0), (c_h, 1.0)
    # upwash modes relative to the plate: (polynomial in x, range, amplitude, d/dt amplitude)
    modes = [((1.0,), full, Vn, Vn_dot),
             ((-a, 1.0), full, b * q, b * q_dot),
             ((1.0,), flap, Ut * delta, Ut_dot * delta + Ut * delta_dot),
             ((-c_h, 1.0), flap, b * delta_dot, b * delta_ddot)]
    lift = mom = hinge = q34 = 0.0
    for poly, rng, v, v_dot in modes:
        lift += 2 * rho * b**2 * _phi_integral(poly, rng, (1.0,), full) * v_dot
        mom += (-2 * rho * b**3 * _phi_integral(poly, rng, (-a, 1.0), full) * v_dot
                + 2 * rho * b**2 * Ut * _phi_integral(poly, rng, (1.0,), full) * v)
        hinge += (-2 * rho * b**3 * _phi_integral(poly, rng, (-c_h, 1.0), flap) * v_dot
                  + 2 * rho * b**2 * Ut * _phi_integral(poly, rng, (1.0,), flap) * v)
        q34 += _downwash_34(poly, rng) * v
    # bound-vortex loading 2 rho Ut Q / sqrt(1 - x^2) per unit chordwise length
    load = 2 * rho * Ut * q34 * b
    lift += load * _quadrature(lambda x: np.ones_like(x), -1.0, 1.0)
    mom += -load * b * _quadrature(lambda x: x - a, -1.0, 1.0)
    hinge += -load * b * _quadrature(lambda x: x - c_h, c_h, 1.0)
    return lift, mom, hinge


# ------------------------------------------------------------------------------------
# indicial responses integrated with the section function
# ------------------------------------------------------------------------------------
def indicial_lift(kind: str, s: np.ndarray, *, speed: float = 30.0, semichord: float = 0.5,
                  rho: float = 1.225, cl_alpha: float = 2 * math.pi, a: float = -0.3,
                  amplitude: float = 0.01) -> np.ndarray:
    """Normalised lift of a rigid section after a step (``kind`` = "aoa" or "gust").

    The aerodynamic states of :func:`casgla.aero.section_loads_function` start at zero and
    are integrated (CVODES, rtol 1e-10) under a constant ``Vn = amplitude U`` (step in
    angle of attack, impulsive apparent-mass load excluded) or a constant gust
    ``wg = amplitude U``. Returns ``L(t) / (rho U b cl_alpha amplitude U)`` at the reduced
    times ``s = U t / b``.
    """
    if kind not in ("aoa", "gust"):
        raise ValueError(f"kind: 'aoa' or 'gust', got {kind!r}")
    fun = section_loads_function()
    sec = SectionData(semichord=semichord, a=a, cl_alpha=cl_alpha, cm0=0.0, cd0=0.0,
                      hinge=None)
    par = sec.parameters(rho)
    x = ca.MX.sym("x", 4)
    w0 = amplitude * speed
    kin = {"Ut": speed, "Ut_dot": 0.0, "Vn": w0 if kind == "aoa" else 0.0, "Vn_dot": 0.0,
           "q": 0.0, "q_dot": 0.0, "delta": 0.0, "delta_dot": 0.0, "delta_ddot": 0.0,
           "wg": w0 if kind == "gust" else 0.0}
    out = fun(**kin, x_aero=x, **par)
    times = np.asarray(s, dtype=float) * semichord / speed
    integ = ca.integrator("indicial", "cvodes", {"x": x, "ode": out["x_aero_dot"]}, 0.0,
                          times, {"abstol": 1e-12, "reltol": 1e-10})
    xs = np.array(integ(x0=np.zeros(4))["xf"])
    lift_f = ca.Function("lift", [x], [out["L"]])
    lift = np.array(lift_f.map(xs.shape[1])(xs)).ravel()
    return lift / (rho * speed * semichord * cl_alpha * w0)


# ------------------------------------------------------------------------------------
# cases
# ------------------------------------------------------------------------------------
def _case_t(quick: bool) -> list[Record]:
    name = "aero.theodorsen_T"
    recs = []
    t05 = t_functions(0.5, 0.0).as_dict()
    for key, ref in REFERENCE_T_C05.items():
        # REFERENCES.md quotes 6 decimals: agreement to their rounding (5e-7) < 1e-6.
        recs.append(record(name, f"{key}(c=0.5)", t05[key], ref, unit="-", tolerance=1e-6,
                           absolute=True, source="REFERENCES.md s.3"))
    for c, a in ((0.5, -0.2),) if quick else ((0.5, -0.2), (0.8, 0.3), (-0.3, -0.5)):
        closed = t_functions(c, a).as_dict()
        pot = potential_flow_t_functions(c, a)
        for key in closed:
            # series truncation ~1e-9; 1e-6 is the acceptance of the issue
            recs.append(record(name, f"{key}(c={c}, a={a}) vs potential flow", closed[key],
                               pot[key], unit="-", tolerance=1e-6, absolute=True,
                               source=_SRC_T))
    return recs


def _case_ck(quick: bool) -> list[Record]:
    name = "aero.theodorsen_Ck"
    k = np.linspace(0.0, 1.0, 501 if quick else 5001)
    exact = theodorsen_function(k)
    jones = jones_function(k)
    src = "Theodorsen 1935; R.T. Jones 1940 (NACA Rep. 681)"
    # Errors in units of the quasi-steady value C(0) = 1, so that k -> 0, where arg C -> 0,
    # is measured like every other k: |C| error, and |C| * phase error (the displacement
    # on the Nyquist plot that the phase error alone causes).
    mag = np.max(np.abs(np.abs(jones) - np.abs(exact)))
    phase = np.max(np.abs(exact) * np.abs(np.angle(jones) - np.angle(exact)))
    comp = np.max(np.abs(jones - exact))
    return [
        record(name, "max abs(abs(C_J) - abs(C)) / C(0), 0<=k<=1", mag, 0.0, unit="-",
               tolerance=0.02, source=src),
        record(name, "max abs(C) abs(arg C_J - arg C) / C(0), 0<=k<=1", phase, 0.0, unit="-",
               tolerance=0.02, source=src),
        record(name, "max abs(C_J - C) / C(0), 0<=k<=1", comp, 0.0, unit="-", tolerance=0.02,
               source=src),
    ]


def _case_step(kind: str, quick: bool) -> list[Record]:
    name = "aero.wagner_step" if kind == "aoa" else "aero.kussner_step"
    ref_fun = WAGNER if kind == "aoa" else KUSSNER
    s = np.linspace(0.0, 200.0, 201 if quick else 2001)
    lift = indicial_lift(kind, s)
    err = np.max(np.abs(lift - ref_fun(s)))
    src = f"the realised state-space model vs its own formula ({ref_fun.source})"
    # 1 % of the steady lift: the acceptance of the issue
    return [record(name, "max abs(L/L_qs - f(s)), 0<=s<=200", err, 0.0, unit="-",
                   tolerance=0.01, source=src),
            record(name, "L/L_qs at s=200", lift[-1], ref_fun(200.0), unit="-",
                   tolerance=0.01, source=src)]


CASES = (
    Case("aero.theodorsen_T", _case_t, kind="closed-form"),
    Case("aero.theodorsen_Ck", _case_ck, kind="closed-form"),
    # the strip model's indicial response against the Jones/Sears formula it realises
    Case("aero.wagner_step", lambda quick: _case_step("aoa", quick), kind="consistency"),
    Case("aero.kussner_step", lambda quick: _case_step("gust", quick), kind="consistency"),
)
