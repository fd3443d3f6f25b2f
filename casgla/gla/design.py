"""H∞ gust-load-alleviation design on a real reduced model (paper Sec. 3).

The design plant is the paper's augmented plant (:func:`casgla.control.gla_plant`): the
reduced model ``eta' = A eta + Bc δ + Bc1 δ̇ + Bc2 δ̈ + Bg w_g`` of one control surface,
the double-integrator actuator ``[δ, δ̇]`` with ``u = δ̈``, performance
``z = [C_z eta; K_c u]`` and one measurement ``y``.

**One scalar gust.** The reduced model has one gust column per strip; the design plant
drives them all by one scalar gust ``w_g`` (weights ``gust_shape``, default 1 on every
strip). Each strip meets the gust at its own time: with ``gust_delays`` (arrival delays
[s], e.g. ``(x_le - min x_le) / U``) the strips are grouped by delay (at most
:data:`MAX_DELAY_GROUPS` groups; a group's delays span at most
:data:`GROUP_PHASE` / ω_max, ω_max the ROM's highest modal frequency, so that no strip's
phase is off by more than ``GROUP_PHASE / 2`` in the ROM's band) and each later group is
driven through a second-order Padé approximation of its mean delay *relative to the first
group's*: a delay common to the whole gust input does not change the H∞ norm
(``|exp(-jωT)| = 1``), and leaving it out keeps the design plant free of the stiff Padé
poles (``~3.5/T``) that millisecond delays would bring.
On a clamped unswept wing every delay is zero; on an aircraft the tail meets the gust
``l_t / U`` later (0.13 s on the UAV at 59 m/s), which changes the low-frequency gust
response by a factor up to 2.6 near the phugoid. The closed-loop simulations always apply
each strip's exact delay (:class:`casgla.gust.GustField`).

**Gust weight.** ``gust_weight="none"`` (the paper's formulation): the H∞ criterion weights
every frequency alike. ``"von_karman"``: the scalar gust is the output of the Von Kármán
rational filter (:meth:`casgla.gust.VonKarman.rational_filter`, scale ``length_scale``)
normalised to unit gain at zero frequency, so the criterion weights the frequencies by the
turbulence spectrum's shape (the paper's turbulence model; the H∞ norm then is a gain from
unit white noise through that shape).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import control as ct
import numpy as np

from casgla.control import LMI, Controller, GeneralisedPlant, gla_plant, synthesise
from casgla.io import write_json

__all__ = ["GLADesign", "GROUP_PHASE", "GUST_WEIGHTS", "MAX_DELAY_GROUPS", "ReducedLike",
           "design", "gust_model", "hinge_plant_row", "surface_index"]

#: Spectral weights of the design gust (see the module docstring).
GUST_WEIGHTS = ("none", "von_karman")
#: Most delay groups of the design gust (each adds a second-order Padé filter).
MAX_DELAY_GROUPS = 4
#: Largest spread of the delays within a group times the ROM's highest frequency [rad].
GROUP_PHASE = 0.25


class ReducedLike(Protocol):
    """What the design needs of a reduced model (``casgla.rom.ReducedModel`` or
    :class:`casgla.gla.modal.ModalModel`)."""

    A: np.ndarray
    Bc: np.ndarray
    Bc1: np.ndarray
    Bc2: np.ndarray
    Bg: np.ndarray
    C: np.ndarray
    output_names: tuple[str, ...]



@dataclass(frozen=True)
class GLADesign:
    """A verified H∞ GLA controller and the plant it was designed on.

    Attributes
    ----------
    controller : casgla.control.Controller
        ``δ̈ = K(s) y`` (positive feedback; input named ``y_<measurement>``, output
        ``delta_ddot``).
    plant : casgla.control.GeneralisedPlant
        The design plant (states ``q_0..q_{m-1}, delta, delta_dot``).
    gamma : float
        Verified closed-loop H∞ norm on the design plant [-].
    Kc : float
        Input-shaping weight on ``u = δ̈`` [-].
    method : str
        Synthesis strategy name (``"riccati"``, ``"lmi"``, ``"constrained-lmi"``).
    surface : int
        Index of the control surface driven (column of ``Bc``).
    measurement : str
        Measured output (a row name of the reduced model's ``C``).
    performance : tuple of str
        Regulated outputs.
    performance_weights : tuple of float
        Weight of each regulated output in ``z`` [m per output unit: the tip row's 1
        makes ``z`` a length].
    gust_shape : ndarray (n_strips,)
        Weights of the design gust on the strips' gust columns [-].
    limits : tuple of (float or None, float or None)
        ``(delta_max [rad], rate_max [rad/s])`` of a constrained design, else (None, None).
    hinge_max : float or None
        Hinge-moment limit of a constrained design [N m] (increment from the equilibrium),
        else None.
    gust_model : Mapping
        How the design gust reaches the strips: delay groups and their Padé delays [s],
        the spectral weight (:func:`gust_model`).
    """

    controller: Controller
    plant: GeneralisedPlant
    gamma: float
    Kc: float
    method: str
    surface: int
    measurement: str
    performance: tuple[str, ...]
    gust_shape: np.ndarray
    limits: tuple[float | None, float | None] = (None, None)
    gust_model: dict = field(default_factory=dict)
    hinge_max: float | None = None
    performance_weights: tuple[float, ...] | None = None

    def __post_init__(self):
        if self.performance_weights is None:
            object.__setattr__(self, "performance_weights", (1.0,) * len(self.performance))

    @property
    def measurement_name(self) -> str:
        """Name of the controller input."""
        return f"y_{self.measurement}"

    def save(self, path: str | Path) -> Path:
        """Write ``<path>.json`` (settings) with the controller and plant beside it
        (``<path>_controller.*``, ``<path>_plant.*``)."""
        path = Path(path)
        self.controller.save(path.with_name(path.name + "_controller"))
        self.plant.save(path.with_name(path.name + "_plant"))
        meta = {"gamma": self.gamma, "Kc": self.Kc, "method": self.method,
                "surface": self.surface, "measurement": self.measurement,
                "performance": list(self.performance), "gust_shape": self.gust_shape,
                "limits": list(self.limits), "gust_model": dict(self.gust_model),
                "hinge_max": self.hinge_max,
                "performance_weights": list(self.performance_weights)}
        return write_json(path.with_suffix(".json"), meta, force=True)

    @classmethod
    def load(cls, path: str | Path) -> GLADesign:
        """Read a design written by :meth:`save`."""
        path = Path(path)
        meta = json.loads(path.with_suffix(".json").read_text())
        return cls(Controller.load(path.with_name(path.name + "_controller")),
                   GeneralisedPlant.load(path.with_name(path.name + "_plant")),
                   float(meta["gamma"]), float(meta["Kc"]), meta["method"],
                   int(meta["surface"]), meta["measurement"], tuple(meta["performance"]),
                   np.asarray(meta["gust_shape"], dtype=float), tuple(meta["limits"]),
                   dict(meta.get("gust_model", {})), meta.get("hinge_max"),
                   tuple(float(v) for v in meta.get("performance_weights",
                                                    [1.0] * len(meta["performance"]))))

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Controller ``(Ak, Bk, Ck, Dk)``: ``xk' = Ak xk + Bk y``, ``δ̈ = Ck xk + Dk y``."""
        s = self.controller.system
        return tuple(np.asarray(m, dtype=float) for m in (s.A, s.B, s.C, s.D))


def surface_index(surface: str | int, names: Sequence[str] | None, n_surfaces: int) -> int:
    """Index of a control surface given by name (needs ``names``) or by index."""
    if isinstance(surface, str):
        if names is None:
            raise ValueError(f"surface: {surface!r} given by name but no surface names were "
                             f"passed (surface_names=...); or give its index 0..{n_surfaces-1}")
        names = list(names)
        if surface not in names:
            raise ValueError(f"surface: unknown control surface {surface!r}; the model has "
                             f"{names}")
        return names.index(surface)
    if isinstance(surface, int | np.integer) and not isinstance(surface, bool):
        if 0 <= int(surface) < n_surfaces:
            return int(surface)
    raise ValueError(f"surface: must be a surface name or an index in 0..{n_surfaces - 1}, "
                     f"got {surface!r}")


def performance_weight_vector(performance: Sequence[str],
                              weights: Sequence[float] | None) -> np.ndarray:
    """The weights of the regulated outputs (default all 1), checked: one finite weight
    >= 0 per output, not all 0 [m per output unit]."""
    if weights is None:
        return np.ones(len(performance))
    wz = np.asarray(weights, dtype=float).ravel()
    if wz.shape != (len(performance),) or not np.all(np.isfinite(wz)) \
            or np.any(wz < 0) or not np.any(wz > 0):
        raise ValueError(f"performance_weights [m per output unit]: need {len(performance)} "
                         f"finite weights >= 0 (one per performance output "
                         f"{tuple(performance)}), not all 0; got {weights!r}")
    return wz


def _row(rom: ReducedLike, name: str, what: str) -> np.ndarray:
    names = list(rom.output_names)
    if not isinstance(name, str) or name not in names:
        raise ValueError(f"{what}: unknown output {name!r}; the reduced model's outputs are "
                         f"{names}")
    return np.asarray(rom.C, dtype=float)[names.index(name)]


def _pade2(T: float) -> ct.StateSpace:
    """Second-order Padé approximation of the delay ``exp(-s T)``."""
    return ct.ss(ct.tf([T * T / 12.0, -T / 2.0, 1.0], [T * T / 12.0, T / 2.0, 1.0]))


def gust_model(Bg: np.ndarray, gust_shape: np.ndarray, *, delays: np.ndarray | None = None,
               weight: str = "none", speed: float | None = None,
               length_scale: float = 750.0, omega_max: float | None = None
               ) -> tuple[np.ndarray, ct.StateSpace | None, dict]:
    """Design-gust input of a reduced model: grouped gust columns, the filter from the
    scalar gust to the groups (Padé delays, spectral weight) and its record.

    Parameters
    ----------
    Bg : ndarray (m, n_strips)
    gust_shape : ndarray (n_strips,)
    delays : ndarray (n_strips,), optional
        Arrival delay of each strip [s] (>= 0); None: all zero.
    weight : {"none", "von_karman"}
    speed : float
        Flight speed [m/s] (for ``"von_karman"``).
    length_scale : float
        Von Kármán scale L [m].
    omega_max : float, optional
        Highest frequency the design model resolves [rad/s] (> 0): strips whose delays
        span less than ``GROUP_PHASE / omega_max`` share a group. None: 5 ms.

    Returns
    -------
    Bg_groups : ndarray (m, n_groups)
    gust_filter : control.StateSpace or None
        Scalar gust -> group inputs (None: one undelayed group, no weight).
    record : dict
    """
    if weight not in GUST_WEIGHTS:
        raise ValueError(f"gust_weight: must be one of {GUST_WEIGHTS}, got {weight!r}")
    ns = Bg.shape[1]
    tau = np.zeros(ns) if delays is None else np.asarray(delays, dtype=float).ravel()
    if tau.shape != (ns,) or not np.all(np.isfinite(tau)) or np.any(tau < 0):
        raise ValueError(f"gust_delays [s]: need {ns} finite delays >= 0, got shape "
                         f"{tau.shape}")
    if omega_max is not None and not (np.isfinite(omega_max) and omega_max > 0):
        raise ValueError(f"omega_max [rad/s]: must be finite and > 0, got {omega_max!r}")
    span = 5e-3 if omega_max is None else GROUP_PHASE / float(omega_max)
    # groups: strips within `span` of a group's first member, at most MAX_DELAY_GROUPS
    # (merged by quantile beyond that)
    order = np.argsort(tau)
    groups: list[list[int]] = []
    for i in order:
        if groups and tau[i] - tau[groups[-1][0]] <= span:
            groups[-1].append(int(i))
        else:
            groups.append([int(i)])
    if len(groups) > MAX_DELAY_GROUPS:
        edges = np.quantile(tau, np.linspace(0, 1, MAX_DELAY_GROUPS + 1))
        lab = np.clip(np.searchsorted(edges, tau, side="right") - 1, 0, MAX_DELAY_GROUPS - 1)
        groups = [np.flatnonzero(lab == k).tolist() for k in range(MAX_DELAY_GROUPS)
                  if np.any(lab == k)]
    g = np.asarray(gust_shape, dtype=float)
    cols, means, parts = [], [], []
    t_ref = float(np.mean(tau[groups[0]]))  # common delay: no effect on the H∞ norm
    for grp in groups:
        cols.append(Bg[:, grp] @ g[grp])
        T = float(np.mean(tau[grp])) - t_ref
        means.append(T)
        parts.append(_pade2(T) if T > 1e-6 else ct.ss([], [], [], [[1.0]]))
    Bgg = np.column_stack(cols)
    record = {"delays_s": means, "reference_delay_s": t_ref,
              "group_sizes": [len(gp) for gp in groups],
              "group_span_s": span, "delay_approximation": "Pade (2, 2)", "weight": weight}
    F = None if len(groups) == 1 and means[0] <= 1e-6 else ct.append(*parts)
    if F is not None:
        F = ct.ss(F.A, F.B @ np.ones((len(groups), 1)), F.C, F.D @ np.ones((len(groups), 1)))
    if weight == "von_karman":
        from casgla.gust import VonKarman

        if speed is None or not (np.isfinite(speed) and speed > 0):
            raise ValueError("speed [m/s]: the Von Karman weight needs the flight speed > 0")
        rf = VonKarman(sigma=1.0, length_scale=length_scale).rational_filter(speed)
        W = ct.ss(rf.A, rf.B, rf.C, rf.D)
        W = W * (1.0 / float(np.asarray(ct.dcgain(W)).ravel()[0]))
        record["length_scale_m"] = float(length_scale)
        F = W if F is None and len(groups) == 1 else ct.series(W, F if F is not None
                                                               else ct.ss([], [], [], [[1.0]]))
    return Bgg, F, record


def hinge_plant_row(plant: GeneralisedPlant, hinge, surface: int, *, name: str | None = None,
                    speed: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The hinge moment of ``surface`` as an output ``e = c x + d u`` of a GLA design plant.

    Parameters
    ----------
    plant : GeneralisedPlant
        Built by :func:`design` (states ``[q (m), delta, delta_dot, gust filter]``).
    hinge : casgla.hinge.LinearOutputs
        Hinge-moment rows on the reduced states (``LinearOutputs.project(rom.V)``).
    surface : int
        Index of the driven surface.
    name : str, optional
        Row of ``hinge`` (default: the row of ``surface``).
    speed : float, optional
        Flight speed [m/s]: scale of a negligible direct gust feedthrough (below).

    Returns
    -------
    c : ndarray (n_states,)
        [N m per unit state] (``q`` rows, ``Dc`` on δ, ``Dc1`` on δ̇).
    d : ndarray (1,)
        Feedthrough of ``u = δ̈`` [N m s^2/rad].

    Raises
    ------
    ValueError
        If the hinge moment has an instantaneous gust feedthrough (the energy-to-peak gain
        would be infinite) or the rows do not fit the plant.
    """
    i = hinge.index(name) if name is not None else surface
    m = hinge.C.shape[1]
    iq = [plant.state_index(f"q_{k}") for k in range(m)]
    if iq != list(range(m)):
        raise ValueError(f"hinge: {m} reduced states do not match the plant's states "
                         f"{plant.states[:m + 2]}...")
    # a direct gust feedthrough makes the energy-to-peak gain infinite. Lift along the local
    # wind gives a small one (the gust tilts the lift at once: apparent-mass response of
    # the accelerations). It is dropped from the design row when a gust on every strip
    # moves the hinge at once by less than 1e-3 of what a flap deflection of the gust's
    # angle (1/U rad per m/s) does
    dg = float(np.abs(hinge.Dg[i]).sum())
    if dg > 0.0:
        ok = speed is not None and np.isfinite(speed) and speed > 0 \
            and dg * speed <= 1e-3 * abs(hinge.Dc[i, surface])
        if not ok:
            raise ValueError(f"hinge: the hinge moment has a direct gust feedthrough "
                             f"({dg:.3g} N m per m/s; flap {abs(hinge.Dc[i, surface]):.3g} "
                             f"N m per rad, speed {speed} m/s); its energy-to-peak bound is "
                             f"infinite")
    c = np.zeros(plant.n_states)
    c[:m] = hinge.C[i]
    c[plant.state_index("delta")] = hinge.Dc[i, surface]
    c[plant.state_index("delta_dot")] = hinge.Dc1[i, surface]
    return c, np.array([hinge.Dc2[i, surface]])


def design(rom: ReducedLike, *, surface: str | int, Kc: float = 1.0, method: Any = None,
           measurement: str = "tip_z", performance: Sequence[str] = ("tip_z",),
           performance_weights: Sequence[float] | None = None,
           gust_shape: np.ndarray | None = None,
           surface_names: Sequence[str] | None = None,
           gust_delays: np.ndarray | None = None, gust_weight: str = "none",
           speed: float | None = None, length_scale: float = 750.0,
           hinge=None, hinge_max: float | None = None) -> GLADesign:
    """Synthesise and verify an H∞ GLA controller on a real reduced model.

    Parameters
    ----------
    rom : ReducedModel
        Real reduced model (fields ``A, Bc, Bc1, Bc2, Bg, C, output_names``).
    surface : str or int
        Control surface (name, with ``surface_names``, or column index of ``Bc``).
    Kc : float
        Weight on ``u = δ̈`` in ``z = [C_z eta; K_c u]`` (paper: 1); finite and > 0.
    method : strategy, optional
        ``Riccati(regularise=...)``, ``LMI()`` (default: the exact solution of the
        noise-free, singular problem) or ``ConstrainedLMI(delta_max=, rate_max=,
        gust_energy=)``.
    measurement : str
        Measured output, a name in ``rom.output_names`` (tip displacement [m] or root
        bending moment [N m]).
    performance : sequence of str
        Regulated outputs ``C_z`` (names in ``rom.output_names``).
    performance_weights : sequence of float, optional
        One finite weight >= 0 per regulated output (not all 0), the rows of ``C_z`` are
        scaled by them [m per output unit]; default all 1. E.g. ``("tip_z", "pitch")``
        with ``(1, 2)`` counts 1 rad of pitch deviation like 2 m of tip deflection.
    gust_shape : ndarray (n_strips,), optional
        Weights of the scalar design gust on each strip's gust column (default all 1).
    surface_names : sequence of str, optional
        Names of the columns of ``Bc`` (e.g. ``aircraft.aero.surface_names``).
    gust_delays : ndarray (n_strips,), optional
        Arrival delay of the gust at each strip [s] (module docstring); None: none.
    gust_weight : {"none", "von_karman"}
        Spectral weight of the design gust (module docstring; the paper's: none).
    speed, length_scale : float
        Flight speed [m/s] and Von Kármán scale [m] of the ``"von_karman"`` weight.
    hinge : casgla.hinge.LinearOutputs, optional
        Hinge-moment rows on the reduced states (needed with ``hinge_max``).
    hinge_max : float, optional
        Hinge-moment limit [N m] (increment from the equilibrium) added to the peak outputs
        of a limit strategy (``ConstrainedLMI`` or ``WeightedLimits``,
        :func:`hinge_plant_row`); > 0.

    Returns
    -------
    GLADesign

    Raises
    ------
    ValueError
        Bad ``Kc``, unknown ``surface``, ``measurement`` or ``performance``, a wrong
        ``gust_shape``.
    casgla.control.SynthesisError
        The synthesis or its verification failed.
    """
    try:
        kc = float(Kc)
    except (TypeError, ValueError):
        kc = float("nan")
    if not np.isfinite(kc) or kc <= 0.0:
        raise ValueError(f"Kc [-]: the weight on the flap acceleration must be finite and > 0, "
                         f"got {Kc!r}")
    Bc = np.asarray(rom.Bc, dtype=float)
    js = surface_index(surface, surface_names, Bc.shape[1])
    c_meas = _row(rom, measurement, "measurement")
    if isinstance(performance, str):
        performance = (performance,)
    performance = tuple(performance)
    if not performance:
        raise ValueError("performance: at least one regulated output is required")
    c_perf = np.vstack([_row(rom, p, "performance") for p in performance])
    wz = performance_weight_vector(performance, performance_weights)
    c_perf = wz[:, None] * c_perf
    Bg = np.asarray(rom.Bg, dtype=float)
    if gust_shape is None:
        g = np.ones(Bg.shape[1])
    else:
        g = np.asarray(gust_shape, dtype=float).ravel()
        if g.shape != (Bg.shape[1],) or not np.all(np.isfinite(g)) or not np.any(g):
            raise ValueError(f"gust_shape [-]: need {Bg.shape[1]} finite weights (one per "
                             f"strip), not all zero; got shape {g.shape}")
    if method is None:
        method = LMI()
    lam = np.linalg.eigvals(np.asarray(rom.A, dtype=float))
    osc = np.abs(lam[np.abs(lam.imag) > 1e-9 * np.maximum(np.abs(lam), 1e-300)])
    w_top = float(osc.max()) if osc.size else float(np.abs(lam).max(initial=0.0))
    Bgg, gfilt, grec = gust_model(Bg, g, delays=gust_delays, weight=gust_weight, speed=speed,
                                  length_scale=length_scale,
                                  omega_max=w_top if w_top > 0 else None)
    gust_names = ("w_g",) if Bgg.shape[1] == 1 else tuple(f"w_g_{k}" for k in
                                                          range(Bgg.shape[1]))
    if gfilt is not None:
        gfilt = ct.ss(gfilt.A, gfilt.B, gfilt.C, gfilt.D, inputs=["w_g"],
                      outputs=list(gust_names) if Bgg.shape[1] > 1 else ["w_g_in"])
        if Bgg.shape[1] == 1:
            gust_names = ("w_g_in",)
    plant = gla_plant(rom.A, Bc[:, js], np.asarray(rom.Bc1)[:, js], np.asarray(rom.Bc2)[:, js],
                      Bgg if Bgg.shape[1] > 1 else Bgg[:, 0], c_meas, c_perf, Kc=kc,
                      meas=(f"y_{measurement}",), perf=tuple(f"z_{p}" for p in performance),
                      gusts=gust_names, gust_filter=gfilt)
    hmax = None
    if hinge_max is not None:
        hmax = float(hinge_max)
        if not (np.isfinite(hmax) and hmax > 0):
            raise ValueError(f"hinge_max [N m]: must be finite and > 0, got {hinge_max!r}")
        if hinge is None:
            raise ValueError("hinge: hinge_max needs the reduced hinge-moment rows "
                             "(casgla.hinge.LinearOutputs.project(rom.V))")
        if not hasattr(method, "peak_outputs"):
            raise ValueError(f"hinge_max: applies to a limit strategy (ConstrainedLMI, "
                             f"WeightedLimits), not {type(method).__name__}")
        import dataclasses

        c, d = hinge_plant_row(plant, hinge, js, speed=speed)
        extra = {nm: (cc, dd, b) for nm, cc, dd, b in (method.peak_outputs or ())}
        extra["hinge_moment"] = (c, d, hmax)
        method = dataclasses.replace(method, peak_outputs=extra)
    ctrl = synthesise(plant, method)
    limits = (getattr(method, "delta_max", None), getattr(method, "rate_max", None))
    return GLADesign(controller=ctrl, plant=plant, gamma=float(ctrl.gamma_verified), Kc=kc,
                     method=ctrl.method, surface=js, measurement=measurement,
                     performance=performance, gust_shape=g, limits=limits, gust_model=grec,
                     hinge_max=hmax, performance_weights=tuple(float(v) for v in wz))
