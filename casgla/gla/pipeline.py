"""The whole GLA loop for either model family: equilibrium → linearise → ROM → H∞ designs →
closed loops (reduced, full linear, full nonlinear) under a 1-cos gust and Von Kármán
turbulence.

The same code serves a clamped wing and a free-flying aircraft
(:mod:`casgla.system`): the family is taken from the model definition (a free definition
with thrust flies; anything else is clamped at its boundary node). In free flight thrust and
the trim surface are held at their trim values, the GLA flap is the control, and the ROM
keeps the longitudinal rigid-body modes the gust excites (short period, phugoid, real
plunge/pitch modes) with the structural and gust modes (:func:`rom_for`).

Used by the ``casgla gla`` command, the validation case ``gla.full_nonlinear``, the sweeps
and the ``studies/*_gla`` studies.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
import scipy.sparse as sp

from casgla import _interrupt
from casgla.aircraft import load_aircraft
from casgla.control import LMI, ConstrainedLMI, Riccati, SynthesisError
from casgla.gla.design import GLADesign, design, performance_weight_vector
from casgla.gla.linear import simulate_linear, simulate_rom
from casgla.gla.nonlinear import NonlinearLoop
from casgla.gla.response import GLAMetrics, GLAResponse, flight_outputs, metrics
from casgla.gust import GustField, OneMinusCosine, VonKarman
from casgla.system import AeroelasticSystem, Equilibrium, build_system

__all__ = ["GLACase", "GLARun", "GLASetup", "METHODS", "evaluate", "make_designs", "prepare",
           "rom_for", "run_gla", "summary", "table"]

#: Synthesis methods of the loop, in the order they are run.
METHODS = ("riccati", "lmi", "constrained")
#: Regularisation of the singular noise-free plant for the Riccati design (sensor noise and
#: process noise of this weight; docs/control.md section 3).
RICCATI_EPS = 1e-4


@dataclass(frozen=True)
class GLACase:
    """Inputs of one GLA run (SI units, radians).

    Attributes
    ----------
    model : str
        Embedded model name or TOML path.
    elements_scale : float
        Mesh refinement factor for :func:`casgla.aircraft.load_aircraft` (> 0).
    family : {"wing", "flight"} or None
        Model family; None: from the definition (:func:`casgla.system.family_of`).
    speed, rho, gravity : float or None
        Flight condition [m/s, kg/m^3, m/s^2]; None: the model's ``[flight]`` table.
    aoa : float or None
        Root angle of attack of a clamped wing [rad] (None: the model's); a free aircraft
        trims its own, so giving it there is an error.
    surface : str or None
        GLA surface; None: the model's ``flight.gla_surface``.
    Kc : float
        Weight on the flap acceleration [-] (> 0).
    performance : tuple of str
        Regulated outputs of the H∞ criterion (names of the model's outputs: ``tip_z``,
        ``root_moment``; in free flight also ``pitch``, ``pitch_rate``, ``v_z``,
        ``climb_rate``); the paper's: the tip alone.
    performance_weights : tuple of float or None
        Their weights in ``z`` [m per output unit] (None: all 1); e.g. ``("tip_z",
        "pitch")`` with ``(1, 2)`` penalises the rigid-body pitch deviation alongside the
        tip.
    gust_weight : {"none", "von_karman"}
        Spectral weight of the design gust (:mod:`casgla.gla.design`; the paper: none).
    gust_delays : bool
        Give the design plant each strip's gust arrival delay (Padé, grouped); False: every
        strip meets the gust at once in the design (the simulations always apply them).
    methods : tuple of str
        Subset of :data:`METHODS`.
    n_structural, n_gust, n_aero : int or None
        ROM size: oscillatory modes (2 real states each), real gust modes and real
        aerodynamic-lag modes (None: the reducer's defaults; see :func:`rom_for`).
    rom_band : (float, float) or None
        Frequency band of the ROM's oscillatory modes [rad/s] (None: the family's default).
    rigid_modes : bool
        Free flight: retain the longitudinal rigid-body modes (short period, phugoid, real
        longitudinal modes) as explicit targets.
    amplitude : float or None
        1-cos peak gust velocity [m/s]; None: ``amplitude_fraction * speed``.
    amplitude_fraction : float
        Peak as a fraction of the flight speed (paper: 0.14).
    duration : float
        1-cos gust duration [s] (paper: 4 s).
    sigma_fraction : float
        Von Kármán RMS as a fraction of the 1-cos peak [-].
    length_scale : float
        Von Kármán scale L [m] (paper: 750 m).
    vk_duration : float
        Turbulence record length [s].
    vk_dt : float
        Sample spacing of the turbulence record [s] (linear between samples).
    seed : int
        Seed of the turbulence record.
    delta_max, rate_max : float or None
        Flap limits of the constrained design [rad, rad/s]; None: ``limit_fraction`` of
        the peaks of the unconstrained LMI design's reduced closed loop under the 1-cos
        gust.
    limit_fraction : float
        See ``delta_max``; in (0, 1].
    hinge_max : float or None
        Hinge-moment limit of the constrained design [N m] (increment of the GLA surface's
        hinge moment from the equilibrium, energy-to-peak like the flap limits); None: not
        limited.
    riccati_eps : float or None
        Regularisation ε of the Riccati design (default :data:`RICCATI_EPS`; its γ is
        that of the regularised plant, and a Riccati design more than 0.5 % above the LMI
        optimum is warned about); None: the ε-continuation to the given plant's optimum.
    rtol, atol : float
        IDAS tolerances of the nonlinear simulations.
    dt : float
        Output sample time [s].
    settle : float
        Simulated time after the 1-cos gust [s].
    """

    model: str = "patil_wing"
    elements_scale: float = 1.0
    family: str | None = None
    speed: float | None = None
    rho: float | None = None
    aoa: float | None = None
    gravity: float | None = None
    surface: str | None = None
    Kc: float = 1.0
    performance: tuple[str, ...] = ("tip_z",)
    performance_weights: tuple[float, ...] | None = None
    gust_weight: str = "none"
    gust_delays: bool = True
    methods: tuple[str, ...] = METHODS
    n_structural: int | None = None
    n_gust: int | None = None
    n_aero: int | None = None
    rom_band: tuple[float, float] | None = None
    rigid_modes: bool = True
    amplitude: float | None = None
    amplitude_fraction: float = 0.14
    duration: float = 4.0
    sigma_fraction: float = 0.25
    length_scale: float = 750.0
    vk_duration: float = 30.0
    vk_dt: float = 0.05
    seed: int = 0
    delta_max: float | None = None
    rate_max: float | None = None
    limit_fraction: float = 0.6
    hinge_max: float | None = None
    riccati_eps: float | None = RICCATI_EPS
    rtol: float = 1e-5
    atol: float = 1e-6
    dt: float = 0.01
    settle: float = 6.0

    def __post_init__(self) -> None:
        for m in self.methods:
            if m not in METHODS:
                raise ValueError(f"methods: unknown method {m!r}; choose from {METHODS}")
        if not self.methods:
            raise ValueError(f"methods: at least one of {METHODS}")
        from casgla.gla.design import GUST_WEIGHTS

        if self.gust_weight not in GUST_WEIGHTS:
            raise ValueError(f"gust_weight: must be one of {GUST_WEIGHTS}, got "
                             f"{self.gust_weight!r}")
        if isinstance(self.performance, str) or not self.performance:
            raise ValueError(f"performance: a tuple of one or more output names, got "
                             f"{self.performance!r}")
        performance_weight_vector(self.performance, self.performance_weights)
        if self.family not in (None, "wing", "flight"):
            raise ValueError(f"family: 'wing', 'flight' or None, got {self.family!r}")
        if not (0.0 < self.limit_fraction <= 1.0):
            raise ValueError(f"limit_fraction [-]: must be in (0, 1], got {self.limit_fraction}")
        for nm, v, unit in (("duration", self.duration, "s"),
                            ("vk_duration", self.vk_duration, "s"),
                            ("length_scale", self.length_scale, "m"), ("dt", self.dt, "s"),
                            ("vk_dt", self.vk_dt, "s"), ("settle", self.settle, "s"),
                            ("sigma_fraction", self.sigma_fraction, "-"),
                            ("amplitude_fraction", self.amplitude_fraction, "-"),
                            ("elements_scale", self.elements_scale, "-"),
                            ("rtol", self.rtol, "-"), ("atol", self.atol, "-")):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{nm} [{unit}]: must be finite and > 0, got {v!r}")
        if self.riccati_eps is not None and not (np.isfinite(self.riccati_eps)
                                                 and 0 < self.riccati_eps <= 1):
            raise ValueError(f"riccati_eps [-]: must be in (0, 1] or None, got "
                             f"{self.riccati_eps!r}")
        if self.amplitude is not None and not (np.isfinite(self.amplitude)
                                               and self.amplitude > 0):
            raise ValueError(f"amplitude [m/s]: must be finite and > 0, got {self.amplitude!r}")
        for nm in ("n_structural", "n_gust", "n_aero"):
            v = getattr(self, nm)
            if v is not None and not (isinstance(v, int | np.integer) and v >= 0):
                raise ValueError(f"{nm}: number of modes must be an integer >= 0, got {v!r}")
        for nm, v, unit in (("delta_max", self.delta_max, "rad"),
                            ("rate_max", self.rate_max, "rad/s"),
                            ("hinge_max", self.hinge_max, "N m")):
            if v is not None and not (np.isfinite(v) and v > 0):
                raise ValueError(f"{nm} [{unit}]: must be finite and > 0, got {v!r}")
        if (self.delta_max is not None or self.rate_max is not None
                or self.hinge_max is not None) and "constrained" not in self.methods:
            raise ValueError("delta_max, rate_max, hinge_max: actuator limits apply to the "
                             "constrained design only; add 'constrained' to the methods")


@dataclass(frozen=True)
class GLARun:
    """Everything a GLA run produced.

    Attributes
    ----------
    case : GLACase
    family : str
    condition : Mapping
        Flight condition used (speed, rho, aoa, gravity), equilibrium figures, gust
        parameters, limits.
    rom_info : Mapping
        Reducer, size, eigenvalues, retained modes, ROM-vs-full errors.
    designs : Mapping[str, GLADesign]
    responses : Mapping[tuple[str, str, str], GLAResponse]
        Key ``(gust, model, method)``: gust ``"one_minus_cosine"`` or ``"von_karman"``,
        model ``"rom" | "linear" | "nonlinear"``, method a design name or ``"open"``.
    metrics : Mapping[tuple[str, str, str], GLAMetrics]
        Same keys (closed loops only).
    timings : Mapping[str, float]
        Wall times of the stages [s].
    warnings : tuple of str
        Everything that makes a number doubtful (unstable equilibrium or ROM, a growing
        response, a limit exceeded): printed and written with the results.
    """

    case: GLACase
    family: str
    condition: Mapping[str, Any]
    rom_info: Mapping[str, Any]
    designs: Mapping[str, GLADesign]
    responses: Mapping[tuple[str, str, str], GLAResponse]
    metrics: Mapping[tuple[str, str, str], GLAMetrics]
    timings: Mapping[str, float] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()


# --------------------------------------------------------------------------------------
def _condition(case: GLACase, system: AeroelasticSystem) -> dict[str, Any]:
    ac = system.aircraft
    fc = ac.flight
    keys = ("speed", "rho", "gravity") + (("aoa",) if system.family == "wing" else ())
    if system.family == "flight" and case.aoa is not None:
        raise ValueError("aoa: a free-flying aircraft trims its own angle of attack; give the "
                         "speed and density only")
    out: dict[str, Any] = {}
    for key in keys:
        v = getattr(case, key)
        if v is None:
            if fc is None:
                raise ValueError(f"{key}: model {ac.name!r} has no [flight] table; give it")
            v = getattr(fc, key)
        out[key] = float(v)
    surface = case.surface or (fc.gla_surface if fc is not None else None)
    if surface is None:
        raise ValueError(f"surface: model {ac.name!r} names no GLA surface; give one")
    if surface not in system.surface_names:
        raise ValueError(f"surface: {surface!r} is not a control surface of {ac.name!r}; "
                         f"surfaces are {list(system.surface_names)}")
    # a GLA surface that also trims the aircraft (the VFA's flap) is fine: the loop adds
    # its increments (and their limits) to the trim deflection, held otherwise
    out["surface"] = surface
    out["surface_trims"] = bool(system.family == "flight" and fc is not None
                                and surface == fc.trim_surface)
    return out


#: ROM defaults per family (arguments of :func:`casgla.rom.reduce`). Free flight: the three
#: gust modes of the paper, from Kuessner clusters 30 % wide (a tapered wing and a tail give a
#: continuum of strip lags: 20 clusters at the default 5 %, each of small participation; on
#: the UAV the wider clusters give the tip FRF error 4.0 % against 3.4 % with all 20, at m = 21
#: instead of 37).
ROM_DEFAULTS = {"wing": {"n_structural": 5, "select": "frequency", "band": None,
                         "n_gust": None, "cluster_rtol": 0.05},
                "flight": {"n_structural": 5, "select": "participation", "band": (0.0, 60.0),
                           "n_gust": 3, "cluster_rtol": 0.3}}


def rom_for(system: AeroelasticSystem, eq: Equilibrium, lin, *,
            n_structural: int | None = None, n_gust: int | None = None,
            n_aero: int | None = None, band: tuple[float, float] | None = None,
            rigid_modes: bool = True):
    """The design ROM of either family and its record.

    Selection criterion (recorded in ``rom.selection``):

    * clamped wing: the ``n_structural`` lowest-frequency oscillatory modes, every
      participating gust cluster and aerodynamic-lag mode (:func:`casgla.rom.reduce`);
    * free flight: the inertial position is dropped first (it feeds nothing:
      :meth:`LinearModel.output_integrators`; the altitude is the integral of the climb
      rate); the ``n_structural`` oscillatory modes with the largest gust/flap-to-tip
      participation in the band (0, 60) rad/s (so the antisymmetric modes a symmetric gust
      does not excite are left out), the participating gust and lag modes, and, with
      ``rigid_modes``, the longitudinal rigid-body modes (short period, phugoid, real
      plunge/pitch modes, :func:`casgla.flight.modes.rigid_body_modes`) as targets; three
      gust modes from 30 %-wide Kuessner clusters (:data:`ROM_DEFAULTS`).

    Returns ``(rom, lin_reduced, info)`` with ``lin_reduced`` the linear model the ROM was
    projected from (positions dropped in free flight). The options are those of
    :class:`GLACase` (None: the family's defaults, :data:`ROM_DEFAULTS`).
    """
    from casgla.rom import ReductionError, reduce

    dflt = ROM_DEFAULTS[system.family]
    n_s = dflt["n_structural"] if n_structural is None else int(n_structural)
    band = band if band is not None else dflt["band"]
    n_gust_given = n_gust is not None
    n_gust = dflt["n_gust"] if n_gust is None else n_gust
    select = dflt["select"]
    info: dict[str, Any] = {}
    lin_r = lin
    targets: list[complex] = []
    if system.family == "flight":
        drop = lin.output_integrators()
        lin_r = lin.without_states(drop)
        info["dropped_states"] = [int(i) for i in drop]
        if rigid_modes:
            from casgla.flight.modes import rigid_body_modes

            rig = rigid_body_modes(system.model, eq.trim, lin_r, keep=drop)
            targets = [m[0] for m in rig]
            info["rigid_modes"] = [{"label": lab, "eigenvalue": [lam.real, lam.imag]}
                                   for lam, lab in rig]
    kw = {"n_structural": n_s, "n_gust": n_gust, "n_aero": n_aero, "select": select,
          "targets": targets, "cluster_rtol": dflt["cluster_rtol"]}
    if band is not None:
        kw["band"] = band
    try:
        rom = reduce(lin_r, **kw)
    except ReductionError as exc:
        # the family's default number of gust modes is an upper bound: a wing whose strips
        # share one lag (an unswept, untapered flying wing) has fewer clusters
        if n_gust_given or kw["n_gust"] is None or "gust-mode clusters" not in str(exc):
            raise
        kw["n_gust"] = None
        rom = reduce(lin_r, **kw)
        info["n_gust_note"] = f"{exc}; every participating cluster kept instead"
    return rom, lin_r, info


def _lateral(system: AeroelasticSystem, lin, lam: complex) -> bool:
    """Is the eigenvector of ``lam`` (free flight) lateral: its side velocity, roll and yaw
    rates larger than its longitudinal velocities and pitch rate? (inverse iteration)"""
    import scipy.sparse.linalg as spla

    A, E = sp.csc_matrix(lin.A, dtype=complex), sp.csc_matrix(lin.E, dtype=complex)
    mu = lam + 1e-8 * max(1.0, abs(lam)) * (1 + 1j)
    lu = spla.splu((A - mu * E).tocsc())
    x = np.random.default_rng(0).standard_normal(A.shape[0]).astype(complex)
    for _ in range(3):
        x = lu.solve(E @ x)
        x /= np.linalg.norm(x)
    s = system.model.slices()
    keep = np.setdiff1d(np.arange(system.model.n_x), lin.dropped if hasattr(lin, "dropped")
                        else np.arange(s["pos"].start, s["pos"].stop))
    pos = {k: int(np.flatnonzero(keep == s[k].start)[0]) for k in ("v", "w")}
    v, w = x[pos["v"]:pos["v"] + 3], x[pos["w"]:pos["w"] + 3]
    return bool(abs(v[1]) + abs(w[0]) + abs(w[2]) > abs(v[0]) + abs(v[2]) + abs(w[1]))


def _stability(system: AeroelasticSystem, lin, rom) -> tuple[dict[str, Any], list[str]]:
    """Stability of the equilibrium (:func:`casgla.diagnostics.equilibrium_stability`:
    every eigenvalue against its own round-off bound) and of the ROM, with warnings. Free
    flight: an unstable *lateral* mode (spiral) is a note, not a warning: a symmetric gust
    does not excite it."""
    from casgla.diagnostics import equilibrium_stability

    warn: list[str] = []
    info: dict[str, Any] = {}
    lam_r = np.linalg.eigvals(np.asarray(rom.A))
    scale = max(1.0, float(np.abs(lam_r).max()))
    info["rom_max_real"] = float(lam_r.real.max())
    if lam_r.real.max() > 1e-9 * scale:
        warn.append(f"the ROM is unstable (max Re lambda = {lam_r.real.max():.4g} 1/s): its "
                    f"closed-loop figures are not an alleviation of a stable response")
    chk = equilibrium_stability(lin, what=f"the {system.family} equilibrium")
    info["full_max_real"] = chk.max_real
    info["stability_method"] = chk.method
    longitudinal = []
    for lam in chk.unstable:
        if system.family == "flight" and _lateral(system, lin, complex(lam)):
            info.setdefault("lateral_unstable", []).append([float(lam.real), float(lam.imag)])
            info.setdefault("notes", []).append(
                f"an unstable lateral mode ({lam.real:.4g} {lam.imag:+.4g}i 1/s, time to "
                f"double {np.log(2) / lam.real:.3g} s) is not excited by a symmetric gust")
        else:
            longitudinal.append(complex(lam))
    if longitudinal:
        top = max(longitudinal, key=lambda v: v.real)
        warn.append(f"the equilibrium is unstable: {len(longitudinal)} eigenvalue(s) in the "
                    f"right half-plane, the largest {top.real:.4g} {top.imag:+.4g}i 1/s (time "
                    f"to double {np.log(2) / top.real:.3g} s; beyond the flutter or divergence "
                    f"boundary, or an unstable flight mode): the open-loop response grows")
    return info, warn


def _growth(r: GLAResponse, t_end_gust: float, *, detrend: bool = False) -> str | None:
    """A growing tip response after the gust (:func:`casgla.diagnostics.response_growth`).

    ``detrend`` (free flight): the record after the gust (seconds) is far shorter than the
    phugoid's period (tens of seconds), whose slow excursion would read as growth; a
    quadratic fit over the record is removed first, so the check judges the oscillations
    the record resolves (the slow modes' stability comes from the eigenvalues,
    :func:`_loop_stability`)."""
    from casgla.diagnostics import response_growth

    if r.t[-1] - t_end_gust < 1.0:
        return None
    y, ref = r.tip_z, None
    if detrend:
        m = r.t >= t_end_gust
        if np.all(np.isfinite(y[m])):
            y = y.copy()
            tt = r.t[m] - t_end_gust
            y[m] -= np.polyval(np.polyfit(tt, y[m], 2), tt)
            ref = 0.0
    chk = response_growth(r.t, y, name=f"{r.model} {'closed' if r.closed_loop else 'open'}"
                          f"-loop tip response", after=t_end_gust, reference=ref)
    return chk.warnings[0] if chk.warnings else None


def _loop_stability(setup: GLASetup, designs: Mapping[str, GLADesign]
                    ) -> tuple[dict[str, Any], list[str], list[str]]:
    """Closed-loop stability of every design from eigenvalues: on the ROM (the verified
    closed-loop poles) and on the full linear model (the descriptor loop's pencil,
    :func:`casgla.diagnostics.equilibrium_stability`). An unstable open-loop lateral mode
    (free flight) that the symmetric loop leaves unchanged is a note. Returns
    ``(info, warnings, notes)``."""
    from types import SimpleNamespace

    from casgla.diagnostics import equilibrium_stability
    from casgla.gla.linear import descriptor_loop

    info: dict[str, Any] = {}
    warns: list[str] = []
    notes: list[str] = []
    lateral = [complex(*v) for v in setup.rom_info.get("lateral_unstable", [])]
    for meth, d in designs.items():
        poles = np.asarray(d.controller.closed_loop_poles)
        rec = {"rom_max_real": float(poles.real.max())}
        scale = max(1.0, float(np.abs(poles).max()))
        if poles.real.max() > 1e-9 * scale:
            warns.append(f"{meth}: the closed loop on the ROM is unstable (max Re lambda = "
                         f"{poles.real.max():.4g} 1/s)")
        Ea, Aa = descriptor_loop(d, setup.lin_rom, closed=True)[:2]
        chk = equilibrium_stability(SimpleNamespace(A=Aa, E=Ea),
                                    what=f"the {meth} closed loop on the full linear model")
        rec["full_linear_max_real"] = chk.max_real
        bad = []
        for lam in chk.unstable:
            lam = complex(lam)
            if any(abs(lam - v) <= 1e-3 * max(abs(v), 1e-3) for v in lateral):
                notes.append(f"{meth}: the unstable lateral mode ({lam.real:.4g} "
                             f"{lam.imag:+.4g}i 1/s) is left unchanged by the symmetric loop")
            else:
                bad.append(lam)
        rec["full_linear_unstable"] = [[v.real, v.imag] for v in bad]
        if bad:
            top = max(bad, key=lambda v: v.real)
            warns.append(f"{meth}: the closed loop on the FULL linear model is UNSTABLE: "
                         f"{len(bad)} eigenvalue(s) in the right half-plane, the largest "
                         f"{top.real:.4g} {top.imag:+.4g}i 1/s (the controller destabilises "
                         f"modes the ROM leaves out, or the ROM misses a mode it acts on)")
        info[meth] = rec
    return info, warns, notes


def _rom_errors(rom, lin_r, surface: int, delays: np.ndarray) -> dict[str, float]:
    """ROM-vs-full tip FRF error over 0.1-50 rad/s, relative to the full FRF's peak: the
    gust input (every strip with its arrival delay ``delays`` [s]) and the flap input."""
    from casgla.rom import full_flap_input, full_frf

    w = np.logspace(-1, np.log10(50.0), 60)
    Bg_f = sp.csc_matrix(lin_r.Bg)
    Bg_r = np.asarray(rom.Bg)
    tau = np.asarray(delays, dtype=float)
    pairs = {"gust": (lambda s_: Bg_f @ np.exp(-s_ * tau), lambda s_: Bg_r @ np.exp(-s_ * tau)),
             "flap": (full_flap_input(lin_r, surface), rom.flap_input(surface))}
    out = {}
    for nm, (bf, br) in pairs.items():
        Hf = np.asarray(full_frf(lin_r, w, bf))[:, 0]
        Hr = np.asarray(rom.frf(w, br))[:, 0]
        out[f"frf_tip_{nm}_max_rel_error"] = float(np.abs(Hr - Hf).max() / np.abs(Hf).max())
    return out


@dataclass
class GLASetup:
    """The stages of a GLA run shared by every design (see :func:`prepare`).

    Attributes
    ----------
    case : GLACase
    system : AeroelasticSystem
    eq : Equilibrium
    lin : LinearModel
        Full linearisation.
    rom : ReducedModel
    lin_rom : LinearModel
        The linear model the ROM was projected from (inertial position dropped in free
        flight): the full linear closed loops run on it.
    condition : dict
    rom_info : dict
    gusts : dict
        ``name -> (GustField, time grid, end of the gust [s])``.
    design_options : dict
        Keyword arguments of :func:`casgla.gla.design.design` (surface, K_c, gust model).
    warnings : list of str
    times : dict
    loops : dict
        Nonlinear loops built so far (by gust and controller order), reused.
    hinge, hinge_rom : casgla.hinge.LinearOutputs or None
        Hinge-moment rows on the states of ``lin_rom`` and on the ROM's states.
    """

    case: GLACase
    system: AeroelasticSystem
    eq: Equilibrium
    lin: Any
    rom: Any
    lin_rom: Any
    condition: dict
    rom_info: dict
    gusts: dict
    design_options: dict
    warnings: list
    times: dict
    loops: dict = field(default_factory=dict)
    hinge: Any = None
    hinge_rom: Any = None

    @property
    def surface_index(self) -> int:
        """Column of the GLA surface among the system's control surfaces."""
        return self.system.surface_names.index(self.condition["surface"])

    @property
    def gust_delays(self) -> np.ndarray:
        """Each strip's gust arrival delay after the most forward strip [s]."""
        x = np.asarray(self.system.strip_le_x, dtype=float)
        return (x - x.min()) / self.eq.speed


def prepare(case: GLACase, *, mass=None, log: Callable[[str], None] = print) -> GLASetup:
    """Model, equilibrium, linearisation, ROM (with its checks) and gusts of ``case``.

    ``mass``: a :class:`casgla.sweep.MassCase` applied to the aircraft before the system is
    built (None: the nominal aircraft)."""
    times: dict[str, float] = {}
    warns: list[str] = []
    t0 = time.perf_counter()
    ac = load_aircraft(case.model, elements_scale=case.elements_scale)
    if mass is not None:
        ac = mass.apply(ac)
    system = build_system(ac, family=case.family)
    cond = _condition(case, system)
    times["build"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    eq_kw = {k: cond[k] for k in ("speed", "rho", "gravity", "aoa") if k in cond}
    eq = system.equilibrium(**eq_kw)
    lin = system.linearise(eq)
    times["equilibrium_linearise"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    rom, lin_r, rinfo = rom_for(system, eq, lin, n_structural=case.n_structural,
                                n_gust=case.n_gust, n_aero=case.n_aero, band=case.rom_band,
                                rigid_modes=case.rigid_modes)
    times["rom"] = time.perf_counter() - t1
    isurf = system.surface_names.index(cond["surface"])
    unknown = [p for p in case.performance if p not in rom.output_names]
    if unknown:
        raise ValueError(f"performance: unknown output(s) {unknown}; the {system.family} "
                         f"model's outputs are {list(rom.output_names)}")
    stab, w = _stability(system, lin_r, rom)
    warns += w
    x_le = np.asarray(system.strip_le_x, dtype=float)
    rom_err = _rom_errors(rom, lin_r, isurf, (x_le - x_le.min()) / eq.speed)
    lam = np.linalg.eigvals(np.asarray(rom.A))
    cond.update({"aoa_equilibrium": eq.aoa, "mass": None if mass is None else mass.name,
                 **{k: v for k, v in eq.info.items()
                    if isinstance(v, int | float | str | dict)}})
    log(f"{ac.name} ({system.family}): {ac.n_elements} elements, {system.assembled.layout.n_x} "
        f"states; U = {eq.speed:g} m/s, rho = {eq.rho:g} kg/m^3, alpha = "
        f"{np.rad2deg(eq.aoa):.3f} deg, g = {eq.gravity:g} m/s^2; static tip z = "
        f"{eq.info['tip_deflection']:.3f} m; ROM m = {rom.m} (tip FRF error gust "
        f"{100 * rom_err['frf_tip_gust_max_rel_error']:.2f} %, flap "
        f"{100 * rom_err['frf_tip_flap_max_rel_error']:.2f} %)")

    U = eq.speed
    amp = case.amplitude if case.amplitude is not None else case.amplitude_fraction * U
    g1 = OneMinusCosine.from_duration(duration=case.duration, speed=U, amplitude=amp)
    x_ref = float(np.min(x_le))
    t_on = 0.5
    f1 = GustField(g1, U, x_le, t0=t_on, x_ref=x_ref)
    t_cos = np.arange(0.0, t_on + case.duration + case.settle + 0.5 * case.dt, case.dt)
    sigma = case.sigma_fraction * amp
    rec = VonKarman(sigma=sigma, length_scale=case.length_scale).generate(
        speed=U, duration=case.vk_duration, dt=case.vk_dt, seed=case.seed)
    fv = GustField(rec, U, x_le, t0=0.0, x_ref=x_ref)
    t_vk = np.arange(0.0, float(rec.t[-1]) + 0.5 * case.dt, case.dt)
    gusts = {"one_minus_cosine": (f1, t_cos, t_on + case.duration + np.ptp(x_le) / U),
             "von_karman": (fv, t_vk, 0.0)}
    energy = 3.0 * amp**2 * case.duration / 8.0
    cond.update({"amplitude": amp, "duration": case.duration, "gust_energy": energy,
                 "sigma": sigma, "sigma_record": rec.sigma, "length_scale": case.length_scale,
                 "vk_duration": case.vk_duration, "seed": case.seed,
                 "gust_weight": case.gust_weight, "gust_delays": case.gust_delays,
                 "performance": list(case.performance),
                 "performance_weights": None if case.performance_weights is None
                 else list(case.performance_weights)})
    dkw = {"surface": cond["surface"], "Kc": case.Kc, "surface_names": system.surface_names,
           "gust_delays": (x_le - x_ref) / U if case.gust_delays else None,
           "gust_weight": case.gust_weight, "speed": U, "length_scale": case.length_scale,
           "performance": tuple(case.performance),
           "performance_weights": None if case.performance_weights is None
           else tuple(case.performance_weights)}
    rom_info = {"reducer": "casgla.rom", "m": int(lam.size), "eigenvalues_real": lam.real,
                "eigenvalues_imag": lam.imag, "n_full": int(lin.n),
                "n_elements": int(ac.n_elements),
                "modes": [{"kind": mi.kind, "eigenvalue": [mi.eigenvalue.real,
                                                           mi.eigenvalue.imag]}
                          for mi in rom.modes], **rom_err, **rinfo, **stab}
    from casgla.hinge import linear_hinge_moments

    hinge = linear_hinge_moments(system, eq, lin)
    if rinfo.get("dropped_states"):
        hinge = hinge.without_states(np.asarray(rinfo["dropped_states"], dtype=int))
    return GLASetup(case, system, eq, lin, rom, lin_r, cond, rom_info, gusts, dkw, warns,
                    times, hinge=hinge, hinge_rom=hinge.project(rom.V))


def make_designs(setup: GLASetup, methods: Sequence[str] | None = None, *,
                 Kc: float | None = None, log: Callable[[str], None] = print
                 ) -> dict[str, GLADesign]:
    """The H∞ designs ``methods`` (default: the case's) on the setup's ROM (``Kc``
    overrides the case's). The
    constrained design's default limits come from the LMI design's ROM peaks under the
    1-cos gust (``case.limit_fraction`` of them)."""
    case, rom = setup.case, setup.rom
    methods = tuple(case.methods if methods is None else methods)
    dkw = dict(setup.design_options)
    if Kc is not None:
        dkw["Kc"] = float(Kc)
    f1, t_cos, _ = setup.gusts["one_minus_cosine"]
    designs: dict[str, GLADesign] = {}
    failed: dict[str, str] = {}
    limits = (case.delta_max, case.rate_max)
    for meth in methods:
        if meth not in METHODS:
            raise ValueError(f"methods: unknown method {meth!r}; choose from {METHODS}")
    for meth in methods:
        t2 = time.perf_counter()
        try:
            if meth == "riccati":
                strat = Riccati(regularise=case.riccati_eps)
            elif meth == "lmi":
                strat = LMI()
            else:
                if limits[0] is None or limits[1] is None:
                    # the reference peaks: the LMI design's, else the Riccati design's
                    ref = designs.get("lmi") or designs.get("riccati") or design(
                        rom, method=Riccati(regularise=case.riccati_eps), **dkw)
                    r = simulate_rom(ref, rom, t_cos, gust=f1)
                    limits = (limits[0] or case.limit_fraction * float(np.max(np.abs(r.delta))),
                              limits[1] or case.limit_fraction
                              * float(np.max(np.abs(r.delta_dot))))
                strat = ConstrainedLMI(delta_max=limits[0], rate_max=limits[1],
                                       gust_energy=setup.condition["gust_energy"])
            hkw = ({"hinge": setup.hinge_rom, "hinge_max": case.hinge_max}
                   if meth == "constrained" and case.hinge_max is not None else {})
            designs[meth] = design(rom, method=strat, **dkw, **hkw)
        except SynthesisError as exc:
            # one failed synthesis does not discard the others; it is reported (printed,
            # in the JSON's warnings and "failed_designs") and the CLI exits non-zero
            setup.times[f"design_{meth}"] = time.perf_counter() - t2
            failed[meth] = str(exc)
            setup.warnings.append(f"design {meth} failed: {exc}")
            log(f"  design {meth}: FAILED ({setup.times[f'design_{meth}']:.1f} s): {exc}")
            continue
        setup.times[f"design_{meth}"] = time.perf_counter() - t2
        log(f"  design {meth}: gamma verified {designs[meth].gamma:.5g}, order "
            f"{designs[meth].controller.order} ({setup.times[f'design_{meth}']:.1f} s)")
    if "riccati" in designs and "lmi" in designs:
        # the fixed-ε Riccati design is optimal for the regularised plant: on the given one
        # it can be well above the singular problem's optimum (the LMI's)
        c = designs["riccati"].controller
        g_r = float((c.diagnostics or {}).get("gamma_on_given_plant", c.gamma_verified))
        g_l = designs["lmi"].gamma
        setup.condition["riccati_vs_lmi"] = g_r / g_l - 1.0
        if g_r > g_l * (1.0 + 5e-3):
            how = ("the eps-continuation" if case.riccati_eps is None else
                   f"fixed regularisation eps = {case.riccati_eps:g}; riccati_eps=None, or "
                   f"--riccati-continuation, solves the given plant")
            setup.warnings.append(
                f"riccati: its controller's norm on the design plant {g_r:.5g} is "
                f"{g_r / g_l - 1:.1%} above the LMI optimum {g_l:.5g} ({how})")
    setup.condition["failed_designs"] = {**setup.condition.get("failed_designs", {}), **failed}
    if "constrained" in methods:
        setup.condition["delta_max"], setup.condition["rate_max"] = limits
        setup.condition["hinge_max"] = case.hinge_max
    if not designs:
        raise SynthesisError("every design failed: " + "; ".join(
            f"{k}: {v}" for k, v in failed.items()))
    return designs


def evaluate(setup: GLASetup, designs: Mapping[str, GLADesign], *, nonlinear: bool = True,
             models: Sequence[str] = ("rom", "linear", "nonlinear"),
             gusts: Sequence[str] | None = None, log: Callable[[str], None] = print
             ) -> tuple[dict, dict, list[str]]:
    """Open and closed loops of ``designs`` on the ROM, the full linear and (with
    ``nonlinear``) the full nonlinear model: ``(responses, metrics, warnings)`` keyed
    ``(gust, model, method)`` (method ``"open"`` for the open loop)."""
    system, eq, rom, lin_r, case = setup.system, setup.eq, setup.rom, setup.lin_rom, setup.case
    derive = _deriver(system, eq)
    responses: dict[tuple[str, str, str], GLAResponse] = {}
    mets: dict[tuple[str, str, str], GLAMetrics] = {}
    warns: list[str] = []
    failed_sims: dict[str, str] = {}
    any_d = next(iter(designs.values()))
    order = max(d.controller.order for d in designs.values())
    for gname, (fld, tt, t_end) in setup.gusts.items():
        if gusts is not None and gname not in gusts:
            continue
        runs: list[tuple[str, Callable[[GLADesign | None], GLAResponse]]] = []
        if "rom" in models:
            runs.append(("rom", lambda d, fld=fld, tt=tt: simulate_rom(
                d or any_d, rom, tt, gust=fld, closed=d is not None, hinge=setup.hinge_rom)))
        if "linear" in models:
            runs.append(("linear", lambda d, fld=fld, tt=tt: simulate_linear(
                d or any_d, lin_r, tt, gust=fld, closed=d is not None, substeps=2,
                hinge=setup.hinge)))
        if nonlinear and "nonlinear" in models:
            kind = "one_minus_cosine" if gname == "one_minus_cosine" else "record"
            key = (gname, order, any_d.measurement, any_d.surface)
            if key not in setup.loops:
                prof = fld.profile
                rs = None if kind != "record" else prof.w.size
                ds = None if kind != "record" else prof.speed * float(prof.t[1] - prof.t[0])
                setup.loops[key] = NonlinearLoop(system, eq, order=order,
                                                 measurement=any_d.measurement,
                                                 surface=any_d.surface, gust=kind,
                                                 record_size=rs, record_spacing=ds,
                                                 rtol=case.rtol, atol=case.atol)
            loop = setup.loops[key]
            runs.append(("nonlinear", lambda d, loop=loop, fld=fld, tt=tt: loop.run(
                tt, d, gust=fld, delta_max=None if d is None else d.limits[0],
                rate_max=None if d is None else d.limits[1])))
        for mname, fn in runs:
            t3 = time.perf_counter()
            for meth, d in (("open", None), *designs.items()):
                if meth != "open" and (gname, mname, "open") not in responses:
                    break  # no open loop to compare with
                try:
                    responses[gname, mname, meth] = derive(fn(d))
                except RuntimeError as exc:
                    if _interrupt.FIRED.is_set():
                        raise KeyboardInterrupt from exc  # the user stopped it: stop
                    # an integrator failure (a diverging loop, a departure) loses this one
                    # simulation, not the run: said in the output and the JSON, exit 1
                    msg = str(exc).split("\n")[0][:300]
                    failed_sims[f"{gname}/{mname}/{meth}"] = msg
                    warns.append(f"{gname} {mname} {meth}: the simulation FAILED: {msg}")
                    log(f"  {gname} {mname} {meth}: FAILED: {msg}")
                    continue
                if d is not None:
                    mets[gname, mname, meth] = metrics(responses[gname, mname, "open"],
                                                       responses[gname, mname, meth],
                                                       gamma=d.gamma)
            setup.times[f"{gname}_{mname}"] = time.perf_counter() - t3
            log(f"  {gname} {mname}: {setup.times[f'{gname}_{mname}']:.1f} s")
        for key, r in responses.items():
            # linear loops: stability from their eigenvalues (_loop_stability)
            if key[0] == gname and key[1] == "nonlinear":
                msg = _growth(r, t_end, detrend=system.family == "flight")
                if msg and msg not in warns:
                    warns.append(f"{gname}: {msg}")
    setup.condition["failed_simulations"] = failed_sims
    stab, swarn, snotes = _loop_stability(setup, designs)
    setup.condition["closed_loop_stability"] = stab
    warns.extend(swarn)
    setup.rom_info.setdefault("notes", []).extend(n for n in snotes
                                                  if n not in setup.rom_info.get("notes", []))
    for (g, m, k), r in responses.items():
        d = designs.get(k)
        if d is not None and d.limits[0] is not None and m == "nonlinear":
            peak = float(np.abs(r.delta).max())
            if peak > d.limits[0] * (1 + 1e-3):
                warns.append(f"{g} {m} {k}: the flap exceeds its limit "
                             f"({np.rad2deg(peak):.3f} > {np.rad2deg(d.limits[0]):.3f} deg)")
        if d is not None and getattr(d, "hinge_max", None) is not None \
                and "hinge_moment" in r.outputs:
            hp = float(np.abs(r.outputs["hinge_moment"]).max())
            if hp > d.hinge_max * (1 + 1e-3):
                # the saturating actuator limits δ and δ̇ only; the hinge bound holds for
                # gusts of the design energy (docs/control.md)
                warns.append(f"{g} {m} {k}: the hinge moment exceeds its limit "
                             f"({hp:.4g} > {d.hinge_max:.4g} N m)")
    for (g, m, k), r in responses.items():
        # the nonlinear loop far from the linear one: the linear design no longer describes
        # it (large rigid-body motion, a departure); said, never left to the table
        lin = responses.get((g, "linear", k))
        if m != "nonlinear" or lin is None or lin.t.shape != r.t.shape:
            continue
        ref = float(np.abs(lin.tip_z).max())
        dev = float(np.abs(r.tip_z - lin.tip_z).max())
        if ref > 0 and dev > 0.5 * ref:
            warns.append(f"{g} nonlinear {k}: the nonlinear loop departs from the linear one "
                         f"(tip difference {dev:.3g} m against a linear peak {ref:.3g} m): "
                         f"the loop leaves the range its design describes")
    for (g, m, k), mt in mets.items():
        if mt.tip_peak_reduction < 0 and g == "one_minus_cosine":
            warns.append(f"{g} {m} {k}: the controller increases the peak tip deflection "
                         f"({100 * mt.tip_peak_reduction:.1f} %)")
    return responses, mets, warns


def run_gla(case: GLACase, *, log: Callable[[str], None] = print,
            nonlinear: bool = True) -> GLARun:
    """Run the GLA loop of ``case`` (see the module docstring): :func:`prepare`,
    :func:`make_designs` of ``case.methods``, :func:`evaluate`.

    ``nonlinear=False`` skips the full nonlinear simulations (reduced and full linear
    loops only).
    """
    t0 = time.perf_counter()
    setup = prepare(case, log=log)
    designs = make_designs(setup, case.methods, log=log)
    responses, mets, warns = evaluate(setup, designs, nonlinear=nonlinear, log=log)
    warns = setup.warnings + warns
    setup.times["total"] = time.perf_counter() - t0
    for wmsg in warns:
        log(f"  WARNING: {wmsg}")
    return GLARun(case, setup.system.family, MappingProxyType(setup.condition),
                  MappingProxyType(setup.rom_info), MappingProxyType(designs),
                  MappingProxyType(responses), MappingProxyType(mets),
                  MappingProxyType(setup.times), tuple(warns))


def _deriver(system: AeroelasticSystem, eq: Equilibrium) -> Callable[[GLAResponse],
                                                                      GLAResponse]:
    """Adds the free aircraft's altitude and load factor to a response."""
    if system.family != "flight":
        return lambda r: r
    s = system.model.slices()
    speed_x = float(abs(eq.x[s["v"].start]))

    def derive(r: GLAResponse) -> GLAResponse:
        return dataclasses.replace(r, outputs=flight_outputs(
            r.t, r.outputs, speed_x=speed_x, pitch0=eq.aoa, gravity=eq.gravity))

    return derive


def summary(run: GLARun) -> dict[str, Any]:
    """JSON-ready summary: condition, ROM, designs, metrics and warnings."""
    des = {}
    for k, d in run.designs.items():
        c = d.controller
        des[k] = {"method": d.method, "gamma_reported": c.gamma_reported,
                  "gamma_verified": c.gamma_verified, "gamma_optimal": c.gamma_optimal,
                  "order": c.order, "solve_time": c.solve_time, "Kc": d.Kc,
                  "delta_max": d.limits[0], "rate_max": d.limits[1],
                  "hinge_max": getattr(d, "hinge_max", None),
                  "performance": list(d.performance),
                  "performance_weights": list(d.performance_weights),
                  "limit_reports": [{"output": r.state, "limit": r.limit,
                                     "worst_peak": r.worst_peak, "slack": r.slack,
                                     "active": r.active}
                                    for r in (c.diagnostics or {}).get("limits", [])]}
    mets = {f"{g}/{m}/{k}": v for (g, m, k), v in run.metrics.items()}
    walls = {f"{g}/{m}/{k}": r.wall_time for (g, m, k), r in run.responses.items()}
    rigid = {}
    for (g, m, k), r in run.responses.items():
        if r.outputs:
            rigid[f"{g}/{m}/{k}"] = {nm: float(np.max(np.abs(v))) for nm, v in r.outputs.items()}
    return {"case": run.case, "family": run.family, "condition": dict(run.condition),
            "rom": dict(run.rom_info), "designs": des, "metrics": mets,
            "peak_outputs": rigid, "simulation_wall_time": walls,
            "timings": dict(run.timings), "warnings": list(run.warnings)}


def table(run: GLARun, models: Sequence[str] = ("nonlinear",)) -> str:
    """Plain-text results table (reductions in %, flap in deg; free flight: the peak
    altitude [m], pitch [deg] and load factor [-] deviations)."""
    flight = run.family == "flight"
    head = (f"{'gust':<17} {'model':<9} {'method':<12} {'gamma':>8} {'tip peak':>9} "
            f"{'tip RMS':>8} {'root M':>8} {'max|d|':>8} {'max|dd|':>8} {'max|H|':>9}")
    unit = (f"{'':<17} {'':<9} {'':<12} {'[-]':>8} {'red. %':>9} {'red. %':>8} "
            f"{'red. %':>8} {'[deg]':>8} {'[deg/s]':>8} {'[N m]':>9}")
    if flight:
        head += f" {'dh':>8} {'dtheta':>8} {'dn_z':>8}"
        unit += f" {'[m]':>8} {'[deg]':>8} {'[-]':>8}"
    lines = [head, unit]
    for (g, m, k), v in run.metrics.items():
        if m not in models:
            continue
        row = (f"{g:<17} {m:<9} {k:<12} {v.gamma:8.4f} {100 * v.tip_peak_reduction:9.2f} "
               f"{100 * v.tip_rms_reduction:8.2f} {100 * v.root_moment_peak_reduction:8.2f} "
               f"{np.rad2deg(v.delta_max):8.3f} {np.rad2deg(v.delta_dot_max):8.3f} "
               f"{v.hinge_moment_max:9.4g}")
        if flight:
            o = run.responses[g, m, k].outputs
            row += (f" {np.abs(o['altitude']).max():8.3f} "
                    f"{np.rad2deg(np.abs(o['pitch']).max()):8.3f} "
                    f"{np.abs(o.get('load_factor', np.zeros(1))).max():8.4f}")
        lines.append(row)
    if flight:
        for m in models:
            if ("one_minus_cosine", m, "open") in run.responses:
                r = run.responses["one_minus_cosine", m, "open"]
                o = r.outputs
                lines.append(f"open loop ({m}, 1-cos): tip peak {np.abs(r.tip_z).max():.4f} m, "
                             f"dh {np.abs(o['altitude']).max():.3f} m, dtheta "
                             f"{np.rad2deg(np.abs(o['pitch']).max()):.3f} deg, dn_z "
                             f"{np.abs(o.get('load_factor', np.zeros(1))).max():.4f}")
    return "\n".join(lines)

