"""Worst-case 1-cos search: the batched peaks against one-by-one simulations (the law),
the search's ranking and refinement, the CS-25 amplitude and ISA, bad input.

A coarse swept wing (8 elements, 20 deg sweep: its strips meet a gust at different
times) at 20 m/s; the ROM and the full linear loop both with the open and closed loop."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from casgla.gla import simulate_linear, simulate_rom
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

sys.path.insert(0, str(Path(__file__).parent))
from _wings import swept_gla_case  # noqa: E402

U = 20.0


@pytest.fixture(scope="module")
def swept():
    return swept_gla_case(U)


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


# --------------------------------------------------------------------------------------
# ISA, CS-25 amplitude, the search's pieces
# --------------------------------------------------------------------------------------
from casgla.sweep.worst_case import (  # noqa: E402
    _confirm,
    amplitude_rule,
    isa_altitude,
    isa_density,
    refine_maximum,
    search,
    worst_gust,
)


@pytest.mark.parametrize("h, rho", [(0.0, 1.225), (5000.0, 0.73612), (11000.0, 0.36392),
                                    (20000.0, 0.088035), (25000.0, 0.039466)])
def test_isa_density_table(h, rho):
    # ISA (= US Standard Atmosphere 1976 below 32 km) densities at geopotential altitudes,
    # tabulated to 5 significant digits
    assert isa_density(h) == pytest.approx(rho, rel=5e-5)
    assert isa_altitude(isa_density(h)) == pytest.approx(h, abs=1e-3)


def test_cs25_amplitude_rule():
    r = amplitude_rule("cs25", rho=1.225)
    H = np.array([9.0, 50.0, 107.0])
    # sea level: U_ref 17.07 m/s EAS = TAS, times (H/107)^(1/6)
    np.testing.assert_allclose(r(H), 17.07 * (H / 107.0) ** (1 / 6), rtol=1e-12)
    hi = amplitude_rule("cs25", rho=0.0789, fg=0.5)  # above the CS-25 table (20.7 km)
    assert hi.altitude > 18288.0 and hi.altitude_used == 18288.0 and "6.36" in hi.note
    assert hi(np.array([107.0]))[0] == pytest.approx(0.5 * 6.36 / np.sqrt(0.0789 / 1.225))
    assert np.all(amplitude_rule(2.5, rho=1.0)(H) == 2.5)
    with pytest.raises(ValueError, match=r"fg \[-\]"):
        amplitude_rule("cs25", rho=1.0, fg=1.5)
    with pytest.raises(ValueError, match=r"rho \[kg/m\^3\]"):
        amplitude_rule("cs25", rho=2.0)
    with pytest.raises(ValueError, match="amplitude"):
        amplitude_rule("far25", rho=1.0)


def test_refine_maximum_finds_the_vertex_and_never_worsens():
    g = np.linspace(0.0, 10.0, 11)
    x, v = refine_maximum(lambda s: -(s - 3.3) ** 2, g, 3)
    assert x == pytest.approx(3.3, abs=1e-3) and v >= -(3.0 - 3.3) ** 2
    x, v = refine_maximum(lambda s: s, g, 10)  # at the end of the grid
    assert x == pytest.approx(10.0) and v == pytest.approx(10.0)


def test_confirm_brackets_the_maximum():
    peaks = -(np.arange(20) - 12.0) ** 2            # maximum at 12
    runs = []

    def run_one(i):
        runs.append(i)
        return {"m": float(peaks[i])}

    # the ranking (a ROM's) puts the maximum at 9: confirmation walks towards 12
    ranked = [np.argsort((np.arange(20) - 9.0) ** 2, kind="stable")]
    order, done = _confirm(run_one, ranked, 20, 2, 6, ["m"])
    assert max(done, key=lambda i: done[i]["m"]) == 12
    assert 11 in done and 13 in done and len(runs) == len(set(runs))
    # with too few extra runs the maximum stays on the edge
    _, done = _confirm(lambda i: {"m": float(peaks[i])}, ranked, 20, 2, 1, ["m"])
    best = max(done, key=lambda i: done[i]["m"])
    assert not (best - 1 in done and best + 1 in done)


@pytest.fixture(scope="module")
def patil_search():
    # fixed small gust (linear regime), 40 H: the closed loop's peaks have an interior
    # maximum; the open-loop peaks grow with H up to the grid's end
    return worst_gust("patil_wing", elements_scale=0.25, n_structural=3,
                      gradients=np.linspace(2.0, 80.0, 40), amplitude=0.1, t_after=2.0,
                      confirm=1, max_extra=6, loops=("closed",), log=lambda s: None)


def test_rom_worst_within_one_grid_step_of_full_order(patil_search):
    res = patil_search
    assert len(res.worst) == 2
    for w in res.worst:
        assert 0 < w.linear_index < res.gradients.size - 1    # an interior maximum
        assert w.within_one_step_linear, w
        assert w.within_one_step_nonlinear and w.nonlinear_bracketed, w
        assert w.rom_refined_peak >= w.rom_peak
    assert not any("more than one grid step" in m for m in res.warnings)


def test_nonlinear_confirmation_agrees_with_the_linear_loop(patil_search):
    res = patil_search
    nl, lin = res.sweeps["nonlinear", "closed"], res.sweeps["linear", "closed"]
    idx = res.confirmed["closed"]
    assert idx.size >= 3 and np.all(nl.gradients == res.gradients[idx])
    # a 0.1 m/s gust on a 20 m/s wing (0.3 deg of incidence): the nonlinear peaks differ
    # from the linearised ones by a second-order term, < 1 %
    for m in ("tip_z", "root_moment"):
        np.testing.assert_allclose(nl.peaks[m], lin.peaks[m][idx], rtol=1e-2)


def test_result_summary_is_json_and_gives_the_gla_gust(patil_search, tmp_path):
    import json

    from casgla.io import write_json

    res = patil_search
    p = write_json(tmp_path / "w.json", res.summary())
    data = json.loads(p.read_text())
    assert set(data["sweeps"]) == {"rom/closed", "linear/closed", "nonlinear/closed"}
    g = res.gla_gust("closed", "tip_z")
    w = res.case("closed", "tip_z")
    assert g["gradient"] == w.nonlinear_gradient
    assert g["duration"] == pytest.approx(2 * w.nonlinear_gradient / 20.0)
    with pytest.raises(ValueError, match="no worst case"):
        res.case("open", "tip_z")


def test_search_bad_input(swept):
    system, eq, lin, rom, d = swept
    kw = {"amplitude": amplitude_rule(1.0, rho=eq.rho), "nonlinear": False,
          "log": lambda s: None}
    with pytest.raises(ValueError, match="increasing"):
        search(system, eq, rom, lin, d, gradients=[5.0, 3.0], **kw)
    with pytest.raises(ValueError, match="loops"):
        search(system, eq, rom, lin, d, gradients=[3.0, 5.0], loops=("half",), **kw)
    with pytest.raises(ValueError, match=r"confirm \[-\]"):
        search(system, eq, rom, lin, d, gradients=[3.0, 5.0], confirm=0, **kw)


@pytest.mark.slow
def test_uav_rom_worst_within_one_grid_step():
    # the free-flying UAV (coarse mesh): a clear interior maximum near H = 33 m
    res = worst_gust("uav", elements_scale=0.25, gradients=np.linspace(9.0, 107.0, 41),
                     nonlinear=False, log=lambda s: None)
    for w in res.worst:
        assert 0 < w.linear_index < 40 and w.within_one_step_linear, w
