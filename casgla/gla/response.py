"""Closed-loop (or open-loop) time histories and the GLA metrics computed from them."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

__all__ = ["GLAMetrics", "GLAResponse", "flight_outputs", "metrics"]


def flight_outputs(t: np.ndarray, outputs: Mapping[str, np.ndarray], *, speed_x: float,
                   pitch0: float, gravity: float) -> dict[str, np.ndarray]:
    """``outputs`` with the rigid-body trajectory deviations derived from them (increments
    from the trim, each (nt,)):

    * ``altitude`` [m]: the time integral of ``climb_rate`` (trapezoidal);
    * ``load_factor`` [-]: normal load factor at the body origin,
      ``(v_z' + q |v_x|) / g + cos(theta) - cos(theta_0)`` from ``v_z``, ``pitch_rate`` (q) and
      ``pitch`` (theta), with the trim's chordwise speed ``speed_x = |v_x|`` (symmetric
      motion; ``v_z'`` by central differences).
    """
    out = dict(outputs)
    if "climb_rate" in out:
        c = np.asarray(out["climb_rate"], dtype=float)
        out["altitude"] = np.concatenate([[0.0], np.cumsum(0.5 * (c[1:] + c[:-1])
                                                           * np.diff(t))])
    if {"v_z", "pitch_rate", "pitch"} <= set(out) and gravity > 0:
        az = np.gradient(np.asarray(out["v_z"], dtype=float), t) + speed_x * np.asarray(
            out["pitch_rate"], dtype=float)
        out["load_factor"] = az / gravity + np.cos(pitch0 + np.asarray(out["pitch"])) \
            - np.cos(pitch0)
    return out


@dataclass(frozen=True)
class GLAResponse:
    """Time histories of one simulation, as increments from the equilibrium.

    Attributes
    ----------
    t : ndarray (nt,)
        Times [s].
    tip_z : ndarray (nt,)
        Tip vertical displacement increment [m] (positive up).
    root_moment : ndarray (nt,)
        Root bending moment increment [N m] (tip-up positive on a right wing).
    delta, delta_dot, delta_ddot : ndarray (nt,)
        Flap angle [rad], rate [rad/s] and acceleration [rad/s^2] increments (zero in
        open loop).
    gust : ndarray (nt,)
        Gust velocity at the first strip [m/s].
    model : str
        ``"rom"``, ``"linear"`` (full-order descriptor) or ``"nonlinear"`` (full model).
    closed_loop : bool
    wall_time : float
        Integration wall time [s].
    stats : Mapping
        Integrator statistics.
    outputs : Mapping[str, ndarray]
        Further named outputs as increments from the equilibrium (e.g. a free aircraft's
        ``altitude`` [m] and ``pitch`` [rad]), each (nt,).
    rate_state : ndarray (nt,) or None
        The actuator's rate state [rad/s] where it differs from the flap rate seen by the
        wing (a flap resting at its magnitude stop).
    """

    t: np.ndarray
    tip_z: np.ndarray
    root_moment: np.ndarray
    delta: np.ndarray
    delta_dot: np.ndarray
    delta_ddot: np.ndarray
    gust: np.ndarray
    model: str
    closed_loop: bool
    wall_time: float
    stats: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    outputs: Mapping[str, np.ndarray] = field(default_factory=lambda: MappingProxyType({}))
    rate_state: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("t", "tip_z", "root_moment", "delta", "delta_dot", "delta_ddot", "gust"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != np.shape(self.t):
                raise ValueError(f"{name}: shape {a.shape}, expected {np.shape(self.t)}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name}: the {self.model} simulation produced non-finite "
                                 f"values")
            a = a.copy()
            a.flags.writeable = False
            object.__setattr__(self, name, a)
        object.__setattr__(self, "stats", MappingProxyType(dict(self.stats)))
        extra = {}
        for name, arr in dict(self.outputs).items():
            a = np.asarray(arr, dtype=float)
            if a.shape != np.shape(self.t) or not np.all(np.isfinite(a)):
                raise ValueError(f"outputs[{name!r}]: need {np.shape(self.t)} finite values, got "
                                 f"shape {a.shape}")
            a = a.copy()
            a.flags.writeable = False
            extra[name] = a
        object.__setattr__(self, "outputs", MappingProxyType(extra))

    def as_dict(self) -> dict[str, Any]:
        """Arrays by name (for npz files)."""
        out = {k: getattr(self, k) for k in ("t", "tip_z", "root_moment", "delta",
                                              "delta_dot", "delta_ddot", "gust")}
        out.update(self.outputs)
        return out


@dataclass(frozen=True)
class GLAMetrics:
    """Open- vs closed-loop figures of one gust case (reductions: 1 - closed/open).

    Attributes
    ----------
    tip_peak_open, tip_peak_closed : float
        max |tip displacement increment| [m].
    tip_peak_reduction : float
        ``1 - closed/open`` [-] (positive: the controller alleviates).
    tip_rms_open, tip_rms_closed, tip_rms_reduction : float
        RMS of the tip increment [m] and its reduction [-].
    root_moment_peak_open, root_moment_peak_closed, root_moment_peak_reduction : float
        max |root bending moment increment| [N m] and its reduction [-].
    delta_max : float
        max |δ| [rad].
    delta_dot_max : float
        max |δ̇| [rad/s].
    delta_extreme : float
        The flap angle of largest magnitude, with its sign [rad].
    gamma : float
        Verified H∞ norm of the design [-].
    hinge_moment_max : float
        max |hinge-moment increment| of the driven surface [N m] (closed loop); nan if the
        response has no ``outputs["hinge_moment"]``.
    hinge_moment_open : float
        The same in open loop [N m] (nan if absent).
    """

    tip_peak_open: float
    tip_peak_closed: float
    tip_peak_reduction: float
    tip_rms_open: float
    tip_rms_closed: float
    tip_rms_reduction: float
    root_moment_peak_open: float
    root_moment_peak_closed: float
    root_moment_peak_reduction: float
    delta_max: float
    delta_dot_max: float
    delta_extreme: float
    gamma: float
    hinge_moment_max: float = float("nan")
    hinge_moment_open: float = float("nan")


def _rms(a: np.ndarray, t: np.ndarray) -> float:
    """Time-weighted RMS (trapezoidal) [unit of a]."""
    span = float(t[-1] - t[0])
    return float(np.sqrt(np.trapezoid(a * a, t) / span))


def metrics(open_loop: GLAResponse, closed_loop: GLAResponse, *, gamma: float) -> GLAMetrics:
    """Compare two simulations of the same gust on the same time grid."""
    if open_loop.t.shape != closed_loop.t.shape or not np.allclose(open_loop.t, closed_loop.t):
        raise ValueError("open_loop, closed_loop: need the same time grid")
    t = open_loop.t

    def red(o: float, c: float, what: str) -> float:
        if o <= 0.0:
            raise ValueError(f"{what}: the open-loop response is zero; no reduction defined")
        return 1.0 - c / o

    tpo, tpc = float(np.max(np.abs(open_loop.tip_z))), float(np.max(np.abs(closed_loop.tip_z)))
    tro, trc = _rms(open_loop.tip_z, t), _rms(closed_loop.tip_z, t)
    rmo = float(np.max(np.abs(open_loop.root_moment)))
    rmc = float(np.max(np.abs(closed_loop.root_moment)))
    k = int(np.argmax(np.abs(closed_loop.delta)))

    def hpeak(r: GLAResponse) -> float:
        h = r.outputs.get("hinge_moment")
        return float("nan") if h is None else float(np.max(np.abs(h)))

    return GLAMetrics(tpo, tpc, red(tpo, tpc, "tip peak"), tro, trc, red(tro, trc, "tip RMS"),
                      rmo, rmc, red(rmo, rmc, "root moment peak"),
                      float(np.max(np.abs(closed_loop.delta))),
                      float(np.max(np.abs(closed_loop.delta_dot))),
                      float(closed_loop.delta[k]), float(gamma), hpeak(closed_loop),
                      hpeak(open_loop))
