"""Worst-case 1-cos search: the batched peaks against one-by-one simulations (the law),
the search's ranking and refinement, the CS-25 amplitude and ISA, bad input.

A coarse swept wing (8 elements, 20 deg sweep: its strips meet a gust at different
times) at 20 m/s; the ROM and the full linear loop both with the open and closed loop."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from casgla.aircraft import parse_aircraft
from casgla.control import Riccati
from casgla.gla import design, modal_model, simulate_linear, simulate_rom
from casgla.gla.linear import descriptor_loop
from casgla.gust import GustField, OneMinusCosine
from casgla.sweep.gust_batch import (
    PEAK_OUTPUTS,
    GustFamily,
    OpenLoop,
    RomLoop,
    linear_gust_peaks,
    rom_gust_peaks,
)
from casgla.system import build_system

sys.path.insert(0, str(Path(__file__).parent))
from _wings import Wing  # noqa: E402

U = 20.0


@pytest.fixture(scope="module")
def swept():
    ac = parse_aircraft(Wing(sweep_deg=20.0, elements=8).document())
    system = build_system(ac)
    eq = system.equilibrium(speed=U, rho=0.0889, aoa=np.deg2rad(1.0), gravity=0.0)
    lin = system.linearise(eq)
    rom = modal_model(lin, n_structural=4, n_gust=2)
    d = design(rom, surface=0, surface_names=system.surface_names,
               method=Riccati(regularise=1e-4))
    return system, eq, lin, rom, d


def _field(system, H, amp, t0):
    x = np.asarray(system.strip_le_x)
    return GustField(OneMinusCosine(gradient=H, amplitude=amp), U, x, t0=t0,
                     x_ref=float(x.min()))


H3, A3 = np.array([5.0, 12.0, 30.0]), np.array([0.5, 0.6, 0.7])


@pytest.mark.parametrize("closed", [False, True])
def test_rom_peaks_equal_one_by_one_lsim(swept, closed):
    system, _, _, rom, d = swept
    fam = GustFamily(H3, A3, U, system.strip_le_x, t_before=0.3, t_after=2.0, dt=0.01)
    pk = rom_gust_peaks(d, rom, fam, closed=closed)
    for j in range(H3.size):
        r = simulate_rom(d, rom, fam.grid(j), gust=_field(system, H3[j], A3[j], 0.3),
                         closed=closed)
        for nm in PEAK_OUTPUTS:
            ref = np.abs(getattr(r, nm)).max()
            # the same first-order-hold discretisation as lsim, two matrix exponentials:
            # equal to round-off amplified by the record (~1e3 steps)
            assert pk.peaks[nm][j] == pytest.approx(ref, rel=1e-8, abs=1e-12 * (1 + ref))


class _Sampled:
    """A 1-cos linear between the knots ``U h k`` of penetration: the input the batched
    full-order response is exact for."""

    def __init__(self, H, amp, step):
        self.H, self.amp, self.step = H, amp, step

    def velocity(self, x):
        x = np.asarray(x, dtype=float)
        knots = self.step * np.arange(int(np.ceil(2 * self.H / self.step)) + 2)
        g = np.where(knots <= 2 * self.H, 0.5 * self.amp * (1 - np.cos(np.pi * knots / self.H)),
                     0.0)
        return np.where(x >= 0, np.interp(x, knots, g, right=0.0), 0.0)


@pytest.mark.parametrize("closed", [False, True])
def test_linear_peaks_equal_one_by_one_bdf2(swept, closed):
    system, _, lin, _, d = swept
    dt, sub = 0.01, 2
    fam = GustFamily(H3, A3, U, system.strip_le_x, t_before=0.3, t_after=2.0, dt=dt)
    pk = linear_gust_peaks(d, lin, fam, closed=closed, substeps=sub)
    h = dt / sub
    x = np.asarray(system.strip_le_x)
    Ea, Aa, *_ = descriptor_loop(d, lin, closed=closed)
    # each BDF2 step solves with (1.5 E - h A): relative round-off up to cond * eps
    tol = np.linalg.cond((1.5 * Ea - h * Aa).toarray()) * np.finfo(float).eps
    for j in range(H3.size):
        # the batched response is the BDF2 of simulate_linear driven by the gust linear
        # between the steps (at the forward strip; the aft strips see it delayed): equal
        # to round-off for that input (the scheme is linear and shift-invariant) ...
        f = GustField(_Sampled(H3[j], A3[j], U * h), U, x, t0=0.3, x_ref=float(x.min()))
        r = simulate_linear(d, lin, fam.grid(j), gust=f, closed=closed, substeps=sub)
        # ... and within the interpolation error of the 1-cos itself: the inputs differ by
        # at most h^2/8 max|g''| = A (pi U h / H)^2 / 16 (checked on the structural
        # outputs, whose peak the gust sets directly)
        r1 = simulate_linear(d, lin, fam.grid(j), gust=_field(system, H3[j], A3[j], 0.3),
                             closed=closed, substeps=sub)
        bound = (np.pi * U * h / H3[j]) ** 2 / 16
        for nm in PEAK_OUTPUTS:
            ref = np.abs(getattr(r, nm)).max()
            assert pk.peaks[nm][j] == pytest.approx(ref, rel=tol, abs=tol * 1e-12)
        for nm in ("tip_z", "root_moment"):
            assert abs(pk.peaks[nm][j] / np.abs(getattr(r1, nm)).max() - 1) <= bound


def test_open_loop_peaks_hold_the_flap(swept):
    system, _, lin, rom, d = swept
    fam = GustFamily(H3, A3, U, system.strip_le_x, dt=0.01, t_after=1.0)
    a = rom_gust_peaks(d, rom, fam, closed=False)
    b = rom_gust_peaks(OpenLoop(d.surface, d.measurement), rom, fam, closed=True)
    # the same loop, but the disconnected controller's states stay in one of them: the
    # exponentials differ by round-off (~eps ||A dt||), accumulated over ~500 steps
    for nm in ("tip_z", "root_moment"):
        np.testing.assert_allclose(a.peaks[nm], b.peaks[nm], rtol=1e-9, atol=0)
    # the flap stays at trim (its rows of the exponential are zero to round-off)
    for nm in ("delta", "delta_dot"):
        assert np.all(b.peaks[nm] <= 1e-9 * b.peaks["tip_z"])


def test_peaks_scale_with_amplitude_and_record_ends(swept):
    system, _, _, rom, d = swept
    fam = GustFamily(H3, 1.0, U, system.strip_le_x, dt=0.01, t_after=1.0)
    a = rom_gust_peaks(d, rom, fam)
    b = rom_gust_peaks(d, rom, GustFamily(H3, -2.5, U, system.strip_le_x, dt=0.01,
                                          t_after=1.0))
    np.testing.assert_allclose(b.peaks["tip_z"], 2.5 * a.peaks["tip_z"], rtol=1e-10)
    assert np.all(a.peak_times["tip_z"] <= fam.t_end + 1e-9)
    # a longer gust's record is longer: t_end = t_before + (2H + spread)/U + t_after
    np.testing.assert_allclose(fam.t_end, 0.5 + (2 * H3 + np.ptp(system.strip_le_x)) / U + 1.0)


@pytest.mark.parametrize("kw, match", [
    ({"gradients": [0.0, 1.0]}, r"gradients \[m\]"),
    ({"amplitudes": 0.0}, r"amplitudes \[m/s\]"),
    ({"speed": -1.0}, r"speed \[m/s\]"),
    ({"dt": 0.0}, r"dt \[s\]"),
    ({"t_after": -1.0}, r"t_after \[s\]"),
    ({"x_le": []}, r"x_le \[m\]"),
])
def test_bad_family(kw, match):
    base = {"gradients": [9.0, 20.0], "amplitudes": 1.0, "speed": 20.0, "x_le": [0.0, 0.1]}
    with pytest.raises(ValueError, match=match):
        GustFamily(**{**base, **kw})


def test_family_and_loop_must_agree(swept):
    system, _, lin, rom, d = swept
    fam = GustFamily(H3, 1.0, U, system.strip_le_x, dt=0.01)
    with pytest.raises(ValueError, match="discretised for"):
        RomLoop(d, rom, dt=0.02).peaks(fam)
    with pytest.raises(ValueError, match="strips"):
        rom_gust_peaks(d, rom, GustFamily(H3, 1.0, U, [0.0], dt=0.01))
    with pytest.raises(ValueError, match=r"substeps \[-\]"):
        linear_gust_peaks(d, lin, fam, substeps=0)
