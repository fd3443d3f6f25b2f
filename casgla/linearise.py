"""Linearisation of the coupled model at an equilibrium: sparse descriptor form.

``E dx' = A dx + Bc d + Bc1 d' + Bc2 d'' + Bg w_g`` with ``x = [q, qd, x_aero]``::

    E = [[I, 0, 0], [0, M, 0], [0, -F_z, I]],   M = d alg / d qdd (structural + added mass)
    A = [[0, I, 0], [-d alg/dx], [d f_aero/dx]]

All blocks are exact CasADi Jacobians. Output rows (:mod:`casgla.outputs`, wing axes): tip
vertical displacement, tip twist (nose up) and root bending moment (tip-up positive on
either wing, whichever way the line is given).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp

from casgla.model import CoupledModel
from casgla.outputs import OUTPUT_NAMES, output_rows, wing_axes
from casgla.trim import TrimResult

__all__ = ["LinearModel", "descriptor_form", "linearise"]


@dataclass(frozen=True)
class LinearModel:
    """Descriptor linear model about an equilibrium (all matrices scipy.sparse CSR).

    Attributes
    ----------
    E, A : sparse (n_x, n_x)
    Bc, Bc1, Bc2 : sparse (n_x, n_surfaces)
        Flap angle, rate and acceleration input matrices.
    Bg : sparse (n_x, n_strips)
        Gust input matrix, one column per strip (vertical gust at its leading edge).
    C : ndarray (3, n_x)
        Output rows: tip vertical displacement [m], tip twist [rad], root bending moment
        [N m].
    output_names : tuple of str
    trim : TrimResult
    """

    E: sp.csr_matrix
    A: sp.csr_matrix
    Bc: sp.csr_matrix
    Bc1: sp.csr_matrix
    Bc2: sp.csr_matrix
    Bg: sp.csr_matrix
    C: np.ndarray
    output_names: tuple[str, ...]
    trim: TrimResult

    @property
    def n(self) -> int:
        return int(self.A.shape[0])

    def output_integrators(self) -> np.ndarray:
        """Indices of states that feed nothing: their columns of ``A`` vanish and of ``E``
        hold only the diagonal 1, and no input drives them (a free aircraft's inertial
        position). They integrate other states and only matter for outputs."""
        A, E = sp.csc_matrix(self.A), sp.csc_matrix(self.E)
        drive = np.asarray(abs(sp.hstack([self.Bc, self.Bc1, self.Bc2, self.Bg])).sum(axis=1)
                           ).ravel()
        out = []
        for j in range(self.n):
            a = A.getcol(j)
            e = E.getcol(j)
            if a.nnz == 0 or not np.any(a.data):
                if e.nnz == 1 and e.indices[0] == j and e.data[0] == 1.0 and drive[j] == 0:
                    out.append(j)
        return np.asarray(out, dtype=int)

    def without_states(self, drop: np.ndarray) -> LinearModel:
        """The model without the states ``drop`` (which must feed no other state, e.g.
        :meth:`output_integrators`); output rows lose their columns."""
        drop = np.asarray(drop, dtype=int)
        keep = np.setdiff1d(np.arange(self.n), drop)
        A, E = sp.csc_matrix(self.A), sp.csc_matrix(self.E)
        if drop.size and (abs(A[keep][:, drop]).sum() > 0 or abs(E[keep][:, drop]).sum() > 0):
            raise ValueError("drop: these states feed other states; they cannot be removed")

        def rows(M):
            return sp.csr_matrix(sp.csr_matrix(M)[keep])

        return LinearModel(sp.csr_matrix(E[keep][:, keep]), sp.csr_matrix(A[keep][:, keep]),
                           rows(self.Bc), rows(self.Bc1), rows(self.Bc2), rows(self.Bg),
                           np.asarray(self.C)[:, keep], self.output_names, self.trim)

    def eigenvalues(self) -> np.ndarray:
        """All finite eigenvalues of the pencil (A, E) [1/s], dense."""
        w = sl.eig(self.A.toarray(), self.E.toarray(), right=False)
        return w[np.isfinite(w)]


def descriptor_form(J: sp.spmatrix, n_x: int, n_z: int, n_u: int, rate_states: np.ndarray
                    ) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
    """Descriptor matrices ``(E, A, B, Bw)`` of a semi-explicit DAE from its Jacobian.

    The DAE is ``x' = F(x, z, u, w)``, ``0 = G(x, z, u, w)`` whose algebraic variables are
    the derivatives of the rate states ``s = x[rate_states]`` (``F_s = z``), as in both model
    families (accelerations). With the Jacobian ``J = d[F; G]/d[x, z, u, w]``::

        rows other than s :  dx' - F_z ds'   =  F_x dx + F_u du + F_w dw
        rows of s         :  G_z ds'         = -G_x dx - G_u du - G_w dw

    Parameters
    ----------
    J : sparse (n_x + n_z, n_x + n_z + n_u + n_w)
    n_x, n_z, n_u : int
    rate_states : ndarray of int (n_z,)
        Indices in ``x`` of the states whose derivatives are ``z`` (in the order of ``z``).
    """
    J = sp.csr_matrix(J)
    s_idx = np.asarray(rate_states, dtype=int)
    if s_idx.shape != (n_z,):
        raise ValueError(f"rate_states: need {n_z} indices, got {s_idx.shape}")
    cut = [0, n_x, n_x + n_z, n_x + n_z + n_u, J.shape[1]]
    Fr, Gr = J[:n_x].tocsc(), J[n_x:].tocsc()
    Fx, Fz, Fu, Fw = (sp.csr_matrix(Fr[:, cut[i]:cut[i + 1]]) for i in range(4))
    Gx, Gz, Gu, Gw = (sp.csr_matrix(Gr[:, cut[i]:cut[i + 1]]) for i in range(4))
    Ez = sp.csr_matrix((np.ones(n_z), (np.arange(n_z), s_idx)), shape=(n_z, n_x))
    Ps = sp.csr_matrix((np.ones(n_z), (s_idx, np.arange(n_z))), shape=(n_x, n_z))
    other = np.ones(n_x)
    other[s_idx] = 0.0
    D = sp.diags(other)
    E = D - D @ Fz @ Ez + Ps @ Gz @ Ez
    return (sp.csr_matrix(E), sp.csr_matrix(D @ Fx - Ps @ Gx), sp.csr_matrix(D @ Fu - Ps @ Gu),
            sp.csr_matrix(D @ Fw - Ps @ Gw))


def linearise(model: CoupledModel, trim: TrimResult) -> LinearModel:
    """Exact linearisation of ``model`` about the equilibrium ``trim`` (the assembled sparse
    Jacobian of :attr:`CoupledModel.assembled`)."""
    n, ns_ = model.n_q, model.n_surfaces
    asm = model.assembled
    lay = asm.layout
    J = asm.jacobian_csc(trim.x, np.zeros(lay.n_z), trim.u, np.zeros(lay.n_strips),
                         model.par(trim.params, trim.qr, trim.gravity))
    E, A, B, Bg = descriptor_form(J, lay.n_x, lay.n_z, lay.n_u, n + np.arange(n))
    C = _output_rows(model, trim)
    return LinearModel(E, A, B[:, :ns_], B[:, ns_:2 * ns_], B[:, 2 * ns_:], Bg, C,
                       OUTPUT_NAMES, trim)


def _output_rows(model: CoupledModel, trim: TrimResult) -> np.ndarray:
    """Rows of :data:`casgla.outputs.OUTPUT_NAMES` in the state ``[q, qd, x_aero]``."""
    C = np.zeros((3, model.n_x))
    C[:, : model.n_q] = output_rows(model.beam, wing_axes(model.aircraft), trim.x[: model.n_q],
                                    trim.qr)
    return C
