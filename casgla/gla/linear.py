"""Linear closed loops of a GLA controller: with the reduced model and with the full-order
descriptor model.

Both loops are ``plant + actuator [δ, δ̇] (δ̈ = u) + controller`` with positive feedback
``u = K(s) y``; the gust drives every strip's column of ``Bg`` with the strip's own delay
(:class:`casgla.gust.GustField`).

* reduced model: an explicit state space, simulated by ``scipy.signal.lsim`` (matrix
  exponential with linear interpolation of the gust between samples: exact for a
  piecewise-linear gust, unconditionally stable for stiff controller poles);
* full order: ``E_a X' = A_a X + B_a w_g`` with ``X = [dx, δ, δ̇, x_K]``, sparse, by
  fixed-step BDF2 with one sparse LU of ``(3/2) E_a - h A_a`` (L-stable, second order;
  the first step is implicit Euler). The step error is ``O((ω h)²)``: at ``h = 2 ms``
  and 40 rad/s below 1e-3 relative.
"""

from __future__ import annotations

import time

import control as ct
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.signal import lsim

from casgla.gla.design import GLADesign
from casgla.gla.response import GLAResponse
from casgla.gust import GustField

__all__ = ["descriptor_loop", "rom_closed_loop", "simulate_linear", "simulate_rom",
           "uniform_grid"]


def uniform_grid(t: np.ndarray) -> np.ndarray:
    """``t`` as a float array if it is uniform and increasing (ValueError otherwise)."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 3:
        raise ValueError("t [s]: need a 1-D grid of >= 3 times")
    dt = np.diff(t)
    if np.any(dt <= 0) or np.ptp(dt) > 1e-9 * max(1.0, abs(t[-1])):
        raise ValueError("t [s]: the grid must be uniform and increasing")
    return t


def _gust(gust: GustField | None, t: np.ndarray, n_strips: int) -> np.ndarray:
    if gust is None:
        return np.zeros((t.size, n_strips))
    if gust.x.shape != (n_strips,):
        raise ValueError(f"gust: the gust field needs one position per strip ({n_strips}); "
                         f"build it with x=model.strip_le_x")
    return np.asarray(gust.velocity(t), dtype=float).reshape(t.size, n_strips)


def _row(names, C, name, what):
    names = list(names)
    if name not in names:
        raise ValueError(f"{what}: unknown output {name!r}; outputs are {names}")
    return np.asarray(C, dtype=float)[names.index(name)]


def rom_closed_loop(design: GLADesign, rom, *, closed: bool = True, hinge=None
                    ) -> ct.StateSpace:
    """The reduced model with actuator and controller as one named state space.

    States ``[eta, delta, delta_dot, x_K]``; inputs ``w_g_<i>`` (one per strip) [m/s];
    outputs the reduced model's outputs, then ``delta`` [rad], ``delta_dot`` [rad/s],
    ``delta_ddot`` [rad/s^2] and, with ``hinge`` (:class:`casgla.hinge.LinearOutputs` on the
    reduced states), ``hinge_moment`` [N m] of the driven surface.
    ``closed=False``: the controller is disconnected (δ = 0).
    """
    A = np.asarray(rom.A, dtype=float)
    m = A.shape[0]
    s = design.surface
    bc, bc1, bc2 = (np.asarray(b, dtype=float)[:, s] for b in (rom.Bc, rom.Bc1, rom.Bc2))
    Bg = np.asarray(rom.Bg, dtype=float)
    C = np.asarray(rom.C, dtype=float)
    cy = _row(rom.output_names, C, design.measurement, "measurement")
    Ak, Bk, Ck, Dk = design.matrices()
    if not closed:
        Bk, Ck, Dk = 0 * Bk, 0 * Ck, 0 * Dk
    k = Ak.shape[0]
    n = m + 2 + k
    Acl = np.zeros((n, n))
    # u = Ck xk + Dk cy eta
    Acl[:m, :m] = A + np.outer(bc2, Dk[0, 0] * cy)
    Acl[:m, m] = bc
    Acl[:m, m + 1] = bc1
    Acl[:m, m + 2:] = np.outer(bc2, Ck[0])
    Acl[m, m + 1] = 1.0
    Acl[m + 1, :m] = Dk[0, 0] * cy
    Acl[m + 1, m + 2:] = Ck[0]
    Acl[m + 2:, :m] = np.outer(Bk[:, 0], cy)
    Acl[m + 2:, m + 2:] = Ak
    Bcl = np.vstack([Bg, np.zeros((2 + k, Bg.shape[1]))])
    ny = C.shape[0]
    Ccl = np.zeros((ny + 3, n))
    Ccl[:ny, :m] = C
    Ccl[ny, m] = 1.0
    Ccl[ny + 1, m + 1] = 1.0
    Ccl[ny + 2, :m] = Dk[0, 0] * cy
    Ccl[ny + 2, m + 2:] = Ck[0]
    states = ([f"eta_{i}" for i in range(m)] + ["delta", "delta_dot"]
              + [f"xk_{i}" for i in range(k)])
    Dcl = np.zeros((ny + 3, Bg.shape[1]))
    names = list(rom.output_names) + ["delta", "delta_dot", "delta_ddot"]
    if hinge is not None:
        if hinge.C.shape[1] != m:
            raise ValueError(f"hinge: rows over {hinge.C.shape[1]} states, the reduced model "
                             f"has {m} (project them: LinearOutputs.project(rom.V))")
        # H = c eta + dc δ + dc1 δ̇ + dc2 δ̈ + dg w, with δ̈ the controller output row
        row = np.zeros(n)
        row[:m] = hinge.C[s]
        row[m], row[m + 1] = hinge.Dc[s, s], hinge.Dc1[s, s]
        row += hinge.Dc2[s, s] * Ccl[ny + 2]
        Ccl = np.vstack([Ccl, row])
        Dcl = np.vstack([Dcl, hinge.Dg[s]])
        names.append("hinge_moment")
    return ct.ss(Acl, Bcl, Ccl, Dcl, inputs=[f"w_g_{i}" for i in range(Bg.shape[1])],
                 outputs=names, states=states, name="rom_closed_loop")


def simulate_rom(design: GLADesign, rom, t: np.ndarray, *, gust: GustField | None,
                 closed: bool = True, hinge=None) -> GLAResponse:
    """Gust response of the reduced model with (or without) the controller.

    Parameters
    ----------
    design : GLADesign
    rom : reduced model (fields ``A, Bc, Bc1, Bc2, Bg, C, output_names``)
    t : ndarray (nt,)
        Uniform output grid [s]; the gust is interpolated linearly between samples.
    gust : GustField or None
        Gust per strip (``x`` one per strip).
    closed : bool
        Connect the controller (False: open loop).
    hinge : casgla.hinge.LinearOutputs, optional
        Hinge-moment rows on the reduced states: adds ``outputs["hinge_moment"]`` [N m].
    """
    t = uniform_grid(t)
    sys = rom_closed_loop(design, rom, closed=closed, hinge=hinge)
    w = _gust(gust, t, sys.ninputs)
    t0 = time.perf_counter()
    _, y, _ = lsim((np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C),
                    np.asarray(sys.D)), w, t - t[0])
    wall = time.perf_counter() - t0
    y = np.atleast_2d(y)
    names = list(sys.output_labels)
    extra = {nm: y[:, names.index(nm)] for nm in rom.output_names
             if nm not in ("tip_z", "root_moment")}
    if hinge is not None:
        extra["hinge_moment"] = y[:, names.index("hinge_moment")]
    return GLAResponse(t, y[:, names.index("tip_z")], y[:, names.index("root_moment")],
                       y[:, names.index("delta")], y[:, names.index("delta_dot")],
                       y[:, names.index("delta_ddot")], w[:, 0], "rom", closed, wall,
                       outputs=extra)


def _descriptor(design: GLADesign, lin, closed: bool):
    """Sparse ``(E_a, A_a, B_a)`` of the full-order loop and the output rows."""
    s = design.surface
    n = lin.n
    bc = lin.Bc.tocsc()[:, s]
    bc1 = lin.Bc1.tocsc()[:, s]
    bc2 = lin.Bc2.tocsc()[:, s]
    cy = _row(lin.output_names, lin.C, design.measurement, "measurement")
    Ak, Bk, Ck, Dk = design.matrices()
    if not closed:
        Bk, Ck, Dk = 0 * Bk, 0 * Ck, 0 * Dk
    k = Ak.shape[0]
    cy_s = sp.csr_matrix(cy[None, :])
    d = float(Dk[0, 0])
    # u = Ck xk + d cy dx
    A11 = lin.A + d * (bc2 @ cy_s)
    top = sp.hstack([A11, bc, bc1, bc2 @ sp.csr_matrix(Ck)])
    r_delta = sp.hstack([sp.csr_matrix((1, n)), sp.csr_matrix([[0.0, 1.0]]),
                         sp.csr_matrix((1, k))])
    r_rate = sp.hstack([d * cy_s, sp.csr_matrix((1, 2)), sp.csr_matrix(Ck)])
    r_k = sp.hstack([sp.csr_matrix(Bk) @ cy_s, sp.csr_matrix((k, 2)), sp.csr_matrix(Ak)])
    Aa = sp.vstack([top, r_delta, r_rate, r_k], format="csc")
    Ea = sp.block_diag([lin.E, sp.identity(2 + k)], format="csc")
    Ba = sp.vstack([lin.Bg, sp.csr_matrix((2 + k, lin.Bg.shape[1]))], format="csc")
    return Ea, Aa, Ba, cy, (Ck, d), k


def descriptor_loop(design: GLADesign, lin, *, closed: bool = True):
    """The full-order loop ``E_a X' = A_a X + B_a w_g``, ``X = [dx, δ, δ̇, x_K]`` (sparse).

    Returns ``(E_a, A_a, B_a, c_y, (C_K, D_K), k)``: the descriptor matrices, the
    measurement row, the controller's output map (``δ̈ = C_K x_K + D_K c_y dx``) and its
    order. ``closed=False``: the controller is disconnected (δ = 0).
    """
    return _descriptor(design, lin, closed)


def simulate_linear(design: GLADesign, lin, t: np.ndarray, *, gust: GustField | None,
                    closed: bool = True, substeps: int = 1, hinge=None) -> GLAResponse:
    """Gust response of the full-order linear (descriptor) model with the controller.

    Parameters
    ----------
    design : GLADesign
    lin : casgla.linearise.LinearModel
    t : ndarray (nt,)
        Uniform output grid [s].
    gust : GustField or None
    closed : bool
        Connect the controller (False: open loop).
    substeps : int
        BDF2 steps per output interval (>= 1); the step is ``h = dt / substeps``.
    hinge : casgla.hinge.LinearOutputs, optional
        Hinge-moment rows on the states of ``lin``: adds ``outputs["hinge_moment"]``
        [N m].
    """
    t = uniform_grid(t)
    if not isinstance(substeps, int) or substeps < 1:
        raise ValueError(f"substeps [-]: must be an integer >= 1, got {substeps!r}")
    Ea, Aa, Ba, cy, (Ck, d), k = _descriptor(design, lin, closed)
    h = (t[1] - t[0]) / substeps
    tf = t[0] + h * np.arange((t.size - 1) * substeps + 1)
    w = _gust(gust, tf, lin.Bg.shape[1])
    t0 = time.perf_counter()
    n_a = Ea.shape[0]
    lu1 = spla.splu((Ea - h * Aa).tocsc())
    lu2 = spla.splu((1.5 * Ea - h * Aa).tocsc())
    X = np.zeros((tf.size, n_a))
    X[1] = lu1.solve(Ea @ X[0] + h * (Ba @ w[1]))
    for i in range(2, tf.size):
        X[i] = lu2.solve(Ea @ (2.0 * X[i - 1] - 0.5 * X[i - 2]) + h * (Ba @ w[i]))
    wall = time.perf_counter() - t0
    if not np.all(np.isfinite(X)):
        raise RuntimeError("simulate_linear: the BDF2 solution is not finite")
    X = X[::substeps]
    n = lin.n
    dx = X[:, :n]
    xk = X[:, n + 2:]
    u = dx @ cy * d + (xk @ Ck[0] if k else 0.0)
    names = list(lin.output_names)
    Y = dx @ np.asarray(lin.C).T
    extra = {nm: Y[:, i] for i, nm in enumerate(names) if nm not in ("tip_z", "root_moment")}
    if hinge is not None:
        s = design.surface
        if hinge.C.shape[1] != n:
            raise ValueError(f"hinge: rows over {hinge.C.shape[1]} states, the model has {n}")
        extra["hinge_moment"] = (dx @ hinge.C[s] + hinge.Dc[s, s] * X[:, n]
                                 + hinge.Dc1[s, s] * X[:, n + 1] + hinge.Dc2[s, s] * u
                                 + w[::substeps] @ hinge.Dg[s])
    return GLAResponse(t, Y[:, names.index("tip_z")], Y[:, names.index("root_moment")],
                       X[:, n], X[:, n + 1], u, w[::substeps, 0], "linear", closed, wall,
                       {"method": "BDF2", "step": h, "n_states": n_a}, outputs=extra)
