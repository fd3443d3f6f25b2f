"""Peaks of the linear gust responses to a family of 1-cos gusts, all gusts at once.

A worst-case search over the gust gradient H simulates the same linear loop under tens of
gusts. Simulated one by one (``scipy.signal.lsim``, :func:`casgla.gla.simulate_linear`),
each gust repeats the discretisation or the LU factorisation; here every gust of the
family shares them and the gusts are the columns of one right-hand side:

* :func:`rom_gust_peaks`: the reduced closed loop (:func:`casgla.gla.rom_closed_loop`)
  discretised once, exactly for an input linear between samples (first-order hold, as
  ``lsim``), then one recurrence over time with the gusts as columns;
* :func:`linear_gust_peaks`: the full-order descriptor loop's response to a unit ramp
  gust field by the fixed-step BDF2 of :func:`casgla.gla.simulate_linear`, started from
  rest (one simulation, one LU factorisation), then every gust as a convolution of its
  slope changes with it.

Each strip meets the gust at its own time (``x_le - x_ref``)/U, as in
:class:`casgla.gust.GustField`. The peak of a response is taken over its own record: from
``t = 0`` to ``t_before + (2 H + spread of the strips) / U + t_after`` (the record
:class:`casgla.sweep.Case` simulates), so a short gust is not credited with a longer
record than the full-order confirmation simulates.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
import scipy.linalg as sl

__all__ = ["GustFamily", "GustPeaks", "OpenLoop", "PEAK_OUTPUTS", "RomLoop", "linear_gust_peaks",
           "rom_gust_peaks"]

#: Outputs whose peaks are recorded (the loop's named outputs).
PEAK_OUTPUTS = ("tip_z", "root_moment", "delta", "delta_dot")


@dataclass(frozen=True)
class OpenLoop:
    """A zero-order 'controller' (the flap held at trim): what the linear loops need of a
    design to simulate the open loop."""

    surface: int
    measurement: str = "tip_z"

    def matrices(self):
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.zeros((1, 1))


@dataclass(frozen=True)
class GustFamily:
    """1-cos gusts of gradients ``gradients`` and peaks ``amplitudes`` met by strips at
    leading-edge positions ``x_le`` at flight speed ``speed``.

    Attributes
    ----------
    gradients : ndarray (n_g,)
        Gust gradients H [m] (> 0; the gust is 2H long).
    amplitudes : ndarray (n_g,)
        Peak gust velocities [m/s] (TAS, positive up; != 0).
    speed : float
        Flight speed [m/s] (> 0).
    x_le : ndarray (n_strips,)
        Leading-edge positions of the strips along x (aft) [m].
    t_before, t_after : float
        Time before the gust reaches the most forward strip, and simulated after it has
        passed the last one [s] (>= 0).
    dt : float
        Output sample time [s] (> 0).
    """

    gradients: np.ndarray
    amplitudes: np.ndarray
    speed: float
    x_le: np.ndarray
    t_before: float = 0.5
    t_after: float = 4.0
    dt: float = 0.01

    def __post_init__(self) -> None:
        g = np.atleast_1d(np.asarray(self.gradients, dtype=float))
        a = np.broadcast_to(np.asarray(self.amplitudes, dtype=float), g.shape).copy()
        if g.ndim != 1 or g.size == 0 or not np.all(np.isfinite(g)) or np.any(g <= 0):
            raise ValueError(f"gradients [m]: need finite gust gradients H > 0, got {g}")
        if not np.all(np.isfinite(a)) or np.any(a == 0):
            raise ValueError(f"amplitudes [m/s]: need finite, non-zero peaks, got {a}")
        x = np.asarray(self.x_le, dtype=float).ravel()
        if x.size == 0 or not np.all(np.isfinite(x)):
            raise ValueError("x_le [m]: need the finite leading-edge positions of the strips")
        for nm, v, lo_open in (("speed", self.speed, True), ("dt", self.dt, True),
                               ("t_before", self.t_before, False),
                               ("t_after", self.t_after, False)):
            v = float(v)
            if not np.isfinite(v) or v < 0 or (lo_open and v == 0):
                raise ValueError(f"{nm} [{'m/s' if nm == 'speed' else 's'}]: must be finite "
                                 f"and {'> 0' if lo_open else '>= 0'}, got {v!r}")
        object.__setattr__(self, "gradients", g)
        object.__setattr__(self, "amplitudes", a)
        object.__setattr__(self, "x_le", x)
        for nm in ("speed", "t_before", "t_after", "dt"):
            object.__setattr__(self, nm, float(getattr(self, nm)))

    @property
    def size(self) -> int:
        return int(self.gradients.size)

    @property
    def t_end(self) -> np.ndarray:
        """End of each gust's record [s], (n_g,)."""
        return self.t_before + (2.0 * self.gradients + np.ptp(self.x_le)) / self.speed \
            + self.t_after

    def grid(self, j: int | None = None) -> np.ndarray:
        """Output times [s] of gust ``j``'s record (None: the longest record)."""
        te = float(self.t_end.max() if j is None else self.t_end[j])
        return self.dt * np.arange(int(np.floor(te / self.dt + 1e-9)) + 1)

    def velocities(self, t: np.ndarray) -> np.ndarray:
        """Gust velocity of every gust at every strip [m/s], shape (nt, n_strips, n_g)."""
        t = np.asarray(t, dtype=float)
        dist = (self.speed * (t - self.t_before))[:, None, None] \
            - (self.x_le - self.x_le.min())[None, :, None]
        H = self.gradients[None, None, :]
        inside = (dist >= 0.0) & (dist <= 2.0 * H)
        w = 0.5 * self.amplitudes[None, None, :] * (1.0 - np.cos(np.pi * dist / H))
        return np.where(inside, w, 0.0)

    def subset(self, idx) -> GustFamily:
        """The gusts ``idx`` (indices) of this family."""
        idx = np.atleast_1d(np.asarray(idx, dtype=int))
        return GustFamily(self.gradients[idx], self.amplitudes[idx], self.speed, self.x_le,
                          self.t_before, self.t_after, self.dt)


@dataclass(frozen=True)
class GustPeaks:
    """Peak responses of one loop to each gust of a family.

    Attributes
    ----------
    model : {"rom", "linear", "nonlinear"}
    closed_loop : bool
    gradients, amplitudes : ndarray (n_g,)
        The gusts [m, m/s].
    peaks : Mapping[str, ndarray]
        ``max |y|`` over each gust's record for the outputs of :data:`PEAK_OUTPUTS`
        (``tip_z`` [m], ``root_moment`` [N m], ``delta`` [rad], ``delta_dot`` [rad/s]),
        each (n_g,).
    peak_times : Mapping[str, ndarray]
        Time of each peak [s], (n_g,).
    t_end : ndarray (n_g,)
        End of each record [s].
    wall_time : float
        Wall time of the simulations [s].
    info : Mapping
        Method and sizes.
    """

    model: str
    closed_loop: bool
    gradients: np.ndarray
    amplitudes: np.ndarray
    peaks: Any
    peak_times: Any
    t_end: np.ndarray
    wall_time: float
    info: Any = field(default_factory=dict)

    def __post_init__(self) -> None:
        for nm in ("peaks", "peak_times"):
            d = {k: np.asarray(v, dtype=float) for k, v in dict(getattr(self, nm)).items()}
            for k, v in d.items():
                if v.shape != self.gradients.shape or not np.all(np.isfinite(v)):
                    raise ValueError(f"{nm}[{k!r}]: need {self.gradients.size} finite values "
                                     f"(a response was not finite)")
            object.__setattr__(self, nm, MappingProxyType(d))
        object.__setattr__(self, "info", MappingProxyType(dict(self.info)))

    @property
    def late_peaks(self) -> dict[str, np.ndarray]:
        """Per output, the gusts whose peak lies in the last 2 % of their record (the
        record may be too short to hold the peak)."""
        return {k: np.flatnonzero(v >= self.t_end - 0.02 * self.t_end)
                for k, v in self.peak_times.items()}


def _peaks_of(Y: dict[str, np.ndarray], t: np.ndarray, fam: GustFamily):
    """Peaks of ``Y[name]`` (nt, n_g) within each gust's record."""
    mask = t[:, None] <= fam.t_end[None, :] + 1e-9
    peaks, times = {}, {}
    for nm, y in Y.items():
        a = np.where(mask, np.abs(y), -1.0)
        k = np.argmax(a, axis=0)
        peaks[nm] = a[k, np.arange(a.shape[1])]
        times[nm] = t[k]
    return peaks, times


class RomLoop:
    """The reduced loop discretised once for the sample time ``dt`` [s]; :meth:`peaks`
    simulates any family of gusts on that sample time.

    Parameters
    ----------
    design : GLADesign or OpenLoop
        Controller (``closed=False`` or an :class:`OpenLoop`: the flap held at trim).
    rom : ReducedModel
    dt : float
        Sample time [s] (> 0).
    closed : bool

    Notes
    -----
    The discretisation is ``lsim``'s first-order hold: exact for a gust linear between
    the samples, which the sampled 1-cos is to ``O((pi U dt / H)^2)``.
    """

    def __init__(self, design, rom, *, dt: float, closed: bool = True):
        from casgla.gla.linear import rom_closed_loop

        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt [s]: must be finite and > 0, got {dt!r}")
        sysc = rom_closed_loop(design, rom, closed=closed)
        A, B, C = (np.asarray(m, dtype=float) for m in (sysc.A, sysc.B, sysc.C))
        names = list(sysc.output_labels)
        rows = np.array([names.index(nm) for nm in PEAK_OUTPUTS])
        n, ns = A.shape[0], B.shape[1]
        t0 = time.perf_counter()
        M = np.zeros((n + 2 * ns, n + 2 * ns))
        M[:n, :n] = A * dt
        M[:n, n:n + ns] = B * dt
        M[n:n + ns, n + ns:] = np.eye(ns)
        eM = sl.expm(M)
        self.AdT = eM[:n, :n].T
        Bd1 = eM[:n, n + ns:]
        self.Bd = np.hstack([eM[:n, n:n + ns] - Bd1, Bd1]).T     # (2 ns, n)
        self.CsT = C[rows].T
        self.n, self.n_strips, self.dt, self.closed = n, ns, float(dt), bool(closed)
        self.setup_time = time.perf_counter() - t0
        self.max_real = float(np.linalg.eigvals(A).real.max()) if n else -np.inf

    def peaks(self, family: GustFamily) -> GustPeaks:
        """Peaks of the response to every gust of ``family`` (its ``dt`` must be this
        loop's)."""
        if family.x_le.size != self.n_strips:
            raise ValueError(f"family: {family.x_le.size} strips, the reduced model has "
                             f"{self.n_strips} gust columns")
        if not np.isclose(family.dt, self.dt, rtol=1e-12, atol=0):
            raise ValueError(f"family: dt = {family.dt:g} s, the loop was discretised for "
                             f"{self.dt:g} s")
        t0 = time.perf_counter()
        t = family.grid()
        W = family.velocities(t)                                   # (nt, ns, n_g)
        x = np.zeros((family.size, self.n))
        Y = np.zeros((t.size, family.size, self.CsT.shape[1]))
        for k in range(t.size - 1):
            x = x @ self.AdT + np.vstack([W[k], W[k + 1]]).T @ self.Bd
            Y[k + 1] = x @ self.CsT
        if not np.all(np.isfinite(Y)):
            raise RuntimeError("rom_gust_peaks: the reduced loop's response is not finite (an "
                               "unstable loop?)")
        peaks, times = _peaks_of({nm: Y[:, :, i] for i, nm in enumerate(PEAK_OUTPUTS)}, t,
                                 family)
        wall = time.perf_counter() - t0
        return GustPeaks("rom", self.closed, family.gradients, family.amplitudes, peaks, times,
                         family.t_end, wall, {"method": "first-order hold, exact "
                                              "discretisation", "n_states": int(self.n),
                                              "dt": self.dt})


def rom_gust_peaks(design, rom, family: GustFamily, *, closed: bool = True) -> GustPeaks:
    """Peaks of the reduced loop's response to every gust of ``family``
    (:class:`RomLoop` discretised for ``family.dt``; which see for the parameters)."""
    return RomLoop(design, rom, dt=family.dt, closed=closed).peaks(family)


def linear_gust_peaks(design, lin, family: GustFamily, *, closed: bool = True,
                      substeps: int = 2) -> GustPeaks:
    """Peaks of the full-order linear loop's response to every gust of ``family``.

    The loop is linear and time-invariant, and every strip meets the same gust profile
    ``g(t)`` with its own delay. So one full-order simulation suffices: the response ``r``
    to a unit *ramp* field (``g = t`` for t >= 0, each strip with its delay) by the BDF2 of
    :func:`casgla.gla.simulate_linear` (step ``h = dt / substeps``) from rest
    (``X_{-1} = X_0 = 0``: the steps a gust meets once it arrives in ``simulate_linear``,
    whose first, backward-Euler, step sees no gust when ``t_before > h``); a gust sampled
    at the steps and linear between them is the ramp sum ``g(t) = sum_k c_k (t - t_k)_+``
    with the slope changes ``c_k = (g_{k+1} - 2 g_k + g_{k-1}) / h``, and its response is
    the convolution ``y_n = sum_k c_k r_{n-k}``: exact for the discrete scheme (BDF2 with
    fixed steps is linear and shift-invariant). The aft strips see the gust delayed by a
    non-integer number of steps, so the batched input is the 1-cos interpolated linearly
    between the steps: it differs from the sampled 1-cos by at most
    ``A (pi U h / H)^2 / 16``.

    Parameters
    ----------
    design : GLADesign or OpenLoop
    lin : LinearModel
        Full linear model (in free flight the one the ROM was projected from, without the
        inertial position).
    family : GustFamily
    closed : bool
    substeps : int
        BDF2 steps per output sample (>= 1).
    """
    import scipy.sparse.linalg as spla
    from scipy.signal import fftconvolve

    from casgla.gla.linear import descriptor_loop

    if not isinstance(substeps, int) or substeps < 1:
        raise ValueError(f"substeps [-]: must be an integer >= 1, got {substeps!r}")
    if lin.Bg.shape[1] != family.x_le.size:
        raise ValueError(f"family: {family.x_le.size} strips, the linear model has "
                         f"{lin.Bg.shape[1]} gust columns")
    t0 = time.perf_counter()
    t = family.grid()
    h = family.dt / substeps
    tf = h * np.arange((t.size - 1) * substeps + 1)
    x = family.x_le
    Ea, Aa, Ba, cy, (Ck, dk), k = descriptor_loop(design, lin, closed=closed)
    n = lin.n
    # output rows of X = [dx, delta, delta_dot, x_K]
    names = list(lin.output_names)
    Cfull = np.asarray(lin.C, dtype=float)
    rows = np.zeros((len(PEAK_OUTPUTS), Ea.shape[0]))
    rows[0, :n] = Cfull[names.index("tip_z")]
    rows[1, :n] = Cfull[names.index("root_moment")]
    rows[2, n] = 1.0
    rows[3, n + 1] = 1.0
    # unit ramp at every strip, each with its delay: w_i(t) = (t - tau_i)_+ [m/s]
    tau = (x - x.min()) / family.speed
    lu = spla.splu((1.5 * Ea - h * Aa).tocsc())
    R = np.zeros((tf.size, len(PEAK_OUTPUTS)))
    Xm, X = np.zeros(Ea.shape[0]), np.zeros(Ea.shape[0])
    for i in range(1, tf.size):
        # BDF2 from rest (X_{-1} = X_0 = 0): the scheme a gust meets once it arrives
        Xn = lu.solve(Ea @ (2.0 * X - 0.5 * Xm) + h * (Ba @ np.maximum(tf[i] - tau, 0.0)))
        Xm, X = X, Xn
        R[i] = rows @ X
    bdf2_wall = time.perf_counter() - t0
    # each gust's profile at the most forward strip, sampled at the steps
    dist = family.speed * (tf - family.t_before)
    Hh = family.gradients
    inside = (dist[:, None] >= 0) & (dist[:, None] <= 2 * Hh[None, :])
    g = np.where(inside, 0.5 * family.amplitudes * (1 - np.cos(np.pi * dist[:, None] / Hh)),
                 0.0)                                                      # (nf, n_g)
    gp = np.vstack([np.zeros((1, g.shape[1])), g, g[-1:]])                 # g_{-1} = 0
    c = (gp[2:] - 2 * gp[1:-1] + gp[:-2]) / h                              # (nf, n_g)
    Y = fftconvolve(c[:, :, None], R[:, None, :], axes=0)[:tf.size]         # (nf, n_g, 4)
    Y = Y[::substeps]
    if not np.all(np.isfinite(Y)):
        raise RuntimeError("linear_gust_peaks: the full-order response is not finite")
    peaks, times = _peaks_of({nm: Y[:, :, i] for i, nm in enumerate(PEAK_OUTPUTS)}, t, family)
    wall = time.perf_counter() - t0
    return GustPeaks("linear", bool(closed), family.gradients, family.amplitudes, peaks, times,
                     family.t_end, wall, {"method": "BDF2 ramp response and convolution",
                                          "step": h, "n_states": int(Ea.shape[0]),
                                          "bdf2_wall_time": bdf2_wall})
