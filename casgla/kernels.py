"""Per-entity kernels of the coupled aeroelastic DAE, shared by both model families.

A kernel is one CasADi SX function of a single mesh entity: a beam element, a lumped mass,
an aerodynamic strip, a thrust point or the rigid body. It takes the entity's
*differentiable* variables stacked in one vector ``v`` (gathered from the DAE variables
``[x, z, u, w_g]``) and its *parameters* ``p`` (mesh data, reference rotations, air
density, gravity), and returns its contributions to the DAE residual stacked in one vector
``r``. The kernels hold no mesh data, so they are built (and compiled) once for every model;
:mod:`casgla.assembly` maps them over the mesh and scatter-adds values and Jacobian blocks.

The same kernels serve the clamped wing (``free=False``: the structure is clamped to the
ground, the air comes with the velocity ``v_air``) and the free-flying aircraft
(``free=True``: the structure is clamped to the body frame, which moves with the body
velocities ``v_B, omega_B`` and the attitude ``quat`` through still air). The equations are
those of :mod:`casgla.flight.model`, written per entity: with the entity's kinetic energy
``T_e(q_e, qd_e, v_B, omega_B)``, strain energy ``U_e`` and gravity potential
``V_e = -g_B . S_e`` (``S_e`` its first mass moment about the body origin, ``g_B = R^T g_I``),
and ``s = [qd_e, v_B, omega_B]``::

    r_q = d/dt(dT_e/dqd_e) - dT_e/dq_e + d(U_e + V_e)/dq_e
    r_v = d/dt(dT_e/dv) + omega x dT_e/dv - m_e g_B
    r_w = d/dt(dT_e/dw) + omega x dT_e/dw + v x dT_e/dv - S_e x g_B

(``d/dt`` by exact directional derivatives along ``[qd, qdd, v', w']``). Summed over the
entities these are exactly the global Lagrange/Kirchhoff equations, because each term is
linear in the energies. A strip contributes minus its generalised aerodynamic forces and,
in free flight, minus its force and moment about the body origin, and the rates of its four
aerodynamic states.

Strip aerodynamics (issue of one lift direction for both families): the local air velocity
relative to the section is ``v_air - (v_B + omega_B x r + r')`` (``v_air`` the free stream
of a clamped wing, 0 in free flight), the section angular velocity ``omega_B +
omega_elastic``; the gust is an inertial vertical velocity whose component along the deformed
section normal drives the Kuessner states. ``lift_axis="wind"`` (default): circulatory lift
normal to the in-plane air velocity relative to the section (gust included) and profile drag
along it (the Kutta-Joukowski force: leading-edge suction cancels the chordwise part of the
normal force); ``"normal"``: lift along the section normal, drag along the chord.
Apparent-mass lift acts along the normal in both.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from functools import cache, cached_property
from pathlib import Path

import casadi as ca
import numpy as np

from casgla.aero.section import section_loads
from casgla.beam.codegen import (
    DEFAULT_FLAGS,
    CodegenError,
    CodegenWarning,
    compile_function,
    default_cache_dir,
)
from casgla.beam.element import (
    N_PROP,
    dissipation,
    kinematics,
    kinetic,
    node_functions,
    node_quaternion,
    unpack,
)
from casgla.beam.rotations import quat_normalised, quat_rate, rotmat_from_quat, spatial_rate

__all__ = ["Kernel", "LIFT_AXES", "N_AERO", "N_STRIP", "body_kernel", "compile_kernels",
           "element_kernel", "kernel_cache_dir", "lumped_kernel", "strip_kernel", "thrust_kernel"]

N_AERO = 4  # aerodynamic states per strip: 2 Wagner + 2 Kuessner
N_STRIP = 3 + 7 + 3  # aft (3), b, a, c_h, has_flap, cl_alpha, cm0, cd0, normal (3)
N_BODY = 16  # v_B, omega_B, v_B', omega_B', quat
LIFT_AXES = ("wind", "normal")


class Kernel:
    """One entity's residual contributions and their exact Jacobian.

    The SX functions are built on first use; :meth:`functions` returns compiled versions
    from the kernel cache (:func:`kernel_cache_dir`), built once per casgla source and
    machine, so a process that finds them there builds no SX graph at all.

    Attributes
    ----------
    name : str
    inputs, params, outputs : tuple of (str, int)
        Named blocks of the differentiable input vector ``v``, the parameter vector ``p``
        and the output vector ``r``, in order.
    aux_names : tuple of str
        Names of the auxiliary outputs (empty: none).
    """

    def __init__(self, name: str, inputs, params, outputs, build: Callable[[], tuple],
                 aux_names: tuple[str, ...] = ()):
        self.name = name
        self.inputs, self.params = tuple(inputs), tuple(params)
        self.outputs, self.aux_names = tuple(outputs), tuple(aux_names)
        self._build = build

    def __repr__(self) -> str:
        return f"Kernel({self.name!r}, n_in={self.n_in}, n_out={self.n_out})"

    @property
    def n_in(self) -> int:
        return sum(s for _, s in self.inputs)

    @property
    def n_par(self) -> int:
        return sum(s for _, s in self.params)

    @property
    def n_out(self) -> int:
        return sum(s for _, s in self.outputs)

    def offset(self, block: str, of: str = "inputs") -> int:
        """Start of a named block in ``v`` (``of="inputs"``), ``p`` or ``r``."""
        pos = 0
        for nm, s in getattr(self, of):
            if nm == block:
                return pos
            pos += s
        raise KeyError(f"{self.name}: no {of} block {block!r}")

    @cached_property
    def _expressions(self) -> tuple:
        v = ca.SX.sym("v", self.n_in)
        p = ca.SX.sym("p", self.n_par)
        r, aux = self._build(_split(self.inputs, v), _split(self.params, p))
        return v, p, r, aux

    @cached_property
    def value(self) -> ca.Function:
        """``(v, p) -> r`` (SX)."""
        v, p, r, _ = self._expressions
        return ca.Function(f"{self.name}_r", [v, p], [r], ["v", "p"], ["r"], {"cse": True})

    @cached_property
    def _jacobian_expr(self) -> ca.SX:
        v, _, r, _ = self._expressions
        return ca.jacobian(r, v)

    @cached_property
    def jacobian(self) -> ca.Function:
        """``(v, p) -> (r, nz)`` (SX): ``nz`` the structural nonzeros of ``dr/dv``
        (column-major, at :attr:`jac_rows`, :attr:`jac_cols`)."""
        v, p, r, _ = self._expressions
        nz = ca.vertcat(*self._jacobian_expr.nonzeros())
        return ca.Function(f"{self.name}_j", [v, p], [r, nz], ["v", "p"], ["r", "nz"],
                           {"cse": True})

    @cached_property
    def aux(self) -> ca.Function | None:
        """``(v, p) -> auxiliary outputs`` (SX) or None."""
        if not self.aux_names:
            return None
        v, p, _, aux = self._expressions
        return ca.Function(f"{self.name}_aux", [v, p], [aux[k] for k in self.aux_names],
                           ["v", "p"], list(self.aux_names), {"cse": True})

    @cached_property
    def _meta(self) -> dict:
        meta = self.cache_folder() / "meta.json"
        if meta.is_file():
            try:
                return json.loads(meta.read_text())
            except (OSError, ValueError):
                pass
        rows, cols = self._jacobian_expr.sparsity().get_triplet()
        data = {"name": self.name, "jac_rows": [int(i) for i in rows],
                "jac_cols": [int(i) for i in cols]}
        _atomic_write(meta, json.dumps(data))
        return data

    @property
    def jac_rows(self) -> np.ndarray:
        """Local row (in ``r``) of each Jacobian nonzero."""
        return np.asarray(self._meta["jac_rows"], dtype=int)

    @property
    def jac_cols(self) -> np.ndarray:
        """Local column (in ``v``) of each Jacobian nonzero."""
        return np.asarray(self._meta["jac_cols"], dtype=int)

    def cache_folder(self) -> Path:
        """This kernel's folder in the kernel cache (keyed by the kernel source)."""
        return kernel_cache_dir() / f"{self.name}-{_source_key()[:16]}"

    def functions(self, use_c: bool) -> tuple[ca.Function, ca.Function, ca.Function | None,
                                               bool]:
        """``(value, jacobian, aux, compiled)``: compiled C from the kernel cache (built
        on first use) if ``use_c`` and a C compiler works, else the SX functions."""
        if use_c:
            try:
                libs = _compiled(self)
            except CodegenError as exc:
                warnings.warn(f"kernel {self.name}: C code generation unavailable ({exc}); "
                              f"using the CasADi VM", CodegenWarning, stacklevel=2)
            else:
                ext = {k: ca.external(f"{self.name}_{k}", str(v)) for k, v in libs.items()}
                return ext["r"], ext["j"], ext.get("aux"), True
        return self.value, self.jacobian, self.aux, False


def _split(spec, vec) -> dict[str, ca.SX]:
    out, pos = {}, 0
    for nm, s in spec:
        out[nm] = vec[pos:pos + s]
        pos += s
    return out


def kernel_cache_dir() -> Path:
    """Folder of compiled kernels: ``<casgla cache>/kernels``."""
    return default_cache_dir() / "kernels"


#: Modules whose source defines the kernels' equations (their hash keys the cache).
_SOURCES = ("casgla.kernels", "casgla.beam.element", "casgla.beam.rotations",
            "casgla.aero.section", "casgla.aero.indicial", "casgla.aero.theodorsen")


@cache
def _source_key() -> str:
    import importlib
    import platform

    h = hashlib.sha256()
    for mod in _SOURCES:
        h.update(Path(importlib.import_module(mod).__file__).read_bytes())
    for part in (ca.__version__, platform.machine(), *DEFAULT_FLAGS):
        h.update(b"\0" + part.encode())
    return h.hexdigest()


def _atomic_write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp_")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def _libraries(k: Kernel) -> tuple[dict[str, Path], list[tuple[str, Callable, Path]]]:
    """A kernel's library paths by tag and the ``(tag, function, path)`` still missing."""
    folder = k.cache_folder()
    want = {"r": lambda: k.value, "j": lambda: k.jacobian}
    if k.aux_names:
        want["aux"] = lambda: k.aux
    out = {tag: folder / f"{k.name}_{tag}.so" for tag in want}
    todo = [(tag, fun, out[tag]) for tag, fun in want.items() if not out[tag].is_file()]
    if todo:
        k._meta  # noqa: B018  (write the Jacobian pattern next to the libraries)
    return out, todo


def _compiled(k: Kernel) -> dict[str, Path]:
    """Shared libraries of a kernel's value, Jacobian (and aux) functions, compiled into
    its cache folder if missing (each in a private folder, renamed into place)."""
    out, todo = _libraries(k)
    for _tag, fun, target in todo:
        compile_function(fun(), target)
    return out


def _workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on every platform
        return os.cpu_count() or 1


def compile_kernels(kernels, *, workers: int | None = None) -> None:
    """Compile the missing libraries of several kernels concurrently, into the kernel
    cache. A first build is the C compiler's time: on n cores it takes about the longest
    library (the element Jacobian) instead of the sum. Failures are left to
    :meth:`Kernel.functions`, which reports them and falls back to the CasADi VM.

    Parameters
    ----------
    kernels : iterable of Kernel
    workers : int, optional
        Compiler processes at once (default: ``$CASGLA_BUILD_WORKERS`` if set, else the
        cores this process may use).
    """
    todo = [item for k in dict.fromkeys(kernels) for item in _libraries(k)[1]]
    if len(todo) < 2:
        return
    todo.sort(key=lambda item: item[0] != "j")  # the long Jacobian compiles first
    if workers is None:
        env = os.environ.get("CASGLA_BUILD_WORKERS")
        try:
            workers = int(env) if env else _workers()
        except ValueError:
            raise ValueError(f"CASGLA_BUILD_WORKERS: an integer >= 1, got {env!r}") from None
    if workers < 1:
        raise ValueError(f"workers: compiler processes, an integer >= 1, got {workers!r}")
    n = min(len(todo), workers)
    with ThreadPoolExecutor(n) as ex:
        futures = [ex.submit(compile_function, fun(), target) for _, fun, target in todo]
        for fut in futures:
            try:
                fut.result()
            except CodegenError:
                pass  # Kernel.functions tries again and warns


def _body_blocks(free: bool, b: dict[str, ca.SX], g):
    """Body velocities, accelerations, gravity and inertial vertical in body axes."""
    if free:
        R = rotmat_from_quat(quat_normalised(b["quat"]))
        return (b["vb"], b["wb"], b["vbd"], b["wbd"], R.T @ ca.vertcat(0, 0, -g),
                R.T @ ca.DM([0.0, 0.0, 1.0]))
    z3 = ca.SX.zeros(3)
    return z3, z3, z3, z3, ca.vertcat(0, 0, -g), ca.DM([0.0, 0.0, 1.0])


_BODY_IN = (("vb", 3), ("wb", 3), ("vbd", 3), ("wbd", 3), ("quat", 4))


def _rigid_rows(T, qs, qds, qdds, vb, wb, vbd, wbd, free: bool, mass, S, gB, U_V, f_q=0):
    """Lagrange rows of the entity's coordinates and, in free flight, its body rows.

    ``f_q`` is a generalised internal force on ``qs`` (strain-rate damping), which has no
    resultant on the body.
    """
    if free:
        s_vel = ca.vertcat(qds, vb, wb)
        s_acc = ca.vertcat(qdds, vbd, wbd)
    else:
        s_vel, s_acc = qds, qdds
    mom = ca.gradient(T, s_vel)
    dmom = ca.jtimes(mom, qs, qds) + ca.jtimes(mom, s_vel, s_acc)
    k = qs.numel()
    r_q = dmom[:k] - ca.gradient(T, qs) + ca.gradient(U_V, qs) + f_q
    if not free:
        return r_q
    Pv, Hw = mom[k:k + 3], mom[k + 3:k + 6]
    r_v = dmom[k:k + 3] + ca.cross(wb, Pv) - mass * gB
    r_w = dmom[k + 3:k + 6] + ca.cross(wb, Hw) + ca.cross(vb, Pv) - ca.cross(S, gB)
    return ca.vertcat(r_q, r_v, r_w)


def _body_out(free: bool) -> tuple:
    return (("r_v", 3), ("r_w", 3)) if free else ()


@cache
def element_kernel(free: bool) -> Kernel:
    """A beam element (12 DOF): inertia, elasticity, strain-rate damping, gravity; body rows
    if ``free``.

    Inputs ``[qe, qde, qdde]`` (+ body), params ``[qr (8), prop (N_PROP), g]``, outputs
    ``r_q (12)`` (+ ``r_v, r_w``).
    """
    ins = (("qe", 12), ("qde", 12), ("qdde", 12)) + (_BODY_IN if free else ())
    pars = (("qr", 8), ("prop", N_PROP), ("g", 1))
    outs = (("r_q", 12),) + _body_out(free)

    def build(b, c):
        qe, qde, qdde, qr, prop = b["qe"], b["qde"], b["qdde"], c["qr"], c["prop"]
        vb, wb, vbd, wbd, gB, _ = _body_blocks(free, b, c["g"])
        L0, R0, C, m, cg, J = unpack(prop)
        gamma, kappa, _, _, _ = kinematics(qe, qr, prop)
        eps = ca.vertcat(gamma, kappa)
        U = 0.5 * L0 * ca.dot(eps, C @ eps)
        T, pts = kinetic(qe, qde, qr, prop, vb, wb)
        S = 0
        for w, pt in pts:
            S = S + w * L0 * m * pt
        _, f_damp = dissipation(eps, qe, qde, prop)
        return _rigid_rows(T, qe, qde, qdde, vb, wb, vbd, wbd, free, L0 * m, S, gB,
                           U - ca.dot(gB, S), f_damp), {}

    return Kernel(f"elem{'_free' if free else ''}", ins, pars, outs, build)


@cache
def lumped_kernel(free: bool) -> Kernel:
    """A rigid lumped mass at a node (6 DOF); params ``[qr (4), lm (13), g]``."""
    ins = (("qn", 6), ("qdn", 6), ("qddn", 6)) + (_BODY_IN if free else ())
    pars = (("qr", 4), ("lm", 13), ("g", 1))
    outs = (("r_q", 6),) + _body_out(free)

    def build(b, c):
        qn, qdn, qddn, lm = b["qn"], b["qdn"], b["qddn"], c["lm"]
        vb, wb, vbd, wbd, gB, _ = _body_blocks(free, b, c["g"])
        R, _ = node_functions()["rotation"](qn, c["qr"])
        Q = node_quaternion(qn[3:6], c["qr"])
        mass, off, J = lm[0], lm[1:4], ca.reshape(lm[4:13], 3, 3)
        pt = qn[0:3] + R @ off
        om = wb + spatial_rate(Q, ca.jtimes(Q, qn, qdn))
        vel = vb + ca.cross(wb, pt) + ca.jtimes(pt, qn, qdn)
        T = 0.5 * mass * ca.dot(vel, vel) + 0.5 * ca.dot(om, R @ J @ R.T @ om)
        S = mass * pt
        return _rigid_rows(T, qn, qdn, qddn, vb, wb, vbd, wbd, free, mass, S, gB,
                           -ca.dot(gB, S)), {}

    return Kernel(f"lumped{'_free' if free else ''}", ins, pars, outs, build)


#: Auxiliary outputs of a strip, per unit span (see :func:`strip_kernel`).
STRIP_AUX = ("kin", "L", "M", "Mh", "D", "alpha")


@cache
def strip_kernel(free: bool, lift_axis: str = "wind") -> Kernel:
    """An aerodynamic strip on its element (12 DOF) with 4 aerodynamic states.

    Inputs ``[qe, qde, qdde, xa (4), ctrl (delta, delta_dot, delta_ddot), wg]`` (+ body),
    params ``[qr (8), prop, strip (N_STRIP), rho, v_air (3)]``; outputs minus the
    generalised forces ``r_q (12)``, the aero state rates ``xa_dot (4)`` and, if ``free``,
    minus the force and the moment about the body origin ``r_v, r_w``. Auxiliary outputs
    (per unit span): ``kin = [Ut, Vn, q]``, lift ``L`` [N/m], moment about the elastic axis
    ``M`` [N m/m], flap hinge moment ``Mh`` [N m/m] (trailing edge down positive), profile
    drag ``D`` [N/m] and the angle of attack ``alpha = atan2(Vn + w_g n, Ut)`` [rad].
    """
    if lift_axis not in LIFT_AXES:
        raise ValueError(f"lift_axis: must be one of {LIFT_AXES}, got {lift_axis!r}")
    ins = ((("qe", 12), ("qde", 12), ("qdde", 12), ("xa", N_AERO), ("ctrl", 3), ("wg", 1))
           + (_BODY_IN if free else ()))
    pars = (("qr", 8), ("prop", N_PROP), ("strip", N_STRIP), ("rho", 1), ("v_air", 3))
    outs = (("r_q", 12), ("xa_dot", N_AERO)) + _body_out(free)

    def build(b, c):
        qe, qde, qdde, xa, ctrl, wg = b["qe"], b["qde"], b["qdde"], b["xa"], b["ctrl"], b["wg"]
        qr, prop, sd, rho = c["qr"], c["prop"], c["strip"], c["rho"]
        vb, wb, vbd, wbd, _, up_b = _body_blocks(free, b, 0.0)
        aft_s, sb, sa, c_h, has_flap = sd[0:3], sd[3], sd[4], sd[5], sd[6]
        cla, cm0, cd0 = sd[7], sd[8], sd[9]
        n_s = sd[10:13]  # positive-lift direction (section frame); n x aft is nose-up
        L0 = prop[0]
        _, _, Lm, Q1, Q2 = kinematics(qe, qr, prop)
        R = Lm @ unpack(prop)[1]
        aft_b, n_b = R @ aft_s, R @ n_s
        k_b = ca.cross(n_b, aft_b)  # nose-up axis
        r_mid = 0.5 * (qe[0:3] + qe[6:9])
        rdot = 0.5 * (qde[0:3] + qde[6:9])
        w1 = spatial_rate(Q1, ca.jtimes(Q1, qe, qde))
        w2 = spatial_rate(Q2, ca.jtimes(Q2, qe, qde))
        omega = wb + 0.5 * (w1 + w2)
        rel = c["v_air"] - (vb + ca.cross(wb, r_mid) + rdot)  # air relative to the section
        Ut = ca.dot(rel, aft_b)
        Vn = ca.dot(rel, n_b)
        qp = ca.dot(omega, k_b)
        kin = ca.vertcat(Ut, Vn, qp)
        if free:
            kin_dot = ca.jtimes(kin, ca.vertcat(qe, qde, vb, wb),
                                ca.vertcat(qde, qdde, vbd, wbd))
        else:
            kin_dot = ca.jtimes(kin, ca.vertcat(qe, qde), ca.vertcat(qde, qdde))
        wg_n = wg * ca.dot(up_b, n_b)  # gust component along the section normal
        loads = section_loads(Ut=Ut, Ut_dot=kin_dot[0], Vn=Vn, Vn_dot=kin_dot[1], q=qp,
                              q_dot=kin_dot[2], delta=ctrl[0], delta_dot=ctrl[1],
                              delta_ddot=ctrl[2], wg=wg_n, x_aero=xa, b=sb, a=sa, c_h=c_h,
                              has_flap=has_flap, cl_alpha=cla, cm0=cm0, cd0=cd0, rho=rho)
        vn_air = Vn + wg_n
        if lift_axis == "wind":
            speed = ca.sqrt(Ut * Ut + vn_air * vn_air)
            e_d = (Ut * aft_b + vn_air * n_b) / speed
            e_l = (Ut * n_b - vn_air * aft_b) / speed
            F = L0 * (loads.L_c * e_l + (loads.L - loads.L_c) * n_b + loads.D * e_d)
        else:
            F = L0 * (loads.L * n_b + loads.D * aft_b)
        M = L0 * loads.M * k_b
        nf = node_functions()["rotation"]
        _, Ts1 = nf(qe[0:6], qr[0:4])
        _, Ts2 = nf(qe[6:12], qr[4:8])
        Qe = ca.vertcat(0.5 * F, 0.5 * Ts1.T @ M, 0.5 * F, 0.5 * Ts2.T @ M)
        parts = [-Qe, loads.x_aero_dot]
        if free:
            parts += [-F, -(ca.cross(r_mid, F) + M)]
        aux = {"kin": kin, "L": loads.L, "M": loads.M, "Mh": loads.Mh, "D": loads.D,
               "alpha": ca.atan2(vn_air, Ut)}
        return ca.vertcat(*parts), aux

    tag = ("_free" if free else "") + ("" if lift_axis == "wind" else "_normal")
    return Kernel(f"strip{tag}", ins, pars, outs, build, STRIP_AUX)


@cache
def thrust_kernel() -> Kernel:
    """A thrust force at a node (free flight): inputs ``[qn (6), T]``, params ``[qr (4),
    direction (3, body axes at reference), follower (0 or 1)]``; outputs minus the nodal
    force ``r_q (6)`` and minus the force and moment about the body origin."""
    ins = (("qn", 6), ("T", 1))
    pars = (("qr", 4), ("direction", 3), ("follower", 1))
    outs = (("r_q", 6), ("r_v", 3), ("r_w", 3))

    def build(b, c):
        Rn, _ = node_functions()["rotation"](b["qn"], c["qr"])
        d = c["follower"] * (Rn @ c["direction"]) + (1 - c["follower"]) * c["direction"]
        f = b["T"] * d
        return ca.vertcat(-f, ca.SX.zeros(3), -f, -ca.cross(b["qn"][0:3], f)), {}

    return Kernel("thrust", ins, pars, outs, build)


@cache
def body_kernel() -> Kernel:
    """Attitude and position kinematics: inputs ``[v_B, omega_B, quat]``, param the
    quaternion norm-restoring rate ``k`` [1/s]; outputs ``quat' (4)``, ``X_I' (3)``."""
    ins = (("vb", 3), ("wb", 3), ("quat", 4))
    pars = (("k", 1),)
    outs = (("quat_dot", 4), ("pos_dot", 3))

    def build(b, c):
        R = rotmat_from_quat(quat_normalised(b["quat"]))
        qd = quat_rate(b["quat"], b["wb"], 0.0) + c["k"] * (1 - ca.dot(b["quat"], b["quat"])) \
            * b["quat"]
        return ca.vertcat(qd, R @ b["vb"]), {}

    return Kernel("body", ins, pars, outs, build)
