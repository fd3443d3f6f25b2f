"""Closed loop of a GLA controller with the full nonlinear model of either family (IDAS).

The model's DAE (:class:`casgla.system.AeroelasticSystem`, clamped wing or free-flying
aircraft) is extended by the actuator states ``[δ, δ̇]`` and the controller states ``x_K``::

    x' = ode(x, z, u_f, w_g),  0 = alg(x, z, u_f, w_g)        (full nonlinear model)
    δ' = δ̇ φ_δ,   δ̇' = δ̈_f,   x_K' = A_K x_K + B_K y,   u = C_K x_K + D_K y

with the flap input ``u_f = u_eq + [δ, δ̇ φ_δ, δ̈_f φ_δ]`` on the designed surface (thrust and
the other surfaces held at the equilibrium) and the measurement ``y`` the increment of a
named nonlinear output (:meth:`AeroelasticSystem.outputs`) from the equilibrium.

**Flap limits** (optional), smooth in the states so that IDAS keeps its step size::

    φ(r) = max(0, 1 - |r|^N)  while the motion pushes outwards, else 1   (N = LIMIT_ORDER)
    rate:      a = u φ(δ̇/δ̇_max)              (u δ̇ > 0: the command drives the rate outwards)
    magnitude: δ' = δ̇ φ_δ                     (δ δ̇ > 0: the flap moves outwards)
               δ̈_f = a φ_a - ψ_δ k_stop δ̇,   φ_a = φ(δ/δ_max) while δ a > 0,
               ψ_δ = |δ/δ_max|^(4N) while δ δ̇ > 0

The flap angle cannot cross its stop (its rate is scaled by ``φ_δ``), at the stop the rate
state decays with ``k_stop`` (the flap rests there with ``δ̇ → 0``), and an inward
acceleration is never limited: the flap leaves the stop as soon as the command reverses. Below
about 70 % of a limit the limiter changes the command by less than 6 %. The wing sees the
actual flap angle, rate and acceleration (``φ_δ``'s own derivative neglected).

**Anti-windup** (optional, :meth:`NonlinearLoop.run` ``antiwindup=L``, e.g.
:func:`casgla.control.observer_antiwindup`): ``x_K' = A_K x_K + B_K y + L (a φ_a - u)``, the
controller observes the command the limiter passes on (stop damping excluded); with no
limit engaged ``a φ_a = u`` exactly and the loop is the plain one. A fast observer (the
default weight of :func:`~casgla.control.observer_antiwindup` put its poles at 2.5e6 1/s
on the 12-element Patil wing, whose controller's fastest pole is 2.6e4 1/s) switches at
the limiter on a microsecond scale, next to the beam's stiff high-frequency modes, and IDAS's step
collapses (``studies/bench/damping.py``: the run fails at t = 2.3 s; damping the beam's
strain rates, ``damping_force = damping_moment = 1e-5`` s, lets it finish in 5100 steps;
an observer capped at ten times the controller's fastest pole, ``max_pole``, in 1581).
:meth:`NonlinearLoop.run` warns when the observer is more than ``AW_SPEED_WARNING`` times
faster than the controller.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Mapping

import casadi as ca
import numpy as np

from casgla.control.simulate import antiwindup_speeds
from casgla.dae import IDAS, wrapped_dae
from casgla.gla.design import GLADesign
from casgla.gla.response import GLAResponse
from casgla.gust import GustField, OneMinusCosine, TurbulenceRecord
from casgla.system import AeroelasticSystem, Equilibrium

__all__ = ["GUST_KINDS", "LIMIT_ORDER", "NonlinearLoop", "simulate_nonlinear"]

#: Exponent N of the smooth limiter (see the module docstring).
LIMIT_ORDER = 8
#: An anti-windup observer faster than this many times the controller's fastest pole is
#: warned about (module docstring).
AW_SPEED_WARNING = 10.0
#: Gust parametrisations of the loop: the closed 1-cos, a sampled record (linear or
#: B-spline in the penetration distance), or none.
GUST_KINDS = ("one_minus_cosine", "record", None)


def _limit(name: str, value: float | None, unit: str) -> float | None:
    if value is None:
        return None
    v = float(value)
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} [{unit}]: must be finite and > 0, got {value!r}")
    return v


def actuator(delta, rate, u, delta_max, rate_max, k_stop, *, passed=False):
    """Limited flap dynamics (CasADi): ``(δ', δ̇', φ_δ)`` of the module docstring, and with
    ``passed`` also the command the limiter passes on, ``a φ_a``."""

    def shape(v, vmax, push):
        # 1 when moving inwards, 1 - (|v|/vmax)^N when pushing outwards: continuous
        return ca.if_else(push > 0, ca.fmax(0.0, 1.0 - (ca.fabs(v) / vmax) ** LIMIT_ORDER),
                          1.0)

    a = u * shape(rate, rate_max, u * rate)
    # the flap angle's rate is limited while it moves outwards, its acceleration only while
    # that points outwards: an inward command always acts (the flap leaves the stop)
    phi_d = shape(delta, delta_max, delta * rate)
    phi_a = shape(delta, delta_max, delta * a)
    # the stop's damping acts only next to the stop (|r|^(4N): 3 % at 90 %, 19 % at 95 %)
    r = ca.fmin(ca.fabs(delta) / delta_max, 1.0)
    psi = ca.if_else(delta * rate > 0, r ** (4 * LIMIT_ORDER), 0.0)
    out = (rate * phi_d, a * phi_a - psi * k_stop * rate, phi_d)
    return (*out, a * phi_a) if passed else out


class NonlinearLoop:
    """The nonlinear closed loop of a model, built once (see the module docstring).

    Parameters
    ----------
    system : AeroelasticSystem
    eq : Equilibrium
        Equilibrium the design was linearised about (initial state).
    order : int
        Largest controller order (>= 0).
    measurement : str
        Measured output (a name of ``system.outputs(eq)``).
    surface : int
        Index of the flap driven.
    gust : {"one_minus_cosine", "record", None}
        Gust kind. ``"record"``: a sampled profile (:class:`casgla.gust.TurbulenceRecord`)
        of ``record_size`` samples at ``record_spacing`` [m] of penetration.
    rtol, atol : float
        IDAS tolerances (required: they set the accuracy).
    max_step : float or None
        Largest IDAS step [s].
    interpolation : {"linear", "bspline"}
        Interpolation of a record: ``"bspline"`` is smooth (a linear interpolant has a slope
        jump at every sample, each of which costs IDAS error-test failures).
    """

    def __init__(self, system: AeroelasticSystem, eq: Equilibrium, *, order: int,
                 measurement: str, surface: int, gust: str | None = "one_minus_cosine",
                 record_size: int | None = None, record_spacing: float | None = None,
                 rtol: float, atol: float, max_step: float | None = 0.05,
                 interpolation: str = "linear"):
        asm = system.assembled
        lay = asm.layout
        nsurf, ns = lay.n_surfaces, lay.n_strips
        if nsurf == 0:
            raise ValueError("system: the model has no control surface")
        if not (isinstance(surface, int | np.integer) and 0 <= surface < nsurf):
            raise ValueError(f"surface: index in 0..{nsurf - 1}, got {surface!r}")
        if not (isinstance(order, int | np.integer) and order >= 0):
            raise ValueError(f"order: controller order must be an integer >= 0, got {order!r}")
        if gust not in GUST_KINDS:
            raise ValueError(f"gust: kind must be one of {GUST_KINDS}, got {gust!r}")
        if interpolation not in ("linear", "bspline"):
            raise ValueError(f"interpolation: 'linear' or 'bspline', got {interpolation!r}")
        outs = system.outputs(eq)
        if measurement not in outs:
            raise ValueError(f"measurement: unknown output {measurement!r}; the model's "
                             f"outputs are {list(outs)}")
        k = int(order)
        self.system, self.eq, self.order, self.outputs = system, eq, k, outs
        self.measurement, self.surface, self.gust_kind = measurement, int(surface), gust
        x_le = np.asarray(system.strip_le_x, dtype=float)

        t = ca.MX.sym("t")
        X = ca.MX.sym("X", lay.n_x + 2 + k)
        z = ca.MX.sym("z", lay.n_z)
        x, xa, xk = X[:lay.n_x], X[lay.n_x:lay.n_x + 2], X[lay.n_x + 2:]
        # parameters: par, u_eq, controller (Ak, Bk, Ck, Dk), limits, k_stop, y_eq, gust
        sizes = {"par": lay.n_par, "u0": lay.n_u, "Ak": k * k, "Bk": k, "Ck": k, "Dk": 1,
                 "lim": 2, "k_stop": 1, "y0": 1, "Lk": k}
        if gust == "one_minus_cosine":
            sizes["gust"] = 5  # amplitude, gradient H, t0, U, x_ref
        elif gust == "record":
            if not (isinstance(record_size, int | np.integer) and record_size >= 2
                    and record_spacing is not None and record_spacing > 0):
                raise ValueError("record_size, record_spacing: a record needs >= 2 samples and "
                                 "a spacing > 0 m")
            sizes["gust"] = int(record_size) + 3  # samples, t0, U, x_ref
        self._sizes = sizes
        p = ca.MX.sym("p", sum(sizes.values()))
        P, pos = {}, 0
        for nm, sz in sizes.items():
            P[nm] = p[pos:pos + sz]
            pos += sz
        # gust per strip
        if gust is None:
            wg = ca.MX.zeros(ns)
        else:
            g = P["gust"]
            if gust == "one_minus_cosine":
                amp, H, t0, U, xr = g[0], g[1], g[2], g[3], g[4]
            else:
                t0, U, xr = g[-3], g[-2], g[-1]
            dist = U * (t - t0) - (ca.DM(x_le) - xr)
            if gust == "one_minus_cosine":
                inside = ca.logic_and(dist >= 0, dist <= 2 * H)
                wg = ca.if_else(inside, 0.5 * amp * (1 - ca.cos(np.pi * dist / H)), 0.0)
            else:
                n_rec = int(record_size)
                grid = float(record_spacing) * np.arange(n_rec)
                interp = ca.interpolant("gust_record", interpolation, [grid.tolist()], 1,
                                        {"inline": True})
                d_c = ca.fmin(ca.fmax(dist, 0.0), float(grid[-1]))
                wg = ca.vertcat(*[interp(d_c[i], g[:n_rec]) for i in range(ns)])
                # outside the record the gust is zero
                wg = ca.if_else(ca.logic_and(dist >= 0, dist <= float(grid[-1])), wg, 0.0)
            self._grid_spacing = None if gust != "record" else float(record_spacing)
        self._record_size = None if gust != "record" else int(record_size)
        y = outs[measurement].function(x, P["par"]) - P["y0"]
        Ak = ca.reshape(P["Ak"], k, k)
        u_cmd = (ca.dot(P["Ck"], xk) if k else 0.0) + P["Dk"] * y
        d_rate, d_acc, phi_d, a_passed = actuator(xa[0], xa[1], u_cmd, P["lim"][0],
                                                  P["lim"][1], P["k_stop"], passed=True)
        sel = np.zeros((lay.n_u, 3))
        for j in range(3):
            sel[j * nsurf + surface, j] = 1.0
        u_f = P["u0"] + ca.mtimes(ca.DM(sel), ca.vertcat(xa[0], d_rate, d_acc * phi_d))
        # anti-windup: the controller observes the command the limiter passes on (L = 0,
        # the default, is the plain loop)
        xk_dot = (ca.mtimes(Ak, xk) + P["Bk"] * y + P["Lk"] * (a_passed - u_cmd)) if k \
            else ca.MX(0, 1)
        dae = wrapped_dae(asm, t=t, X=X, z=z, p=p, x=x, u=u_f, wg=wg, par=P["par"],
                          extra_ode=ca.vertcat(d_rate, d_acc, xk_dot), name="gla_loop")
        self._idas = IDAS(dae, rtol=rtol, atol=atol, max_step=max_step, name="gla_loop")
        self._aux = ca.Function("aux", [t, X, p], [y, d_rate, d_acc * phi_d, wg[0], u_cmd])
        # the wing's inputs and gust per sample (to recompute the hinge moments with
        # casgla.hinge.hinge_moment_series, as tests/test_gla.py does)
        self._inputs = ca.Function("inputs", [t, X, p], [u_f, wg])
        # everything a run reports, per output sample, in one function: one conversion
        # of the trajectory and one mapped call (each conversion of a 1000 x 500
        # trajectory to CasADi costs ~50 ms, more than the function)
        self._post_args = (t, X, z, p, x, u_f, wg, P["par"])
        self._post_fn: ca.Function | None = None
        self._post_maps: dict[int, ca.Function] = {}
        self._H0: float | None = None
        self.rtol, self.atol, self.max_step = rtol, atol, max_step

    # ----------------------------------------------------------------------------------
    def _gust_params(self, gust: GustField | None) -> np.ndarray:
        kind = self.gust_kind
        if kind is None:
            if gust is not None:
                raise ValueError("gust: the loop was built without a gust (gust=None)")
            return np.zeros(0)
        le = np.asarray(self.system.strip_le_x, dtype=float)
        if gust is None:
            # zero gust of the loop's kind (e.g. a drift check)
            if kind == "one_minus_cosine":
                return np.array([0.0, 1.0, 0.0, 1.0, 0.0])
            return np.concatenate([np.zeros(self._record_size), [0.0, 1.0, 0.0]])
        if gust.x.shape != le.shape or not np.allclose(gust.x, le, rtol=0, atol=1e-12):
            raise ValueError("gust: the gust field must be built on the strips' leading edges "
                             "(x=system.strip_le_x)")
        prof = gust.profile
        if kind == "one_minus_cosine":
            if not isinstance(prof, OneMinusCosine):
                raise ValueError(f"gust: the loop was built for a 1-cos gust, got "
                                 f"{type(prof).__name__}")
            return np.array([prof.amplitude, prof.gradient, gust.t0, gust.speed, gust.x_ref])
        if not isinstance(prof, TurbulenceRecord):
            raise ValueError(f"gust: the loop was built for a sampled record, got "
                             f"{type(prof).__name__}")
        ds = prof.speed * float(prof.t[1] - prof.t[0])
        if prof.w.size != self._record_size or not np.isclose(ds, self._grid_spacing,
                                                               rtol=1e-12):
            raise ValueError(f"gust: the loop was built for records of {self._record_size} "
                             f"samples at {self._grid_spacing:g} m; got {prof.w.size} at "
                             f"{ds:g} m")
        return np.concatenate([prof.w, [gust.t0, gust.speed, gust.x_ref]])

    def _params(self, design: GLADesign | None, gust: GustField | None,
                delta_max: float | None, rate_max: float | None,
                k_stop: float | None, antiwindup=None) -> np.ndarray:
        k = self.order
        Ap, Bp, Cp, Dp = np.zeros((k, k)), np.zeros(k), np.zeros(k), 0.0
        Lp = np.zeros(k)
        if design is not None:
            if design.measurement != self.measurement:
                raise ValueError(f"design: measures {design.measurement!r}, the loop was "
                                 f"built for {self.measurement!r}")
            if design.surface != self.surface:
                raise ValueError(f"design: drives surface {design.surface}, the loop was "
                                 f"built for surface {self.surface}")
            Ak, Bk, Ck, Dk = design.matrices()
            kk = Ak.shape[0]
            if kk > k:
                raise ValueError(f"design: controller order {kk} > the loop's order {k}")
            Ap[:kk, :kk], Bp[:kk], Cp[:kk], Dp = Ak, Bk[:, 0], Ck[0], float(Dk[0, 0])
            if antiwindup is not None:
                L = np.asarray(antiwindup, dtype=float).ravel()
                if L.size != kk or not np.all(np.isfinite(L)):
                    raise ValueError(f"antiwindup: need {kk} finite gains (one per "
                                     f"controller state), got {L.size}")
                Lp[:kk] = L
                obs, own = antiwindup_speeds(design.controller.system, L)
                if obs > AW_SPEED_WARNING * own:
                    warnings.warn(f"antiwindup: the observer's fastest pole ({obs:.3g} 1/s) "
                                  f"is {obs / max(own, 1e-300):.0f} times the controller's "
                                  f"({own:.3g} 1/s); such an observer can make IDAS's step "
                                  f"collapse at the limiter: cap it with "
                                  f"observer_antiwindup(..., max_pole=...)", UserWarning,
                                  stacklevel=3)
        elif antiwindup is not None:
            raise ValueError("antiwindup: needs a controller (design is None)")
        big = 1e30  # an inactive limit
        dm, rm = (big if v is None else v for v in (delta_max, rate_max))
        if k_stop is None:
            # the rate state decays within a tenth of the time to sweep the range at the rate
            # limit, and never slower than 50 1/s
            k_stop = 50.0 if rate_max is None or delta_max is None else max(
                50.0, 10.0 * rate_max / delta_max)
        eq = self.eq
        y0 = self.outputs[self.measurement].value(eq.x, eq.par)
        return np.concatenate([eq.par, eq.u, Ap.ravel(order="F"), Bp, Cp, [Dp], [dm, rm],
                               [float(k_stop)], [y0], Lp,
                               self._gust_params(gust)])

    def run(self, t: np.ndarray, design: GLADesign | None, *, gust: GustField | None = None,
            delta_max: float | None = None, rate_max: float | None = None,
            k_stop: float | None = None, hinge: bool = True,
            antiwindup=None) -> GLAResponse:
        """Simulate on the grid ``t`` [s] with ``design`` (None: open loop), the gust (of the
        loop's kind; None: no gust) and optional flap limits [rad, rad/s].

        ``antiwindup``: gains ``L`` (shape ``(n_K,)``, e.g.
        :func:`casgla.control.observer_antiwindup`) of the observer anti-windup of the
        module docstring (None: none).

        ``hinge``: add ``outputs["hinge_moment"]``, the driven surface's hinge-moment
        increment [N m] (with IDAS's accelerations: :func:`casgla.hinge.hinge_moment_series`).

        Raises
        ------
        RuntimeError
            If IDAS fails (the message has IDAS's diagnosis).
        """
        delta_max = _limit("delta_max", delta_max, "rad")
        rate_max = _limit("rate_max", rate_max, "rad/s")
        if k_stop is not None:
            _limit("k_stop", k_stop, "1/s")
        t = np.asarray(t, dtype=float)
        if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
            raise ValueError("t [s]: need >= 2 strictly increasing times")
        p = self._params(design, gust, delta_max, rate_max, k_stop, antiwindup)
        lay = self.system.assembled.layout
        X0 = np.concatenate([self.eq.x, np.zeros(2 + self.order)])
        wg0 = (np.zeros(lay.n_strips) if gust is None
               else np.asarray(gust.velocity(np.array([t[0]]))).ravel())
        z0 = self.system.assembled.consistent_z(self.eq.x, self.eq.u, wg0, self.eq.par)
        w0 = time.perf_counter()
        try:
            res = self._idas.run(t, X0, z0, p)
        except RuntimeError as exc:
            raise RuntimeError(f"the nonlinear GLA loop failed: {exc}") from exc
        wall = time.perf_counter() - w0
        nx = lay.n_x
        vals = [np.asarray(v).ravel() for v in
                self._post(t.size)(t, ca.DM(res.x.T), ca.DM(res.z.T),
                                   np.repeat(p[:, None], t.size, axis=1))]
        y, rate_f, acc_f, wg_first, _ = vals[:5]
        eq = self.eq
        n_out = len(self.outputs)
        series = {nm: v - o.value(eq.x, eq.par)
                  for (nm, o), v in zip(self.outputs.items(), vals[5:5 + n_out], strict=True)}
        extra: Mapping[str, np.ndarray] = {nm: v for nm, v in series.items()
                                           if nm not in ("tip_z", "root_moment")}
        extra = dict(extra)
        if hinge:
            H = vals[-1]
            if not np.all(np.isfinite(H)):
                raise ValueError("hinge moments: non-finite values along the trajectory")
            extra["hinge_moment"] = H - self._hinge0()
        stats = dict(res.stats)
        return GLAResponse(t, series["tip_z"], series["root_moment"], res.x[:, nx], rate_f,
                           acc_f, wg_first, "nonlinear", design is not None, wall, stats,
                           outputs=extra, rate_state=res.x[:, nx + 1])

    def _post(self, nt: int) -> ca.Function:
        """``(t, X, z, p) -> (y, rate, acc, wg_0, u_cmd, outputs..., H)`` mapped over
        ``nt`` samples: the auxiliary signals, every output of the model (absolute) and the
        driven surface's hinge moment [N m] with IDAS's accelerations
        (:func:`casgla.hinge.hinge_moment_series`)."""
        if self._post_fn is None:
            from casgla.hinge import hinge_moment_function

            t, X, z, p, x, u_f, wg, par = self._post_args
            aux = self._aux(t, X, p)
            outs = [o.function(x, par) for o in self.outputs.values()]
            H = hinge_moment_function(self.system)(x, z, u_f, wg, par)[self.surface]
            self._post_fn = ca.Function("post", [t, X, z, p], [*aux, *outs, H])
        if nt not in self._post_maps:
            self._post_maps = {nt: self._post_fn.map(nt)}  # one grid at a time
        return self._post_maps[nt]

    def _hinge0(self) -> float:
        """The driven surface's hinge moment at the equilibrium [N m] (consistent
        accelerations)."""
        if self._H0 is None:
            from casgla.hinge import hinge_moment_series

            eq = self.eq
            ns = self.system.assembled.layout.n_strips
            H = hinge_moment_series(self.system, eq.par, eq.x[None, :], eq.u[None, :],
                                    np.zeros((1, ns)))
            self._H0 = float(H[0, self.surface])
        return self._H0


def simulate_nonlinear(system: AeroelasticSystem, eq: Equilibrium, t: np.ndarray,
                       design: GLADesign | None, *, gust: GustField | None, rtol: float,
                       atol: float, delta_max: float | None = None,
                       rate_max: float | None = None, max_step: float | None = 0.05,
                       surface: int = 0, measurement: str = "tip_z") -> GLAResponse:
    """Gust response of the full nonlinear model with the controller in the loop.

    One-off form of :class:`NonlinearLoop` (which see for the parameters); ``design=None``
    simulates the open loop (flap held at the equilibrium); ``surface`` and
    ``measurement`` are used only then.
    """
    kind = None if gust is None else (
        "one_minus_cosine" if isinstance(gust.profile, OneMinusCosine) else "record")
    rs = sp_ = None
    if kind == "record":
        rs = gust.profile.w.size
        sp_ = gust.profile.speed * float(gust.profile.t[1] - gust.profile.t[0])
    if design is not None:
        surface, measurement = design.surface, design.measurement
    loop = NonlinearLoop(system, eq, order=0 if design is None else design.controller.order,
                         measurement=measurement, surface=surface, gust=kind, record_size=rs,
                         record_spacing=sp_, rtol=rtol, atol=atol, max_step=max_step)
    return loop.run(t, design, gust=gust, delta_max=delta_max, rate_max=rate_max)
