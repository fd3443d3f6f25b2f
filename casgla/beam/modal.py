"""Modal analysis of the structure about any static equilibrium.

``K phi = omega^2 M phi`` with the exact tangent stiffness ``K = dr/dq`` and mass matrix
``M = dr/dqdd`` (CasADi Jacobians). Modes are labelled by the strain-energy share of each
strain component (axial, shear, torsion, out-of-plane bending, in-plane bending), which
does not depend on the axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from casgla.beam.model import BeamModel
from casgla.beam.static import NodalLoads, StaticResult, rebase

__all__ = ["ModalResult", "modal_analysis", "structural_matrices"]

KINDS = ("axial", "shear", "torsion", "bending-out", "bending-in")


@dataclass(frozen=True)
class ModalResult:
    """Natural frequencies and mode shapes.

    Attributes
    ----------
    omega : ndarray, shape (k,)
        Natural frequencies [rad/s], ascending.
    shapes : ndarray, shape (n_free, k)
        Mass-normalised mode shapes (free coordinates).
    labels : tuple of str
        e.g. ``"bending-out 1"``, ``"torsion 1"``.
    energy_share : ndarray, shape (k, 5)
        Strain-energy fraction of axial, shear, torsion, out-of-plane and in-plane bending.
    """

    omega: np.ndarray
    shapes: np.ndarray
    labels: tuple[str, ...]
    energy_share: np.ndarray

    @property
    def frequency_hz(self) -> np.ndarray:
        return self.omega / (2 * np.pi)


def structural_matrices(model: BeamModel, state: StaticResult | None = None, *,
                        loads: NodalLoads | None = None, gravity: bool | float = False
                        ) -> tuple[sp.csc_matrix, sp.csc_matrix]:
    """Tangent stiffness and mass matrices (sparse) at ``state`` (default undeformed)."""
    nn = model.aircraft.n_nodes
    loads = loads or NodalLoads.zeros(nn)
    if state is None:
        q, qr = model.q0(), model.identity_ref()
    else:
        q, qr = rebase(model, state.q, state.qr)
    n = model.n
    qs, a = ca.MX.sym("q", n), ca.MX.sym("a", n)
    z = ca.DM.zeros(n)
    env = model.env(gravity=gravity)
    args = (qr, env, loads.dead.ravel(), loads.follower.ravel())
    r = model.residual(qs, z, a, *args)
    f = ca.Function("KM", [qs, a], [ca.jacobian(r, qs), ca.jacobian(r, a)]).expand()
    K, M = f(q, np.zeros(n))
    return sp.csc_matrix(K.sparse()), sp.csc_matrix(M.sparse())


def strain_operator(model: BeamModel, q: np.ndarray, qr: np.ndarray) -> np.ndarray:
    qs = ca.MX.sym("q", model.n)
    g, k = model.strains(qs, qr)
    eps = ca.vertcat(ca.vec(g), ca.vec(k))
    return np.asarray(ca.Function("B", [qs], [ca.jacobian(eps, qs)])(q))


def modal_analysis(model: BeamModel, state: StaticResult | None = None, *, n_modes: int = 10,
                   loads: NodalLoads | None = None, gravity: bool | float = False
                   ) -> ModalResult:
    """Lowest ``n_modes`` modes about ``state`` (undeformed if omitted).

    Parameters
    ----------
    model : BeamModel
    state : StaticResult, optional
        Equilibrium to linearise about; ``loads``/``gravity`` must be those it was solved
        with (they enter the tangent stiffness).
    n_modes : int
        Number of modes (1 <= n_modes < n_free).
    """
    n = model.n
    if not isinstance(n_modes, int) or not (1 <= n_modes < n):
        raise ValueError(f"n_modes: must be an integer in 1..{n - 1}, got {n_modes!r}")
    K, M = structural_matrices(model, state, loads=loads, gravity=gravity)
    symmetric = abs(K - K.T).max() <= 1e-10 * abs(K).max()
    if n <= 3000:
        Kd, Md = K.toarray(), M.toarray()
        if symmetric:
            w2, V = sl.eigh(Kd, Md, subset_by_index=[0, n_modes - 1])
        else:
            w2, V = sl.eig(Kd, Md)
            w2, V = w2.real, V.real
    else:
        w2, V = spla.eigs(K, k=n_modes, M=M, sigma=0.0) if not symmetric else spla.eigsh(
            K, k=n_modes, M=M, sigma=0.0)
        w2, V = w2.real, V.real
    order = np.argsort(w2)[:n_modes]
    w2, V = w2[order], V[:, order]
    if np.any(w2 < -1e-8 * max(1.0, abs(w2).max())):
        raise ValueError(f"equilibrium is statically unstable: eigenvalue omega^2 = {w2.min():.3e}")
    omega = np.sqrt(np.clip(w2, 0.0, None))
    Md = M.toarray() if sp.issparse(M) else M
    V = V / np.sqrt(np.einsum("ik,ij,jk->k", V, Md, V))

    q, qr = (model.q0(), model.identity_ref()) if state is None else rebase(model, state.q,
                                                                                state.qr)
    B = strain_operator(model, q, qr)
    ne = model.aircraft.n_elements
    C = model.aircraft.stiffness
    L = model.aircraft.lengths
    share = np.zeros((n_modes, 5))
    for k in range(n_modes):
        de = (B @ V[:, k]).reshape(2, ne, 3, order="C")  # [gamma|kappa], element, component
        d6 = np.concatenate([de[0], de[1]], axis=1)  # (ne, 6)
        e = 0.5 * L[:, None] * d6 * np.einsum("eij,ej->ei", C, d6)
        comp = e.sum(axis=0)
        share[k] = [comp[0], comp[1] + comp[2], comp[3], comp[4], comp[5]]
        share[k] /= max(share[k].sum(), 1e-300)
    counts: dict[str, int] = {}
    labels = []
    for k in range(n_modes):
        kind = KINDS[int(np.argmax(share[k]))]
        counts[kind] = counts.get(kind, 0) + 1
        labels.append(f"{kind} {counts[kind]}")
    return ModalResult(omega, V, tuple(labels), share)
