"""Envelope robustness: disk margins on loops with known margins, the frequency-response
H∞ evaluator against the Hamiltonian bisection, closed-loop stability flags (a stable
design and a deliberately destabilised loop) on a coarse swept wing."""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import control as ct
import numpy as np
import pytest
import scipy.sparse as sp

from casgla.control import hinf_norm
from casgla.gla import rom_closed_loop
from casgla.sweep.robustness import (
    closed_loop_stability,
    disk_margin,
    evaluate_point,
    flap_loop_response,
    frequency_peak,
    performance_response,
)

sys.path.insert(0, str(Path(__file__).parent))
from _wings import swept_gla_case  # noqa: E402

U = 20.0
W = np.logspace(-2, 2, 400)


def _tf(num, den):
    def L(w):
        s = 1j * w
        return np.polyval(num, s) / np.polyval(den, s)
    return L


def test_integrator_has_90_degrees_and_unbounded_gain():
    # L = k/s: |S - 1/2| = 1/2 at every frequency: alpha = 2, the disk is Re f > 0
    dm = disk_margin(_tf([3.0], [1.0, 0.0]), W)
    assert dm.alpha == pytest.approx(2.0, rel=1e-12)
    assert dm.gain_margin[0] == pytest.approx(0.0, abs=1e-12)
    assert math.isinf(dm.gain_margin[1])
    assert dm.phase_margin == pytest.approx(90.0, abs=1e-9)


def test_constant_gain_margins_are_analytic():
    # L = a: S = 1/(1+a), alpha = 2|1+a|/|1-a|; for a = 0.5 alpha = 6: only a gain of
    # -2 (the disk's edge) destabilises; phase margin 2 atan(alpha/2)
    dm = disk_margin(lambda w: 0.5 + 0j, W)
    assert dm.alpha == pytest.approx(6.0, rel=1e-12)
    assert dm.phase_margin == pytest.approx(math.degrees(2 * math.atan(3.0)), rel=1e-12)
    # a = 3: alpha = 4: the gain may drop to (1 - 2)/(1 + 2) < 0 -> 0 and rise without
    # bound; the symmetric formula of the phase margin still holds
    dm = disk_margin(lambda w: 3.0 + 0j, W)
    assert dm.alpha == pytest.approx(4.0, rel=1e-12)
    assert dm.phase_margin == pytest.approx(math.degrees(2 * math.atan(2.0)), rel=1e-12)


def test_disk_margin_matches_python_control_and_its_definition():
    num, den = [4.0], [1.0, 6.0, 11.0, 6.0]
    L = _tf(num, den)
    w = np.logspace(-2, 2, 4000)
    ref, dgm_db, dpm = ct.disk_margins(ct.tf(num, den), w)
    dm = disk_margin(L, np.logspace(-2, 2, 200))
    # refined between coarse grid points: at least as small as the dense grid's minimum,
    # and equal to it within the dense grid's resolution (relative step 2.3e-3, a
    # quadratic minimum: ~1e-6)
    assert dm.alpha <= ref * (1 + 1e-12)
    assert dm.alpha == pytest.approx(ref, rel=1e-5)
    assert dm.gain_margin_db[1] == pytest.approx(dgm_db, rel=1e-4)
    assert dm.phase_margin == pytest.approx(dpm, rel=1e-4)
    # the definition: at the critical frequency a gain f of the disk's edge,
    # f = (1 + d/2)/(1 - d/2) with |d| = alpha, puts a closed-loop pole on the axis
    f = -1.0 / L(dm.frequency)
    d = 2 * (f - 1) / (f + 1)
    assert abs(d) == pytest.approx(dm.alpha, rel=1e-6)
    # a real gain beyond the classical margin (15 here) destabilises; the disk-based upper
    # gain is below it
    assert dm.gain_margin[1] < 15.0


def test_frequency_peak_equals_hamiltonian_norm():
    sys_ = ct.ss(ct.tf([1.0, 0.2], [1.0, 0.1, 4.0]) * ct.tf([3.0], [1.0, 1.5, 25.0]))
    ref = hinf_norm(sys_).value
    A, B, C = (np.asarray(m) for m in (sys_.A, sys_.B, sys_.C))

    def g(w):
        return float(abs((C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B))[0, 0]))

    val, _ = frequency_peak(g, np.logspace(-2, 2, 100))
    # Brent to xatol 1e-7 in log(omega) around a quadratic peak; the bisection's bracket 1e-7
    assert val == pytest.approx(ref, rel=1e-6)


# --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def swept():
    return swept_gla_case(U)


def _as_descriptor(rom):
    """The ROM as a 'linear model' (E = I) the full-order tools take."""
    m = rom.A.shape[0]
    return SimpleNamespace(n=m, E=sp.identity(m, format="csc"), A=sp.csc_matrix(rom.A),
                           Bc=sp.csc_matrix(rom.Bc), Bc1=sp.csc_matrix(rom.Bc1),
                           Bc2=sp.csc_matrix(rom.Bc2), Bg=sp.csc_matrix(rom.Bg),
                           C=np.asarray(rom.C), output_names=tuple(rom.output_names))


def test_full_order_gamma_evaluator_on_the_rom_equals_bisection(swept):
    _, _, _, rom, d = swept
    loop = rom_closed_loop(d, rom)
    names = list(loop.output_labels)
    c = np.vstack([np.asarray(loop.C)[names.index("tip_z")],
                   d.Kc * np.asarray(loop.C)[names.index("delta_ddot")]])
    b = np.asarray(loop.B) @ d.gust_shape[:, None]
    ref = hinf_norm(ct.ss(loop.A, b, c, np.zeros((2, 1)))).value
    T = performance_response(d, _as_descriptor(rom), np.zeros(rom.Bg.shape[1]))
    val, _ = frequency_peak(T, np.logspace(-2, 2.5, 300))
    assert val == pytest.approx(ref, rel=1e-6)


def test_flap_loop_disk_margin_on_the_rom_matches_python_control(swept):
    _, _, _, rom, d = swept
    s = d.surface
    m = rom.A.shape[0]
    cy = np.asarray(rom.C)[list(rom.output_names).index(d.measurement)]
    A = np.zeros((m + 2, m + 2))
    A[:m, :m] = rom.A
    A[:m, m], A[:m, m + 1] = np.asarray(rom.Bc)[:, s], np.asarray(rom.Bc1)[:, s]
    A[m, m + 1] = 1.0
    B = np.concatenate([np.asarray(rom.Bc2)[:, s], [0.0, 1.0]])[:, None]
    G = ct.ss(A, B, np.concatenate([cy, [0.0, 0.0]])[None, :], 0)
    Ak, Bk, Ck, Dk = d.matrices()
    L = -ct.ss(Ak, Bk, Ck, Dk) * G
    w = np.logspace(-2, 2.5, 6000)
    ref = ct.disk_margins(L, w)[0]
    dm = disk_margin(flap_loop_response(d, _as_descriptor(rom)), np.logspace(-2, 2.5, 300))
    assert dm.alpha <= ref * (1 + 1e-9)
    assert dm.alpha == pytest.approx(ref, rel=1e-4)  # the dense grid's resolution


@dataclass(frozen=True)
class _StaticGain:
    """δ̈ = k y: a 'controller' with no states."""

    surface: int
    measurement: str
    k: float
    performance: tuple = ("tip_z",)
    gust_shape: np.ndarray = None
    Kc: float = 1.0
    gust_model: dict = None

    def matrices(self):
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[self.k]])


def test_stability_flags(swept):
    system, eq, lin, rom, d = swept
    assert closed_loop_stability(d, lin).stable
    # positive feedback of the tip displacement into the flap acceleration, with the sign
    # that makes dtip/dflap * k > 0 at low frequency: a real unstable root
    g0 = np.asarray(flap_loop_response(_StaticGain(d.surface, "tip_z", -1.0), lin)(1e-3))
    k = 50.0 * np.sign(-g0.real) if g0.real != 0 else 50.0
    bad = _StaticGain(d.surface, "tip_z", float(-k), gust_shape=d.gust_shape, gust_model={})
    chk = closed_loop_stability(bad, lin)
    assert not chk.stable and chk.max_real > 0 and chk.n_unstable >= 1
    setup = SimpleNamespace(lin_rom=lin, surface_index=d.surface, gust_delays=np.zeros(
        lin.Bg.shape[1]), eq=eq, system=system, condition={"mass": None})
    p = evaluate_point(bad, setup, gradients=[9.0, 20.0], amplitude=1.0,
                       omega=np.logspace(-1, 1, 20))
    assert not p.closed_loop.stable and p.gamma is None and p.disk is None
    assert "closed" not in p.peaks and any("UNSTABLE" in w for w in p.warnings)
    q = evaluate_point(d, setup, gradients=[9.0, 20.0], amplitude=1.0,
                       omega=np.logspace(-1, 1.5, 60))
    assert q.closed_loop.stable and q.gamma is not None and q.disk.alpha > 0
    assert q.peaks["closed"]["tip_z"] > 0
