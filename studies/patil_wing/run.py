"""Study: the Patil HALE wing (Patil, Hodges & Cesnik 2001), clamped at the root.

Four parts, all on the nonlinear coupled model (geometrically-exact beam + unsteady strip
theory, :func:`casgla.model.build_coupled`) at rho = 0.0889 kg/m^3 (20 km), gravity off,
with the strip lift normal to the local relative wind (the default) and, for comparison,
along the chord normal (``lift_axis="normal"``, models ``*_normal``):

(a) **V-g / root locus** at alpha_0 = 0, with and without the profile-drag preload:
    eigenvalues of the pencil (A, E) about the static equilibrium at each speed, the
    lowest aeroelastic modes tracked from speed to speed (for the plots), flutter (the
    least-stable oscillatory eigenvalue crossing into the right half-plane) and divergence
    (a real eigenvalue crossing zero), both refined by bisection on speed.
(b) **Nonlinear flutter speed vs static tip deflection**: for each root angle of attack
    the wing deflects under its steady lift; the flutter speed is found about the deformed
    equilibrium (scan in speed with continuation of the equilibrium, then bisection on the
    growth rate of the least-stable oscillatory eigenvalue) together with the static tip
    deflection at that speed.
(c) **Gust responses**: a 1-cos gust and a Von Karman record (exact-spectrum generator),
    full nonlinear IDAS simulation from the static equilibrium, histories of the tip
    displacement and root bending moment.
(d) **Flutter vs the tip displacement set by a tip load** at zero root AoA, the case of
    the published curve of Patil et al. (2001), compared with its digitised points one by
    one (:data:`PATIL_2001_SPEED`, :data:`PATIL_2001_FREQUENCY`).

Usage: ``python studies/patil_wing/run.py [--quick] [--force] [--lift-axis both|wind|normal]``
writes ``results/`` (``summary.json``, ``vg_*.npz``, ``flutter_vs_tip_*.npz``,
``tip_load_*.npz``, ``gust_*.npz``). Quick mode uses a 24-element mesh and coarser grids;
the full mode the 48-element model file.
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.optimize import brentq, linear_sum_assignment

from casgla.aircraft import load_aircraft
from casgla.beam.static import NodalLoads, solve_static
from casgla.flutter import flutter_sweep
from casgla.gust import GustField, OneMinusCosine, TurbulenceRecord, VonKarman
from casgla.io import prepare_output, write_json
from casgla.linearise import linearise
from casgla.model import CoupledModel, build_coupled
from casgla.simulate import WingSimulation, simulate_wing
from casgla.trim import TrimError, TrimResult, static_equilibrium

HERE = Path(__file__).resolve().parent
RHO = 0.0889  # kg/m^3, 20 km (REFERENCES.md section 2)
OMEGA_OSC = 0.5  # rad/s: eigenvalues with a smaller imaginary part count as non-oscillatory
#: Patil, Hodges & Cesnik (2001), J. Aircraft 38(1), the figure of flutter speed and
#: frequency vs tip displacement (the wing deflected by a tip load at zero root AoA):
#: points digitised from the figure by the authors of AeroBeams.jl, repository
#: luizpancini/AeroBeams.jl, files test/referenceData/SMW/flutterSpeedVsTipDisp.txt and
#: flutterFreqVsTipDisp.txt at commit 399b9d6c1cf32a8d9a64e2325a244d24c5529150. The same
#: numbers are tabulated in docs/references.md (a test checks that they agree).
#: Pairs (tip displacement [m], flutter speed [m/s]).
PATIL_2001_SPEED = (
    (0.005489, 32.147), (0.14888, 31.942), (0.29824, 31.667), (0.47138, 30.697),
    (0.63253, 29.518), (0.79967, 28.408), (0.95484, 27.159), (1.1339, 25.772),
    (1.3070, 24.384), (1.4562, 23.414), (1.5995, 22.512), (1.7309, 22.307),
    (1.9103, 22.728), (2.0836, 23.011), (2.2688, 22.667), (2.4420, 22.114),
    (2.5376, 21.630), (2.6629, 20.867), (2.7584, 20.313))
#: Pairs (tip displacement [m], flutter frequency [rad/s]), same figure and source.
PATIL_2001_FREQUENCY = (
    (0.015814, 22.615), (0.18909, 22.410), (0.38025, 21.997), (0.56539, 21.305),
    (0.74452, 20.405), (0.97741, 19.367), (1.2163, 18.189), (1.4014, 17.289),
    (1.6044, 16.180), (1.8014, 15.211), (2.0163, 14.033), (2.2493, 13.134),
    (2.4463, 12.373), (2.7390, 11.545))


@dataclass(frozen=True)
class StudyConfig:
    """Grids and settings of one run (all speeds in m/s, angles in degrees, times in s)."""

    quick: bool
    elements_scale: float
    vg_speeds: tuple[float, ...]
    n_modes: int
    omega_max: float  # rad/s: eigenvalues beyond it are left out (stiff axial/shear modes)
    aoa_deg: tuple[float, ...]
    scan_min: float
    scan_max: float
    scan_step: float
    speed_tol: float  # bisection width on the instability speeds
    gust_speed: float
    gust_aoa_deg: float
    gust_length: float  # 1-cos total length 2H [m]
    gust_amplitude: float  # [m/s]
    gust_duration: float
    vk_sigma: float
    vk_length: float  # turbulence scale L [m]
    vk_duration: float
    vk_dt: float
    vk_seed: int
    vk_ramp: float  # cosine fade-in of the record [s]
    rtol: float
    atol: float
    output_dt: float
    lift_axes: tuple[str, ...] = ("wind", "normal")  # the first: the gust model's
    tip_load_disp: tuple[float, ...] = ()  # part (d): static tip displacements [m]
    # part (d) on the default model (wind axis, profile drag as in Patil's data) and its
    # chord-normal twin; without drag the two axes give the same linearisation here (the
    # circulatory lift vanishes at the edge-on equilibrium), tested in tests/test_wing.py
    tip_load_models: tuple[str, ...] = ("drag", "drag_normal")
    parts: tuple[str, ...] = ("a", "b", "c", "d")


def model_names(cfg: StudyConfig) -> dict[str, tuple[bool, str]]:
    """The study's models: name -> (profile drag, lift axis). The first lift axis gives
    ``no_drag`` and ``drag``; another axis ``A`` gives ``no_drag_A`` and ``drag_A``."""
    out = {}
    for k, axis in enumerate(cfg.lift_axes):
        for name, drag in (("no_drag", False), ("drag", True)):
            out[name if k == 0 else f"{name}_{axis}"] = (drag, axis)
    return out


def published_tips() -> tuple[float, ...]:
    """Zero and the tip displacements of the published flutter speeds [m]: our curve is
    computed there (the published frequencies, at other displacements, are compared by
    linear interpolation in it; its points are at most 0.19 m apart)."""
    return (0.0,) + tuple(x for x, _ in PATIL_2001_SPEED)


def config(quick: bool) -> StudyConfig:
    """The study's settings; ``quick`` runs in a few minutes on a 24-element mesh."""
    common = dict(n_modes=8, omega_max=250.0, scan_min=10.0, gust_speed=20.0,
                  gust_aoa_deg=1.0, gust_length=20.0, gust_amplitude=1.0, vk_sigma=1.0,
                  vk_length=750.0, vk_dt=0.01, vk_seed=2001, vk_ramp=1.0, rtol=1e-5,
                  atol=1e-6, output_dt=0.02)
    if quick:
        return StudyConfig(quick=True, elements_scale=0.5,
                           vg_speeds=tuple(np.arange(5.0, 40.01, 2.5)),
                           aoa_deg=(0.0, 0.5, 1.0, 1.5, 2.0, 3.0), scan_max=40.0, scan_step=2.0,
                           speed_tol=0.05, gust_duration=6.0, vk_duration=10.0,
                           tip_load_disp=published_tips(), **common)
    return StudyConfig(quick=False, elements_scale=1.0,
                       vg_speeds=tuple(np.arange(5.0, 40.01, 1.0)),
                       aoa_deg=(0.0, 0.1, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5,
                                3.0, 4.0, 5.0),
                       scan_max=40.0, scan_step=2.0, speed_tol=0.01, gust_duration=10.0,
                       vk_duration=60.0, tip_load_disp=published_tips(), **common)


# --------------------------------------------------------------------------------------
# eigenvalues about an equilibrium
# --------------------------------------------------------------------------------------
def equilibrium_eigenvalues(model: CoupledModel, trim: TrimResult,
                            omega_max: float) -> np.ndarray:
    """Eigenvalues of the linearised pencil in the closed upper half-plane, |lambda| <=
    ``omega_max`` [1/s], sorted by imaginary part; shape (k,) complex."""
    w = linearise(model, trim).eigenvalues()
    w = w[(np.abs(w) <= omega_max) & (w.imag >= 0.0)]
    if not np.all(np.isfinite(w)):
        raise RuntimeError("non-finite eigenvalues of the linearised wing")
    return w[np.argsort(w.imag)]


def _oscillatory(w: np.ndarray) -> np.ndarray:
    return w[w.imag > OMEGA_OSC]


def least_stable(w: np.ndarray, kind: str) -> complex | None:
    """The eigenvalue with the largest real part among the oscillatory (``kind =
    "flutter"``) or real (``"divergence"``) eigenvalues ``w``, or None.

    Oscillatory eigenvalues whose real part is at round-off level (|Re| <= 1e-6 |lambda|)
    are left out: the in-plane modes of a drag-free wing at zero AoA carry no aerodynamic
    damping (Re ~ 1e-12) and are not flutter.
    """
    if kind == "flutter":
        c = _oscillatory(w)
        c = c[np.abs(c.real) > 1e-6 * np.maximum(1.0, np.abs(c))]
    elif kind == "divergence":
        c = w[w.imag == 0.0]
    else:
        raise ValueError(f"kind: 'flutter' or 'divergence', got {kind!r}")
    return complex(c[int(np.argmax(c.real))]) if c.size else None


def continue_equilibrium(model: CoupledModel, start: TrimResult, speed: float, aoa: float,
                         max_splits: int = 3, forces: np.ndarray | None = None) -> TrimResult:
    """Equilibrium at ``speed`` [m/s] continued from ``start``; if Newton fails, the speed
    step is split into 2, 4, ... 2**max_splits sub-steps. ``forces``: dead nodal forces
    (n_nodes, 3) [N] held at every speed (:func:`casgla.trim.static_equilibrium`).

    Raises
    ------
    TrimError
        The last failure, when even the finest sub-steps fail.
    """
    err: TrimError | None = None
    u0 = float(start.params[0])
    for k in range(max_splits + 1):
        tr = start
        try:
            for u in np.linspace(u0, speed, 2**k + 1)[1:]:
                tr = static_equilibrium(model, speed=float(u), rho=RHO, aoa=aoa, start=tr,
                                        forces=forces)
            return tr
        except TrimError as exc:
            err = exc
    raise err


def track_modes(eigs: list[np.ndarray], speeds: np.ndarray, n_modes: int) -> np.ndarray:
    """Follow the ``n_modes`` lowest-frequency oscillatory eigenvalues of the first speed
    through the sweep: optimal assignment to the eigenvalues nearest the linear
    extrapolation from the two previous speeds.

    Returns
    -------
    ndarray, shape (n_speeds, n_modes) complex
    """
    first = _oscillatory(eigs[0])
    if first.size < n_modes:
        raise ValueError(f"n_modes: only {first.size} oscillatory eigenvalues below "
                         f"omega_max at {speeds[0]} m/s")
    out = np.empty((len(eigs), n_modes), dtype=complex)
    out[0] = first[:n_modes]
    for i in range(1, len(eigs)):
        pred = out[i - 1] if i == 1 else out[i - 1] + (out[i - 1] - out[i - 2]) * (
            (speeds[i] - speeds[i - 1]) / (speeds[i - 1] - speeds[i - 2]))
        cand = eigs[i]
        cost = np.abs(pred[:, None] - cand[None, :])
        rows, cols = linear_sum_assignment(cost)
        out[i, rows] = cand[cols]
    return out


@dataclass(frozen=True)
class Crossing:
    """An eigenvalue crossing the imaginary axis, bracketed in speed.

    Attributes
    ----------
    speed : float
        Interpolated crossing speed [m/s] inside the final bracket.
    frequency : float
        Imaginary part at the crossing [rad/s] (0 for divergence).
    bracket : tuple of float
        Final bracket [m/s]: stable at the first, unstable at the second speed.
    eigenvalues : tuple of complex
        The least-stable eigenvalue at the bracket ends [1/s].
    evaluations : int
        Equilibria linearised in the bisection.
    """

    speed: float
    frequency: float
    bracket: tuple[float, float]
    eigenvalues: tuple[complex, complex]
    evaluations: int


def refine_crossing(model: CoupledModel, *, aoa: float,
                    lo: tuple[float, TrimResult, complex], hi: tuple[float, complex],
                    tol: float, omega_max: float, kind: str,
                    forces: np.ndarray | None = None) -> Crossing:
    """Bisection on speed for the onset of instability, about the deformed equilibrium.

    The function bisected is the largest real part of the oscillatory (flutter) or real
    (divergence) eigenvalues, see :func:`least_stable`: continuous in speed, negative at
    ``lo`` and >= 0 at ``hi``. Its zero needs no mode tracking, which fails when the
    flutter mode's frequency sweeps past a neighbour between two speeds.

    Parameters
    ----------
    model : CoupledModel
    aoa : float
        Root angle of attack [rad].
    lo : (speed, trim, eigenvalue)
        Stable speed [m/s], its equilibrium (the start of each new equilibrium) and its
        least-stable eigenvalue (Re < 0).
    hi : (speed, eigenvalue)
        Unstable speed [m/s] and its least-stable eigenvalue (Re >= 0).
    tol : float
        Final bracket width [m/s], > 0.
    kind : {"flutter", "divergence"}
    forces : ndarray (n_nodes, 3), optional
        Dead nodal forces [N] of the equilibria (:func:`continue_equilibrium`).
    """
    if not tol > 0:
        raise ValueError(f"tol: bracket width must be > 0 m/s, got {tol}")
    (ua, tra, la), (ub, lb) = lo, hi
    if not (ua < ub and la.real < 0 <= lb.real):
        raise ValueError(f"lo, hi: need a stable lower and an unstable upper speed, got "
                         f"{ua} m/s ({la}) and {ub} m/s ({lb})")
    n = 0
    while ub - ua > tol:
        um = 0.5 * (ua + ub)
        trm = continue_equilibrium(model, tra, um, aoa, forces=forces)
        lm = least_stable(equilibrium_eigenvalues(model, trm, omega_max), kind)
        if lm is None:
            raise RuntimeError(f"no {kind} eigenvalue at {um:.4g} m/s")
        n += 1
        if lm.real < 0:
            ua, la, tra = um, lm, trm
        else:
            ub, lb = um, lm
    s = -la.real / (lb.real - la.real)
    return Crossing(float(ua + s * (ub - ua)), float(la.imag + s * (lb.imag - la.imag)),
                    (float(ua), float(ub)), (la, lb), n)


# --------------------------------------------------------------------------------------
# (a) V-g sweep at zero AoA
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class VgSweep:
    """Eigenvalue sweep of the clamped wing at one root angle of attack.

    Attributes
    ----------
    speeds : ndarray (n,)
        [m/s].
    modes : ndarray (n, n_modes) complex
        Tracked lowest aeroelastic modes [1/s].
    eigenvalues : ndarray (n, k) complex
        All eigenvalues with Im >= 0 and |lambda| <= omega_max, nan-padded [1/s].
    tip_z : ndarray (n,)
        Static tip vertical displacement [m].
    flutter, divergence : Crossing or None
    library_check : dict
        :func:`casgla.flutter.flutter_sweep` over the two grid speeds around each crossing.
    """

    speeds: np.ndarray
    modes: np.ndarray
    eigenvalues: np.ndarray
    tip_z: np.ndarray
    flutter: Crossing | None
    divergence: Crossing | None
    library_check: dict = field(default_factory=dict)


def vg_sweep(model: CoupledModel, speeds, *, aoa: float, n_modes: int, omega_max: float,
             tol: float) -> VgSweep:
    """Eigenvalues vs speed, tracked modes, flutter and divergence (see module docstring).

    Parameters
    ----------
    speeds : array_like
        Increasing speeds [m/s].
    aoa : float
        Root angle of attack [rad].
    n_modes : int
        Modes to track.
    omega_max : float
        Largest |lambda| kept [rad/s].
    tol : float
        Bisection width of the instability speeds [m/s].
    """
    speeds = np.asarray(speeds, dtype=float)
    eigs, trims, tip = [], [], []
    start = None
    for U in speeds:
        try:
            tr = static_equilibrium(model, speed=float(U), rho=RHO, aoa=aoa, start=start,
                                    steps=1 if start is not None else 3)
        except TrimError:
            break  # no equilibrium beyond here (past divergence at non-zero AoA)
        start = tr
        trims.append(tr)
        tip.append(tr.tip_displacement(model)[2])
        eigs.append(equilibrium_eigenvalues(model, tr, omega_max))
    speeds = speeds[: len(eigs)]
    modes = track_modes(eigs, speeds, n_modes)
    kmax = max(e.size for e in eigs)
    table = np.full((len(eigs), kmax), np.nan + 0j)
    for i, e in enumerate(eigs):
        table[i, : e.size] = e

    found: dict[str, Crossing] = {}
    check: dict = {}
    for kind in ("flutter", "divergence"):
        lam = [least_stable(e, kind) for e in eigs]
        for i in range(1, len(eigs)):
            la, lb = lam[i - 1], lam[i]
            if la is not None and lb is not None and la.real < 0 <= lb.real:
                found[kind] = refine_crossing(model, aoa=aoa, lo=(speeds[i - 1], trims[i - 1], la),
                                              hi=(speeds[i], lb), tol=tol, omega_max=omega_max,
                                              kind=kind)
                lib = flutter_sweep(model, speeds[i - 1: i + 1], rho=RHO, aoa=aoa)
                if kind == "flutter":
                    check["flutter_speed"] = lib.flutter_speed
                    check["flutter_frequency"] = lib.flutter_frequency
                else:
                    check["divergence_speed"] = lib.divergence_speed
                break
    flutter, divergence = found.get("flutter"), found.get("divergence")
    return VgSweep(speeds, modes, table, np.asarray(tip), flutter, divergence, check)


# --------------------------------------------------------------------------------------
# (b) nonlinear flutter about the deformed equilibrium
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FlutterPoint:
    """Flutter about the static equilibrium at one root angle of attack.

    Attributes
    ----------
    aoa_deg : float
        Root angle of attack [deg].
    crossing : Crossing or None
        None when no flutter was found in the scanned range (see ``note``).
    tip : ndarray (3,)
        Static tip displacement at the flutter speed [m] (nan without flutter).
    evaluations : int
        Equilibria linearised (scan + bisection).
    note : str
    tip_load : float
        Dead vertical tip force that deflects the wing [N] (part (d); 0 in part (b)).
    """

    aoa_deg: float
    crossing: Crossing | None
    tip: np.ndarray
    evaluations: int
    note: str = ""
    tip_load: float = 0.0


def nonlinear_flutter(model: CoupledModel, aoa_deg: float, *, scan: np.ndarray,
                      first: int, tol: float, omega_max: float,
                      tip_load: float = 0.0) -> FlutterPoint:
    """Flutter speed about the deformed equilibrium at root AoA ``aoa_deg`` [deg], with a
    dead vertical force ``tip_load`` [N] at the tip (body z, up positive).

    The equilibrium is continued along ``scan`` [m/s] from its first speed; eigenvalues are
    computed from index ``first`` on (moved down while the first checked speed is already
    unstable) until an oscillatory eigenvalue is unstable (:func:`least_stable`), then the
    onset is bisected (:func:`refine_crossing`) and the equilibrium at the flutter speed
    gives the tip. The equilibrium is continued with sub-steps where Newton needs them
    (:func:`continue_equilibrium`).
    """
    aoa = np.deg2rad(aoa_deg)
    forces = tip_forces(model, tip_load) if tip_load else None
    trims: list[TrimResult] = []

    def trim(i: int) -> TrimResult:
        while len(trims) <= i:
            u = float(scan[len(trims)])
            trims.append(continue_equilibrium(model, trims[-1], u, aoa, forces=forces)
                         if trims else static_equilibrium(model, speed=u, rho=RHO, aoa=aoa,
                                                          steps=3, forces=forces))
        return trims[i]

    evals = 0
    nan3 = np.full(3, np.nan)
    i0 = first
    while True:
        prev = None
        for i in range(i0, scan.size):
            try:
                tr = trim(i)
            except TrimError as exc:
                return FlutterPoint(aoa_deg, None, nan3, evals,
                                    f"no equilibrium at {scan[i]:.3g} m/s: {exc}"[:200],
                                    tip_load)
            lam = least_stable(equilibrium_eigenvalues(model, tr, omega_max), "flutter")
            evals += 1
            if lam is not None and lam.real >= 0:
                break
            prev = (i, lam)
        else:
            return FlutterPoint(aoa_deg, None, nan3, evals,
                                f"stable up to {scan[-1]:.3g} m/s", tip_load)
        if prev is not None and prev[1] is not None:
            break
        if i0 == 0:
            return FlutterPoint(aoa_deg, None, nan3, evals,
                                f"unstable already at {scan[0]:.3g} m/s", tip_load)
        i0 = max(0, i0 - 3)
    ia, la = prev
    cr = refine_crossing(model, aoa=aoa, lo=(float(scan[ia]), trims[ia], la),
                         hi=(float(scan[i]), lam), tol=tol, omega_max=omega_max, kind="flutter",
                         forces=forces)
    trf = continue_equilibrium(model, trims[ia], cr.speed, aoa, forces=forces)
    return FlutterPoint(aoa_deg, cr, trf.tip_displacement(model), evals + cr.evaluations,
                        tip_load=tip_load)


def flutter_vs_tip(model: CoupledModel, aoa_deg, *, scan: np.ndarray, tol: float,
                   omega_max: float) -> list[FlutterPoint]:
    """:func:`nonlinear_flutter` for each AoA [deg]; each scan starts a few steps below the
    previous flutter speed (continuation of the equilibrium always starts at ``scan[0]``)."""
    out: list[FlutterPoint] = []
    first = 0
    for a in aoa_deg:
        pt = nonlinear_flutter(model, float(a), scan=scan, first=first, tol=tol,
                               omega_max=omega_max)
        out.append(pt)
        if pt.crossing is not None:
            first = max(0, int(np.searchsorted(scan, pt.crossing.speed)) - 3)
    return out


# --------------------------------------------------------------------------------------
# (d) flutter vs the tip displacement set by a tip load, against Patil et al. 2001
# --------------------------------------------------------------------------------------
def tip_forces(model: CoupledModel, load: float) -> np.ndarray:
    """Dead nodal forces (n_nodes, 3) [N]: ``load`` along body z at the wing tip."""
    f = np.zeros((model.aircraft.n_nodes, 3))
    f[model.aircraft.tip_node(), 2] = load
    return f


def tip_load_for(model: CoupledModel, tip_z: float, *, xtol: float = 1e-7) -> float:
    """Dead vertical tip force [N] whose static deflection of the bare structure raises the
    tip by ``tip_z`` [m] (>= 0).

    At zero root AoA and without profile drag the deformed wing meets the air edge-on (no
    twist, the free stream in every section plane), so its aerodynamic loads vanish and
    this is the aeroelastic equilibrium at every speed; with drag the in-plane drag load
    moves the tip slightly (the tip at the flutter speed is reported either way).
    """
    if not (np.isfinite(tip_z) and tip_z >= 0):
        raise ValueError(f"tip_z: tip displacement must be >= 0 m, got {tip_z}")
    if tip_z == 0:
        return 0.0
    beam, tip = model.beam, model.aircraft.tip_node()

    def rise(load: float) -> float:
        loads = NodalLoads.zeros(model.aircraft.n_nodes).add(tip, [0.0, 0.0, load, 0, 0, 0])
        st = solve_static(beam, loads, steps=4)
        return float(st.positions[tip, 2] - model.aircraft.nodes[tip, 2]) - tip_z

    hi = 1.0
    while rise(hi) < 0:
        hi *= 2.0
        if hi > 1e7:
            raise RuntimeError(f"no tip load up to {hi:g} N raises the tip by {tip_z} m")
    return float(brentq(rise, 0.0, hi, xtol=xtol))


def tip_load_curve(model: CoupledModel, tip_z, *, scan: np.ndarray, tol: float,
                   omega_max: float) -> list[FlutterPoint]:
    """:func:`nonlinear_flutter` at zero root AoA with the tip load of each static tip
    displacement ``tip_z`` [m] (:func:`tip_load_for`), each scan starting a few steps below
    the previous flutter speed."""
    out: list[FlutterPoint] = []
    first = int(np.searchsorted(scan, 30.0)) - 3 if scan[-1] > 30.0 else 0
    for z in tip_z:
        pt = nonlinear_flutter(model, 0.0, scan=scan, first=max(0, first), tol=tol,
                               omega_max=omega_max, tip_load=tip_load_for(model, float(z)))
        out.append(pt)
        if pt.crossing is not None:
            first = max(0, int(np.searchsorted(scan, pt.crossing.speed)) - 3)
    return out


def published_comparison(points: list[FlutterPoint], reference, what: str) -> dict:
    """Our flutter speed (``what = "speed"``) or frequency (``"frequency"``) at each
    published tip displacement of ``reference`` ((tip [m], value) pairs), linearly
    interpolated in our curve over the static tip displacement at flutter (exact where a
    computed point sits at the published displacement), with the error at each point.
    Published points outside our computed range get no value."""
    ok = [p for p in points if p.crossing is not None]
    tips = np.array([p.tip[2] for p in ok])
    vals = np.array([getattr(p.crossing, what) for p in ok])
    order = np.argsort(tips)
    tips, vals = tips[order], vals[order]
    rows = []
    for x, ref in reference:
        inside = tips.size > 0 and tips[0] - 1e-6 <= x <= tips[-1] + 1e-6
        ours = float(np.interp(x, tips, vals)) if inside else None
        rows.append({"tip": x, "published": ref, "ours": ours,
                     "error": None if ours is None else ours - ref,
                     "relative_error": None if ours is None else (ours - ref) / ref})
    rel = [abs(r["relative_error"]) for r in rows if r["relative_error"] is not None]
    return {"rows": rows, "max_abs_relative_error": max(rel) if rel else None,
            "rms_relative_error": float(np.sqrt(np.mean(np.square(rel)))) if rel else None}


# --------------------------------------------------------------------------------------
# (c) gust responses
# --------------------------------------------------------------------------------------
def faded_record(rec: TurbulenceRecord, duration: float, ramp: float) -> TurbulenceRecord:
    """The first ``duration`` [s] of ``rec`` with a half-cosine fade-in over ``ramp`` [s],
    so that the simulation leaves its equilibrium smoothly."""
    keep = rec.t <= duration
    t, w = rec.t[keep], rec.w[keep].copy()
    fade = t < ramp
    w[fade] *= 0.5 * (1.0 - np.cos(np.pi * t[fade] / ramp))
    return TurbulenceRecord(t=t, w=w, speed=rec.speed)


def gust_history(sim: WingSimulation) -> dict[str, np.ndarray]:
    """Arrays saved for one simulation."""
    keys = ("nsteps", "n_call_daeF", "n_call_jacF", "t_wall_daeF", "t_wall_jacF", "netfails",
            "nncfails")
    return {"t": sim.t, "tip_z": sim.tip_z, "tip_z_increment": sim.tip_z_increment,
            "root_moment": sim.root_moment, "gust": sim.gust[:, 0],
            "wall_time": np.array(sim.wall_time),
            **{f"stat_{k}": np.array(float(sim.stats[k])) for k in keys if k in sim.stats}}


@dataclass(frozen=True)
class GustResponses:
    """Nonlinear gust responses from one static equilibrium.

    Attributes
    ----------
    one_minus_cosine, von_karman : WingSimulation
    record_sigma_long : float
        RMS of the whole generated turbulence record [m/s].
    record_sigma_used : float
        RMS of the simulated part of the record (after the fade-in) [m/s].
    """

    one_minus_cosine: WingSimulation
    von_karman: WingSimulation
    record_sigma_long: float
    record_sigma_used: float


def gust_responses(model: CoupledModel, cfg: StudyConfig) -> GustResponses:
    """1-cos and Von Karman responses at ``cfg.gust_speed`` and ``cfg.gust_aoa_deg``."""
    U = cfg.gust_speed
    tr = static_equilibrium(model, speed=U, rho=RHO, aoa=np.deg2rad(cfg.gust_aoa_deg), steps=3)
    cos = OneMinusCosine.from_length(length=cfg.gust_length, amplitude=cfg.gust_amplitude)
    # the front reaches the foremost leading edge at t0: the record starts at the equilibrium
    x_ref = float(model.strip_le_x.min())
    t0 = 0.2  # s: a short still interval before the 1-cos gust
    field_cos = GustField(cos, speed=U, x=model.strip_le_x, t0=t0, x_ref=x_ref)
    grid = np.arange(0.0, cfg.gust_duration + 1e-9, cfg.output_dt)
    s_cos = simulate_wing(model, tr, grid, gust=field_cos, rtol=cfg.rtol, atol=cfg.atol)
    vk = VonKarman(sigma=cfg.vk_sigma, length_scale=cfg.vk_length)
    # a long record resolves the spectrum down to ~V/L; the simulation uses its start
    long = vk.generate(speed=U, duration=max(20 * cfg.vk_length / U, cfg.vk_duration + 1),
                       dt=cfg.vk_dt, seed=cfg.vk_seed)
    rec = faded_record(long, cfg.vk_duration + 1.0, cfg.vk_ramp)
    field_vk = GustField(rec, speed=U, x=model.strip_le_x, t0=0.0, x_ref=x_ref)
    grid = np.arange(0.0, cfg.vk_duration + 1e-9, cfg.output_dt)
    s_vk = simulate_wing(model, tr, grid, gust=field_vk, rtol=cfg.rtol, atol=cfg.atol)
    used = rec.w[(rec.t >= cfg.vk_ramp) & (rec.t <= cfg.vk_duration)]
    return GustResponses(s_cos, s_vk, long.sigma, float(np.std(used)))


# --------------------------------------------------------------------------------------
# driver
# --------------------------------------------------------------------------------------
def _finite(x: float | None) -> float | None:
    """JSON holds no NaN: a missing number is written as null."""
    return float(x) if x is not None and math.isfinite(x) else None


def _crossing_dict(c: Crossing | None) -> dict | None:
    if c is None:
        return None
    return {"speed": c.speed, "frequency": c.frequency, "bracket": list(c.bracket),
            "eigenvalues": [[z.real, z.imag] for z in c.eigenvalues],
            "evaluations": c.evaluations}


def _save_vg(path: Path, vg: VgSweep) -> None:
    np.savez(path, speeds=vg.speeds, modes=vg.modes, eigenvalues=vg.eigenvalues,
             tip_z=vg.tip_z)


def _save_points(path: Path, pts: list[FlutterPoint]) -> None:
    def arr(f):
        return np.array([f(p) if p.crossing is not None else np.nan for p in pts])

    np.savez(path, aoa_deg=np.array([p.aoa_deg for p in pts]),
             tip_load=np.array([p.tip_load for p in pts]),
             flutter_speed=arr(lambda p: p.crossing.speed),
             flutter_frequency=arr(lambda p: p.crossing.frequency),
             tip=np.array([p.tip for p in pts]))


def _point_dict(p: FlutterPoint) -> dict:
    return {"aoa_deg": p.aoa_deg, "tip_load": p.tip_load, "crossing": _crossing_dict(p.crossing),
            "tip_displacement": [_finite(v) for v in p.tip], "evaluations": p.evaluations,
            "note": p.note}


def run(cfg: StudyConfig, out: Path, *, log=print) -> dict:
    """Run all parts with ``cfg`` and write ``out`` (which must exist)."""
    t_start = time.perf_counter()
    ac = load_aircraft("patil_wing", elements_scale=cfg.elements_scale)
    names = model_names(cfg)
    unknown = set(cfg.tip_load_models) - set(names)
    if unknown:
        raise ValueError(f"tip_load_models: unknown models {sorted(unknown)}; the study has "
                         f"{sorted(names)}")
    models = {name: build_coupled(ac, profile_drag=drag, lift_axis=axis)
              for name, (drag, axis) in names.items()}
    summary: dict = {"config": asdict(cfg), "rho": RHO, "n_elements": ac.n_elements,
                     "n_states": models["drag"].n_x, "python": sys.version.split()[0],
                     "machine": platform.machine(),
                     "models": {n: {"profile_drag": d, "lift_axis": a}
                                for n, (d, a) in names.items()},
                     "vg": {}, "flutter_vs_tip": {}, "tip_load": {}}
    if "a" in cfg.parts:
        for name, m in models.items():
            t0 = time.perf_counter()
            vg = vg_sweep(m, cfg.vg_speeds, aoa=0.0, n_modes=cfg.n_modes, omega_max=cfg.omega_max,
                          tol=cfg.speed_tol)
            _save_vg(out / f"vg_{name}.npz", vg)
            summary["vg"][name] = {"flutter": _crossing_dict(vg.flutter),
                                   "divergence": _crossing_dict(vg.divergence),
                                   "flutter_sweep_check": {k: _finite(v) for k, v in
                                                           vg.library_check.items()},
                                   "wall_time": time.perf_counter() - t0}
            log(f"V-g {name}: flutter {summary['vg'][name]['flutter']}, divergence "
                f"{summary['vg'][name]['divergence']}")
    scan = np.arange(cfg.scan_min, cfg.scan_max + 1e-9, cfg.scan_step)
    if "b" in cfg.parts:
        for name, m in models.items():
            t0 = time.perf_counter()
            pts = flutter_vs_tip(m, cfg.aoa_deg, scan=scan, tol=cfg.speed_tol,
                                 omega_max=cfg.omega_max)
            _save_points(out / f"flutter_vs_tip_{name}.npz", pts)
            summary["flutter_vs_tip"][name] = {"points": [_point_dict(p) for p in pts],
                                               "wall_time": time.perf_counter() - t0}
            for p in pts:
                c = p.crossing
                log(f"  {name} AoA {p.aoa_deg:5.2f} deg: " + (
                    f"U_F {c.speed:.3f} m/s, {c.frequency:.2f} rad/s, tip z {p.tip[2]:.3f} m"
                    if c else p.note))
    for name in cfg.tip_load_models if "d" in cfg.parts else ():
        t0 = time.perf_counter()
        pts = tip_load_curve(models[name], cfg.tip_load_disp, scan=scan, tol=cfg.speed_tol,
                             omega_max=cfg.omega_max)
        _save_points(out / f"tip_load_{name}.npz", pts)
        cmp = {"speed": published_comparison(pts, PATIL_2001_SPEED, "speed"),
               "frequency": published_comparison(pts, PATIL_2001_FREQUENCY, "frequency")}
        summary["tip_load"][name] = {"points": [_point_dict(p) for p in pts],
                                     "published_comparison": cmp,
                                     "wall_time": time.perf_counter() - t0}
        for p in pts:
            c = p.crossing
            log(f"  {name} tip load {p.tip_load:7.3f} N: " + (
                f"U_F {c.speed:.3f} m/s, {c.frequency:.2f} rad/s, tip z {p.tip[2]:.3f} m"
                if c else p.note))
        log(f"  {name} vs Patil et al. 2001: speed max |rel. error| "
            f"{cmp['speed']['max_abs_relative_error']}, frequency "
            f"{cmp['frequency']['max_abs_relative_error']}")
    if "c" in cfg.parts:
        gr = gust_responses(models["drag"], cfg)
        summary["gust"] = {"model": "drag", "record_sigma_long": gr.record_sigma_long,
                           "record_sigma_used": gr.record_sigma_used}
        for name, s in (("one_minus_cosine", gr.one_minus_cosine), ("von_karman", gr.von_karman)):
            np.savez(out / f"gust_{name}.npz", **gust_history(s))
            dz = s.tip_z_increment
            summary["gust"][name] = {
                "tip_z_trim": s.tip_z_trim, "tip_increment_max": float(dz.max()),
                "tip_increment_min": float(dz.min()), "tip_increment_rms": float(np.std(dz)),
                "root_moment_trim": float(s.root_moment[0]),
                "root_moment_max": float(s.root_moment.max()),
                "root_moment_min": float(s.root_moment.min()),
                "simulated_time": float(s.t[-1] - s.t[0]), "wall_time": s.wall_time,
                "nsteps": int(s.stats.get("nsteps", -1))}
            log(f"gust {name}: {summary['gust'][name]}")
    summary["wall_time"] = time.perf_counter() - t_start
    write_json(out / "summary.json", summary, force=True)  # ``out`` is new (prepare_output)
    return summary


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="24 elements, coarse grids")
    ap.add_argument("--force", action="store_true", help="replace an existing results/")
    ap.add_argument("--out", type=Path, default=HERE / "results")
    ap.add_argument("--lift-axis", choices=("both", "wind", "normal"), default="both",
                    help="strip lift direction(s) of the models (default both; the first, "
                         "wind, also runs the gust responses)")
    ap.add_argument("--parts", nargs="+", choices=("a", "b", "c", "d"),
                    help="run only these parts (default all)")
    args = ap.parse_args(argv)
    try:
        prepare_output(args.out, args.force)
    except FileExistsError as exc:
        print(exc, file=sys.stderr)
        return 2
    cfg = config(args.quick)
    if args.lift_axis != "both":
        cfg = replace(cfg, lift_axes=(args.lift_axis,), tip_load_models=("drag",))
    if args.parts is not None:
        cfg = replace(cfg, parts=tuple(args.parts))
    summary = run(cfg, args.out)
    print(f"done in {summary['wall_time']:.0f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
