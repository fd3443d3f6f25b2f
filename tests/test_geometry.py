"""General geometry: swept, dihedral, tapered, left-hand and reversed wings.

Each test here failed on the code before wing axes (casgla.outputs), the static/dynamic
crossing classification (casgla.flutter) and the explicit chord and section axes of the
format (casgla.aircraft); the laws over random geometries are in
test_geometry_properties.py. The independent reference is a Ritz-Galerkin model written
from the classical swept-wing equations (tests/_galerkin.py).
"""

import json

import numpy as np
import pytest
from _wings import Wing, to_toml

from casgla.aircraft import parse_aircraft
from casgla.cli import main
from casgla.flutter import flutter_sweep
from casgla.linearise import linearise
from casgla.model import build_coupled
from casgla.trim import static_equilibrium
from casgla.validation.galerkin import divergence_speed

RHO = 0.0889


def galerkin(w: Wing) -> float | None:
    """Divergence speed of the generated wing from the independent model (its chord is
    streamwise: the chord normal to the beam is c cos(sweep))."""
    t, lam = w.taper, np.deg2rad(w.sweep_deg)
    return divergence_speed(span=w.span, sweep=lam, EI=lambda x: w.EI2 * (1 + (t**3 - 1) * x),
                            GJ=lambda x: w.GJ * (1 + (t**3 - 1) * x),
                            chord_n=lambda x: w.chord * (1 + (t - 1) * x) * np.cos(lam),
                            a=w.elastic_axis, cl_alpha=2 * np.pi, rho=RHO)


# --------------------------------------------------------------------------------------
# divergence is a real eigenvalue crossing zero
def test_swept_back_wing_has_no_spurious_divergence():
    # The wing: 25 deg swept back, 5 deg dihedral, 2:1 taper, outer-half flap.
    # A complex pair of the (non-symmetric) static aeroelastic stiffness crosses zero near
    # 70 m/s; det K_ae stays positive and no real eigenvalue crosses, and the independent
    # model has no divergence at all (sweep-back wash-out).
    w = Wing(sweep_deg=25.0, dihedral_deg=5.0, taper=0.5, elements=8)
    res = flutter_sweep(build_coupled(w.aircraft(), profile_drag=False), [40.0, 100.0],
                        rho=RHO)
    assert res.divergence_speed is None
    assert res.n_unstable_static.tolist() == [0, 0]
    assert np.all(res.static_margin > 0)
    g = galerkin(w)
    assert g is None or g > 1e3


@pytest.mark.parametrize("sweep, bracket", [(1.0, (57.0, 60.0)), (0.0, (46.0, 49.0)),
                                            (-15.0, (20.0, 23.0))])
def test_divergence_against_independent_galerkin(sweep, bracket):
    # 1 deg back: a pair of real eigenvalues of K_ae meets, goes complex with a negative
    # real part (50 m/s) and splits into two negative reals; the determinant changes sign
    # only at 58.5 m/s, where the independent model diverges. The old criterion
    # (smallest real part over all eigenvalues) reported 49 m/s.
    # Tolerance 2 %: the two-node elements converge as h^2 (8 elements: 1 % on the
    # unswept wing, 16: 0.03 %, measured) and the crossing is interpolated over 3 m/s.
    w = Wing(sweep_deg=sweep, dihedral_deg=5.0, taper=0.5, elements=8)
    res = flutter_sweep(build_coupled(w.aircraft(), profile_drag=False), list(bracket),
                        rho=RHO)
    assert res.divergence is not None and not res.divergence.bound_only
    assert res.divergence.kind == "divergence" and res.divergence.frequency == 0.0
    assert res.divergence_speed == pytest.approx(galerkin(w), rel=0.02)
    # the character of a divergence mode: bending and torsion, no axial/shear energy
    ch = res.divergence.character
    assert sum(ch.values()) == pytest.approx(1.0)
    assert ch["torsion"] + ch["bending-out"] > 0.95


def test_flutter_is_a_complex_crossing_with_its_character():
    w = Wing(elements=8)  # the Patil wing's section, 8 elements: torsion-bending flutter
    res = flutter_sweep(build_coupled(w.aircraft(), profile_drag=False), [30.0, 34.0],
                        rho=RHO)
    f = res.flutter
    assert f is not None and f.kind == "flutter" and f.frequency > 0
    assert 30.0 < f.speed < 34.0
    # the classical bending-torsion flutter of this wing: mostly torsion energy, coupled
    assert f.character["torsion"] > 0.5 and f.character["bending-out"] > 0.05
    assert f.label == "torsion"


# --------------------------------------------------------------------------------------
# a sweep reports every failed point; an absent crossing is null in the JSON
def test_sweep_reports_failed_points_and_continues_or_stops():
    # forward sweep diverges at ~21 m/s: at 3 deg the equilibria at 30 and 40 m/s fail;
    # "continue" records the failure at 30 m/s and still tries 40 m/s
    m = build_coupled(Wing(sweep_deg=-15.0, elements=8).aircraft(), profile_drag=False)
    res = flutter_sweep(m, [15.0, 30.0, 40.0], rho=RHO, aoa=np.deg2rad(3.0))
    assert [f.speed for f in res.failures] == [30.0, 40.0]
    for f in res.failures:
        assert "did not converge" in f.reason or "singular" in f.reason
    assert res.converged.tolist() == [True, False, False] and res.on_failure == "continue"
    stop = flutter_sweep(m, [15.0, 30.0, 40.0], rho=RHO, aoa=np.deg2rad(3.0),
                         on_failure="stop")
    assert stop.converged.tolist() == [True, False, False] and len(stop.failures) == 1
    with pytest.raises(ValueError, match="on_failure"):
        flutter_sweep(m, [15.0, 30.0], rho=RHO, on_failure="ignore")


def test_flutter_json_holds_null_for_absent_crossings(tmp_path, capsys):
    out = tmp_path / "f.json"
    model = tmp_path / "w.toml"
    model.write_text(to_toml(Wing(elements=6).document()))
    assert main(["flutter", str(model), "--rho", str(RHO), "--speeds", "5:10:2",
                 "--json", str(out)]) == 0
    rec = json.loads(out.read_text())
    assert rec["flutter_speed"] is None and rec["divergence_speed"] is None
    assert rec["flutter"] is None and rec["divergence"] is None
    assert "none in range" in capsys.readouterr().out


# --------------------------------------------------------------------------------------
# a line given tip -> root is the same wing
def _cli(tmp_path, w: Wing, argv: list[str], name: str) -> dict:
    model = tmp_path / f"{name}.toml"
    model.write_text(to_toml(w.document()))
    out = tmp_path / f"{name}.json"
    assert main([argv[0], str(model), *argv[1:], "--json", str(out)]) == 0
    return json.loads(out.read_text())


def test_reversed_line_trim_flutter_gust(tmp_path):
    w = Wing(sweep_deg=25.0, dihedral_deg=5.0, taper=0.5, elements=6)
    trim = ["trim-static", "--speed", "25", "--rho", str(RHO), "--aoa", "3"]
    a, b = _cli(tmp_path, w, trim, "fwd"), _cli(tmp_path, w.flipped(), trim, "rev")
    assert b["tip_displacement"] == pytest.approx(a["tip_displacement"], rel=1e-6, abs=1e-9)
    assert b["tip_twist_deg"] == pytest.approx(a["tip_twist_deg"], rel=1e-6)
    assert b["root_bending_moment"] == pytest.approx(a["root_bending_moment"], rel=1e-6)
    fl = ["flutter", "--rho", str(RHO), "--speeds", "38:44:2"]
    a, b = _cli(tmp_path, w, fl, "ffwd"), _cli(tmp_path, w.flipped(), fl, "frev")
    assert b["flutter_speed"] == pytest.approx(a["flutter_speed"], rel=1e-6)
    gust = ["gust", "--speed", "25", "--rho", str(RHO), "--aoa", "3", "--duration", "0.4",
            "--one-minus-cosine", "5", "1"]
    a, b = _cli(tmp_path, w, gust, "gfwd"), _cli(tmp_path, w.flipped(), gust, "grev")
    assert a["root_moment"][0] > 0  # tip-up bending at a positive angle of attack
    # the same physical wing: the same moment history (IDAS tolerance 1e-5 relative)
    assert np.allclose(b["root_moment"], a["root_moment"], rtol=1e-3,
                       atol=1e-3 * np.abs(a["root_moment"]).max())


def test_reversed_line_linear_outputs():
    w = Wing(sweep_deg=10.0, taper=0.6, elements=6)
    lins = []
    for v in (w, w.flipped()):
        m = build_coupled(v.aircraft())
        lins.append(linearise(m, static_equilibrium(m, speed=20.0, rho=RHO, aoa=0.05)))
    # same outputs: the same transfer at zero frequency from the flap (order-free check)
    for lin in lins:
        assert lin.output_names == ("tip_z", "tip_twist", "root_moment")
    g = [lin.C @ np.linalg.solve(lin.A.toarray(), -lin.Bc.toarray()) for lin in lins]
    assert np.allclose(g[1], g[0], rtol=1e-6, atol=1e-9 * np.abs(g[0]).max())
    assert g[0][2, 0] > 0  # a flap down raises the lift: tip-up root moment


# --------------------------------------------------------------------------------------
# a left wing reads like a right wing
def test_left_wing_reads_like_the_mirrored_right_wing(tmp_path, capsys):
    w = Wing(sweep_deg=25.0, dihedral_deg=5.0, taper=0.5, elements=6, twist_deg=(2.0, -1.0))
    trim = ["trim-static", "--speed", "25", "--rho", str(RHO), "--aoa", "3", "--gravity"]
    r, left = _cli(tmp_path, w, trim, "right"), _cli(tmp_path, w.mirrored(), trim, "left")
    assert r["root_bending_moment"] > 0 and r["tip_displacement"][2] > 0
    assert left["root_bending_moment"] == pytest.approx(r["root_bending_moment"], rel=1e-6)
    assert left["tip_twist_deg"] == pytest.approx(r["tip_twist_deg"], rel=1e-6)
    assert left["tip_displacement"][1] == pytest.approx(-r["tip_displacement"][1], rel=1e-6)
    assert "tip-up positive" in capsys.readouterr().out


# --------------------------------------------------------------------------------------
# streamwise chord and chord-aligned section axes
def _swept(**aero_extra) -> dict:
    doc = Wing(sweep_deg=30.0, dihedral_deg=10.0, elements=4, flap=None).document()
    doc["beams"][0]["aero"]["chord"] = 1.0
    doc["beams"][0]["aero"].update(aero_extra)
    return doc


def test_chord_is_streamwise_by_default():
    c30 = np.cos(np.deg2rad(30.0))
    ac = parse_aircraft(_swept())
    # the strips carry the chord normal to the beam: c cos(sweep)
    assert np.allclose(ac.aero.chord, c30)
    # so the lifting area is the streamwise chord times the projected span (along y, z)
    area, _ = ac.reference_area()
    assert area == pytest.approx(1.0 * 16.0 * c30)
    normal = parse_aircraft(_swept(chord_direction="normal"))
    assert np.allclose(normal.aero.chord, 1.0)
    with pytest.raises(ValueError, match="chord_direction"):
        parse_aircraft(_swept(chord_direction="spanwise"))


def test_section_axes_follow_the_chord_on_a_swept_dihedral_wing():
    ac = parse_aircraft(_swept())
    F = ac.frames
    # e2 along the chord: aft = -e2 exactly on a right wing, e3 normal to beam and chord
    assert np.allclose(ac.aero.aft, [0.0, -1.0, 0.0], atol=1e-12)
    x_in_plane = np.array([1.0, 0.0, 0.0]) - F[:, 0, 0][:, None] * F[:, :, 0]
    assert np.allclose(np.einsum("eij,ej->ei", F.transpose(0, 2, 1), x_in_plane)[:, 2], 0.0,
                       atol=1e-12)
    assert np.all(F[:, 2, 2] > 0)  # on the side of up = +z
    # the old construction stays available: e3 = up made normal to the beam, which leaves
    # the chord off e2 by ~ sin(sweep) sin(dihedral)
    doc = _swept()
    doc["beams"][0]["section_axes"] = "up"
    old = parse_aircraft(doc)
    assert abs(old.aero.aft[0, 2]) > 0.05
    doc["beams"][0]["section_axes"] = "skewed"
    with pytest.raises(ValueError, match="section_axes"):
        parse_aircraft(doc)


# --------------------------------------------------------------------------------------
# the linear output rows are the derivatives of the nonlinear outputs
@pytest.mark.parametrize("flip", [False, True])
def test_output_rows_are_derivatives_of_the_nonlinear_outputs(flip):
    from casgla import outputs

    w = Wing(sweep_deg=20.0, dihedral_deg=6.0, taper=0.6, elements=6, side=-1)
    w = w.flipped() if flip else w
    m = build_coupled(w.aircraft())
    tr = static_equilibrium(m, speed=25.0, rho=RHO, aoa=0.06, gravity=True, steps=2)
    ax = outputs.wing_axes(m.aircraft)
    q0 = tr.x[: m.n_q]
    rows = outputs.output_rows(m.beam, ax, q0, tr.qr)
    dq = np.random.default_rng(1).standard_normal(m.n_q) * 1e-3

    def moment(q):
        return outputs.root_moment(m.beam, ax, outputs.root_strains(m.beam, ax, q, tr.qr))[0]

    # central differences: error O(h^2) against the h^0 derivative; h = 1e-3 of a 1e-3
    # perturbation keeps it far below 1e-6 of the value while round-off stays ~eps/h
    h = 1e-3
    fd = (moment(q0 + h * dq) - moment(q0 - h * dq)) / (2 * h)
    assert rows[2] @ dq == pytest.approx(fd, rel=1e-6)
    tip = m.beam.dofs.node_slice(ax.tip_node).start + 2
    assert rows[0] @ dq == pytest.approx(dq[tip], rel=1e-12)
    # the twist row: the rotation increment about the deformed nose-up axis (unit length)
    assert np.linalg.norm(rows[1]) == pytest.approx(1.0, rel=1e-12)
