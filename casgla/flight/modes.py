"""Linearisation about a flight trim and eigen-analysis with mode labels.

Descriptor form ``E dx' = A dx + Bc d + Bc1 d' + Bc2 d'' + Bg w_g (+ Bt dT)`` with the state
of :mod:`casgla.flight.model`. The algebraic accelerations ``z = [qdd, v', w']`` are the
derivatives of the states ``s = [qd, v, w]``, so with ``G = alg`` and ``F = ode``::

    rows of q, quat, X_I :  dx'              = F_x dx
    rows of s            :  G_z ds'          = -G_x dx - G_u du - G_w dw
    rows of x_aero       :  dxa' - F_z ds'   =  F_x dx + F_u du + F_w dw

All blocks are exact (algorithmic differentiation, sparse).

Mode labels
-----------
Each eigenvector is split into a rigid-body part (body velocities relative to the speed,
angular rates times the mean chord over the speed, attitude angles) and an elastic part
(largest nodal rotation relative to the body, nodal displacement over the mean chord). A
mode with the larger rigid part is a flight mode: *longitudinal* if (v_x, v_z, omega_y,
pitch) dominate its rigid part, *lateral* otherwise. The **phugoid** is the slowest
longitudinal oscillation whose speed change exceeds its angle-of-attack change (|u|/U >
|alpha|, stability axes; failing a rigid one, an elastic mode with a longitudinal rigid part
and speed exchange, as on a very flexible wing); the **short period** is the oscillation
with alpha > |u|/U and the largest pitch-attitude content |theta| / (rigid + elastic part),
elastic modes included (on a flexible wing it couples with bending and its elastic part may
dominate), among the modes of reduced frequency omega c_ref / (2 U) <= 0.5 (a quasi-steady
flight mode); lateral oscillatory is **Dutch roll**; lateral real modes are **roll**
(fastest) and **spiral** (slowest).
Eigenvalues within ``1e-3`` 1/s of zero (heading; the inertial position does not feed
back and is left out of the eigen-problem) are **neutral**; the quaternion-norm direction
is **quaternion norm**. Modes whose aerodynamic states (scaled to equivalent angles
``x_i eps_i / b``) dominate are **Wagner lag** or **Kuessner (gust)** modes. Elastic modes take the
strain-energy label of :mod:`casgla.beam.modal` (bending-out, bending-in, torsion, ...);
modes dominated by aerodynamic states (Wagner/Kuessner lags) are **aero lag**.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp

from casgla.aero.indicial import KUSSNER, WAGNER
from casgla.beam.modal import KINDS, strain_operator
from casgla.flight.model import FreeFlightModel
from casgla.flight.trim import FlightTrim
from casgla.linearise import LinearModel, descriptor_form
from casgla.outputs import beam_of_node, root_moment_row, tip_z_row, wing_axes

__all__ = ["FlightModes", "linearise_flight", "flight_modes", "thrust_input_matrix"]

# |lambda| [1/s] below which a mode is neutral: the heading/position eigenvalues form a
# Jordan block, which a dense QZ resolves only to ~sqrt(eps) |A| (1e-4 1/s here); a mode
# with a time constant beyond 1000 s is neutral for flight-mechanics purposes
_NEUTRAL = 1e-3


@dataclass(frozen=True)
class FlightModes:
    """Eigenvalues and labelled modes of the trimmed aircraft.

    Attributes
    ----------
    eigenvalues : ndarray, complex (n,)
        One of each complex-conjugate pair (non-negative imaginary part), sorted by
        frequency [1/s].
    vectors : ndarray, complex (n_x, n)
        Right eigenvectors.
    labels : tuple of str
    rigid_share : ndarray (n,)
        Rigid-body part / (rigid + elastic part), in [0, 1].
    linear : LinearModel
    """

    eigenvalues: np.ndarray
    vectors: np.ndarray
    labels: tuple[str, ...]
    rigid_share: np.ndarray
    linear: LinearModel

    @property
    def frequency(self) -> np.ndarray:
        """Damped frequencies |Im lambda| [rad/s]."""
        return np.abs(self.eigenvalues.imag)

    @property
    def damping(self) -> np.ndarray:
        """Damping ratios -Re lambda / |lambda| [-] (nan for neutral modes)."""
        mag = np.abs(self.eigenvalues)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(mag > _NEUTRAL, -self.eigenvalues.real / mag, np.nan)

    @property
    def period(self) -> np.ndarray:
        """Periods 2 pi / |Im lambda| [s] (inf for real modes)."""
        with np.errstate(divide="ignore"):
            return np.where(self.frequency > 0, 2 * np.pi / self.frequency, np.inf)

    def find(self, label: str) -> int:
        """Index of the first mode whose label starts with ``label``."""
        for k, lab in enumerate(self.labels):
            if lab.startswith(label):
                return k
        raise ValueError(f"label: no mode labelled {label!r}; labels are {self.labels}")


def _blocks(model: FreeFlightModel, trim: FlightTrim):
    """``(E, A, B, Bw)`` from the assembled sparse Jacobian at the trim."""
    asm = model.assembled
    lay = asm.layout
    J = asm.jacobian_csc(trim.x, np.zeros(lay.n_z), trim.u, np.zeros(lay.n_strips),
                         model.par(trim.params, trim.qr))
    s = model.slices()
    s_idx = np.concatenate([np.arange(s["qd"].start, s["qd"].stop),
                            np.arange(s["v"].start, s["w"].stop)])
    return descriptor_form(J, lay.n_x, lay.n_z, lay.n_u, s_idx)


def linearise_flight(model: FreeFlightModel, trim: FlightTrim) -> LinearModel:
    """Exact descriptor linearisation about ``trim`` as a :class:`casgla.linearise.
    LinearModel` (thrust columns: :func:`thrust_input_matrix`).

    Output rows ``C``: wing-tip vertical displacement relative to the body [m], root
    bending moment of the right wing (body-x component of the root element's section
    moment) [N m], pitch rate [rad/s], vertical velocity of the origin in body axes [m/s].
    """
    E, A, B, Bw = _blocks(model, trim)
    ns_ = model.n_surfaces
    C = _output_rows(model, trim)
    return LinearModel(E, A, B[:, :ns_], B[:, ns_:2 * ns_], B[:, 2 * ns_:3 * ns_], Bw, C,
                       ("tip_z", "root_moment", "pitch_rate", "v_z"), trim)


def thrust_input_matrix(model: FreeFlightModel, trim: FlightTrim) -> sp.csr_matrix:
    """Input matrix of the thrust of each thrust point [N], shape (n_x, n_thrust)."""
    _, _, B, _ = _blocks(model, trim)
    return sp.csr_matrix(B[:, 3 * model.n_surfaces:])


def _output_rows(model: FreeFlightModel, trim: FlightTrim) -> np.ndarray:
    ac = model.aircraft
    beam = model.beam
    s = model.slices()
    C = np.zeros((4, model.n_x))
    axes = wing_axes(ac, beam_of_node(ac, trim.tip_node))
    q = trim.x[s["q"]]
    C[0, s["q"]] = tip_z_row(beam, axes)
    C[1, s["q"]] = root_moment_row(beam, axes, q, trim.qr)
    C[2, s["w"].start + 1] = 1.0
    C[3, s["v"].start + 2] = 1.0
    return C


def flight_modes(model: FreeFlightModel, trim: FlightTrim, *, n: int | None = None,
                 max_frequency: float | None = None, solver: str = "balanced") -> FlightModes:
    """Eigenvalues of the trimmed aircraft with mode labels (dense eigen-solution).

    Parameters
    ----------
    n : int, optional
        Keep the ``n`` lowest-frequency modes (default all finite ones).
    max_frequency : float, optional
        Keep modes with |lambda| below this [rad/s].
    solver : {"balanced", "qz"}
        ``"balanced"`` (default): the standard problem ``E^-1 A`` (``E``, the generalised
        mass matrix with identity blocks, is non-singular), solved with balancing, which
        keeps the flight modes accurate next to stiff structural modes (a UAV stiffened by
        1e4 has axial modes at ~1e7 rad/s: the unbalanced QZ then loses its phugoid).
        ``"qz"``: QZ of the pencil ``(A, E)``.
    """
    if solver not in ("balanced", "qz"):
        raise ValueError(f"solver: must be 'balanced' or 'qz', got {solver!r}")
    lin = linearise_flight(model, trim)
    pos = model.slices()["pos"]
    red = np.setdiff1d(np.arange(model.n_x), np.arange(pos.start, pos.stop))
    Ad, Ed = lin.A.toarray(), lin.E.toarray()
    Ar, Er = Ad[np.ix_(red, red)], Ed[np.ix_(red, red)]
    if solver == "qz":
        w, Vr = sl.eig(Ar, Er)
    else:
        w, Vr = sl.eig(np.linalg.solve(Er, Ar))  # LAPACK geev balances (gebal) first
    V = np.zeros((model.n_x, w.size), dtype=complex)
    V[red] = Vr
    with np.errstate(divide="ignore", invalid="ignore"):
        # the position follows the velocity: lambda dX = R dv + dR v
        V[pos] = (Ad[pos][:, red] @ Vr) / np.where(w == 0, np.inf, w)
    ok = np.isfinite(w)
    w, V = w[ok], V[:, ok]
    keep = w.imag >= -1e-12 * np.maximum(1.0, np.abs(w))
    w, V = w[keep], V[:, keep]
    if max_frequency is not None:
        m = np.abs(w) <= max_frequency
        w, V = w[m], V[:, m]
    order = np.lexsort((np.abs(w.real), np.abs(w)))
    w, V = w[order], V[:, order]
    if n is not None:
        if not isinstance(n, int) or n < 1:
            raise ValueError(f"n: number of modes must be an integer >= 1, got {n!r}")
        w, V = w[:n], V[:, :n]
    labels, share = _label(model, trim, w, V)
    return FlightModes(w, V, tuple(labels), share, lin)


# least pitch-attitude content |theta| / (rigid + elastic part) of a short period: below it
# an oscillation is elastic with an incidental rigid response (the UAV's wing-bending modes
# carry < 0.005, its bending-coupled short period 0.035, the rigid one ~0.5)
_SP_MIN_PITCH = 0.01
# largest reduced frequency omega c_ref / (2 U) of a short period: a quasi-steady flight
# mode (k ~ 0.01-0.1; the UAV's 0.03). Elastic modes shaking the body frame at high
# frequency carry as much pitch content (0.02-0.05 at 60-365 rad/s on the UAV, k 0.6-3.5)
_SP_MAX_REDUCED_FREQUENCY = 0.5

_EPS = np.array(WAGNER.b + KUSSNER.b)  # decay rates eps_i of the aero states [-]


def _semichords(model: FreeFlightModel) -> np.ndarray:
    return 0.5 * np.asarray(model.aircraft.aero.chord) if model.n_strips else np.ones(0)


def _label(model: FreeFlightModel, trim: FlightTrim, w: np.ndarray, V: np.ndarray):
    ac = model.aircraft
    s = model.slices()
    U = trim.speed
    cref = float(np.mean(ac.aero.chord)) if ac.aero is not None else 1.0
    B = strain_operator(model.beam, trim.x[s["q"]], trim.qr)
    ne = ac.n_elements
    Lel = ac.lengths
    quat0 = trim.x[s["quat"]]
    kinds = []
    shares = np.zeros(w.size)
    # stability axes of the trim (forward along the flight path, down), body coordinates
    fwd = -np.array([np.cos(trim.aoa), 0.0, np.sin(trim.aoa)])
    down = np.array([np.sin(trim.aoa), 0.0, -np.cos(trim.aoa)])
    speed_part = np.zeros(w.size)  # |u| / U
    aoa_part = np.zeros(w.size)  # |alpha| = |w| / U
    pitch_part = np.zeros(w.size)  # |theta| / (rigid + elastic part)
    lon_rigid = np.zeros(w.size, dtype=bool)
    for k in range(w.size):
        v = V[:, k] / np.abs(V[:, k]).max()
        dq = v[s["q"]].reshape(-1, 6)
        dv, dw = v[s["v"]], v[s["w"]]
        dquat = v[s["quat"]]
        # attitude angles (body axes) of the quaternion perturbation: 2 quat0^* (x) dquat
        w0, r0 = quat0[0], quat0[1:]
        vec = w0 * dquat[1:] - dquat[0] * r0 - np.cross(r0, dquat[1:])
        ang = 2 * vec
        radial = dquat @ quat0  # norm direction
        lon = np.abs(np.array([dv[0] / U, dv[2] / U, dw[1] * cref / U, ang[1]]))
        lat = np.abs(np.array([dv[1] / U, dw[0] * cref / U, dw[2] * cref / U, ang[0], ang[2]]))
        rigid = float(np.sqrt(np.sum(lon**2) + np.sum(lat**2)))
        elastic = float(max(np.abs(dq[:, 3:]).max(initial=0.0),
                            np.abs(dq[:, :3]).max(initial=0.0) / cref))
        xa = np.abs(v[s["aero"]]).reshape(-1, 4) * _EPS[None, :] / _semichords(model)[:, None]
        aero = float(xa.max(initial=0.0))
        shares[k] = rigid / max(rigid + elastic, 1e-300)
        speed_part[k], aoa_part[k] = abs(dv @ fwd) / U, abs(dv @ down) / U
        pitch_part[k] = abs(ang[1]) / max(rigid + elastic, 1e-300)
        lon_rigid[k] = np.linalg.norm(lon) >= np.linalg.norm(lat)
        lam = w[k]
        if abs(lam) < _NEUTRAL:
            kinds.append("neutral")
        elif (abs(lam + 2 * model.quat_stabilisation) <= 1e-6 * max(1.0, abs(lam))
              and abs(radial) > 0.5 * np.abs(dquat).max(initial=0.0)):
            # the norm decouples: d|q|^2/dt = 2 k (1 - |q|^2) |q|^2, eigenvalue -2 k
            kinds.append("quaternion norm")
        elif aero > rigid + elastic and abs(lam.imag) <= _NEUTRAL:
            # a lag is real: oscillatory modes are flight or elastic modes
            # Kuessner states do not feed back (the pencil is block triangular), so only the
            # gust modes' eigenvectors have Kuessner components; their eigenvalues are
            # -eps U_t / b with each strip's local chordwise speed U_t, not exactly U
            kus = np.abs(v[s["aero"]].reshape(-1, 4)[:, 2:]).max(initial=0.0)
            kinds.append("Kuessner (gust)" if kus > 1e-6 else "Wagner lag")
        elif rigid >= elastic:
            kinds.append("lon" if np.linalg.norm(lon) >= np.linalg.norm(lat) else "lat")
        elif elastic > 0:
            de = (B @ v[s["q"]]).reshape(2, ne, 3, order="C")
            d6 = np.concatenate([de[0], de[1]], axis=1)
            e = 0.5 * Lel[:, None] * np.abs(d6 * np.einsum("eij,ej->ei", ac.stiffness,
                                                           d6.conj()))
            comp = e.sum(axis=0)
            sh = np.array([comp[0], comp[1] + comp[2], comp[3], comp[4], comp[5]])
            kinds.append("elastic:" + KINDS[int(np.argmax(sh))])
        else:
            kinds.append("aero lag")
    labels = list(kinds)
    osc = np.abs(w.imag) > _NEUTRAL
    lon_osc = [k for k, kd in enumerate(kinds) if kd == "lon" and osc[k]]
    for k in lon_osc:
        labels[k] = "longitudinal"
    # phugoid: the slowest longitudinal oscillation exchanging speed (not angle of attack);
    # on a very flexible aircraft (the VFA) the wing bends through the cycle and the elastic
    # part dominates, so failing a rigid one, elastic modes with a longitudinal rigid part,
    # pitch content and speed exchange compete (the UAV's bending modes have |alpha| > |u|/U)
    ph = [k for k in lon_osc if speed_part[k] > aoa_part[k]]
    if not ph:
        ph = [k for k in range(w.size) if osc[k] and kinds[k].startswith("elastic:")
              and lon_rigid[k] and speed_part[k] > aoa_part[k]
              and pitch_part[k] >= _SP_MIN_PITCH
              and abs(w[k].imag) * cref / (2 * U) <= _SP_MAX_REDUCED_FREQUENCY]
    k_ph = min(ph, key=lambda k: abs(w[k])) if ph else None
    if k_ph is not None:
        labels[k_ph] = "phugoid"
    # short period: an angle-of-attack and pitch oscillation (alpha > u / U) with the largest
    # pitch-attitude content; on a flexible aircraft it couples with wing bending and may be
    # dominated by the elastic part, so elastic modes with a longitudinal rigid part compete
    sp_ = [k for k in range(w.size) if osc[k] and labels[k] != "phugoid" and lon_rigid[k]
           and (kinds[k] == "lon" or kinds[k].startswith("elastic:"))
           and aoa_part[k] > speed_part[k] and pitch_part[k] >= _SP_MIN_PITCH
           and abs(w[k].imag) * cref / (2 * U) <= _SP_MAX_REDUCED_FREQUENCY]
    k_sp = max(sp_, key=lambda k: pitch_part[k]) if sp_ else None
    if k_sp is not None:
        labels[k_sp] = "short period"
    for k, kd in enumerate(kinds):
        if kd == "lon" and abs(w[k].imag) <= _NEUTRAL:
            labels[k] = "longitudinal (real)"
    lat_real = [k for k, kd in enumerate(kinds) if kd == "lat" and abs(w[k].imag) <= _NEUTRAL]
    lat_real.sort(key=lambda k: abs(w[k]))
    for k in lat_real:
        labels[k] = "lateral (real)"
    if len(lat_real) >= 2:
        labels[lat_real[0]] = "spiral"
        labels[lat_real[-1]] = "roll"
    elif len(lat_real) == 1:
        # a lone slow real lateral mode is the spiral (roll may merge with the Wagner lags)
        labels[lat_real[0]] = "spiral" if abs(w[lat_real[0]]) < 0.5 else "roll"
    for k, kd in enumerate(kinds):
        if kd == "lat" and abs(w[k].imag) > _NEUTRAL:
            labels[k] = "Dutch roll" if "Dutch roll" not in labels else "lateral"
    counts: dict[str, int] = {}
    for k, kd in enumerate(kinds):
        if kd.startswith("elastic:") and k not in (k_sp, k_ph):
            name = kd.split(":")[1]
            counts[name] = counts.get(name, 0) + 1
            labels[k] = f"{name} {counts[name]}"
    return labels, shares


#: Labels of the longitudinal rigid-body modes a symmetric gust excites.
RIGID_LONGITUDINAL = ("short period", "phugoid", "longitudinal (real)")


def rigid_body_modes(model: FreeFlightModel, trim: FlightTrim, lin: LinearModel, *,
                     keep: np.ndarray | None = None, k: int = 40,
                     labels: tuple[str, ...] = RIGID_LONGITUDINAL
                     ) -> list[tuple[complex, str]]:
    """The longitudinal rigid-body modes of the trimmed aircraft, by a sparse eigen-solve.

    The ``k`` eigenvalues of ``lin`` (a linearisation without the states ``keep``, e.g. the
    inertial position) nearest the origin are labelled as in :func:`flight_modes`; those
    labelled ``labels`` (short period, phugoid, real longitudinal modes) are returned, one
    per conjugate pair (Im >= 0), as ``(eigenvalue [1/s], label)``.
    """
    from casgla.rom import _shift_invert_eigs

    A, E = sp.csc_matrix(lin.A), sp.csc_matrix(lin.E)
    lam, X = _shift_invert_eigs(A, E, complex(-1e-4, 0.0), min(k, A.shape[0] - 2))
    up = lam.imag >= -1e-12 * np.maximum(1.0, np.abs(lam))
    lam, X = lam[up], X[:, up]
    full = np.setdiff1d(np.arange(model.n_x), np.asarray([] if keep is None else keep,
                                                          dtype=int))
    V = np.zeros((model.n_x, lam.size), dtype=complex)
    V[full] = X
    order = np.argsort(np.abs(lam))
    lam, V = lam[order], V[:, order]
    labs, _ = _label(model, trim, lam, V)
    return [(complex(lm), lb) for lm, lb in zip(lam, labs, strict=True)
            if lb in labels and abs(lm) > _NEUTRAL]
