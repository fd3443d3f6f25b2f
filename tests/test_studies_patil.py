"""Smoke test of the Patil-wing study (studies/patil_wing/run.py) on an 8-element wing."""

import dataclasses
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # dataclasses look their module up while the class is built
    spec.loader.exec_module(mod)
    return mod


study = _load("patil_wing_run", ROOT / "studies" / "patil_wing" / "run.py")


def tiny_config():
    # 8 elements, speeds bracketing flutter (~32.7 m/s) and divergence (~37 m/s), one
    # nonzero AoA, one tip load, 1 s of each gust, the default lift axis only: about 30 s
    return dataclasses.replace(study.config(True), elements_scale=8 / 48,
                               vg_speeds=(26.0, 30.0, 34.0, 38.0), n_modes=4,
                               aoa_deg=(0.0, 1.0), scan_min=20.0, scan_max=36.0,
                               scan_step=4.0, speed_tol=0.1, gust_duration=1.0,
                               vk_duration=1.0, vk_ramp=0.3, lift_axes=("wind",),
                               tip_load_disp=(0.0, 1.3070), tip_load_models=("drag",))


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("patil") / "results"
    study.prepare_output(out, force=False)
    cfg = tiny_config()
    summary = study.run(cfg, out, log=lambda *_: None)
    return cfg, out, summary


@pytest.mark.slow
def test_linear_flutter_and_divergence(results):
    cfg, out, s = results
    for name in ("no_drag", "drag"):
        fl = s["vg"][name]["flutter"]
        lo, hi = fl["bracket"]
        assert hi - lo <= cfg.speed_tol
        # the tracked eigenvalue is stable at the lower and unstable at the upper end
        assert fl["eigenvalues"][0][0] < 0 <= fl["eigenvalues"][1][0]
        assert lo <= fl["speed"] <= hi
        # REFERENCES.md section 2: 32.21-32.58 m/s, 22.26-22.61 rad/s; issue acceptance 2 %
        # and 3 %. Eight elements suffice: the first torsion and second bending modes that
        # coalesce are within 0.2 % of the 48-element ones at this mesh.
        assert 32.21 * 0.98 <= fl["speed"] <= 32.58 * 1.02
        assert 22.26 * 0.97 <= fl["frequency"] <= 22.61 * 1.03
        # the library sweep over the same 4 m/s grid interval interpolates the growth rate
        # linearly: its crossing agrees to the curvature of Re(lambda)(U), ~1 %
        assert s["vg"][name]["flutter_sweep_check"]["flutter_speed"] == pytest.approx(
            fl["speed"], rel=0.02)
    # divergence of the unloaded wing: 37.2 m/s within 2 % (REFERENCES.md section 2); the
    # drag preload couples bending and torsion through the deflection and lowers it
    div0 = s["vg"]["no_drag"]["divergence"]["speed"]
    assert div0 == pytest.approx(37.2, rel=0.02)
    assert s["vg"]["drag"]["divergence"]["speed"] < div0
    vg = np.load(out / "vg_no_drag.npz")
    assert vg["modes"].shape == (len(cfg.vg_speeds), cfg.n_modes)
    assert np.all(vg["modes"].imag >= 0)


@pytest.mark.slow
def test_flutter_speed_falls_with_tip_deflection(results):
    _, out, s = results
    for name in ("no_drag", "drag"):
        pts = np.load(out / f"flutter_vs_tip_{name}.npz")
        assert np.all(np.isfinite(pts["flutter_speed"]))
        # zero AoA: flutter about the undeformed wing, no out-of-plane deflection
        assert abs(pts["tip"][0, 2]) < 1e-9
        assert pts["tip"][1, 2] > 0.5  # 1 deg of root AoA bends the tip up by metres
        # Patil et al. 2001: the flutter speed falls as the static tip deflection grows
        assert pts["flutter_speed"][1] < pts["flutter_speed"][0] - 3.0
        assert pts["flutter_frequency"][1] < pts["flutter_frequency"][0]
    # the zero-AoA point of the curve is the linear flutter of the V-g sweep
    p0 = s["flutter_vs_tip"]["no_drag"]["points"][0]["crossing"]["speed"]
    assert p0 == pytest.approx(s["vg"]["no_drag"]["flutter"]["speed"], abs=0.1)


@pytest.mark.slow
def test_tip_load_curve_against_patil(results):
    _, out, s = results
    pts = np.load(out / "tip_load_drag.npz")
    assert pts["tip_load"][0] == 0.0 and pts["tip_load"][1] > 0
    # the tip load is found for the bare structure (1.307 m there); at the flutter speed
    # the drag load and the lift of the twist it induces through the curved wing move the
    # tip further, so the tip at flutter is the one reported and compared
    assert pts["tip"][1, 2] > 1.0
    assert pts["flutter_speed"][1] < pts["flutter_speed"][0] - 3.0
    cmp = s["tip_load"]["drag"]["published_comparison"]["speed"]
    rows = {r["tip"]: r for r in cmp["rows"]}
    assert rows[2.7584]["ours"] is None  # beyond the computed curve
    ok = np.isfinite(pts["flutter_speed"])
    order = np.argsort(pts["tip"][ok, 2])
    r = rows[1.3070]
    # our curve interpolated at the published displacement (linear in the tip)
    assert r["ours"] == pytest.approx(float(np.interp(
        1.3070, pts["tip"][ok, 2][order], pts["flutter_speed"][ok][order])), rel=1e-12)
    assert r["error"] == pytest.approx(r["ours"] - 24.384)
    # a coarse wing (8 elements, bracket 0.1 m/s) is still within 10 % of the published
    # point at 1.3 m (the 24- and 48-element values are in studies/patil_wing/README.md)
    assert abs(r["relative_error"]) < 0.10


def test_published_points_match_the_docs_table():
    text = (ROOT / "docs" / "references.md").read_text()
    part = text.split("**Flutter vs tip displacement, digitised.**")[1].split("\n## ")[0]
    tables = []
    for block in part.split("\n\n"):
        rows = [ln for ln in block.splitlines() if ln.startswith("| ") and "---" not in ln]
        if rows:
            tables.append([tuple(float(c) for c in ln.strip("| ").split(" | "))
                           for ln in rows[1:]])
    assert tables == [list(study.PATIL_2001_SPEED), list(study.PATIL_2001_FREQUENCY)]


def test_published_comparison_interpolates_in_our_curve():
    def point(tip, speed):
        cr = study.Crossing(speed, 20.0, (speed, speed), (0j, 0j), 0)
        return study.FlutterPoint(0.0, cr, np.array([0.0, 0.0, tip]), 1)

    pts = [point(1.0, 30.0), point(0.0, 32.0), point(2.0, 22.0),
           study.FlutterPoint(0.0, None, np.full(3, np.nan), 1, "stable")]
    cmp = study.published_comparison(pts, ((0.5, 30.0), (1.5, 27.0), (2.5, 20.0)), "speed")
    ours = [r["ours"] for r in cmp["rows"]]
    assert ours == [31.0, 26.0, None]
    assert cmp["rows"][1]["relative_error"] == pytest.approx(-1.0 / 27.0)
    assert cmp["max_abs_relative_error"] == pytest.approx(1.0 / 27.0)


def test_tip_load_for_reaches_the_displacement():
    from casgla.aircraft import load_aircraft
    from casgla.model import build_coupled

    m = build_coupled(load_aircraft("patil_wing", elements_scale=4 / 48), profile_drag=False)
    load = study.tip_load_for(m, 1.5)
    # small-deflection estimate 3 EI w / L^3 = 22 N; the large deflection needs more
    assert 22.0 < load < 30.0
    tr = study.static_equilibrium(m, speed=20.0, rho=study.RHO,
                                  forces=study.tip_forces(m, load), steps=2)
    assert tr.tip_displacement(m)[2] == pytest.approx(1.5, abs=1e-6)
    assert study.tip_load_for(m, 0.0) == 0.0
    with pytest.raises(ValueError, match="tip_z"):
        study.tip_load_for(m, -1.0)


@pytest.mark.slow
def test_gust_histories(results):
    cfg, out, s = results
    cos = np.load(out / "gust_one_minus_cosine.npz")
    assert cos["t"][-1] == pytest.approx(cfg.gust_duration)
    assert cos["tip_z_increment"][0] == 0.0
    assert cos["tip_z_increment"].max() > 0.05  # an upward gust lifts the tip
    i = int(np.argmax(cos["tip_z_increment"]))
    assert cos["root_moment"][i] > cos["root_moment"][0]
    assert cos["gust"].max() <= cfg.gust_amplitude
    vk = np.load(out / "gust_von_karman.npz")
    assert vk["gust"][0] == 0.0  # the record fades in from the equilibrium
    assert np.all(np.isfinite(vk["root_moment"]))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_elements"] == 8
    assert summary["gust"]["von_karman"]["nsteps"] > 0


def test_refuses_to_overwrite(tmp_path):
    out = tmp_path / "results"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    with pytest.raises(FileExistsError, match="--force"):
        study.prepare_output(out, force=False)
    assert study.main(["--quick", "--out", str(out)]) == 2
    assert (out / "summary.json").read_text() == "{}"
    study.prepare_output(out, force=True)
    assert out.is_dir() and not any(out.iterdir())


def test_track_modes_follows_crossing_branches():
    # two modes whose frequencies cross between speeds: sorting by frequency would swap
    # them, extrapolated assignment keeps each branch
    U = np.linspace(0.0, 10.0, 11)
    a = -0.1 - 0.01 * U + 1j * (10.0 + U)
    b = -0.5 + 0.02 * U + 1j * (20.0 - U)
    eigs = [np.sort_complex(np.array([a[i], b[i], -3.0 + 0j])) for i in range(U.size)]
    eigs = [e[np.argsort(e.imag)] for e in eigs]
    modes = study.track_modes(eigs, U, 2)
    np.testing.assert_allclose(modes[:, 0], a)
    np.testing.assert_allclose(modes[:, 1], b)
    with pytest.raises(ValueError, match="n_modes"):
        study.track_modes(eigs, U, 3)


def test_faded_record_starts_at_zero():
    rec = study.TurbulenceRecord(t=np.arange(0.0, 3.0, 0.01), w=np.ones(300), speed=20.0)
    f = study.faded_record(rec, 2.0, 0.5)
    assert f.w[0] == 0.0
    np.testing.assert_array_equal(f.w[f.t >= 0.5], 1.0)
    assert np.all(np.diff(f.w[f.t < 0.5]) > 0)
    assert f.t[-1] <= 2.0
