"""Linear closed-loop simulation of a generalised plant with a saturating flap actuator.

The plant's actuator states ``δ`` (flap angle) and ``δ̇`` (flap rate), driven by
``u = δ̈``, are given hard limits:

* **rate limit** ``|δ̇| ≤ δ̇_max``: when ``δ̇`` reaches a limit and the command pushes
  further, ``δ̈ = 0`` (the rate stays on the limit) until the command reverses;
* **magnitude limit** ``|δ| ≤ δ_max``: when ``δ`` reaches a stop, the flap stops
  (``δ̇ = 0``, ``δ̈ = 0``) until the command ``u`` points back inside.

The switching is handled exactly by event location (``scipy.integrate.solve_ivp``), so
the flap never exceeds its limits by more than the event tolerance. The aerodynamic
coupling sees the actual ``δ``, ``δ̇`` and the actual ``δ̈`` (zero while limited).
Without limits this is the plain linear closed loop ``F_l(P, K)``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import control as ct
import numpy as np
from scipy.integrate import solve_ivp

from casgla.control.norms import controller_matrices
from casgla.control.plant import GeneralisedPlant


def one_minus_cosine(peak: float, duration: float, start: float = 0.0
                     ) -> Callable[[float], float]:
    """1-cos gust ``w(t) = (peak/2)(1 - cos(2π (t - start)/duration))`` on
    ``[start, start + duration]``, zero elsewhere.

    Parameters
    ----------
    peak : float
        Peak gust velocity [m/s].
    duration : float
        Gust duration [s]; > 0.
    start : float
        Onset time [s]; >= 0.
    """
    if not (np.isfinite(peak)):
        raise ValueError(f"peak [m/s]: must be finite, got {peak}")
    if not (duration > 0 and np.isfinite(duration)):
        raise ValueError(f"duration [s]: must be finite and > 0, got {duration}")
    if not (start >= 0 and np.isfinite(start)):
        raise ValueError(f"start [s]: must be finite and >= 0, got {start}")

    def w(t: float) -> float:
        s = t - start
        if s < 0.0 or s > duration:
            return 0.0
        return 0.5 * peak * (1.0 - np.cos(2.0 * np.pi * s / duration))

    return w


def one_minus_cosine_energy(peak: float, duration: float) -> float:
    """``∫ w² dt = 3 peak² duration / 8`` [(m/s)² s] for :func:`one_minus_cosine`."""
    return 3.0 * peak * peak * duration / 8.0


@dataclass(frozen=True)
class SaturatedSimulation:
    """Time histories of a closed-loop simulation.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Time [s].
    outputs : Mapping[str, numpy.ndarray]
        Plant outputs (performance and measurements) by name, each shape (N,).
    delta, delta_dot : numpy.ndarray, shape (N,)
        Actual flap angle [rad] and rate [rad/s].
    u_command, u_actual : numpy.ndarray, shape (N,)
        Commanded and realised flap acceleration [rad/s²].
    limited : numpy.ndarray of bool, shape (N,)
        Whether a limit is engaged at each sample.
    n_events : int
        Limit engagements and releases located.
    status : str
        ``"ok"`` or the integrator's message.
    """

    t: np.ndarray
    outputs: Mapping[str, np.ndarray]
    delta: np.ndarray
    delta_dot: np.ndarray
    u_command: np.ndarray
    u_actual: np.ndarray
    limited: np.ndarray
    n_events: int
    status: str

    def __getitem__(self, name: str) -> np.ndarray:
        """A plant output by name."""
        if name not in self.outputs:
            raise KeyError(f"{name!r}: outputs are {list(self.outputs)}")
        return self.outputs[name]

    @property
    def peak_delta(self) -> float:
        """max |δ| [rad]."""
        return float(np.max(np.abs(self.delta)))

    @property
    def peak_rate(self) -> float:
        """max |δ̇| [rad/s]."""
        return float(np.max(np.abs(self.delta_dot)))

    @property
    def limited_fraction(self) -> float:
        """Fraction of samples with a limit engaged [-]."""
        return float(np.mean(self.limited))


def antiwindup_speeds(controller: ct.StateSpace, L) -> tuple[float, float]:
    """Fastest pole magnitudes [1/s] ``(observer, controller)``: of ``A_K - L C_K`` and of
    ``A_K`` (0 for a static controller), for a single-output controller and anti-windup
    gains ``L`` (n_K,)."""
    A = np.asarray(controller.A, dtype=float)
    C = np.asarray(controller.C, dtype=float)
    if not A.size:
        return 0.0, 0.0
    L = np.asarray(L, dtype=float).ravel()
    return (float(np.max(np.abs(np.linalg.eigvals(A - np.outer(L, C[0]))))),
            float(np.max(np.abs(np.linalg.eigvals(A)))))


def observer_antiwindup(controller: ct.StateSpace, *, weight: float = 1.0,
                        max_pole: float | None = None) -> np.ndarray:
    """Observer-type anti-windup gain ``L`` of a single-output controller (Åström &
    Rundqwist 1989): while the actuator is limited the controller runs as an observer of
    its own output, ``x_K' = (A_K - L C_K) x_K + (B_K - L D_K) y``, so its states stop
    integrating a command the flap cannot follow.

    ``L = P C_Kᵀ / r`` with ``P`` the stabilising solution of the filter Riccati equation
    ``A_K P + P A_Kᵀ - P C_Kᵀ C_K P / r + B_K B_Kᵀ = 0``: the "process noise" enters where
    the measurement does, and ``r = weight² |C_K B_K|² / |B_K|²`` makes the gain invariant
    to the controller's state and output scaling. A larger ``weight`` gives a gentler
    observer (``weight -> inf``: no anti-windup).

    The observer can be far faster than the controller (poles of 2.5e6 1/s at weight 1 for
    a controller whose fastest pole is 2.6e4 1/s, ``studies/bench/damping.py``); in the
    nonlinear loop such a pole can make IDAS's step collapse. ``max_pole`` caps it: the
    weight is raised from ``weight`` until every pole of ``A_K - L C_K`` is within
    ``max_pole`` in magnitude.

    Parameters
    ----------
    controller : control.StateSpace
        One output (``δ̈``), any number of inputs.
    weight : float
        Scale of ``r`` [-]; > 0 (the smallest weight tried with ``max_pole``).
    max_pole : float or None
        Largest magnitude of an observer pole [1/s]; > the largest controller pole
        magnitude (the limit of a vanishing gain). None: no cap.

    Returns
    -------
    ndarray (n_K,)

    Raises
    ------
    ValueError
        Bad input, an unstable observer, or a ``max_pole`` no weight can meet.
    """
    import scipy.linalg as sl

    if not (np.isfinite(weight) and weight > 0):
        raise ValueError(f"weight [-]: must be finite and > 0, got {weight}")
    A, B, C = (np.asarray(m, dtype=float) for m in (controller.A, controller.B, controller.C))
    if C.shape[0] != 1:
        raise ValueError(f"controller: one output is required, got {C.shape[0]}")
    nb = np.linalg.norm(B)
    scale = (np.linalg.norm(C @ B) / nb) ** 2 if nb > 0 else 1.0
    Q = B @ B.T + 1e-9 * np.linalg.norm(B @ B.T) * np.eye(A.shape[0])

    def gain(w: float) -> np.ndarray:
        r = w**2 * scale
        P = sl.solve_continuous_are(A.T, C.T, Q, np.array([[r]]))
        L = (P @ C.T / r).ravel()
        if not np.all(np.linalg.eigvals(A - np.outer(L, C)).real < 0):
            raise ValueError("observer_antiwindup: A_K - L C_K is not stable")
        return L

    def fastest(L: np.ndarray) -> float:
        return antiwindup_speeds(controller, L)[0]

    L = gain(weight)
    if max_pole is None or fastest(L) <= max_pole:
        return L
    own = antiwindup_speeds(controller, L)[1]
    if not (np.isfinite(max_pole) and max_pole > own):
        raise ValueError(f"max_pole [1/s]: must exceed the controller's fastest pole "
                         f"{own:.4g} 1/s (the observer's limit as the gain vanishes), got "
                         f"{max_pole!r}")
    # bisection on log(weight): the poles slow down as the weight grows
    lo = hi = np.log(weight)
    for _ in range(60):
        lo, hi = hi, hi + np.log(10.0)
        if fastest(gain(np.exp(hi))) <= max_pole:
            break
    else:
        raise ValueError(f"max_pole [1/s]: no weight up to {np.exp(hi):.3g} brings the "
                         f"observer's poles within {max_pole:.4g} 1/s")
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        if fastest(gain(np.exp(mid))) <= max_pole:
            hi = mid
        else:
            lo = mid
    return gain(np.exp(hi))


def simulate_saturated(plant: GeneralisedPlant, controller: ct.StateSpace,
                       gust: Mapping[str, Callable[[float], float]], *, t_final: float,
                       rtol: float, atol: float, delta_max: float | None = None,
                       rate_max: float | None = None, n_samples: int = 2001,
                       delta_state: str = "delta", rate_state: str = "delta_dot",
                       method: str = "LSODA", max_step: float | None = None,
                       max_events: int = 10000, antiwindup=None) -> SaturatedSimulation:
    """Simulate ``F_l(P, K)`` from rest with flap magnitude and rate saturation.

    Parameters
    ----------
    plant : GeneralisedPlant
        Plant with actuator states ``delta_state``, ``rate_state`` and ``D22 = 0``.
    controller : control.StateSpace
        Controller named like the plant's ``y`` → ``u`` (one control input, ``δ̈``).
    gust : mapping {exogenous input name: callable t [s] → value}
        Inputs not listed are zero.
    t_final : float
        End time [s]; > 0.
    rtol, atol : float
        Integrator tolerances (required: they set the accuracy).
    delta_max, rate_max : float or None
        Limits [rad], [rad/s]; ``None`` = no limit.
    n_samples : int
        Output samples on ``[0, t_final]``.
    method : str
        ``solve_ivp`` method (default LSODA, which copes with the stiff controllers of
        near-optimal designs).
    max_step : float or None
        Largest integrator step [s] (default ``t_final / 1000``): the plant starts at rest,
        so without it the first step could jump over a gust that starts later.
    antiwindup : array_like, shape (n_K,), optional
        Anti-windup gain ``L``: the controller runs ``x_K' = A_K x_K + B_K y
        + L (u_actual - u_command)`` (zero while no limit is engaged; see
        :func:`observer_antiwindup`). Default: none.

    Returns
    -------
    SaturatedSimulation
    """
    if not (t_final > 0 and np.isfinite(t_final)):
        raise ValueError(f"t_final [s]: must be finite and > 0, got {t_final}")
    if not (rtol > 0 and atol > 0):
        raise ValueError(f"rtol, atol [-]: must be > 0, got {rtol}, {atol}")
    for v, nm, un in ((delta_max, "delta_max", "rad"), (rate_max, "rate_max", "rad/s")):
        if v is not None and not (v > 0 and np.isfinite(v)):
            raise ValueError(f"{nm} [{un}]: must be finite and > 0, got {v}")
    if len(plant.u) != 1:
        raise ValueError(f"plant: one control input (δ̈) is required, got {plant.u}")
    for name in gust:
        if name not in plant.w:
            raise ValueError(f"gust: {name!r} is not an exogenous input of the plant {plant.w}")
    b = plant.blocks()
    if np.any(b.D22 != 0.0):
        raise ValueError("plant: D22 must be 0 (no direct u → y path) for the saturated "
                         "simulation")
    Ak, Bk, Ck, Dk = controller_matrices(plant, controller)
    n, k = plant.n_states, Ak.shape[0]
    aw = np.zeros(k) if antiwindup is None else np.asarray(antiwindup, dtype=float).ravel()
    if aw.shape != (k,) or not np.all(np.isfinite(aw)):
        raise ValueError(f"antiwindup: need {k} finite gains (one per controller state), got "
                         f"shape {aw.shape}")
    i_d, i_r = plant.state_index(delta_state), plant.state_index(rate_state)
    dmax = np.inf if delta_max is None else float(delta_max)
    rmax = np.inf if rate_max is None else float(rate_max)
    C = np.vstack([b.C1, b.C2])
    D1 = np.vstack([b.D11, b.D21])
    D2 = np.vstack([b.D12, b.D22])
    out_names = plant.z + plant.y
    w_idx = [(plant.w.index(nm), fn) for nm, fn in gust.items()]

    def wvec(t):
        w = np.zeros(len(plant.w))
        for i, fn in w_idx:
            w[i] = fn(t)
        return w

    def command(t, s):
        x, xk = s[:n], s[n:]
        y = b.C2 @ x + b.D21 @ wvec(t)
        return float((Ck @ xk + Dk @ y)[0])

    def rhs(mode):
        pos, rate = mode

        def f(t, s):
            x, xk = s[:n], s[n:]
            w = wvec(t)
            y = b.C2 @ x + b.D21 @ w
            u = float((Ck @ xk + Dk @ y)[0])
            ua = 0.0 if (pos or rate) else u
            dx = b.A @ x + b.B1 @ w + b.B2[:, 0] * ua
            if pos:
                dx[i_d] = 0.0
                dx[i_r] = 0.0
            elif rate:
                dx[i_r] = 0.0
            return np.concatenate([dx, Ak @ xk + Bk @ y + aw * (ua - u)])

        return f

    def events(mode):
        pos, rate = mode
        ev = []
        if pos == 0:
            if np.isfinite(dmax):
                ev.append((lambda t, s: s[i_d] - dmax, +1, (+1, 0)))
                ev.append((lambda t, s: s[i_d] + dmax, -1, (-1, 0)))
            if rate == 0 and np.isfinite(rmax):
                ev.append((lambda t, s: s[i_r] - rmax, +1, (0, +1)))
                ev.append((lambda t, s: s[i_r] + rmax, -1, (0, -1)))
            if rate != 0:
                # leave the rate limit when the command points back inside
                ev.append((lambda t, s: command(t, s), -rate, (0, 0)))
        else:
            # leave the stop when the command points back inside
            ev.append((lambda t, s: command(t, s), -pos, (0, 0)))
        fns = []
        for fn, direction, new in ev:
            fn.terminal = True
            fn.direction = direction
            fns.append((fn, new))
        return fns

    hmax = t_final / 1000.0 if max_step is None else float(max_step)
    if not hmax > 0:
        raise ValueError(f"max_step [s]: must be > 0, got {max_step}")
    t_eval = np.linspace(0.0, t_final, n_samples)
    state = np.zeros(n + k)
    mode = (0, 0)
    t0 = 0.0
    segs = []
    n_events, status = 0, "ok"
    while t0 < t_final:
        evs = events(mode)
        sol = solve_ivp(rhs(mode), (t0, t_final), state, method=method, rtol=rtol,
                        atol=atol, events=[e for e, _ in evs] or None, dense_output=True,
                        max_step=hmax)
        if sol.status < 0:
            status = sol.message
            segs.append((t0, sol.t[-1], sol.sol, mode))
            break
        t1 = sol.t[-1]
        segs.append((t0, t1, sol.sol, mode))
        if sol.status == 0:
            break
        hit = [i for i, te in enumerate(sol.t_events) if len(te)]
        j = hit[0]
        new = evs[j][1]
        state = sol.y_events[j][0].copy()
        if new[0] != 0:
            state[i_d] = new[0] * dmax
            state[i_r] = 0.0
        elif new[1] != 0:
            state[i_r] = new[1] * rmax
        mode = new
        t0 = t1
        n_events += 1
        if n_events > max_events:
            status = f"stopped after {max_events} limit events (chattering)"
            break
    # sample the segments
    X = np.zeros((n_samples, n + k))
    modes = np.zeros((n_samples, 2))
    for ta, tb, dense, md in segs:
        m = (t_eval >= ta) & (t_eval <= tb)
        if np.any(m):
            X[m] = dense(t_eval[m]).T
            modes[m] = md
    last = t_eval > segs[-1][1]
    X[last] = np.nan
    x, xk = X[:, :n], X[:, n:]
    W = np.array([wvec(t) for t in t_eval])
    Y = (b.C2 @ x.T + b.D21 @ W.T).T
    U = (Ck @ xk.T + Dk @ Y.T).T[:, 0]
    lim = np.any(modes != 0, axis=1)
    Ua = np.where(lim, 0.0, U)
    # raw states: the events hold them on the limits, nothing is clipped afterwards
    delta, rate = x[:, i_d].copy(), x[:, i_r].copy()
    Z = (C @ x.T + D1 @ W.T + D2 @ Ua[None, :]).T
    outputs = {nm: Z[:, i] for i, nm in enumerate(out_names)}
    return SaturatedSimulation(t_eval, outputs, delta, rate, U, Ua, lim, n_events, status)
