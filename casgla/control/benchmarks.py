"""Test plants: seeded random plants, published benchmark problems, closed-form cases and an
aeroelastic-like modal GLA plant.

Published data are from COMPleib (F. Leibfritz, "COMPleib: COnstrained Matrix-optimization
Problem library", Tech. Report, Univ. Trier, 2004; matrices as distributed with the
library, version 1.1), each citing its original source. They are stated as
``x' = A x + B1 w + B u``, ``z = C1 x + D11 w + D12 u``, ``y = C x + D21 w``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from casgla.control.plant import GeneralisedPlant, gla_plant, plant_from_matrices


# --- seeded random plants ----------------------------------------------------------------
def random_plant(seed: int, n: int, *, nw: int = 2, nu: int = 1, nz: int = 2, ny: int = 1,
                 d11: bool = False, n_unstable: int = 1) -> GeneralisedPlant:
    """A seeded random regular plant (D12 full column rank, D21 full row rank).

    Poles: ``n_unstable`` in the right half plane (real parts 0.05…0.5 rad/s), the rest
    stable with real parts −0.05…−5 rad/s; complex pairs for about half of them, imaginary
    parts 0.2…10 rad/s. The modal form is mixed by a random orthogonal-times-diagonal
    similarity (condition number ≤ 10). ``D12 = [0; I] + 0.2 N``, ``D21 = [0, I] + 0.2 N``,
    ``D11 = 0.3 N`` if ``d11``.
    """
    if n < 1:
        raise ValueError(f"n [-]: plant order must be >= 1, got {n}")
    if not (nz >= nu and nw >= ny):
        raise ValueError("random_plant: need nz >= nu and nw >= ny for a regular problem")
    r = np.random.default_rng(seed)
    blocks = []
    k = 0
    n_uns = min(n_unstable, n)
    while k < n:
        unstable = k < n_uns
        re = r.uniform(0.05, 0.5) if unstable else -np.exp(r.uniform(np.log(0.05), np.log(5)))
        if n - k >= 2 and r.random() < 0.5:
            im = np.exp(r.uniform(np.log(0.2), np.log(10.0)))
            blocks.append(np.array([[re, im], [-im, re]]))
            k += 2
        else:
            blocks.append(np.array([[re]]))
            k += 1
    A0 = np.zeros((n, n))
    i = 0
    for b in blocks:
        m = b.shape[0]
        A0[i:i + m, i:i + m] = b
        i += m
    Q, _ = np.linalg.qr(r.standard_normal((n, n)))
    S = np.diag(np.exp(r.uniform(-np.log(10) / 2, np.log(10) / 2, n)))
    T = Q @ S
    A = T @ A0 @ np.linalg.inv(T)
    B1 = r.standard_normal((n, nw))
    B2 = r.standard_normal((n, nu))
    C1 = r.standard_normal((nz, n))
    C2 = r.standard_normal((ny, n))
    D12 = np.vstack([np.zeros((nz - nu, nu)), np.eye(nu)]) + 0.2 * r.standard_normal((nz, nu))
    D21 = np.hstack([np.zeros((ny, nw - ny)), np.eye(ny)]) + 0.2 * r.standard_normal((ny, nw))
    D11 = 0.3 * r.standard_normal((nz, nw)) if d11 else None
    return plant_from_matrices(A, B1, B2, C1, C2, D11, D12, D21)


STRUCTURES = ("d21_zero", "d12_zero", "both_singular", "infimum_zero", "lightly_damped")


def structured_plant(seed: int, n: int, structure: str) -> GeneralisedPlant:
    """A seeded random plant of a singular or otherwise awkward structure.

    ``structure``:

    * ``"d21_zero"`` — noise-free measurement (``D21 = 0``, 1 measurement);
    * ``"d12_zero"`` — no control penalty (``D12 = 0``; 2 performance outputs);
    * ``"both_singular"`` — ``D12 = 0`` and ``D21 = 0``;
    * ``"infimum_zero"`` — every state actuated (``B2`` square, invertible) and measured
      (``y = x``), ``D12 = D21 = 0``: high gain drives ``||F_l||∞`` to 0, so the infimum
      is 0 and not attained;
    * ``"lightly_damped"`` — the poles of :func:`random_plant` with damping ratios
      1e-3…1e-2 on the complex pairs, ``D21 = 0`` (like the noise-free GLA plant).
    """
    if structure not in STRUCTURES:
        raise ValueError(f"structure: must be one of {STRUCTURES}, got {structure!r}")
    r = np.random.default_rng(10_000 + seed)
    base = random_plant(seed, n, nw=2, nu=1, nz=2, ny=1)
    A, B1, B2, C1, C2, D11, D12, D21, D22 = base.blocks()
    if structure == "lightly_damped":
        lam = np.linalg.eigvals(A)
        pairs = sorted({(abs(x.imag), x.real) for x in lam if x.imag > 0})
        A0 = np.zeros((n, n))
        k = 0
        for im, _ in pairs:
            zeta = np.exp(r.uniform(np.log(1e-3), np.log(1e-2)))
            wn = im
            A0[k:k + 2, k:k + 2] = [[-zeta * wn, wn], [-wn, -zeta * wn]]
            k += 2
        for x in lam:
            if abs(x.imag) == 0 and k < n:
                A0[k, k] = x.real
                k += 1
        Q, _ = np.linalg.qr(r.standard_normal((n, n)))
        A = Q @ A0 @ Q.T
        D21 = np.zeros_like(D21)
    elif structure == "d21_zero":
        D21 = np.zeros_like(D21)
    elif structure == "d12_zero":
        D12 = np.zeros_like(D12)
    elif structure == "both_singular":
        D12, D21 = np.zeros_like(D12), np.zeros_like(D21)
    else:  # infimum_zero
        B2 = r.standard_normal((n, n)) + 2.0 * np.eye(n)
        C2 = np.eye(n)
        D12 = np.zeros((C1.shape[0], n))
        D21 = np.zeros((n, B1.shape[1]))
    return plant_from_matrices(A, B1, B2, C1, C2, None, D12, D21)


# --- published benchmarks (COMPleib) -----------------------------------------------------
@dataclass(frozen=True)
class Benchmark:
    """A published plant: name, source, the plant and whether D12/D21 are regular."""

    name: str
    source: str
    plant: GeneralisedPlant
    regular: bool


def _ac4() -> Benchmark:
    # COMPleib AC4: missile autopilot; B. Fares, P. Apkarian, D. Noll, "An augmented
    # Lagrangian method for a class of LMI-constrained problems in robust control theory",
    # Int. J. Control 74(4):348-360, 2001.
    A = [[-0.876, 1, -0.1209, 0], [8.9117, 0, -130.75, 0], [0, 0, -150, 0], [-1, 0, 0, -0.05]]
    B = [[0], [0], [150], [0]]
    C = [[-1, 0, 0, 0], [0, -1, 0, 0]]
    B1 = [[0, 0], [0, 0], [0, 0], [0, 1]]
    C1 = [[-0.25, 0, 0, 3.487], [0, 0, -3, 0]]
    D11 = [[0, 0.25], [0, 0]]
    D12 = [[0], [3]]
    D21 = [[0, 1], [0.01, 0]]
    P = plant_from_matrices(A, B1, B, C1, C, D11, D12, D21)
    return Benchmark("COMPleib AC4", "Fares, Apkarian & Noll 2001 (missile autopilot)", P,
                     True)


_HE_A = np.hstack([
    np.array([[0, 0, 0, 0.99857378005981], [0, 0, 1.0, -0.0031822193414],
              [0, 0, -11.5704956054688, -2.54463768005371],
              [0, 0, 0.43935656547546, -1.99818229675293],
              [0, 0, -2.04089546203613, -0.4589991569519],
              [-32.1036071777344, 0, -0.50335502624512, 2.29785919189453],
              [0.10216116905212, 32.0578308105469, -2.34721755981445, -0.50361156463623],
              [-1.91097259521484, 1.71382904052734, -0.00400543212891, -0.05741119384766]]),
    np.array([[0.05338427424431, 0, 0, 0], [0.0595246553421, 0, 0, 0],
              [-0.0636026263237, 0.10678052902222, -0.09491866827011, 0.00710757449269],
              [0, 0.01665188372135, 0.01846204698086, -0.00118747074157],
              [-0.73502779006958, 0.01925575733185, -0.00459562242031, 0.00212036073208],
              [0, -0.0212158113718, -0.02116791903973, 0.01581159234047],
              [0.83494758605957, 0.02122657001019, -0.0378797352314, 0.00035400385968],
              [0, 0.01398963481188, -0.00090675335377, -0.29051351547241]])])
_HE_B = np.array([
    [0, 0, 0, 0], [0, 0, 0, 0],
    [0.12433505058289, 0.08278584480286, -2.75247764587402, -0.01788876950741],
    [-0.03635892271996, 0.47509527206421, 0.01429074257612, 0],
    [0.30449151992798, 0.01495801657438, -0.49651837348938, -0.20674192905426],
    [0.28773546218872, -0.54450607299805, -0.01637935638428, 0],
    [-0.01907348632812, 0.01636743545532, -0.54453611373901, 0.23484230041504],
    [-4.82063293457031, -0.00038146972656, 0, 0]])


def _he5() -> Benchmark:
    # COMPleib HE5: helicopter (Skogestad & Postlethwaite, "Multivariable Feedback Control",
    # Wiley 1996, Sec. 12.2 data) with 3 disturbances, 4 controls, 2 measurements.
    B1 = np.zeros((8, 3))
    B1[2, 0] = B1[3, 1] = B1[4, 2] = 1.0
    C1 = np.array([[0, 0, 0, 0, 0, 0.0595, 0.05329, -0.9968], [1.0, 0, 0, 0, 0, 0, 0, 0],
                   [0, 1.0, 0, 0, 0, 0, 0, 0], [0, 0, 0, -0.05348, 1.0, 0, 0, 0]])
    C = np.array([[0, 0, 1.0, 0, 0, 0, 0, 0], [0, 0, 0, 1.0, 0, 0, 0, 0]])
    D21 = np.array([[0.01, 0, 0], [0, 0.01, 0]])
    P = plant_from_matrices(_HE_A, B1, _HE_B, C1, C, np.zeros((4, 3)), np.eye(4), D21)
    return Benchmark("COMPleib HE5", "Skogestad & Postlethwaite 1996 Sec. 12.2 (helicopter)",
                     P, True)


def _ac2() -> Benchmark:
    # COMPleib AC2 (AC1 with C1, D12 of the regulator problem): Y. S. Hung and
    # A. G. J. MacFarlane, "Multivariable Feedback: A Quasi-Classical Approach", LNCIS,
    # Springer 1982 (aircraft). D21 = 0: singular output-feedback problem.
    A = [[0, 0, 1.132, 0, -1], [0, -0.0538, -0.1712, 0, 0.0705], [0, 0, 0, 1, 0],
         [0, 0.0485, 0, -0.8556, -1.013], [0, -0.2909, 0, 1.0532, -0.6859]]
    B = [[0, 0, 0], [-0.12, 1, 0], [0, 0, 0], [4.419, 0, -1.665], [1.575, 0, -0.0732]]
    C = [[1, 0, 0, 0, 0], [0, 1, 0, 0, 0], [0, 0, 1, 0, 0]]
    B1 = [[0.03593, 0, 0.01672], [0, 0.00989, 0], [0, -0.07548, 0], [0, 0, 0.05635],
          [0.00145, 0, 0.06743]]
    C1 = np.zeros((5, 5))
    C1[0, 1] = C1[1, 2] = 1.0
    C1 /= np.sqrt(2.0)
    D12 = np.zeros((5, 3))
    D12[2, 0] = D12[3, 1] = D12[4, 2] = 1.0
    D12 /= np.sqrt(2.0)
    P = plant_from_matrices(A, B1, B, C1, C, None, D12, np.zeros((3, 3)))
    return Benchmark("COMPleib AC2", "Hung & MacFarlane 1982 (aircraft), D21 = 0", P, False)


_AC15_A = [[-0.037, 0.0123, 0.00055, -1], [0, 0, 1, 0], [-6.37, 0, -0.23, 0.0618],
           [1.25, 0, 0.016, -0.0457]]
_AC15_B = [[0.00084, 0.000236], [0, 0], [0.08, 0.804], [-0.0862, -0.0665]]


def _ac15_c1_d12():
    C1 = np.vstack([np.eye(4), np.zeros((2, 4))])
    D12 = np.vstack([np.zeros((4, 2)), np.eye(2)])
    return C1, D12


def _ac15() -> Benchmark:
    # COMPleib AC15: Mach 2.7 supersonic transport; L. F. Miller, R. G. Cochran,
    # J. W. Howze, "Output feedback stabilization by minimization of a spectral radius
    # functional", IEEE TAC 19:257-258, 1974 (as cited by COMPleib). D21 = 0.
    C = [[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    C1, D12 = _ac15_c1_d12()
    P = plant_from_matrices(_AC15_A, np.eye(4), _AC15_B, C1, C, None, D12, np.zeros((3, 4)))
    return Benchmark("COMPleib AC15", "Miller, Cochran & Howze 1974 (SST), D21 = 0", P, False)


def _ac16() -> Benchmark:
    # COMPleib AC16: AC15 with the full state measured (C = I, D21 = 0): a state-feedback
    # problem, regular for the Riccati state-feedback branch.
    C1, D12 = _ac15_c1_d12()
    P = plant_from_matrices(_AC15_A, np.eye(4), _AC15_B, C1, np.eye(4), None, D12,
                            np.zeros((4, 4)))
    return Benchmark("COMPleib AC16", "AC15 with full state measured (state feedback)", P,
                     False)


def _he1() -> Benchmark:
    # COMPleib HE1: longitudinal VTOL helicopter; S. N. Singh, A. A. R. Coelho, "Nonlinear
    # control of mismatched uncertain linear systems and application to control of
    # aircraft", J. Dyn. Syst. Meas. Control 106:203-210, 1984. D21 = 0.
    A = [[-0.0366, 0.0271, 0.0188, -0.4555], [0.0482, -1.01, 0.0024, -4.0208],
         [0.1002, 0.3681, -0.707, 1.42], [0, 0, 1, 0]]
    B = [[0.4422, 0.1761], [3.5446, -7.5922], [-5.52, 4.49], [0, 0]]
    C = [[0, 1, 0, 0]]
    B1 = [[0.04678, 0], [0.04572, 0.00988], [0.04369, 0.00111], [-0.02179, 0]]
    C1 = np.array([[2, 0, 0, 0], [0, 1, 0, 0]]) / np.sqrt(2.0)
    D12 = np.eye(2) / np.sqrt(2.0)
    P = plant_from_matrices(A, B1, B, C1, C, None, D12, np.zeros((1, 2)))
    return Benchmark("COMPleib HE1", "Singh & Coelho 1984 (VTOL helicopter), D21 = 0", P,
                     False)


def compleib_plant(path) -> Benchmark:
    """A COMPleib problem from a ``.npz`` written by ``studies/compleib/convert.py``.

    COMPleib (Leibfritz 2004) is not shipped with casgla; the file holds the problem's
    matrices under COMPleib's names (``A, B1, B, C1, C, D11, D12, D21``) and ``source``.
    Empty ``B1``/``C1`` (problems stated for stabilisation only) raise ``ValueError``.
    """
    from pathlib import Path

    path = Path(path)
    d = np.load(path)
    A = d["A"]

    def get(k, shape):
        m = np.asarray(d[k], dtype=float)
        return np.zeros(shape) if m.size == 0 else m.reshape(shape)

    B1, B, C1, C = d["B1"], d["B"], d["C1"], d["C"]
    if B1.size == 0 or C1.size == 0:
        raise ValueError(f"{path.stem}: no B1 or C1 (not an H∞ problem)")
    nw, nu, nz, ny = B1.shape[1], B.shape[1], C1.shape[0], C.shape[0]
    P = plant_from_matrices(A, B1, B, C1, C, get("D11", (nz, nw)), get("D12", (nz, nu)),
                            get("D21", (ny, nw)))
    b = P.blocks()
    regular = bool(np.linalg.matrix_rank(b.D12) == nu and np.linalg.matrix_rank(b.D21) == ny)
    return Benchmark(f"COMPleib {path.stem}", str(d["source"]), P, regular)


def benchmarks() -> tuple[Benchmark, ...]:
    """All sourced benchmark problems (regular first)."""
    return (_ac4(), _he5(), _ac16(), _ac2(), _ac15(), _he1())


# --- closed-form problems ----------------------------------------------------------------
def scalar_output_feedback(a: float) -> GeneralisedPlant:
    """``x' = a x + w1 + u``, ``z = [x; u]``, ``y = x + w2``; γ* = a + sqrt(a² + 2).

    Derivation (Glover–Doyle conditions, all scalars): with ``q = 1 - γ⁻²`` the X∞ and
    Y∞ equations are both ``2 a X - q X² + 1 = 0``, stabilising root
    ``X = Y = (a + s)/q``, ``s = sqrt(a² + q)`` (needs ``a² + q > 0``). The coupling
    ``X Y < γ²`` is ``a + s < γ q``; squaring (``γq - a > 0`` on the feasible branch) and
    dividing by ``q`` gives ``γ² - 2aγ - 2 > 0``, i.e. ``γ > a + sqrt(a² + 2)``, and
    ``a² + q > 0`` holds there for every ``a``. So γ* = a + sqrt(a² + 2) (√2 for a = 0).
    """
    return plant_from_matrices([[a]], [[1.0, 0.0]], [[1.0]], [[1.0], [0.0]], [[1.0]],
                               None, [[0.0], [1.0]], [[0.0, 1.0]])


def scalar_output_feedback_gamma(a: float) -> float:
    """γ* of :func:`scalar_output_feedback`."""
    return float(a + np.sqrt(a * a + 2.0))


def scalar_state_feedback(a: float, b1: float, b2: float, c: float) -> GeneralisedPlant:
    """``x' = a x + b1 w + b2 u``, ``z = [c x; u]``, ``y = x`` (a < 0).

    Derivation: with static ``u = -k x`` the loop is ``b1 [c; -k] / (s - a + b2 k)``,
    whose gain peaks at ω = 0: ``γ(k)² = b1² (c² + k²)/(b2 k - a)²``. Its stationary
    point ``-a k - b2 c² = 0`` gives ``k = -b2 c²/a`` (stabilising for a < 0) and
    ``γ*² = b1² c² / (a² + b2² c²)``. The X∞ Hamiltonian condition
    ``a² + c² (b2² - b1²/γ²) > 0`` gives the same bound, so no dynamic or
    full-information controller does better.
    """
    return plant_from_matrices([[a]], [[b1]], [[b2]], [[c], [0.0]], [[1.0]], None,
                               [[0.0], [1.0]], [[0.0]])


def scalar_state_feedback_gamma(a: float, b1: float, b2: float, c: float) -> float:
    """γ* of :func:`scalar_state_feedback` (a < 0)."""
    return float(abs(b1 * c) / np.sqrt(a * a + b2 * b2 * c * c))


def parrott_plant(D11) -> GeneralisedPlant:
    """A plant whose γ* is set by its feedthrough: Parrott's theorem.

    ``D12 = [0; 1]``, ``D21 = [0, 1]`` (2×2 D11), one stable state coupled to nothing
    that reaches z. Then ``F_l = D11 + D12 D_K D21`` can change only the (2, 2) entry, and
    the smallest achievable norm is ``max(σ̄[d11, d12], σ̄[d11; d21])`` (Parrott 1978), a
    bound the static ``D_K = -d22 + d21 d11 d12 / (γ² - d11²)`` attains.
    """
    D11 = np.asarray(D11, dtype=float)
    return plant_from_matrices([[-1.0]], [[1.0, 0.0]], [[1.0]], [[0.0], [0.0]], [[0.0]],
                               D11, [[0.0], [1.0]], [[0.0, 1.0]])


def parrott_gamma(D11) -> float:
    """γ* of :func:`parrott_plant`."""
    D = np.asarray(D11, dtype=float)
    return float(max(np.linalg.norm(D[0, :]), np.linalg.norm(D[:, 0])))


# --- aeroelastic-like modal plant --------------------------------------------------------
def aeroelastic_modal_plant(seed: int = 0, *, n_modes: int = 3, n_gust: int = 3,
                            Kc: float = 1.0, noise: float | None = None,
                            **kwargs) -> GeneralisedPlant:
    """A GLA plant shaped like the paper's ROM, with the double-integrator flap actuator.

    ``n_modes`` lightly damped structural modes (real 2×2 blocks, frequencies 2…40
    rad/s, damping ratios 2…8 %) and ``n_gust`` real gust (Küssner-like) poles −0.5…−8
    rad/s that do not feed back; flap derivatives ``Bc, Bc1, Bc2`` and gust input ``Bg``
    seeded random; measurement and performance: the wing-tip displacement ``C_tip`` [m]
    (modal displacements only). Extra keyword arguments go to :func:`gla_plant`.
    """
    r = np.random.default_rng(seed)
    m = 2 * n_modes + n_gust
    A = np.zeros((m, m))
    om = np.sort(np.exp(r.uniform(np.log(2.0), np.log(40.0), n_modes)))
    ze = r.uniform(0.02, 0.08, n_modes)
    for i, (w, z) in enumerate(zip(om, ze, strict=True)):
        # modal coordinates [q, q'/ω]: x' = [[0, ω], [-ω, -2ζω]] x
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = [[0.0, w], [-w, -2.0 * z * w]]
    pg = -np.sort(np.exp(r.uniform(np.log(0.5), np.log(8.0), n_gust)))
    A[2 * n_modes:, 2 * n_modes:] = np.diag(pg)
    # gust states drive the structural modes (aero lag), not vice versa
    A[1:2 * n_modes:2, 2 * n_modes:] = r.standard_normal((n_modes, n_gust)) * om[:, None]
    Bg = np.zeros(m)
    Bg[1:2 * n_modes:2] = 0.2 * r.standard_normal(n_modes) * om
    Bg[2 * n_modes:] = -pg
    Bc = np.zeros(m)
    Bc[1:2 * n_modes:2] = r.standard_normal(n_modes) * om
    Bc1 = np.zeros(m)
    Bc1[1:2 * n_modes:2] = 0.05 * r.standard_normal(n_modes)
    Bc2 = np.zeros(m)
    Bc2[1:2 * n_modes:2] = 0.002 * r.standard_normal(n_modes)
    C_tip = np.zeros((1, m))
    C_tip[0, 0:2 * n_modes:2] = 0.1 * np.abs(r.standard_normal(n_modes)) / om * om[0]
    return gla_plant(A, Bc, Bc1, Bc2, Bg, C_tip, C_tip, Kc=Kc, noise=noise, **kwargs)
