"""H∞ norm, energy-to-peak gain and the lower LFT, against closed forms."""

import control as ct
import numpy as np
import pytest

from casgla.control import closed_loop, energy_to_peak, hinf_norm, plant_from_matrices
from casgla.control.norms import sigma_max


@pytest.mark.parametrize("a", [0.01, 1.0, 300.0])
def test_first_order(a):
    # ||1/(s + a)||∞ = 1/a at ω = 0 (exact); rtol 1e-7 is the iteration's bracket.
    r = hinf_norm(([[-a]], [[1.0]], [[1.0]], [[0.0]]))
    assert abs(r.value * a - 1.0) < 1e-7


@pytest.mark.parametrize("zeta", [0.3, 0.02, 1e-4])
def test_lightly_damped_resonance(zeta):
    # ωn = 10: peak 1/(2ζ sqrt(1-ζ²))/ωn² at ω = ωn sqrt(1 - 2ζ²) (closed form).
    wn = 10.0
    A = [[0.0, 1.0], [-wn * wn, -2 * zeta * wn]]
    r = hinf_norm((A, [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]]))
    exact = 1.0 / (2 * zeta * np.sqrt(1 - zeta * zeta)) / wn ** 2
    assert abs(r.value / exact - 1.0) < 1e-6
    assert abs(r.frequency / (wn * np.sqrt(1 - 2 * zeta ** 2)) - 1.0) < 1e-3


def test_stiff_system():
    # Poles at 1e-3 and 1e5 rad/s plus a resonance ζ = 1e-3 at 50 rad/s; the resonance
    # peak 1/(2ζ ωn²) = 0.2 dominates the slow pole's DC contribution 1e-3·0.1 = 1e-4.
    wn, z = 50.0, 1e-3
    A = np.zeros((4, 4))
    A[0:2, 0:2] = [[0.0, 1.0], [-wn * wn, -2 * z * wn]]
    A[2, 2], A[3, 3] = -1e-3, -1e5
    B = np.array([[0.0], [1.0], [1e-7], [1e5]])
    C = np.array([[1.0, 0.0, 1.0, 1e-6]])
    r = hinf_norm((A, B, C, np.zeros((1, 1))))
    w = np.linspace(wn * 0.99, wn * 1.01, 200001)
    dense = sigma_max(A, B, C, np.zeros((1, 1)), w).max()
    assert abs(r.value / dense - 1.0) < 1e-6
    assert abs(r.value * 2 * z * wn * wn - 1.0) < 2e-3


@pytest.mark.parametrize("seed", range(5))
def test_mimo_against_dense_grid(seed):
    # A dense grid (20 000 points) gives a lower bound; the norm must be ≥ it and within
    # 1e-3 of it (grid spacing near the peak of these moderately damped systems).
    r = np.random.default_rng(seed)
    n = 6
    A = r.standard_normal((n, n)) - 3.0 * np.eye(n)
    B, C, D = r.standard_normal((n, 2)), r.standard_normal((3, n)), 0.2 * r.standard_normal((3, 2))
    val = hinf_norm((A, B, C, D)).value
    w = np.concatenate([[0.0], np.logspace(-3, 3, 20000)])
    grid = sigma_max(A, B, C, D, w).max()
    assert val >= grid * (1 - 1e-9)
    assert val <= grid * (1 + 1e-3)


def test_feedthrough_only_and_unstable():
    r = hinf_norm(([[-1.0]], [[0.0]], [[0.0]], [[3.0]]))
    assert abs(r.value - 3.0) < 1e-12
    with pytest.warns(UserWarning, match="not stable"):
        r = hinf_norm(([[0.5]], [[1.0]], [[1.0]], [[0.0]]))
    assert r.value == np.inf and not r.stable
    with pytest.warns(UserWarning, match="not stable"):
        assert hinf_norm(([[0.0]], [[1.0]], [[1.0]], [[0.0]])).value == np.inf
    with pytest.raises(ValueError, match="rtol"):
        hinf_norm(([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), rtol=0.0)


def test_energy_to_peak_first_order():
    # x' = -a x + b w, e = c x: sup |e| over ||w||₂ ≤ 1 is |c b|/sqrt(2a) (Gramian b²/2a).
    a, b, c = 2.0, 3.0, 0.5
    g = energy_to_peak(([[-a]], [[b]], [[c]], [[0.0]]))
    assert abs(g[0] - abs(b * c) / np.sqrt(2 * a)) < 1e-12
    with pytest.raises(ValueError, match="feedthrough"):
        energy_to_peak(([[-a]], [[b]], [[c]], [[1.0]]))


def _plant():
    return plant_from_matrices([[-1.0, 0.5], [0.0, -2.0]], [[1.0], [0.5]],
                               [[0.0, 1.0], [1.0, 0.0]], [[1.0, 0.0], [0.0, 0.0]],
                               [[1.0, 1.0], [0.0, 1.0]], None, [[0.0, 0.0], [1.0, 1.0]],
                               [[0.1], [0.2]], [[0.3, 0.0], [0.0, 0.1]])


def test_closed_loop_by_name_and_d22():
    P = _plant()
    r = np.random.default_rng(0)
    Ak = -np.eye(1)
    Bk, Ck = r.standard_normal((1, 2)), r.standard_normal((2, 1))
    Dk = 0.3 * r.standard_normal((2, 2))
    K = ct.ss(Ak, Bk, Ck, Dk, inputs=["y_0", "y_1"], outputs=["u_0", "u_1"])
    # the same controller with its signals listed in another order
    Kp = ct.ss(Ak, Bk[:, ::-1], Ck[::-1, :], Dk[::-1, ::-1], inputs=["y_1", "y_0"],
               outputs=["u_1", "u_0"])
    L1, L2 = closed_loop(P, K), closed_loop(P, Kp)
    b = P.blocks()

    def fr(s, Bx, Cx, Dx):
        return Cx @ np.linalg.solve(s * np.eye(2) - b.A, Bx) + Dx

    for s in (0.0, 1.0j, 5.0j):
        g1 = np.asarray(L1(s))
        g2 = np.asarray(L2(s))
        assert np.allclose(g1, g2, atol=1e-12)
        # frequency-domain lower LFT with D22: P11 + P12 K (I - P22 K)⁻¹ P21
        def Pj(Bx, Cx, Dx, s=s):
            return fr(s, Bx, Cx, Dx)

        Kj = Ck @ np.linalg.solve(s * np.eye(1) - Ak, Bk) + Dk
        P22 = Pj(b.B2, b.C2, b.D22)
        ref = Pj(b.B1, b.C1, b.D11) + Pj(b.B2, b.C1, b.D12) @ Kj @ np.linalg.solve(
            np.eye(2) - P22 @ Kj, Pj(b.B1, b.C2, b.D21))
        assert np.allclose(g1.reshape(ref.shape), ref, atol=1e-12)


def test_closed_loop_wrong_names():
    P = _plant()
    K = ct.ss([], [], [], np.zeros((2, 2)), inputs=["a", "b"], outputs=["u_0", "u_1"])
    with pytest.raises(ValueError, match="must be the plant measurements"):
        closed_loop(P, K)


@pytest.mark.parametrize("seed", range(4))
def test_energy_to_peak_with_a_slow_mode_nearly_unseen_by_the_output(seed):
    """A closed loop with a pole at -1e-6 1/s that the output hardly sees: the Gramian is
    ~1e6 along that mode and C W Cᵀ is O(1). In modal coordinates the answer is exact,
    (CWCᵀ) = Σ_ij c_i c_j b_i b_j / -(λ_i + λ_j) = 1/2 + 1/60 + 2/31; the modes are mixed
    by a similarity of condition 1e4. The Cholesky-factor (Hammarling) Gramian is then
    accurate to ~eps·cond² = 2e-8 (measured ≤ 3.2e-8); 1e-6 is the bound. The plain
    Bartels–Stewart Gramian misses it by up to 4e-3 on these seeds (and on the UAV's
    constrained loop returned a negative variance, which was clipped to a zero peak)."""
    from casgla.control.norms import energy_to_peak

    lam = np.array([-1e-6, -1.0, -30.0])
    exact = 1 / 2 + 1 / 60 + 2 / 31
    rng = np.random.default_rng(seed)
    Q1, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    Q2, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    T = Q1 @ np.diag([1.0, 100.0, 1e4]) @ Q2
    Ti = np.linalg.inv(T)
    A = T @ np.diag(lam) @ Ti
    B = T @ np.ones((3, 1))
    C = np.array([[0.0, 1.0, 1.0]]) @ Ti
    A0 = A.copy()
    g = energy_to_peak((A, B, C, np.zeros((1, 1))))
    assert g[0] ** 2 == pytest.approx(exact, rel=1e-6)
    assert np.array_equal(A, A0)  # the solver's in-place Schur form is on a copy
