"""Assembly of the beam structure: one CasADi function per element, mapped and assembled.

The generalised coordinates are the 6 DOF of every node except the root node, which is
clamped (to the ground for a clamped wing, to the body frame for a free aircraft). Node
DOF order is ``[x, y, z, psi_x, psi_y, psi_z]`` per node, nodes in mesh order, so the
Jacobians of a single beam are banded.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sp

from casgla.aircraft import Aircraft
from casgla.beam.element import N_ENV, element_functions, element_properties, node_functions

GRAVITY = 9.80665  # m/s^2, standard gravity


@dataclass(frozen=True)
class DofMap:
    """Map between free generalised coordinates and full nodal DOF vectors.

    Attributes
    ----------
    n_nodes : int
    root : int
        Clamped node.
    P : scipy.sparse.csr_matrix, shape (6 n_nodes, n_free)
        Selection ``q_full = P q + q_fixed``.
    q_fixed : ndarray, shape (6 n_nodes,)
        Fixed (root) node DOF values: its reference position and zero rotation.
    free_nodes : ndarray of int
        Nodes in the order of the free coordinates.
    """

    n_nodes: int
    root: int
    P: sp.csr_matrix
    q_fixed: np.ndarray
    free_nodes: np.ndarray

    @property
    def n(self) -> int:
        return int(self.P.shape[1])

    def full(self, q: np.ndarray) -> np.ndarray:
        """Full nodal DOF vector (6 n_nodes,) of free coordinates ``q``."""
        return self.P @ np.asarray(q, dtype=float) + self.q_fixed

    def node_slice(self, node: int) -> slice:
        """Slice of node ``node`` in the free coordinate vector (error for the root)."""
        if node == self.root:
            raise ValueError(f"node {node} is the clamped root node and has no free DOF")
        k = int(np.flatnonzero(self.free_nodes == node)[0])
        return slice(6 * k, 6 * k + 6)

    def positions(self, q: np.ndarray) -> np.ndarray:
        """Node positions (n_nodes, 3) [m]."""
        return self.full(q).reshape(-1, 6)[:, :3]


def dof_map(aircraft: Aircraft) -> DofMap:
    n_nodes = aircraft.n_nodes
    root = aircraft.root_node
    free = np.array([i for i in range(n_nodes) if i != root], dtype=int)
    rows = (6 * free[:, None] + np.arange(6)).ravel()
    P = sp.csr_matrix((np.ones(rows.size), (rows, np.arange(rows.size))), shape=(6 * n_nodes,
                                                                                  rows.size))
    q_fixed = np.zeros(6 * n_nodes)
    q_fixed[6 * root: 6 * root + 3] = aircraft.nodes[root]
    return DofMap(n_nodes, root, P, q_fixed, free)


def _dm(a: sp.spmatrix) -> ca.DM:
    a = sp.csc_matrix(a)
    return ca.DM(ca.Sparsity(a.shape[0], a.shape[1], a.indptr.tolist(), a.indices.tolist()),
                 a.data.tolist())


@dataclass(frozen=True)
class BeamModel:
    """Symbolic structural model of an :class:`~casgla.aircraft.Aircraft`.

    Attributes
    ----------
    aircraft : Aircraft
    dofs : DofMap
    props : ndarray, shape (N_PROP, n_elements)
        Packed element properties.
    lumped : ndarray, shape (13, n_lumped)
        Packed lumped masses ``[M, offset, J]``.
    residual : casadi.Function
        ``(q, qd, qdd, qr, env, f_dead, f_fol) -> r`` (n_free,):
        ``M(q) qdd + h(q, qd) + dU/dq + dV/dq - Q_ext = 0``. ``qr`` (4 n_nodes,) are the
        nodes' reference quaternions (identity unless re-based), ``env = [v_B, omega_B,
        g_B]``, loads ``f_dead``/``f_fol`` (6 n_nodes,) per node ``[F, M]`` in N and N m.
    energy : casadi.Function
        ``(q, qd, qr, env) -> (T, U, V)`` [J].
    dissipation : casadi.Function
        ``(q, qd, qr) -> D``: the strain-rate dissipation function [W / 2]; the damping
        forces dissipate the power ``2 D``.
    strains : casadi.Function
        ``(q, qr) -> (gamma, kappa)``, each (3, n_elements).
    """

    aircraft: Aircraft
    dofs: DofMap
    props: np.ndarray
    lumped: np.ndarray
    residual: ca.Function
    energy: ca.Function
    dissipation: ca.Function
    strains: ca.Function

    @property
    def n(self) -> int:
        """Number of free generalised coordinates."""
        return self.dofs.n

    def identity_ref(self) -> np.ndarray:
        """Reference quaternions of the undeformed configuration (4 n_nodes,)."""
        qr = np.zeros((self.aircraft.n_nodes, 4))
        qr[:, 0] = 1.0
        return qr.ravel()

    def q0(self) -> np.ndarray:
        """Free coordinates of the undeformed configuration."""
        full = np.zeros((self.aircraft.n_nodes, 6))
        full[:, :3] = self.aircraft.nodes
        return self.dofs.P.T @ full.ravel()

    def env(self, *, gravity: bool | float = False, v_body=(0, 0, 0), w_body=(0, 0, 0),
            g_body=None) -> np.ndarray:
        """Environment vector ``[v_B, omega_B, g_B]``.

        ``gravity=True`` applies standard gravity along -z; a float gives its magnitude
        [m/s^2]; ``g_body`` gives the full vector.
        """
        if g_body is None:
            g = GRAVITY if gravity is True else float(gravity or 0.0)
            g_body = (0.0, 0.0, -g)
        out = np.concatenate([np.asarray(v_body, float), np.asarray(w_body, float),
                              np.asarray(g_body, float)])
        if out.shape != (N_ENV,) or not np.all(np.isfinite(out)):
            raise ValueError("env: v_body, w_body, g_body must be finite 3-vectors")
        return out

    def element_dofs(self) -> np.ndarray:
        """Indices into the full nodal DOF vector of each element's 12 DOF, (12, n_el)."""
        el = self.aircraft.elements
        return np.vstack([6 * el[:, 0] + k for k in range(6)]
                         + [6 * el[:, 1] + k for k in range(6)])


def build_beam(aircraft: Aircraft, *, expand: bool = True) -> BeamModel:
    """Build the symbolic structural model.

    Parameters
    ----------
    aircraft : Aircraft
    expand : bool
        Expand the assembled MX graph into an SX function (faster evaluation and Jacobians;
        the default).
    """
    dofs = dof_map(aircraft)
    ne = aircraft.n_elements
    nn = aircraft.n_nodes
    lens = aircraft.lengths
    props = np.column_stack([
        element_properties(lens[e], aircraft.frames[e], aircraft.stiffness[e], aircraft.mass[e],
                           aircraft.cg[e], aircraft.inertia[e], aircraft.damping[e])
        for e in range(ne)
    ])
    lumped = np.column_stack([
        np.concatenate([[lm.mass], lm.offset, lm.inertia.ravel(order="F")])
        for lm in aircraft.lumped
    ]) if aircraft.lumped else np.zeros((13, 0))

    n = dofs.n
    q = ca.MX.sym("q", n)
    qd = ca.MX.sym("qd", n)
    qdd = ca.MX.sym("qdd", n)
    qr = ca.MX.sym("qr", 4 * nn)
    env = ca.MX.sym("env", N_ENV)
    f_dead = ca.MX.sym("f_dead", 6 * nn)
    f_fol = ca.MX.sym("f_fol", 6 * nn)

    P = _dm(dofs.P)
    qf = ca.mtimes(P, q) + ca.DM(dofs.q_fixed)
    qdf = ca.mtimes(P, qd)
    qddf = ca.mtimes(P, qdd)

    el = aircraft.elements
    idx = np.vstack([6 * el[:, 0] + k for k in range(6)] + [6 * el[:, 1] + k for k in range(6)])
    flat = idx.ravel(order="F").tolist()
    qr_idx = np.vstack([4 * el[:, 0] + k for k in range(4)] + [4 * el[:, 1] + k for k in range(4)])
    qr_flat = qr_idx.ravel(order="F").tolist()

    def gather(v, ids, rows):
        return ca.reshape(v[ids], rows, len(ids) // rows)

    Qe, Qde, Qdde = gather(qf, flat, 12), gather(qdf, flat, 12), gather(qddf, flat, 12)
    QRe = gather(qr, qr_flat, 8)
    PR = ca.DM(props)
    ENV = ca.repmat(env, 1, ne)

    ef = element_functions()
    nf = node_functions()
    Re = ef["residual"].map(ne)(Qe, Qde, Qdde, QRe, PR, ENV)
    # scatter-add of element residuals: r_full = A vec(Re)
    A = sp.csr_matrix((np.ones(len(flat)), (np.asarray(flat), np.arange(len(flat)))),
                      shape=(6 * nn, 12 * ne))
    r_full = ca.mtimes(_dm(A), ca.vec(Re))

    # lumped masses
    E_T, E_U, E_V = ef["energy"].map(ne)(Qe, Qde, QRe, PR, ENV)
    T_tot = ca.sum2(E_T)
    U_tot = ca.sum2(E_U)
    V_tot = ca.sum2(E_V)
    if aircraft.lumped:
        nodes = [lm.node for lm in aircraft.lumped]
        nl = len(nodes)
        ids = np.concatenate([6 * k + np.arange(6) for k in nodes]).tolist()
        rids = np.concatenate([4 * k + np.arange(4) for k in nodes]).tolist()
        QL, QdL, QddL = gather(qf, ids, 6), gather(qdf, ids, 6), gather(qddf, ids, 6)
        QRL = gather(qr, rids, 4)
        LM = ca.DM(lumped)
        RL = nf["lumped"].map(nl)(QL, QdL, QddL, QRL, LM, ca.repmat(env, 1, nl))
        AL = sp.csr_matrix((np.ones(len(ids)), (np.asarray(ids), np.arange(len(ids)))),
                           shape=(6 * nn, 6 * nl))
        r_full = r_full + ca.mtimes(_dm(AL), ca.vec(RL))
        LT, LV = nf["lumped_energy"].map(nl)(QL, QdL, QRL, LM, ca.repmat(env, 1, nl))
        T_tot += ca.sum2(LT)
        V_tot += ca.sum2(LV)

    # nodal loads
    Qn = nf["loads"].map(nn)(ca.reshape(qf, 6, nn), ca.reshape(qr, 4, nn),
                             ca.reshape(f_dead, 6, nn), ca.reshape(f_fol, 6, nn))
    r_full = r_full - ca.vec(Qn)
    r = ca.mtimes(P.T, r_full)

    residual = ca.Function("beam_residual", [q, qd, qdd, qr, env, f_dead, f_fol], [r],
                           ["q", "qd", "qdd", "qr", "env", "f_dead", "f_fol"], ["r"])
    energy = ca.Function("beam_energy", [q, qd, qr, env], [T_tot, U_tot, V_tot],
                         ["q", "qd", "qr", "env"], ["T", "U", "V"])
    dissipation = ca.Function("beam_dissipation", [q, qd, qr],
                              [ca.sum2(ef["dissipation"].map(ne)(Qe, Qde, QRe, PR))],
                              ["q", "qd", "qr"], ["D"])
    g_, k_ = ef["strain"].map(ne)(Qe, QRe, PR)
    strains = ca.Function("beam_strains", [q, qr], [g_, k_], ["q", "qr"], ["gamma", "kappa"])
    if expand:
        residual, energy, strains = residual.expand(), energy.expand(), strains.expand()
        dissipation = dissipation.expand()
    return BeamModel(aircraft, dofs, props, lumped, residual, energy, dissipation, strains)
