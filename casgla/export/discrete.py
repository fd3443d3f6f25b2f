"""Discrete-time controllers: Tustin with prewarping, and a check of the rate against the
controller's poles.

**Tustin with prewarping.** ``s <- (w_p / tan(w_p T / 2)) (z - 1)/(z + 1)`` at the sample
time ``T = 1 / rate``: the bilinear map of the state space with the warped step
``T' = 2 tan(w_p T / 2) / w_p`` (python-control's ``sample``; ``T' = T`` without
prewarping). The discrete frequency response equals the continuous one exactly at
``w_p`` (test), and everywhere else it is the continuous one at the warped frequency
``(2/T') tan(w T / 2)``.

**Rate check.** Tustin maps a controller pole ``lam`` to ``z = (1 + lam T'/2) / (1 -
lam T'/2)``, the pole of a continuous system at ``s_eq = ln(z) / T``. For ``|lam| T`` small
``s_eq = lam (1 + (lam T)^2 / 12 + ...)`` (plus ``(w_p T)^2 / 12`` from prewarping): the
fastest poles are the worst mapped. :func:`pole_check` computes the exact relative error
``|s_eq - lam| / |lam|`` of every pole; the rate is refused when the largest exceeds the
tolerance (default 1 %, i.e. ``|lam|max T`` about 0.35, a rate of about 2.9 ``|lam|max``
[Hz per rad/s] or a Nyquist frequency of 9 ``|lam|max``). Below that the step response of
the discrete controller is the continuous one within the trapezoidal rule's error
``(T^2 t / 12) C (w_p^2 I - A^2) e^{A t} B`` (docs/export.md; test).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import control as ct
import numpy as np

__all__ = ["DEFAULT_POLE_TOLERANCE", "DiscreteController", "PoleCheck", "RateTooLowError",
           "discretise", "pole_check", "pole_mapping_error", "warped_step"]

#: Largest relative error of a pole's Tustin image (see the module docstring).
DEFAULT_POLE_TOLERANCE = 0.01


class RateTooLowError(ValueError):
    """The sampling rate maps a controller pole worse than the tolerance."""


def _rate(rate: float) -> float:
    if isinstance(rate, bool) or not isinstance(rate, int | float | np.integer | np.floating):
        raise ValueError(f"rate [Hz]: must be a finite number > 0, got {rate!r}")
    r = float(rate)
    if not (math.isfinite(r) and r > 0):
        raise ValueError(f"rate [Hz]: must be finite and > 0, got {rate!r}")
    return r


def warped_step(rate: float, prewarp: float | None) -> float:
    """The bilinear map's step ``T' = 2 tan(w_p T / 2) / w_p`` [s] (``T`` without
    prewarping).

    Raises
    ------
    ValueError
        ``prewarp`` [rad/s] not in [0, pi rate) (it must lie below the Nyquist frequency).
    """
    T = 1.0 / _rate(rate)
    if prewarp is None or prewarp == 0.0:
        return T
    w = float(prewarp)
    nyq = math.pi / T
    if not (math.isfinite(w) and 0.0 < w < nyq):
        raise ValueError(f"prewarp [rad/s]: must be in [0, {nyq:.6g}) (below the Nyquist "
                         f"frequency pi * rate), got {prewarp!r}")
    return 2.0 * math.tan(0.5 * w * T) / w


def pole_mapping_error(poles: np.ndarray, rate: float, prewarp: float | None) -> np.ndarray:
    """Relative error ``|ln(z)/T - lam| / |lam|`` of each pole's Tustin image (0 for a pole
    at the origin, inf for one mapped to infinity)."""
    T = 1.0 / _rate(rate)
    Tw = warped_step(rate, prewarp)
    lam = np.asarray(poles, dtype=complex).ravel()
    out = np.zeros(lam.size)
    for i, p in enumerate(lam):
        if p == 0:
            continue
        den = 1.0 - 0.5 * p * Tw
        if den == 0:
            out[i] = math.inf
            continue
        z = (1.0 + 0.5 * p * Tw) / den
        out[i] = abs(np.log(z) / T - p) / abs(p) if z != 0 else math.inf
    return out


@dataclass(frozen=True)
class PoleCheck:
    """How well a rate maps a controller's poles.

    Attributes
    ----------
    rate : float
        Sampling rate [Hz].
    tolerance : float
        Largest accepted relative pole error [-].
    max_error : float
        Largest relative error of a pole's image [-].
    worst_pole : complex
        The pole with that error [rad/s].
    fastest_pole : float
        Largest pole magnitude [rad/s].
    min_rate : float
        Smallest rate [Hz] meeting the tolerance with the same prewarping.
    """

    rate: float
    tolerance: float
    max_error: float
    worst_pole: complex
    fastest_pole: float
    min_rate: float

    @property
    def ok(self) -> bool:
        return self.max_error <= self.tolerance

    def record(self) -> dict:
        return {"rate_hz": self.rate, "tolerance": self.tolerance, "ok": self.ok,
                "max_relative_pole_error": self.max_error,
                "worst_pole_rad_s": [self.worst_pole.real, self.worst_pole.imag],
                "fastest_pole_rad_s": self.fastest_pole, "min_rate_hz": self.min_rate}


def pole_check(poles: np.ndarray, rate: float, *, prewarp: float | None = None,
               tolerance: float = DEFAULT_POLE_TOLERANCE) -> PoleCheck:
    """Relative Tustin error of the poles at ``rate`` and the smallest rate meeting
    ``tolerance`` (bisection on log rate; the error decreases with the rate)."""
    if not (isinstance(tolerance, float | int) and 0 < tolerance < 1):
        raise ValueError(f"tolerance [-]: must be in (0, 1), got {tolerance!r}")
    lam = np.asarray(poles, dtype=complex).ravel()
    err = pole_mapping_error(lam, rate, prewarp)
    k = int(np.argmax(err)) if err.size else 0
    fastest = float(np.max(np.abs(lam))) if lam.size else 0.0

    def worst(r: float) -> float:
        e = pole_mapping_error(lam, r, prewarp)
        return float(np.max(e)) if e.size else 0.0

    if fastest == 0.0:
        min_rate = 0.0
    else:
        # rates must stay above prewarp / pi (below it the prewarp passes Nyquist)
        lo = 1.000001 * prewarp / math.pi if prewarp else 1e-6 * fastest
        hi = max(rate, lo)
        while worst(hi) > tolerance:
            hi *= 2.0
        if worst(lo) <= tolerance:
            min_rate = lo
        else:
            for _ in range(60):
                mid = math.sqrt(lo * hi)
                lo, hi = (mid, hi) if worst(mid) > tolerance else (lo, mid)
            min_rate = hi
    return PoleCheck(float(rate), float(tolerance), float(err[k]) if err.size else 0.0,
                     complex(lam[k]) if lam.size else 0j, fastest, min_rate)


@dataclass(frozen=True)
class DiscreteController:
    """``y_k = C x_k + D u_k``, ``x_{k+1} = A x_k + B u_k`` at ``rate``.

    Attributes
    ----------
    A, B, C, D : ndarray
        Discrete matrices, shapes (n, n), (n, n_u), (n_y, n), (n_y, n_u).
    rate : float
        Sampling rate [Hz]; ``dt = 1 / rate`` [s].
    prewarp : float or None
        Prewarping frequency [rad/s] (None: plain Tustin).
    inputs, outputs, states : tuple of str
        Signal names.
    check : PoleCheck
        The rate check of the continuous poles.
    continuous : tuple of ndarray
        The continuous ``(A, B, C, D)`` it was made from.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    rate: float
    prewarp: float | None
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    states: tuple[str, ...]
    check: PoleCheck
    continuous: tuple[np.ndarray, ...] = field(repr=False, default=())

    @property
    def dt(self) -> float:
        return 1.0 / self.rate

    def step(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One update: ``(y, x_next)``.

        Each entry is summed left to right over ``[C | D] [x; u]`` (``[A | B]``), the
        order of the generated C code (:func:`casgla.export.c_source`), with no fused
        multiply-add: the two agree to the last bit where the C compiler does not contract
        (ISO C mode of GCC), and to round-off elsewhere.
        """
        xu = np.concatenate([x, u])
        y = np.cumsum(self._CD * xu, axis=1)[:, -1] if xu.size else np.zeros(self.C.shape[0])
        xn = np.cumsum(self._AB * xu, axis=1)[:, -1] if self.A.shape[0] else np.zeros(0)
        return y, xn

    @functools.cached_property
    def _CD(self) -> np.ndarray:
        return np.hstack([self.C, self.D])

    @functools.cached_property
    def _AB(self) -> np.ndarray:
        return np.hstack([self.A, self.B])

    def simulate(self, u: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
        """Outputs for inputs ``u`` of shape (n_steps, n_u) from ``x0`` (default 0);
        returns shape (n_steps, n_y)."""
        u = np.asarray(u, dtype=float).reshape(len(u), -1)
        if u.shape[1] != self.B.shape[1]:
            raise ValueError(f"u: need {self.B.shape[1]} input column(s), got {u.shape[1]}")
        x = np.zeros(self.A.shape[0]) if x0 is None else np.asarray(x0, dtype=float)
        y = np.empty((u.shape[0], self.C.shape[0]))
        for k in range(u.shape[0]):
            y[k], x = self.step(x, u[k])
        return y


def discretise(sys: ct.StateSpace, rate: float, *, prewarp: float | None = None,
               tolerance: float = DEFAULT_POLE_TOLERANCE, allow_pole_error: bool = False,
               names: Sequence[Sequence[str]] | None = None) -> DiscreteController:
    """Tustin discretisation with optional prewarping, after the rate check.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous controller.
    rate : float
        Sampling rate [Hz], > 0.
    prewarp : float or None
        Prewarping frequency [rad/s], in [0, pi rate); None or 0: none.
    tolerance : float
        Largest accepted relative error of a pole's image (:func:`pole_check`).
    allow_pole_error : bool
        Discretise even when the check fails (the check is kept in the result).
    names : (inputs, outputs, states), optional
        Signal names (default: those of ``sys``).

    Raises
    ------
    RateTooLowError
        The check fails and ``allow_pole_error`` is false; the message gives the
        smallest acceptable rate.
    """
    if not sys.isctime():
        raise ValueError("sys: must be a continuous-time system")
    r = _rate(rate)
    Tw = warped_step(r, prewarp)  # validates prewarp
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    for nm, m in (("A", A), ("B", B), ("C", C), ("D", D)):
        if not np.all(np.isfinite(m)):
            raise ValueError(f"sys: the controller's {nm} matrix is not finite")
    poles = np.linalg.eigvals(A) if A.size else np.zeros(0, dtype=complex)
    chk = pole_check(poles, r, prewarp=prewarp, tolerance=tolerance)
    if not chk.ok and not allow_pole_error:
        raise RateTooLowError(
            f"rate [Hz]: {r:g} Hz maps the controller pole {chk.worst_pole:.6g} rad/s with a "
            f"{100 * chk.max_error:.3g} % error (tolerance {100 * tolerance:g} %); use a rate "
            f">= {chk.min_rate:.6g} Hz (fastest pole {chk.fastest_pole:.6g} rad/s), or reduce "
            f"the controller's fast modes")
    if A.shape[0]:
        from scipy.signal import cont2discrete

        Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), Tw, method="bilinear")
    else:
        Ad, Bd, Cd, Dd = A, B, C, D
    if names is None:
        names = (tuple(sys.input_labels), tuple(sys.output_labels), tuple(sys.state_labels))
    ins, outs, sts = (tuple(str(n) for n in ns) for ns in names)
    return DiscreteController(np.asarray(Ad), np.asarray(Bd), np.asarray(Cd), np.asarray(Dd),
                              r, None if not prewarp else float(prewarp), ins, outs, sts,
                              chk, (A, B, C, D))
