"""Independent Ritz-Galerkin model of the static aeroelasticity of a clamped swept wing.

The reference of the swept-wing divergence checks (tests/test_geometry.py,
studies/swept_wing). Written from the classical equations, not from casgla's code
(Bisplinghoff, Ashley & Halfman, *Aeroelasticity*, 1955, sec. 8-5; Hodges & Pierce,
*Introduction to Structural Dynamics and Aeroelasticity*, 2011, sec. 5.5): a straight
beam of length L swept by Lambda (tip aft positive), bending w(s) and twist theta(s) (nose
up), with strip theory normal to the beam. A section sees the normal velocity
U cos(Lambda) theta - U sin(Lambda) w' and the chordwise speed U cos(Lambda), so per unit
length of the beam

    L'(s) = q cl_alpha c_n cos^2(Lambda) (theta - tan(Lambda) w'),   M'(s) = e L'(s)

with q = rho U^2 / 2, c_n the chord normal to the beam and e = b (a + 1/2) the distance of
the aerodynamic centre ahead of the elastic axis. The virtual work
int EI w'' dw'' + GJ theta' dtheta' = int L' (dw + e dtheta) with polynomial trial
functions (w = sum a_i xi^(i+1), theta = sum b_j xi^j, xi = s / L: clamped at the root)
gives K x = q A x; divergence is the smallest positive real q. Dihedral is a rotation
about the free stream: at zero angle of attack it changes nothing.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def divergence_speed(*, span: float, sweep: float, EI: Callable, GJ: Callable,
                     chord_n: Callable, a: float, cl_alpha: float, rho: float,
                     n: int = 8, n_gauss: int = 48) -> float | None:
    """Divergence speed [m/s] (None: no positive real divergence pressure).

    ``EI``, ``GJ``, ``chord_n`` are functions of xi in [0, 1] (vectorised); ``sweep`` [rad].
    """
    x, wq = np.polynomial.legendre.leggauss(n_gauss)
    xi, wq = 0.5 * (x + 1), 0.5 * wq * span  # ds = L dxi
    p = np.arange(2, n + 2)  # bending exponents
    r = np.arange(1, n + 1)  # twist exponents
    phi = xi[:, None] ** p
    dphi = p * xi[:, None] ** (p - 1) / span
    ddphi = p * (p - 1) * xi[:, None] ** (p - 2) / span**2
    psi = xi[:, None] ** r
    dpsi = r * xi[:, None] ** (r - 1) / span
    c = chord_n(xi)
    e = 0.5 * c * (a + 0.5)
    k = cl_alpha * c * np.cos(sweep) ** 2
    K = np.zeros((2 * n, 2 * n))
    K[:n, :n] = ddphi.T @ ((wq * EI(xi))[:, None] * ddphi)
    K[n:, n:] = dpsi.T @ ((wq * GJ(xi))[:, None] * dpsi)
    A = np.zeros((2 * n, 2 * n))
    t = np.tan(sweep)
    A[:n, :n] = -t * phi.T @ ((wq * k)[:, None] * dphi)
    A[:n, n:] = phi.T @ ((wq * k)[:, None] * psi)
    A[n:, :n] = -t * psi.T @ ((wq * k * e)[:, None] * dphi)
    A[n:, n:] = psi.T @ ((wq * k * e)[:, None] * psi)
    mu = np.linalg.eigvals(np.linalg.solve(K, A))
    real = mu[(np.abs(mu.imag) <= 1e-9 * np.abs(mu)) & (mu.real > 0)].real
    if not real.size:
        return None
    q = 1.0 / real.max()
    return float(np.sqrt(2 * q / rho))
