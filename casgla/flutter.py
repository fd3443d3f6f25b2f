"""Flutter and divergence speeds of a clamped wing from eigenvalues along a speed sweep.

At each speed the wing is brought to its (nonlinear) static aeroelastic equilibrium at the
given root angle of attack and linearised. Two kinds of instability are told apart:

* **divergence** (static): a *real* eigenvalue of the static aeroelastic stiffness
  ``K_ae = J_qq - J_qa J_aa^-1 J_aq`` (the equilibrium Jacobian with the aerodynamic
  states at their steady values) crosses zero, so ``det K_ae`` changes sign and a real
  eigenvalue of the dynamic system passes through the origin. ``K_ae`` is not symmetric:
  a complex pair of its eigenvalues with a negative real part is not a static
  instability (its determinant contribution ``|lambda|^2`` stays positive), nor are the
  two negative real eigenvalues such a pair may split into; on a swept-back wing such a
  pair does cross while the wing stays statically stable (whether it moves is the dynamic
  system's question, answered by the flutter search).
* **flutter** (dynamic): a complex pair of eigenvalues of the pencil ``(A, E)`` crosses
  the imaginary axis.

Each crossing is located between the two sweep points that bracket it (linear
interpolation of the crossing eigenvalue's real part, in the dynamic pressure for
divergence and in the speed for flutter) and reported with its eigenvector's character:
the strain-energy shares of axial, shear, torsion, out-of-plane and in-plane bending.
A speed whose equilibrium fails is recorded with its reason; the sweep then continues
(``on_failure="continue"``, from the last converged equilibrium) or stops
(``on_failure="stop"``), as asked.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg as sl

from casgla.linearise import linearise
from casgla.model import CoupledModel
from casgla.trim import TrimError, TrimResult, static_equilibrium

__all__ = ["Crossing", "SweepFailure", "FlutterResult", "flutter_sweep",
           "static_stiffness", "linear_divergence_speed", "ENERGY_KINDS"]

_ZETA_TOL = 1e-6  # damping ratio below which a mode is unstable (round-off margin)
#: Strain-energy kinds of :attr:`Crossing.character`, in order.
ENERGY_KINDS = ("axial", "shear", "torsion", "bending-out", "bending-in")


@dataclass(frozen=True)
class Crossing:
    """An instability found in a sweep.

    Attributes
    ----------
    kind : str
        ``"divergence"`` (a real eigenvalue of the static aeroelastic stiffness crosses
        zero) or ``"flutter"`` (a complex pair of the dynamic system crosses the imaginary
        axis).
    speed : float
        Interpolated crossing speed [m/s].
    frequency : float
        Frequency of the crossing pair [rad/s] (0 for divergence).
    bracket : tuple of float
        The sweep speeds on either side [m/s].
    bound_only : bool
        True when the eigenvalue is already unstable at the lower bracket speed (the first
        speed of the sweep): ``speed`` is then only an upper bound.
    character : dict of str to float
        Strain-energy shares of the crossing eigenvector (structural part) at the upper
        bracket speed, keys :data:`ENERGY_KINDS`, summing to 1.
    label : str
        The dominant kind, e.g. ``"torsion"``.
    """

    kind: str
    speed: float
    frequency: float
    bracket: tuple[float, float]
    bound_only: bool
    character: dict[str, float]
    label: str


@dataclass(frozen=True)
class SweepFailure:
    """A sweep speed whose static equilibrium failed, and why."""

    speed: float
    reason: str


@dataclass(frozen=True)
class FlutterResult:
    """Eigenvalue sweep and the instabilities found in it.

    Attributes
    ----------
    speeds : ndarray (n,)
        Swept free-stream speeds [m/s].
    converged : ndarray (n,) of bool
        Whether the equilibrium at each speed converged (the other arrays hold nan where
        it did not; :attr:`failures` says why).
    eigenvalues : ndarray (n, k) complex
        The ``k`` least-damped eigenvalues below ``omega_max`` at each speed [1/s]
        (sorted by decreasing real part; nan-padded).
    tip_deflection : ndarray (n,)
        Static tip vertical displacement at each speed [m].
    static_margin : ndarray (n,)
        The real eigenvalue of the static aeroelastic stiffness nearest zero, signed with
        ``det K_ae`` (units of the structural coordinates: N/m or N m/rad): positive
        before divergence, it goes through zero there.
    n_unstable_static : ndarray (n,) of int
        Number of negative real eigenvalues of the static aeroelastic stiffness (-1 where
        the equilibrium failed); its parity is the sign of ``det K_ae``.
    flutter, divergence : Crossing or None
        The first crossing of each kind, None when the range holds none.
    failures : tuple of SweepFailure
    on_failure : str
        ``"continue"`` or ``"stop"``: what the sweep did after a failure.
    """

    speeds: np.ndarray
    converged: np.ndarray
    eigenvalues: np.ndarray
    tip_deflection: np.ndarray
    static_margin: np.ndarray
    n_unstable_static: np.ndarray
    flutter: Crossing | None
    divergence: Crossing | None
    failures: tuple[SweepFailure, ...]
    on_failure: str

    @property
    def flutter_speed(self) -> float | None:
        """Flutter speed [m/s], None when the range holds no flutter."""
        return None if self.flutter is None else self.flutter.speed

    @property
    def flutter_frequency(self) -> float | None:
        """Flutter frequency [rad/s], None when the range holds no flutter."""
        return None if self.flutter is None else self.flutter.frequency

    @property
    def divergence_speed(self) -> float | None:
        """Divergence speed [m/s], None when the range holds no divergence."""
        return None if self.divergence is None else self.divergence.speed

    def to_dict(self) -> dict:
        """JSON-ready record: an absent crossing or a failed point is ``None``."""

        def col(a):
            return [None if not np.isfinite(v) else float(v) for v in a]

        ev = [[[float(z.real), float(z.imag)] for z in row if np.isfinite(z)]
              if ok else None for row, ok in zip(self.eigenvalues, self.converged, strict=True)]
        cross = {k: None if c is None else {
            "kind": c.kind, "speed": c.speed, "frequency": c.frequency,
            "bracket": list(c.bracket), "bound_only": c.bound_only,
            "character": dict(c.character), "label": c.label}
            for k, c in (("flutter", self.flutter), ("divergence", self.divergence))}
        return {"speeds": self.speeds.tolist(), "converged": self.converged.tolist(),
                "flutter_speed": self.flutter_speed,
                "flutter_frequency": self.flutter_frequency,
                "divergence_speed": self.divergence_speed, **cross,
                "eigenvalues": ev, "tip_deflection": col(self.tip_deflection),
                "static_margin": col(self.static_margin),
                "n_unstable_static": self.n_unstable_static.tolist(),
                "failures": [{"speed": f.speed, "reason": f.reason} for f in self.failures],
                "on_failure": self.on_failure}


def static_stiffness(model: CoupledModel, trim: TrimResult) -> np.ndarray:
    """Static aeroelastic stiffness ``K_ae`` (n_q, n_q) at the equilibrium ``trim``.

    ``K_ae = J_qq - J_qa J_aa^-1 J_aq``: the equilibrium Jacobian (structural residual and
    steady aerodynamic-state equations) with the aerodynamic states eliminated. It is the
    structural tangent stiffness minus the aerodynamic stiffness; not symmetric.
    """
    from casgla.trim import _CACHE

    if id(model.assembled) not in _CACHE:
        raise ValueError("static_stiffness: trim must come from static_equilibrium(model, ...)")
    f = _CACHE[id(model.assembled)].f
    n = model.n_q
    env = model.beam.env(gravity=trim.gravity)
    _, J = f(np.concatenate([trim.x[:n], trim.x[2 * n:]]), trim.u, trim.params, trim.qr, env)
    J = J.sparse().toarray()
    return J[:n, :n] - J[:n, n:] @ np.linalg.solve(J[n:, n:], J[n:, :n])


def linear_divergence_speed(model: CoupledModel, *, rho: float) -> float | None:
    """Linear divergence speed [m/s] of the undeformed wing (zero angle of attack, no
    gravity), None when it has none.

    At the undeformed state the static aeroelastic stiffness is affine in the dynamic
    pressure, ``K_ae = K_s - q K_a`` (with ``profile_drag=False``: a drag preload would
    deform the wing), so two speeds give ``K_s`` and ``K_a`` exactly, and divergence is
    the smallest positive *real* ``q`` of ``K_s v = q K_a v``. No sweep, no
    interpolation: the reference for :func:`flutter_sweep` at zero angle of attack.
    """
    u1, u2 = 10.0, 20.0
    k1 = static_stiffness(model, static_equilibrium(model, speed=u1, rho=rho))
    t2 = static_equilibrium(model, speed=u2, rho=rho)
    k2 = static_stiffness(model, t2)
    q0 = model.beam.q0()
    if np.abs(t2.x[: model.n_q] - q0).max() > 1e-9 * max(1.0, np.abs(q0).max()):
        raise ValueError("linear_divergence_speed: the wing deforms at zero angle of attack "
                         "(profile drag, cm0 or pretwist load it); build the model with "
                         "profile_drag=False and use a wing without a zero-incidence load, "
                         "or flutter_sweep")
    q1, q2 = 0.5 * rho * u1**2, 0.5 * rho * u2**2
    ka = (k1 - k2) / (q2 - q1)
    ks = k1 + q1 * ka
    mu = sl.eigvals(ka, ks)  # K_a v = mu K_s v, q = 1 / mu
    real = mu[np.isfinite(mu) & (mu.imag == 0.0)].real
    real = real[real > 0]
    return float(np.sqrt(2.0 / (real.max() * rho))) if real.size else None


def _static_real(Kae: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Real eigenvalues of ``K_ae`` and their eigenvectors (columns).

    LAPACK returns the real eigenvalues of a real matrix with an imaginary part of exactly
    zero; complex pairs are left out (they do not change the sign of the determinant).
    """
    w, V = sl.eig(Kae)
    real = w.imag == 0.0
    return w[real].real, V[:, real].real


def _energy_shares(model: CoupledModel, trim: TrimResult, v: np.ndarray) -> dict[str, float]:
    """Strain-energy shares of the structural displacement ``v`` (n_q,), possibly complex,
    about ``trim``: (1/2) sum_e L_e Re(conj(d) . C d), d the element strains of ``v``."""
    beam, ac = model.beam, model.aircraft
    qs = ca.MX.sym("q", beam.n)
    g, k = beam.strains(qs, trim.qr)
    B = np.asarray(ca.Function("B", [qs], [ca.jacobian(ca.vertcat(ca.vec(g), ca.vec(k)),
                                                        qs)])(trim.x[: beam.n]))
    ne = ac.n_elements
    d = (B @ v).reshape(2, ne, 3)
    d6 = np.concatenate([d[0], d[1]], axis=1)  # (ne, 6)
    e = 0.5 * ac.lengths[:, None] * np.real(np.conj(d6) * np.einsum("eij,ej->ei",
                                                                     ac.stiffness, d6))
    c = e.sum(axis=0)
    share = np.array([c[0], c[1] + c[2], c[3], c[4], c[5]])
    share = np.clip(share, 0.0, None) / max(float(np.clip(share, 0.0, None).sum()), 1e-300)
    return {kind: float(s) for kind, s in zip(ENERGY_KINDS, share, strict=True)}


def _character(shares: dict[str, float]) -> str:
    return max(shares, key=shares.get)


def flutter_sweep(model: CoupledModel, speeds, *, rho: float, aoa: float = 0.0,
                  gravity: bool | float = False, omega_max: float = 1000.0,
                  n_keep: int = 12, on_failure: str = "continue") -> FlutterResult:
    """Sweep speeds and locate flutter (dynamic) and divergence (static).

    Parameters
    ----------
    model : CoupledModel
    speeds : array_like
        Increasing speeds [m/s] (> 0).
    rho : float
        Air density [kg/m^3].
    aoa : float
        Root angle of attack [rad] (0: linear flutter about the undeformed wing).
    gravity : bool or float
        As in :func:`casgla.trim.static_equilibrium`.
    omega_max : float
        Eigenvalues with |lambda| above this [rad/s] are left out: the stiff axial and
        shear modes (~1e6 rad/s) carry round-off real parts of order 1e-2 that are not
        instabilities.
    n_keep : int
        Eigenvalues stored per speed.
    on_failure : {"continue", "stop"}
        After a speed whose equilibrium fails: go on to the next speed (starting from the
        last converged equilibrium, with continuation) or end the sweep there. Either way
        the failure is recorded in :attr:`FlutterResult.failures`.
    """
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or speeds.size < 2 or np.any(np.diff(speeds) <= 0) or speeds[0] <= 0:
        raise ValueError("speeds: need >= 2 increasing speeds > 0 m/s")
    if on_failure not in ("continue", "stop"):
        raise ValueError(f"on_failure: must be 'continue' or 'stop', got {on_failure!r}")
    n = speeds.size
    eig = np.full((n, n_keep), np.nan + 0j)
    tipz = np.full(n, np.nan)
    growth = np.full(n, np.nan)
    freq = np.full(n, np.nan)
    kmin = np.full(n, np.nan)
    nneg = np.full(n, -1, dtype=int)
    ok = np.zeros(n, dtype=bool)
    trims: list[TrimResult | None] = [None] * n
    real_static: list[tuple[np.ndarray, np.ndarray] | None] = [None] * n
    all_osc: list[np.ndarray | None] = [None] * n
    failures: list[SweepFailure] = []
    start = None
    for i, U in enumerate(speeds):
        try:
            tr = static_equilibrium(model, speed=float(U), rho=rho, aoa=aoa, gravity=gravity,
                                    start=start, steps=1 if start is not None else 2)
        except TrimError as exc:
            failures.append(SweepFailure(float(U), str(exc)))
            if on_failure == "stop":
                break
            continue
        start, trims[i], ok[i] = tr, tr, True
        tipz[i] = tr.tip_displacement(model)[2]
        w = linearise(model, tr).eigenvalues()
        w = w[np.abs(w) <= omega_max]
        osc = w[w.imag > 1e-6]
        keep = w[np.argsort(-w.real)][:n_keep]
        eig[i, : keep.size] = keep
        all_osc[i] = osc
        if osc.size:
            # a mode counts as unstable only beyond round-off: damping ratio below -1e-6
            # (undamped modes, e.g. in-plane bending without drag, sit at Re ~ +-1e-9 |l|)
            margin = osc.real - _ZETA_TOL * np.abs(osc)
            j = int(np.argmax(margin))
            growth[i], freq[i] = margin[j], osc[j].imag
        lam, vec = _static_real(static_stiffness(model, tr))
        real_static[i] = (lam, vec)
        nneg[i] = int(np.sum(lam < 0))
        kmin[i] = (-1.0) ** nneg[i] * abs(float(lam[_nearest_zero(lam)])) if lam.size else np.nan

    good = np.flatnonzero(ok)
    divergence = _divergence(model, speeds, good, nneg, real_static, trims)
    flutter = _flutter(model, speeds, good, growth, freq, all_osc, trims, omega_max)
    return FlutterResult(speeds, ok, eig, tipz, kmin, nneg, flutter, divergence,
                         tuple(failures), on_failure)


def _nearest_zero(lam: np.ndarray) -> int:
    return int(np.argmin(np.abs(lam)))


def _divergence(model, speeds, good, nneg, real_static, trims) -> Crossing | None:
    """First sweep interval (between converged speeds) over which a real eigenvalue of the
    static aeroelastic stiffness crosses zero: the sign of ``det K_ae`` (the parity of
    the number of negative real eigenvalues) changes. Two real eigenvalues that leave a
    complex pair on the negative side do not change it: no static bifurcation."""
    if good.size and nneg[good[0]] % 2:
        i = int(good[0])
        lam, vec = real_static[i]
        j = _nearest_zero(lam)
        sh = _energy_shares(model, trims[i], vec[:, j])
        return Crossing("divergence", float(speeds[i]), 0.0, (float(speeds[i]),) * 2, True,
                        sh, _character(sh))
    for a, b in zip(good[:-1], good[1:], strict=True):
        if nneg[b] % 2 == nneg[a] % 2:
            continue
        lam_a, vec_a = real_static[a]
        lam_b, vec_b = real_static[b]
        # follow each real eigenvalue at b back to a by its eigenvector; the crossing one
        # changes sign (the one nearest zero need not be it: a soft bending eigenvalue
        # can sit nearer zero than the torsion one that crosses)
        na = vec_a / np.linalg.norm(vec_a, axis=0)
        nb = vec_b / np.linalg.norm(vec_b, axis=0)
        cos = np.abs(nb.T @ na)  # (n_b, n_a)
        k = np.argmax(cos, axis=1)
        flips = np.flatnonzero((lam_b * lam_a[k] < 0) & (cos[np.arange(k.size), k] > 0.5))
        if flips.size:
            j = int(flips[np.argmax(cos[flips, k[flips]])])
            la, lb = float(lam_a[k[j]]), float(lam_b[j])
            sh = _energy_shares(model, trims[b], vec_b[:, j])
            # the aerodynamic stiffness is proportional to the dynamic pressure:
            # interpolate the crossing eigenvalue in U^2
            q2 = speeds[a] ** 2 + (speeds[b] ** 2 - speeds[a] ** 2) * la / (la - lb)
            return Crossing("divergence", float(np.sqrt(q2)), 0.0,
                            (float(speeds[a]), float(speeds[b])), False, sh, _character(sh))
        # no eigenvalue could be followed across the interval: bracket only
        j = _nearest_zero(lam_b)
        sh = _energy_shares(model, trims[b], vec_b[:, j])
        return Crossing("divergence", float(speeds[b]), 0.0,
                        (float(speeds[a]), float(speeds[b])), True, sh, _character(sh))
    return None


def _flutter(model, speeds, good, growth, freq, all_osc, trims, omega_max) -> Crossing | None:
    """First sweep interval over which a complex pair crosses into the right half-plane;
    the same mode is tracked back to the previous speed (nearest eigenvalue)."""
    for a, b in zip(good[:-1], good[1:], strict=True):
        if not (np.isfinite(growth[b]) and growth[b] >= 0 and np.isfinite(growth[a])):
            continue
        cur = all_osc[b]
        lam_b = cur[int(np.argmin(np.abs(cur.imag - freq[b])))]
        prev = all_osc[a]
        lam_a = prev[int(np.argmin(np.abs(prev - lam_b)))]
        if lam_a.real < 0:
            s = -lam_a.real / (lam_b.real - lam_a.real)
            uf = speeds[a] + s * (speeds[b] - speeds[a])
            wf = lam_a.imag + s * (lam_b.imag - lam_a.imag)
            bound = False
        else:
            uf, wf, bound = speeds[a], lam_a.imag, True  # unstable already: bound only
        sh = _flutter_shares(model, trims[b], lam_b)
        return Crossing("flutter", float(uf), float(wf), (float(speeds[a]), float(speeds[b])),
                        bound, sh, _character(sh))
    if good.size and np.isfinite(growth[good[0]]) and growth[good[0]] >= 0:
        i = int(good[0])
        osc = all_osc[i]
        lam = osc[int(np.argmin(np.abs(osc.imag - freq[i])))]
        sh = _flutter_shares(model, trims[i], lam)
        return Crossing("flutter", float(speeds[i]), float(lam.imag), (float(speeds[i]),) * 2,
                        True, sh, _character(sh))
    return None


def _flutter_shares(model: CoupledModel, trim: TrimResult, lam: complex) -> dict[str, float]:
    """Energy shares of the structural part of the dynamic eigenvector nearest ``lam``."""
    lin = linearise(model, trim)
    w, V = sl.eig(lin.A.toarray(), lin.E.toarray())
    j = int(np.nanargmin(np.abs(np.where(np.isfinite(w), w, np.inf) - lam)))
    return _energy_shares(model, trim, V[: model.n_q, j])
