"""Validation cases of the free-flying aircraft (issue 5): conservation, rigid trim, phugoid.

The test aircraft (:func:`flight_test_aircraft`) is small on purpose: a fuselage beam, two
wings, a horizontal tail with an elevator, a fin and a nose mass; its rigid limit is
compared with closed forms computed here independently of the CasADi model (strip sums in
NumPy).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import fsolve

from casgla.aero.indicial import WAGNER
from casgla.aero.theodorsen import t_functions
from casgla.aircraft import Aircraft, parse_aircraft
from casgla.flight.kinematics import GRAVITY
from casgla.validation.report import Case, Record, record

_TWO_PI = 2 * np.pi

# flight condition of the test aircraft: mass ratio 2m/(rho S c) ~ 150, so the pitch
# damping barely couples into the phugoid (Lanchester's assumption of constant AoA)
TEST_SPEED = 60.0  # m/s
TEST_RHO = 0.1  # kg/m^3


def flight_test_aircraft_dict(*, aero: bool = True, wing_elements: int = 3, nose_mass: float = 60.0,
                       fin: bool = True) -> dict:
    """Definition (dict for :func:`casgla.aircraft.parse_aircraft`) of the test aircraft.

    Fuselage x in [-1, 3] m, wings to y = +-4 m (chord 1 m, elastic axis at mid-chord),
    horizontal tail at x = 3 m (semi-span 1.5 m, chord 0.6 m, 25 % chord elevator), fin
    1 m high (chord 0.6 m), nose mass ``nose_mass`` [kg] at x = -1 m. The reference node is
    the wing root at the origin.
    """
    sec = dict(EA=1e7, GA2=1e7, GA3=1e7, GJ=2e4, EI2=5e4, EI3=1e6, mass=1.0, I1=0.05,
               I2=0.01, I3=0.05)
    d = {"name": "flight_test_aircraft", "boundary": {"type": "clamped", "node": [0.0, 0.0, 0.0]},
         "beams": [
             {"name": "right_wing", "up": [0, 0, 1], "segments": [
                 {"start": [0, 0, 0], "end": [0, 4.0, 0], "elements": wing_elements}], **sec},
             {"name": "left_wing", "up": [0, 0, 1], "segments": [
                 {"start": [0, 0, 0], "end": [0, -4.0, 0], "elements": wing_elements}], **sec},
             {"name": "fuselage", "up": [0, 0, 1], "segments": [
                 {"start": [-1.0, 0, 0], "end": [0.0, 0, 0], "elements": 1},
                 {"end": [3.0, 0, 0], "elements": 2}], **sec},
         ],
         "lumped_masses": [{"position": [-1.0, 0, 0], "mass": nose_mass,
                            "inertia": [0.5, 0.5, 0.5], "name": "nose"}]}
    if not aero:
        return d
    cla = _TWO_PI
    wing = {"chord": 1.0, "elastic_axis": 0.0, "cl_alpha": cla, "cm0": 0.0, "cd0": 0.01}
    d["beams"][0]["aero"] = wing
    d["beams"][1]["aero"] = wing
    tail = {"chord": 0.6, "elastic_axis": 0.0, "cl_alpha": cla, "cm0": 0.0, "cd0": 0.01,
            "control_surfaces": [{"name": "elevator", "eta": [0.0, 1.0], "hinge": 0.5}]}
    light = dict(sec | {"mass": 0.5})
    for name, y in (("right_tail", 1.5), ("left_tail", -1.5)):
        d["beams"].append({"name": name, "up": [0, 0, 1], "segments": [
            {"start": [3.0, 0, 0], "end": [3.0, y, 0], "elements": 1}], **light, "aero": tail})
    if fin:
        d["beams"].append({"name": "fin", "up": [0, 1, 0], "segments": [
            {"start": [3.0, 0, 0], "end": [3.0, 0, 1.0], "elements": 1}], **light,
            "aero": {"chord": 0.6, "elastic_axis": 0.0, "cl_alpha": cla, "cm0": 0.0,
                     "cd0": 0.01}})
    return d


def flight_test_aircraft(**kw) -> Aircraft:
    """:func:`flight_test_aircraft_dict` parsed."""
    return parse_aircraft(flight_test_aircraft_dict(**kw), source="flight_test_aircraft")


def _strip_geometry(aircraft: Aircraft) -> dict:
    """Undeformed strip and mass data of ``aircraft`` for the NumPy references."""
    st = aircraft.aero
    el = aircraft.elements[st.element]
    F = aircraft.frames[st.element]
    aft = np.einsum("sij,sj->si", F, st.aft)
    nrm = np.einsum("sij,sj->si", F, st.normal)
    c_h = np.where(st.surface >= 0, st.hinge, 0.5)
    return {"st": st, "mid": 0.5 * (aircraft.nodes[el[:, 0]] + aircraft.nodes[el[:, 1]]),
            "aft": aft, "nrm": nrm, "k": np.cross(nrm, aft), "L0": aircraft.lengths[st.element],
            "b": 0.5 * st.chord, "tf": t_functions(c_h, st.a), "mp": aircraft.mass_properties()}


def _rigid_loads(geo: dict, v: np.ndarray, omega: np.ndarray, f_delta: np.ndarray, rho: float,
                 lift_axis: str, *, wagner=None, v_dot=None, omega_dot=None):
    """Strip loads of the rigid aircraft: resultant force and moment about the centre of
    mass, body axes [N, N m], the three-quarter-chord downwash Q and chordwise speed Ut of
    every strip [m/s].

    ``v`` is the inertial velocity of the centre of mass, ``omega`` the body rate (body
    axes) and ``f_delta`` the flap angle of each strip [rad]. Per unit span (Theodorsen)::

        Q = Vn + b (1/2 - a) q + T10/pi Ut delta
        L_c = cl_a rho Ut b Q_eff,   D = rho Ut^2 b cd0
        M = b (a + 1/2) L_c + 2 rho Ut^2 b^2 cm0 - rho b^2 (T4 + T10) Ut^2 delta
            - pi rho b^3 Ut q / 2 + (apparent-mass terms)

    with ``(Ut, Vn)`` the air velocity ``-(v + omega x (r - r_cg))`` relative to the strip's
    reference point along its chord and normal and ``q`` the strip's nose-up rate.
    Quasi-steady (``wagner=None``): ``Q_eff = Q``. Otherwise ``wagner = (x, A, eps)`` holds
    the 2 Wagner states of each strip, shape (n_strips, 2) [m], with ``Q_eff = (1 - sum A_i)
    Q + sum A_i eps_i (Ut/b) x_i``. ``v_dot``, ``omega_dot`` (rates of the body components)
    add the apparent-mass lift ``pi rho b^2 (Vn' - a b q')`` and moment ``pi rho b^3 (a Vn' -
    b (1/8 + a^2) q')``. The circulatory lift acts along the chord normal (``lift_axis=
    "normal"``) or normal to the in-plane air velocity, with the drag along it (``"wind"``);
    the apparent-mass lift acts along the normal.
    """
    st, b, tf = geo["st"], geo["b"], geo["tf"]
    aft, nrm, kk = geo["aft"], geo["nrm"], geo["k"]
    arm = geo["mid"] - geo["mp"].cg
    rel = -(v[None, :] + np.cross(omega[None, :], arm))
    Ut, Vn = np.einsum("si,si->s", rel, aft), np.einsum("si,si->s", rel, nrm)
    qp = kk @ omega
    Q = Vn + b * (0.5 - st.a) * qp + tf.T10 / np.pi * Ut * f_delta
    if wagner is None:
        Q_eff = Q
    else:
        xw, A_w, eps = wagner
        Q_eff = (1 - sum(A_w)) * Q + sum(A_w[i] * eps[i] * Ut / b * xw[:, i]
                                         for i in range(len(A_w)))
    Lc = st.cl_alpha * rho * Ut * b * Q_eff
    D = rho * Ut**2 * b * st.cd0
    M = (b * (st.a + 0.5) * Lc + 2 * rho * Ut**2 * b**2 * st.cm0
         - rho * b**2 * (tf.T4 + tf.T10) * Ut**2 * f_delta - 0.5 * np.pi * rho * b**3 * Ut * qp)
    Lnc = np.zeros_like(Lc)
    if v_dot is not None:
        rel_dot = -(v_dot[None, :] + np.cross(omega_dot[None, :], arm))
        Ut_dot = np.einsum("si,si->s", rel_dot, aft)
        Vn_dot = np.einsum("si,si->s", rel_dot, nrm)
        q_dot = kk @ omega_dot
        Lnc = (np.pi * rho * b**2 * (Vn_dot - st.a * b * q_dot)
               - rho * b**2 * tf.T4 * Ut_dot * f_delta)
        M = M + (np.pi * rho * b**3 * (st.a * Vn_dot - b * (0.125 + st.a**2) * q_dot)
                 - 2 * rho * b**3 * tf.T9 * Ut_dot * f_delta)
    if lift_axis == "normal":
        e_l, e_d = nrm, aft
    elif lift_axis == "wind":
        speed = np.hypot(Ut, Vn)[:, None]
        e_d = (Ut[:, None] * aft + Vn[:, None] * nrm) / speed
        e_l = (Ut[:, None] * nrm - Vn[:, None] * aft) / speed
    else:
        raise ValueError(f"lift_axis: must be 'normal' or 'wind', got {lift_axis!r}")
    Fs = geo["L0"][:, None] * (Lc[:, None] * e_l + Lnc[:, None] * nrm + D[:, None] * e_d)
    Ms = np.cross(arm, Fs) + geo["L0"][:, None] * M[:, None] * kk
    return Fs.sum(0), Ms.sum(0), Q, Ut


def _thrust_line(aircraft: Aircraft, thrust_node: int | None, thrust_direction):
    if thrust_node is None:
        if not aircraft.thrust:
            raise ValueError("thrust_node: the aircraft has no thrust line; give a node index")
        t = aircraft.thrust[0]
        return aircraft.nodes[t.node], np.asarray(t.direction, float)
    return aircraft.nodes[thrust_node], np.asarray(thrust_direction, float)


def rigid_trim_reference(aircraft: Aircraft, *, speed: float, rho: float,
                         thrust_node: int | None = None, trim_surface: str,
                         gravity: float = GRAVITY, thrust_direction=(-1.0, 0.0, 0.0),
                         lift_axis: str = "wind", guess=(0.05, 0.0, 10.0)
                         ) -> tuple[float, float, float]:
    """Level-flight trim of the rigid (undeformed) aircraft from the strip data, in NumPy.

    Steady strip loads of :func:`_rigid_loads` (Theodorsen at zero frequency) with the
    relative wind ``U (cos theta, 0, sin theta)`` in body axes. Solves body x force, z force
    and pitching moment about the centre of mass (thrust along ``thrust_direction`` at
    ``thrust_node``, default the aircraft's first thrust line) for (theta, delta, thrust).
    ``lift_axis`` as in :func:`casgla.flight.model.build_free_flight`.

    Returns
    -------
    theta [rad], delta [rad], thrust [N]
    """
    geo = _strip_geometry(aircraft)
    st, mp = geo["st"], geo["mp"]
    f = (st.surface == st.surface_names.index(trim_surface)).astype(float)
    r_t, d_t = _thrust_line(aircraft, thrust_node, thrust_direction)
    W = mp.mass * gravity

    def eqs(y):
        th, de, T = y
        v = -speed * np.array([np.cos(th), 0.0, np.sin(th)])
        Fa, Ma, _, _ = _rigid_loads(geo, v, np.zeros(3), f * de, rho, lift_axis)
        gB = gravity * np.array([np.sin(th), 0.0, -np.cos(th)])
        Fx = Fa + mp.mass * gB + T * d_t
        Mo = Ma + np.cross(r_t - mp.cg, T * d_t)
        return [Fx[0] / W, Fx[2] / W, Mo[1] / W]

    sol, info, ok, msg = fsolve(eqs, guess, full_output=True, xtol=1e-13)
    if ok != 1 or np.abs(eqs(sol)).max() > 1e-10:
        raise RuntimeError(f"closed-form rigid trim did not converge: {msg}")
    return float(sol[0]), float(sol[1]), float(sol[2])


@dataclass(frozen=True)
class RigidLongitudinal:
    """Four-state longitudinal model of the rigid aircraft (stability axes, classical signs).

    States ``(u, w, q, theta)``: forward speed and downward velocity perturbations of the
    centre of mass along the trim flight path [m/s], nose-up pitch rate [rad/s] and pitch
    attitude [rad]; ``x' = A x``.

    Attributes
    ----------
    A : ndarray, shape (4, 4)
    eigenvalues : ndarray, complex (4,)
        Sorted by |lambda| [1/s].
    phugoid, short_period : complex
        The slower and the faster oscillatory pair (positive imaginary part) [1/s]; nan if
        the pair is not oscillatory.
    unsteady_eigenvalues : ndarray, complex (4 + 2 n_strips,)
        The same aircraft with the Wagner lag of the circulatory lift (2 states per strip,
        R. T. Jones's approximation of :data:`casgla.aero.indicial.WAGNER`) and the
        apparent mass of every strip, sorted by |lambda| [1/s].
    unsteady_phugoid, unsteady_short_period : complex
        Its two oscillatory pairs [1/s].
    derivatives : dict
        Dimensional derivatives per unit mass / pitch inertia ``X_u, X_w, X_q, Z_u, Z_w,
        Z_q, M_u, M_w, M_q`` [1/s, m/s, 1/(m s), rad/s^2 per rad/s ...].
    speed, gravity : float
        Trim speed U [m/s] and g [m/s^2].
    theta, delta, thrust : float
        Trim pitch [rad], trim-surface deflection [rad], thrust [N].
    mass, inertia_yy : float
        [kg], pitch inertia about the centre of mass [kg m^2].
    """

    A: np.ndarray
    eigenvalues: np.ndarray
    phugoid: complex
    short_period: complex
    unsteady_eigenvalues: np.ndarray
    unsteady_phugoid: complex
    unsteady_short_period: complex
    derivatives: dict
    speed: float
    gravity: float
    theta: float
    delta: float
    thrust: float
    mass: float
    inertia_yy: float

    @property
    def lanchester_period(self) -> float:
        """Lanchester's phugoid period sqrt(2) pi U / g [s]."""
        return float(np.sqrt(2) * np.pi * self.speed / self.gravity)

    def quasi_static_phugoid(self, *, pitch_damping: bool = True, speed_moment: bool = True
                             ) -> complex:
        """Phugoid of the reduced model with quasi-static w and q (w' = q' = 0) [1/s].

        The ``w`` and ``q`` rows give ``q = c u``, ``w = d u`` with::

            c = (M_w Z_u - Z_w M_u) / (Z_w M_q - (U + Z_q) M_w)

        and ``s^2 - (X_u + X_w d + X_q c) s + g c = 0``; with ``M_u = Z_q = 0``,
        ``omega^2 = (-g Z_u / U) / (1 - Z_w M_q / (U M_w))``: the pitch damping lowers the
        phugoid frequency by the factor in the denominator. ``pitch_damping=False`` drops
        M_q (and Z_q, X_q), ``speed_moment=False`` drops M_u.
        """
        d = self.derivatives
        U, g = self.speed, self.gravity
        Mq = d["M_q"] if pitch_damping else 0.0
        Zq = d["Z_q"] if pitch_damping else 0.0
        Xq = d["X_q"] if pitch_damping else 0.0
        Mu = d["M_u"] if speed_moment else 0.0
        K = np.array([[d["Z_w"], U + Zq], [d["M_w"], Mq]])
        dw, c = np.linalg.solve(K, -np.array([d["Z_u"], Mu]))
        lam = np.roots([1.0, -(d["X_u"] + d["X_w"] * dw + Xq * c), g * c])
        return complex(lam[np.argmax(lam.imag)])


def _pair(lams: np.ndarray, slow: bool) -> complex:
    osc = sorted((lam for lam in lams if lam.imag > 1e-12), key=abs)
    if not osc:
        return complex(np.nan, np.nan)
    return complex(osc[0] if slow else osc[-1])


def rigid_longitudinal_reference(aircraft: Aircraft, *, speed: float, rho: float,
                                 trim_surface: str, thrust_node: int | None = None,
                                 thrust_direction=(-1.0, 0.0, 0.0), gravity: float = GRAVITY,
                                 lift_axis: str = "wind") -> RigidLongitudinal:
    """Independent rigid-aircraft longitudinal model from the strip data, in NumPy.

    Trims with :func:`rigid_trim_reference`, then differentiates the rigid-body equations
    about the centre of mass (mass and pitch inertia from ``aircraft.mass_properties()``)::

        m (v' + omega x v) = F_aero + F_thrust + m g_B,   I_yy q' = M_cg,   theta' = q

    with the quasi-steady strip loads of :func:`_rigid_loads` (each strip sees the pitch
    rate through its arm from the centre of mass and its three-quarter-chord downwash) by
    central finite differences (steps 1e-6 relative to U, U/c and 1 rad). The thrust is held
    at its trim value (it does not depend on the speed).
    """
    if not (np.isfinite(speed) and speed > 0):
        raise ValueError(f"speed: the flight speed must be > 0 m/s, got {speed}")
    if not (np.isfinite(rho) and rho > 0):
        raise ValueError(f"rho: the air density must be > 0 kg/m^3, got {rho}")
    th0, de0, T0 = rigid_trim_reference(aircraft, speed=speed, rho=rho, thrust_node=thrust_node,
                                        trim_surface=trim_surface, gravity=gravity,
                                        thrust_direction=thrust_direction, lift_axis=lift_axis)
    geo = _strip_geometry(aircraft)
    st, mp = geo["st"], geo["mp"]
    f = (st.surface == st.surface_names.index(trim_surface)).astype(float) * de0
    r_t, d_t = _thrust_line(aircraft, thrust_node, thrust_direction)
    Iyy = float(mp.inertia_cg[1, 1])
    # stability axes in body coordinates: forward along the trim flight path and down
    fwd = -np.array([np.cos(th0), 0.0, np.sin(th0)])
    down = np.array([np.sin(th0), 0.0, -np.cos(th0)])

    def rates(x):
        u, w, q, dth = x
        v = (speed + u) * fwd + w * down
        om = np.array([0.0, q, 0.0])
        Fa, Ma, _, _ = _rigid_loads(geo, v, om, f, rho, lift_axis)
        th = th0 + dth
        gB = gravity * np.array([np.sin(th), 0.0, -np.cos(th)])
        acc = (Fa + T0 * d_t) / mp.mass + gB - np.cross(om, v)
        Mcg = Ma[1] + np.cross(r_t - mp.cg, T0 * d_t)[1]
        return np.array([acc @ fwd, acc @ down, Mcg / Iyy, q])

    cbar = float(np.mean(st.chord))
    h = 1e-6 * np.array([speed, speed, speed / cbar, 1.0])
    A = np.column_stack([(rates(h[j] * np.eye(4)[j]) - rates(-h[j] * np.eye(4)[j]))
                         / (2 * h[j]) for j in range(4)])
    lam = np.linalg.eigvals(A)
    lam = lam[np.argsort(np.abs(lam))]
    names = ("u", "w", "q")
    der = {f"X_{n}": A[0, j] for j, n in enumerate(names)}
    der |= {f"Z_{n}": A[1, j] for j, n in enumerate(names)}
    der |= {f"M_{n}": A[2, j] for j, n in enumerate(names)}
    der["Z_q"] -= speed  # the w row holds U q from omega x v

    # unsteady: E x' = A x with x = (u, w, q, theta, Wagner states), residual by differences
    A_w, eps = np.array(WAGNER.A), np.array(WAGNER.b)
    b = geo["b"]
    _, _, Q0, Ut0 = _rigid_loads(geo, speed * fwd, np.zeros(3), f, rho, lift_axis)
    xw0 = (Q0 * b / Ut0)[:, None] / eps[None, :]  # equilibrium: eps Ut/b x = Q
    nw = xw0.size

    def residual(x, xd):
        u, w, q, dth = x[:4]
        xw = xw0 + x[4:].reshape(xw0.shape)
        v = (speed + u) * fwd + w * down
        om = np.array([0.0, q, 0.0])
        vd = xd[0] * fwd + xd[1] * down
        Fa, Ma, Q, Ut = _rigid_loads(geo, v, om, f, rho, lift_axis, wagner=(xw, A_w, eps),
                                     v_dot=vd, omega_dot=np.array([0.0, xd[2], 0.0]))
        th = th0 + dth
        gB = gravity * np.array([np.sin(th), 0.0, -np.cos(th)])
        acc = (Fa + T0 * d_t) / mp.mass + gB - np.cross(om, v)
        Mcg = Ma[1] + np.cross(r_t - mp.cg, T0 * d_t)[1]
        xw_dot = -eps[None, :] * (Ut / b)[:, None] * xw + Q[:, None]
        return np.concatenate([xd[:4] - [acc @ fwd, acc @ down, Mcg / Iyy, q],
                               xd[4:] - xw_dot.ravel()])

    n = 4 + nw
    hx = np.concatenate([h, np.full(nw, 1e-6 * float(np.abs(xw0).max()))])
    zero = np.zeros(n)
    I_n = np.eye(n)
    Au = -np.column_stack([(residual(hx[j] * I_n[j], zero) - residual(-hx[j] * I_n[j], zero))
                           / (2 * hx[j]) for j in range(n)])
    Eu = np.column_stack([(residual(zero, hx[j] * I_n[j]) - residual(zero, -hx[j] * I_n[j]))
                          / (2 * hx[j]) for j in range(n)])
    lam_u = np.linalg.eigvals(np.linalg.solve(Eu, Au))
    lam_u = lam_u[np.argsort(np.abs(lam_u))]
    return RigidLongitudinal(A, lam, _pair(lam, True), _pair(lam, False), lam_u,
                             _pair(lam_u, True), _pair(lam_u, False),
                             {k: float(v) for k, v in der.items()}, float(speed),
                             float(gravity), th0, de0, T0, float(mp.mass), Iyy)


def _model(rigid: bool, **kw):
    from casgla.flight.model import ThrustPoint, build_free_flight, stiffened

    ac = flight_test_aircraft(**kw)
    if rigid:
        ac = stiffened(ac, 1e4)
    return ac, build_free_flight(ac, thrust=(ThrustPoint("engine", ac.root_node),))


def _rigid_trim(quick: bool) -> list[Record]:
    from casgla.flight.trim import trim_flight

    ac, m = _model(True)
    tr = trim_flight(m, speed=TEST_SPEED, rho=TEST_RHO, trim_surface="elevator")
    th, de, T = rigid_trim_reference(ac, speed=TEST_SPEED, rho=TEST_RHO,
                                     thrust_node=ac.root_node, trim_surface="elevator")
    src = "closed-form strip sums (NumPy), rigid aircraft"
    # 1 %: the acceptance tolerance of issue 5 (the stiffened aircraft deflects ~1e-6 m)
    return [record("flight.rigid_trim", "trim AoA", tr.aoa, th, unit="rad", tolerance=0.01,
                   source=src),
            record("flight.rigid_trim", "elevator", tr.controls["elevator"], de, unit="rad",
                   tolerance=0.01, source=src),
            record("flight.rigid_trim", "thrust", tr.thrust, T, unit="N", tolerance=0.01,
                   source=src)]


def _phugoid(quick: bool) -> list[Record]:
    from casgla.flight.modes import flight_modes
    from casgla.flight.trim import trim_flight

    ac, m = _model(True)
    tr = trim_flight(m, speed=TEST_SPEED, rho=TEST_RHO, trim_surface="elevator")
    fm = flight_modes(m, tr, max_frequency=200.0)
    k = fm.find("phugoid")
    ref = np.sqrt(2) * np.pi * TEST_SPEED / tr.gravity
    rl = rigid_longitudinal_reference(ac, speed=TEST_SPEED, rho=TEST_RHO,
                                      trim_surface="elevator", thrust_node=ac.root_node)
    src = "rigid 4-state + Wagner strip model (NumPy, rigid_longitudinal_reference)"
    # 10 %: Lanchester's estimate neglects drag and the pitch-damping coupling
    return [record("flight.phugoid", "phugoid period", fm.period[k], ref, unit="s",
                   tolerance=0.10, source="Lanchester: sqrt(2) pi U / g",
                   kind="closed-form"),
            # 1e-4: the same physics; the stiffened structure deflects ~1e-6 m
            record("flight.phugoid", "phugoid period vs rigid model", fm.period[k],
                   2 * np.pi / rl.unsteady_phugoid.imag, unit="s", tolerance=1e-4, source=src)]


def _uav_phugoid(quick: bool) -> list[Record]:
    """Stiffened UAV (x1e4): phugoid and short period against the independent rigid model
    (Lanchester's estimate does not hold for it: the pitch damping lengthens the phugoid)."""
    from casgla.aircraft import list_models, load_aircraft
    from casgla.flight.model import build_free_flight, stiffened
    from casgla.flight.modes import flight_modes
    from casgla.flight.trim import trim_flight

    if "uav" not in list_models():
        return []
    ac = stiffened(load_aircraft("uav", elements_scale=0.25 if quick else 1.0), 1e4)
    fc = getattr(ac, "flight", None)
    U, rho = getattr(fc, "speed", 59.0), getattr(fc, "rho", 0.0789)
    m = build_free_flight(ac)
    tr = trim_flight(m, speed=U, rho=rho, steps=4)
    fm = flight_modes(m, tr, max_frequency=30.0)
    rl = rigid_longitudinal_reference(ac, speed=U, rho=rho, trim_surface=tr.trim_surface)
    ph, sp_ = fm.eigenvalues[fm.find("phugoid")], fm.eigenvalues[fm.find("short period")]
    src = "rigid 4-state + Wagner strip model (NumPy, rigid_longitudinal_reference)"
    # 1e-3: the same physics (observed 1e-5); the margin covers the residual flexibility
    # of the x1e4 structure and the finite differences of the reference
    return [record("flight.uav_phugoid", "phugoid period", 2 * np.pi / ph.imag,
                   2 * np.pi / rl.unsteady_phugoid.imag, unit="s", tolerance=1e-3, source=src),
            record("flight.uav_phugoid", "short-period frequency", sp_.imag,
                   rl.unsteady_short_period.imag, unit="rad/s", tolerance=1e-3, source=src),
            record("flight.uav_phugoid", "short-period decay rate", -sp_.real,
                   -rl.unsteady_short_period.real, unit="1/s", tolerance=1e-3, source=src),
            # 2 %: the quasi-static (w' = q' = 0) phugoid of the 4-state derivatives, the
            # classical approximation that keeps the pitch damping (Cook 2007, Ch. 6)
            record("flight.uav_phugoid", "quasi-static phugoid period",
                   2 * np.pi / rl.quasi_static_phugoid().imag,
                   2 * np.pi / rl.phugoid.imag, unit="s", tolerance=0.02,
                   source="reduced-order phugoid with pitch damping")]


def momentum_case(t_final: float, *, rtol: float = 1e-8):
    """Free-free aircraft (two wings and a lumped mass, no air, no gravity) started
    spinning and flexing; returns (simulation, model, state, drift dict)."""
    from casgla.flight.model import build_free_flight
    from casgla.flight.simulate import FlightState, simulate_flight

    sec = dict(EA=2e3, GA2=2e3, GA3=2e3, GJ=50.0, EI2=80.0, EI3=200.0, mass=1.0, I1=0.05,
               I2=0.05, I3=0.05)
    d = {"name": "free_free", "boundary": {"type": "clamped", "node": [0.0, 0.0, 0.0]},
         "beams": [{"name": "right", "up": [0, 0, 1], "segments": [
             {"start": [0, 0, 0], "end": [0, 2.0, 0], "elements": 2}], **sec},
             {"name": "left", "up": [0, 0, 1], "segments": [
                 {"start": [0, 0, 0], "end": [0, -2.0, 0], "elements": 2}], **sec}],
         "lumped_masses": [{"position": [0, 0, 0], "mass": 3.0, "offset": [0.2, 0.0, 0.1],
                            "inertia": [0.2, 0.3, 0.4]}]}
    ac = parse_aircraft(d, source="free_free")
    m = build_free_flight(ac)
    s = m.slices()
    x = m.x0(v_body=(1.0, 0.5, -0.3), omega_body=(0.4, 0.3, 0.8), quat=(0.9, 0.1, 0.3, 0.2))
    for node in m.beam.dofs.free_nodes:
        y = ac.nodes[node, 1]
        sl = m.beam.dofs.node_slice(node)
        a, bb = 0.01, 0.1  # bending shape dz = a y^2 and rate bb |y| y (with slopes)
        x[s["q"].start + sl.start + 2] += a * y * y
        x[s["q"].start + sl.start + 3] += 2 * a * y
        x[s["qd"].start + sl.start + 2] += bb * y * abs(y)
        x[s["qd"].start + sl.start + 3] += 2 * bb * abs(y)
    st = FlightState(x, m.beam.identity_ref(), m.params(speed=1.0, rho=0.0, gravity=False),
                     np.zeros(m.n_u))
    tg = np.linspace(0.0, t_final, int(round(t_final / 0.02)) + 1)
    sim = simulate_flight(m, st, tg, rtol=rtol, atol=rtol * 1e-2, max_step=0.01, max_order=5)
    P, H, E = [], [], []
    for xx in sim.x:
        p, h = m.momentum(xx, st.qr)
        P.append(np.asarray(p).ravel())
        H.append(np.asarray(h).ravel())
        E.append(float(sum(m.energy(xx, st.qr, st.params))))
    P, H, E = np.array(P), np.array(H), np.array(E)
    drift = {"P": float(np.abs(P - P[0]).max() / np.linalg.norm(P[0])),
             "H": float(np.abs(H - H[0]).max() / np.linalg.norm(H[0])),
             "E": float(np.abs(E - E[0]).max() / abs(E[0])),
             "quat": float(np.abs(sim.quat_norm - 1).max())}
    return sim, m, st, drift


def _momentum(quick: bool) -> list[Record]:
    _, _, _, d = momentum_case(2.0 if quick else 20.0)
    src = "exact invariants of the free-free DAE"
    return [record("flight.momentum", "linear momentum drift (rel.)", d["P"], 0.0, unit="-",
                   tolerance=1e-8, source=src, absolute=True),
            record("flight.momentum", "angular momentum drift (rel.)", d["H"], 0.0, unit="-",
                   tolerance=1e-8, source=src, absolute=True),
            record("flight.momentum", "energy drift (rel.)", d["E"], 0.0, unit="-",
                   tolerance=1e-4, source=src, absolute=True),
            record("flight.momentum", "quaternion norm drift", d["quat"], 0.0, unit="-",
                   tolerance=1e-9, source=src, absolute=True)]


def _uav_trim(quick: bool) -> list[Record]:
    from casgla.aircraft import list_models, load_aircraft
    from casgla.flight.model import build_free_flight
    from casgla.flight.trim import trim_flight

    if "uav" not in list_models():
        return []  # the UAV model is not in this installation
    ac = load_aircraft("uav")
    fc = getattr(ac, "flight", None)
    m = build_free_flight(ac)
    tr = trim_flight(m, speed=getattr(fc, "speed", 59.0), rho=getattr(fc, "rho", 0.0789),
                     steps=4)
    # the UAV model's mass was chosen so that it trims near the paper's alpha_0 = 4 deg:
    # this checks that the model still does (+-1 deg), not the trim against the paper
    return [record("flight.uav_trim", "trim AoA near the 4 deg the model was built for",
                   np.rad2deg(tr.aoa), 4.0, unit="deg", tolerance=1.0, absolute=True,
                   source="models/uav.toml: mass chosen to trim near the paper's alpha_0 "
                   "= 4 deg (not an independent reference)")]


# exact invariants and Lanchester's formula are independent of the code; the rigid
# references are second implementations of the same strip model (NumPy): consistency
CASES = (Case("flight.momentum", _momentum, kind="closed-form"),
         Case("flight.rigid_trim", _rigid_trim, kind="consistency"),
         Case("flight.phugoid", _phugoid, kind="consistency"),
         Case("flight.uav_trim", _uav_trim, kind="consistency"),
         Case("flight.uav_phugoid", _uav_phugoid, kind="consistency"))
