"""Assembly of the coupled DAE from the per-entity kernels of :mod:`casgla.kernels`.

For a clamped wing (``free=False``) or a free-flying aircraft (``free=True``) this builds
one CasADi function of the DAE variables and parameters::

    residual(x, z, u, wg, par) -> (ode, alg)        x' = ode,  0 = alg

with the states of :mod:`casgla.model` (clamped: ``x = [q, qd, x_aero]``, ``z = qdd``) or
:mod:`casgla.flight.model` (free: ``x = [q, qd, x_aero, v_B, omega_B, quat, X_I]``,
``z = [qdd, v_B', omega_B']``), the inputs ``u = [delta, delta_dot, delta_ddot]`` per control
surface (then thrust per thrust point, free flight), the gust ``wg`` per strip and the
parameters ``par = [qr (4 n_nodes), rho, g, v_air (3), k_quat]`` (reference nodal
quaternions, air density [kg/m^3], gravity [m/s^2], free stream of a clamped wing [m/s],
quaternion norm-restoring rate [1/s]).

Each kernel is mapped over its entities; values and exact Jacobian blocks are scatter-added
by constant sparse matrices, so the residual and its sparse Jacobian
``d(ode, alg)/d(x, z, u, wg)`` cost a few kernel calls per entity and no symbolic
differentiation of the assembled system. The dense rows and columns of the free-flight body
equations are sums of per-entity blocks: they never pass through a dense matrix.

The residual carries its Jacobian as CasADi's ``custom_jacobian``, so any expression built on
it (a closed loop with actuator and controller, in an IDAS integrator) is differentiated
through the assembled Jacobian instead of the expression graph. Kernels are compiled to C
once per casgla version and machine (:func:`casgla.beam.codegen.compiled`, cached on disk;
the CasADi VM is the fallback), independently of the mesh.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np
import scipy.sparse as sp

from casgla.aircraft import Aircraft
from casgla.beam.model import build_beam
from casgla.kernels import (
    N_AERO,
    Kernel,
    body_kernel,
    compile_kernels,
    element_kernel,
    lumped_kernel,
    strip_kernel,
    thrust_kernel,
)

__all__ = ["AssembledDAE", "DAELayout", "assemble", "strip_table"]


@dataclass(frozen=True)
class DAELayout:
    """Sizes and slices of the DAE variables.

    Attributes
    ----------
    free : bool
    n_q, n_strips, n_surfaces, n_thrust, n_nodes : int
    """

    free: bool
    n_q: int
    n_strips: int
    n_surfaces: int
    n_thrust: int
    n_nodes: int

    @property
    def n_x(self) -> int:
        return 2 * self.n_q + N_AERO * self.n_strips + (13 if self.free else 0)

    @property
    def n_z(self) -> int:
        return self.n_q + (6 if self.free else 0)

    @property
    def n_u(self) -> int:
        return 3 * self.n_surfaces + self.n_thrust

    @property
    def n_par(self) -> int:
        return 4 * self.n_nodes + 6

    def slices(self) -> dict[str, slice]:
        """Slices of ``x``: ``q, qd, aero`` (and ``v, w, quat, pos`` in free flight)."""
        n, na = self.n_q, N_AERO * self.n_strips
        o = 2 * n + na
        s = {"q": slice(0, n), "qd": slice(n, 2 * n), "aero": slice(2 * n, o)}
        if self.free:
            s.update({"v": slice(o, o + 3), "w": slice(o + 3, o + 6),
                      "quat": slice(o + 6, o + 10), "pos": slice(o + 10, o + 13)})
        return s

    def par(self, qr: np.ndarray, *, rho: float, g: float, v_air=(0.0, 0.0, 0.0),
            k_quat: float = 0.0) -> np.ndarray:
        """The parameter vector ``[qr, rho, g, v_air, k_quat]``."""
        qr = np.asarray(qr, dtype=float).ravel()
        if qr.shape != (4 * self.n_nodes,):
            raise ValueError(f"qr: need {4 * self.n_nodes} reference quaternion entries, got "
                             f"{qr.size}")
        return np.concatenate([qr, [float(rho), float(g)], np.asarray(v_air, float).ravel(),
                               [float(k_quat)]])


@dataclass(frozen=True)
class AssembledDAE:
    """The assembled DAE of one model (see the module docstring).

    Attributes
    ----------
    layout : DAELayout
    residual : casadi.Function
        ``(x, z, u, wg, par) -> (ode, alg)`` (MX, with ``custom_jacobian``).
    jacobian : casadi.Function
        ``(x, z, u, wg, par) -> J``, sparse ``(n_x + n_z, n_x + n_z + n_u + n_strips)``: rows
        ``[ode; alg]``, columns ``[x, z, u, wg]``.
    expanded : casadi.Function
        ``residual`` as one SX function (VM kernels): for symbolic work (higher derivatives,
        trim Jacobians of small models).
    strip_outputs : casadi.Function
        ``(x, z, u, wg, par) -> (kin (3, ns), L, M, Mh, D, alpha (1, ns))`` per strip.
    resultants : casadi.Function
        ``(x, z, u, wg, par) -> (F_aero, M_aero, F_thrust, M_thrust)``: aerodynamic and thrust
        force [N] and moment about the body origin [N m], body axes (free flight; zero for a
        clamped structure).
    compiled : bool
        Kernels run as compiled C.
    lift_axis : str
    """

    layout: DAELayout
    residual: ca.Function
    jacobian: ca.Function
    strip_outputs: ca.Function
    resultants: ca.Function
    compiled: bool
    lift_axis: str
    _expand: Callable[[], ca.Function] = field(repr=False, compare=False)
    info: dict[str, Any] = field(default_factory=dict)
    _expand_strips: Callable[[], ca.Function] | None = field(default=None, repr=False,
                                                             compare=False)

    @cached_property
    def expanded(self) -> ca.Function:
        """``residual`` as one SX function of the same arguments (VM kernels, built on first
        use): for symbolic work such as higher derivatives."""
        return self._expand()

    @cached_property
    def strip_outputs_sx(self) -> ca.Function:
        """``strip_outputs`` as one SX function (VM kernels, built on first use): the
        compiled auxiliary outputs carry no derivatives; this one does (e.g. the exact
        linearisation of the hinge moments, :mod:`casgla.hinge`)."""
        if self._expand_strips is None:
            raise ValueError("strip_outputs_sx: this assembly has no expandable strip outputs")
        return self._expand_strips()

    def jacobian_csc(self, x, z, u, wg, par) -> sp.csc_matrix:
        """Numeric Jacobian as a SciPy CSC matrix."""
        J = self.jacobian(x, z, u, wg, par)
        return sp.csc_matrix(J.sparse())

    def consistent_z(self, x, u, wg, par) -> np.ndarray:
        """Algebraic variables (accelerations) consistent with the state ``x``: the
        algebraic equation is affine in them (generalised mass matrix, apparent mass
        included), so one sparse solve with its Jacobian block is exact.

        Raises
        ------
        ValueError
            If the generalised mass matrix is singular at ``x``.
        """
        import scipy.sparse.linalg as spla

        lay = self.layout
        z0 = np.zeros(lay.n_z)
        _, alg = self.residual(x, z0, u, wg, par)
        J = self.jacobian_csc(x, z0, u, wg, par)
        M = J[lay.n_x:, lay.n_x:lay.n_x + lay.n_z].tocsc()
        z = spla.spsolve(M, -np.asarray(alg).ravel())
        if not np.all(np.isfinite(z)):
            raise ValueError("x: singular generalised mass matrix at this state")
        return np.asarray(z, dtype=float)


def strip_table(aircraft: Aircraft, profile_drag: bool) -> tuple[np.ndarray, np.ndarray]:
    """Per-strip data of the strip kernel, (N_STRIP, n_strips), and the body x of each
    strip's undeformed leading edge (n_strips,) [m] (gust arrival)."""
    strips = aircraft.aero
    sdat = np.vstack([
        strips.aft.T, 0.5 * strips.chord, strips.a,
        np.where(strips.surface >= 0, strips.hinge, 0.5),
        (strips.surface >= 0).astype(float), strips.cl_alpha, strips.cm0,
        strips.cd0 * float(bool(profile_drag)), strips.normal.T,
    ])
    el = aircraft.elements[strips.element]
    mid = 0.5 * (aircraft.nodes[el[:, 0]] + aircraft.nodes[el[:, 1]])
    aft_body = np.einsum("sij,sj->si", aircraft.frames[strips.element], strips.aft)
    le_x = mid[:, 0] - (0.5 * strips.chord) * (1 + strips.a) * aft_body[:, 0]
    return sdat, le_x


# --------------------------------------------------------------------------------------
class _Builder:
    """Index tables of one model: where each kernel input comes from and goes to."""

    def __init__(self, aircraft: Aircraft, free: bool, n_q: int, free_of: np.ndarray,
                 q_fixed: np.ndarray, thrust: tuple):
        strips = aircraft.aero
        ns = 0 if strips is None else strips.n
        nsurf = 0 if strips is None else len(strips.surface_names)
        self.ac, self.free = aircraft, free
        self.lay = DAELayout(free, n_q, ns, nsurf, len(thrust) if free else 0,
                             aircraft.n_nodes)
        lay = self.lay
        self.nV = lay.n_x + lay.n_z + lay.n_u + ns
        self.nR = lay.n_x + lay.n_z
        nn = aircraft.n_nodes
        self.free_of = free_of
        # constants appended to the variables: q_fixed (6 nn), then 0 and 1
        self.consts = np.concatenate([q_fixed, [0.0, 1.0]])
        self.c_zero = self.nV + 6 * nn
        self.c_one = self.c_zero + 1
        sl = lay.slices()
        self.sl = sl
        self.ox, self.oz, self.ou, self.ow = 0, lay.n_x, lay.n_x + lay.n_z, \
            lay.n_x + lay.n_z + lay.n_u
        # parameter vector: par (n_par), then per-kernel constant data
        self.p_rho, self.p_g = 4 * nn, 4 * nn + 1
        self.p_vair, self.p_k = 4 * nn + 2, 4 * nn + 5

    # differentiable-variable indices -------------------------------------------------
    def dof(self, full: np.ndarray, what: str) -> np.ndarray:
        """Indices in [V; consts] of nodal DOFs (full DOF numbers, any shape)."""
        f = self.free_of[full]
        if what == "q":
            return np.where(f >= 0, self.ox + f, self.nV + full)
        base = {"qd": self.ox + self.lay.n_q, "qdd": self.oz}[what]
        return np.where(f >= 0, base + f, self.c_zero)

    def body(self, n_ent: int) -> np.ndarray:
        """Indices of ``[v, w, v', w', quat]`` (16, n_ent)."""
        s, nq = self.sl, self.lay.n_q
        col = np.concatenate([np.arange(s["v"].start, s["w"].stop),
                              self.oz + nq + np.arange(6),
                              np.arange(s["quat"].start, s["quat"].stop)])
        return np.repeat(col[:, None], n_ent, axis=1)

    def alg_rows(self, full: np.ndarray) -> np.ndarray:
        f = self.free_of[full]
        return np.where(f >= 0, self.lay.n_x + f, -1)

    def body_rows(self, n_ent: int) -> np.ndarray:
        r = self.lay.n_x + self.lay.n_q + np.arange(6)
        return np.repeat(r[:, None], n_ent, axis=1)


@dataclass
class _Part:
    kernel: Kernel
    v_idx: np.ndarray  # (n_in, n_ent) into [V; consts]
    p_idx: np.ndarray  # (n_par, n_ent) into [par; data]
    rows: np.ndarray   # (n_out, n_ent) into R (-1: dropped)
    name: str


def _node_ids(nodes: np.ndarray, k: int) -> np.ndarray:
    return k * np.asarray(nodes)[None, :] + np.arange(k)[:, None]


def assemble(aircraft: Aircraft, *, free: bool, profile_drag: bool = True,
             lift_axis: str = "wind", thrust: tuple = (), use_c: bool | None = None,
             name: str | None = None) -> AssembledDAE:
    """Assemble the DAE of ``aircraft`` from the kernels.

    Parameters
    ----------
    aircraft : Aircraft
        Its reference node ``root_node`` is clamped (to the ground, or to the body frame
        if ``free``).
    free : bool
        Free-flying aircraft (body states and equations) or clamped structure.
    profile_drag : bool
        Include the strips' c_d0.
    lift_axis : {"wind", "normal"}
        Direction of the circulatory strip lift (:func:`casgla.kernels.strip_kernel`).
    thrust : tuple
        Thrust points (``node``, ``direction``, ``follower``) of a free aircraft.
    use_c : bool, optional
        Compile the kernels to C (cached); default: yes unless ``$CASGLA_NO_CODEGEN`` is
        set. Without a compiler the VM is used with a :class:`CodegenWarning`.
    """
    import os

    if use_c is None:
        use_c = not os.environ.get("CASGLA_NO_CODEGEN")
    beam = build_beam(aircraft, expand=False)
    nn = aircraft.n_nodes
    coo = beam.dofs.P.tocoo()
    free_of = -np.ones(6 * nn, dtype=int)
    free_of[coo.row] = coo.col
    b = _Builder(aircraft, free, beam.n, free_of, beam.dofs.q_fixed, tuple(thrust))
    lay = b.lay
    data: list[np.ndarray] = []  # constant parameter data, appended after par
    n_par = lay.n_par

    def const_block(arr: np.ndarray) -> np.ndarray:
        """Register (k, n_ent) constant data; return its indices into [par; data]."""
        arr = np.asarray(arr, dtype=float)
        start = n_par + sum(d.size for d in data)
        data.append(arr.ravel(order="F"))
        return start + np.arange(arr.size).reshape(arr.shape, order="F")

    def rep(i: int, n_ent: int) -> np.ndarray:
        return np.full((1, n_ent), i)

    parts: list[_Part] = []
    el = aircraft.elements
    ne = aircraft.n_elements
    edofs = np.vstack([_node_ids(el[:, 0], 6), _node_ids(el[:, 1], 6)])  # (12, ne)
    eqr = np.vstack([_node_ids(el[:, 0], 4), _node_ids(el[:, 1], 4)])
    body_in = [b.body(ne)] if free else []
    body_out = [b.body_rows(ne)] if free else []

    # structure
    ker = element_kernel(free)
    parts.append(_Part(ker, np.vstack([b.dof(edofs, "q"), b.dof(edofs, "qd"),
                                       b.dof(edofs, "qdd")] + body_in),
                       np.vstack([eqr, const_block(beam.props), rep(b.p_g, ne)]),
                       np.vstack([b.alg_rows(edofs)] + body_out), "elements"))
    if aircraft.lumped:
        ln = np.array([m.node for m in aircraft.lumped], dtype=int)
        nl = ln.size
        ld = _node_ids(ln, 6)
        ker = lumped_kernel(free)
        parts.append(_Part(ker, np.vstack([b.dof(ld, "q"), b.dof(ld, "qd"), b.dof(ld, "qdd")]
                                          + ([b.body(nl)] if free else [])),
                           np.vstack([_node_ids(ln, 4), const_block(beam.lumped),
                                      rep(b.p_g, nl)]),
                           np.vstack([b.alg_rows(ld)] + ([b.body_rows(nl)] if free else [])),
                           "lumped"))
    # aerodynamics
    strips = aircraft.aero
    ns, nsurf = lay.n_strips, lay.n_surfaces
    le_x = np.zeros(0)
    if ns:
        sdat, le_x = strip_table(aircraft, profile_drag)
        se = strips.element
        sdofs, sqr = edofs[:, se], eqr[:, se]
        xa = b.sl["aero"].start + np.arange(N_AERO * ns).reshape(N_AERO, ns, order="F")
        ctrl = np.full((3, ns), b.c_zero)
        for k in range(ns):
            if strips.surface[k] >= 0:
                ctrl[:, k] = b.ou + strips.surface[k] + nsurf * np.arange(3)
        wgi = (b.ow + np.arange(ns))[None, :]
        ker = strip_kernel(free, lift_axis)
        parts.append(_Part(
            ker,
            np.vstack([b.dof(sdofs, "q"), b.dof(sdofs, "qd"), b.dof(sdofs, "qdd"), xa, ctrl,
                       wgi] + ([b.body(ns)] if free else [])),
            np.vstack([sqr, const_block(beam.props[:, se]), const_block(sdat), rep(b.p_rho, ns),
                       b.p_vair + np.arange(3)[:, None] + np.zeros((1, ns), dtype=int)]),
            np.vstack([b.alg_rows(sdofs), xa] + ([b.body_rows(ns)] if free else [])),
            "strips"))
    if free:
        for k, t in enumerate(thrust):
            node = int(t.node)
            nd = _node_ids(np.array([node]), 6)
            ker = thrust_kernel()
            d = np.asarray(t.direction, dtype=float).reshape(3, 1)
            fol = np.array([[float(getattr(t, "follower", True))]])
            parts.append(_Part(ker, np.vstack([b.dof(nd, "q"), [[b.ou + 3 * nsurf + k]]]),
                               np.vstack([_node_ids(np.array([node]), 4), const_block(d),
                                          const_block(fol)]),
                               np.vstack([b.alg_rows(nd), b.body_rows(1)]), f"thrust_{k}"))
        s = b.sl
        ker = body_kernel()
        parts.append(_Part(ker, np.concatenate([np.arange(s["v"].start, s["w"].stop),
                                                np.arange(s["quat"].start,
                                                          s["quat"].stop)])[:, None],
                           np.array([[b.p_k]]),
                           np.concatenate([np.arange(s["quat"].start, s["pos"].stop)])[:, None],
                           "body"))

    # linear part: q' = qd, qd' = qdd (and v' = v_dot, w' = w_dot)
    n = lay.n_q
    lr = [np.arange(n), n + np.arange(n)]
    lc = [n + np.arange(n), b.oz + np.arange(n)]
    if free:
        s = b.sl
        lr.append(np.arange(s["v"].start, s["w"].stop))
        lc.append(b.oz + n + np.arange(6))
    lr, lc = np.concatenate(lr), np.concatenate(lc)
    Lmat = sp.csc_matrix((np.ones(lr.size), (lr, lc)), shape=(b.nR, b.nV))

    # --- symbolic assembly
    x, z = ca.MX.sym("x", lay.n_x), ca.MX.sym("z", lay.n_z)
    u, wg = ca.MX.sym("u", lay.n_u), ca.MX.sym("wg", ns)
    par = ca.MX.sym("par", lay.n_par)
    V = ca.vertcat(x, z, u, wg)
    Vext = ca.vertcat(V, ca.DM(b.consts))
    data_vec = np.concatenate(data) if data else np.zeros(0)
    Pext = ca.vertcat(par, ca.DM(data_vec))

    if use_c:
        compile_kernels([pt.kernel for pt in parts])  # first build: compilers in parallel

    def build(use: bool, with_jac: bool = True):
        r_terms = [ca.mtimes(_dm(Lmat), V)]
        jac_vals = [ca.DM(Lmat.tocoo().data)]
        jac_r, jac_c = [Lmat.tocoo().row], [Lmat.tocoo().col]
        aux_out = None
        any_c = False
        result = {"aero": ca.MX.zeros(6), "thrust": ca.MX.zeros(6)}
        for pt in parts:
            fv, fj, fa, is_c = pt.kernel.functions(use)
            any_c |= is_c
            n_ent = pt.v_idx.shape[1]
            vv = ca.reshape(Vext[pt.v_idx.ravel(order="F").tolist()], pt.v_idx.shape[0], n_ent)
            pp = ca.reshape(Pext[pt.p_idx.ravel(order="F").tolist()], pt.p_idx.shape[0], n_ent)
            val = fv.map(n_ent)(vv, pp)
            rows = pt.rows.ravel(order="F")
            keep = rows >= 0
            S = sp.csc_matrix((np.ones(keep.sum()), (rows[keep], np.flatnonzero(keep))),
                              shape=(b.nR, rows.size))
            r_terms.append(ca.mtimes(_dm(S), ca.vec(val)))
            if pt.name == "strips" and fa is not None:
                aux_out = fa.map(n_ent)(vv, pp)
            kind = "aero" if pt.name == "strips" else "thrust" if pt.name.startswith(
                "thrust") else None
            if free and kind:
                o = pt.kernel.offset("r_v", "outputs")
                result[kind] = result[kind] - ca.sum2(val[o:o + 6, :])
            if not with_jac:
                continue
            _, jnz = fj.map(n_ent)(vv, pp)
            k = pt.kernel
            jr = pt.rows[k.jac_rows, :]
            cidx = pt.v_idx[k.jac_cols, :]
            jc = np.where(cidx < b.nV, cidx, -1)
            jr = np.where(jc >= 0, jr, -1)
            jac_r.append(jr.ravel(order="F"))
            jac_c.append(jc.ravel(order="F"))
            jac_vals.append(ca.vec(jnz))
        R = r_terms[0]
        for term in r_terms[1:]:
            R = R + term
        if not with_jac:
            return R, None, aux_out, any_c, result
        rows_all, cols_all = np.concatenate(jac_r), np.concatenate(jac_c)
        pattern, Smat = _pattern((b.nR, b.nV), rows_all, cols_all)
        J = ca.MX(pattern, ca.mtimes(Smat, ca.vertcat(*jac_vals)))
        return R, J, aux_out, any_c, result

    R, J, aux_out, any_c, result = build(use_c)
    nm = name or ("flight_dae" if free else "wing_dae")
    ins, in_names = [x, z, u, wg, par], ["x", "z", "u", "wg", "par"]
    ode, alg = R[:lay.n_x], R[lay.n_x:]
    jac_fn = ca.Function(f"{nm}_jac", ins, [J], in_names, ["J"])
    # custom Jacobian: blocks of every output w.r.t. every input (zero for par)
    outs_sym = [ca.MX.sym("ode", lay.n_x), ca.MX.sym("alg", lay.n_z)]
    cuts = np.cumsum([0, lay.n_x, lay.n_z, lay.n_u, ns])
    blocks, bnames = [], []
    for oi, (o0, o1, onm) in enumerate(((0, lay.n_x, "ode"), (lay.n_x, b.nR, "alg"))):
        del oi
        for ii, inm in enumerate(in_names):
            if inm == "par":
                blocks.append(ca.MX(o1 - o0, lay.n_par))
            else:
                blocks.append(J[o0:o1, int(cuts[ii]):int(cuts[ii + 1])])
            bnames.append(f"jac_{onm}_{inm}")
    cj = ca.Function(f"jac_{nm}", ins + outs_sym, blocks, in_names + ["ode", "alg"], bnames)
    residual = ca.Function(nm, ins, [ode, alg], in_names, ["ode", "alg"],
                           {"custom_jacobian": cj, "jac_penalty": 0,
                            "is_diff_in": [True, True, True, True, False]})

    def expand() -> ca.Function:
        # the same assembly with VM kernels, expanded to one SX function
        Rv = build(False, with_jac=False)[0]
        return ca.Function(f"{nm}_sx", ins, [Rv[:lay.n_x], Rv[lay.n_x:]], in_names,
                           ["ode", "alg"]).expand()
    def aux_of(aux):
        return [ca.MX(3, 0)] + [ca.MX(1, 0)] * 5 if aux is None else list(aux)

    aux_list = aux_of(aux_out)

    def expand_strips() -> ca.Function:
        return ca.Function(f"{nm}_strips_sx", ins, aux_of(build(False, with_jac=False)[2]),
                           in_names, ["kin", "L", "M", "Mh", "D", "alpha"]).expand()
    strip_outputs = ca.Function(f"{nm}_strips", ins, aux_list, in_names,
                                ["kin", "L", "M", "Mh", "D", "alpha"])
    resultants = ca.Function(f"{nm}_resultants", ins,
                             [result["aero"][:3], result["aero"][3:], result["thrust"][:3],
                              result["thrust"][3:]], in_names,
                             ["F_aero", "M_aero", "F_thrust", "M_thrust"])
    info = {"parts": {pt.name: pt.v_idx.shape[1] for pt in parts}, "le_x": le_x,
            "jacobian_nnz": int(J.nnz())}
    return AssembledDAE(lay, residual, jac_fn, strip_outputs, resultants, any_c, lift_axis,
                        expand, info, expand_strips)


def _dm(a: sp.spmatrix) -> ca.DM:
    a = sp.csc_matrix(a)
    return ca.DM(ca.Sparsity(a.shape[0], a.shape[1], a.indptr.tolist(), a.indices.tolist()),
                 a.data.tolist())


def _pattern(shape: tuple[int, int], rows: np.ndarray, cols: np.ndarray
             ) -> tuple[ca.Sparsity, ca.DM]:
    """Sparsity of the sum of entries ``(rows, cols)`` (-1: dropped) and the constant matrix
    mapping the entry vector onto its nonzeros (CSC order)."""
    keep = (rows >= 0) & (cols >= 0)
    key = cols[keep].astype(np.int64) * shape[0] + rows[keep]
    uniq, inv = np.unique(key, return_inverse=True)
    S = sp.csc_matrix((np.ones(inv.size), (inv, np.flatnonzero(keep))),
                      shape=(uniq.size, rows.size))
    pattern = ca.Sparsity.triplet(shape[0], shape[1], (uniq % shape[0]).tolist(),
                                  (uniq // shape[0]).tolist())
    return pattern, _dm(S)
