"""Laws over random geometries (hypothesis): each test checks a law, not a stored number.

* mirror symmetry: a left wing is the mirror image of a right wing: same frequencies,
  mirrored deflections, the same loads, outputs and aeroelastic eigenvalues;
* reversal invariance: a wing whose line is given tip to root is the same wing;
* in-plane rotation invariance: sweep changes nothing in vacuo;
* continuity as sweep and dihedral go to zero;
* rigid-body invariance of the free-flying aircraft: translating it changes nothing,
  rotating its structure about the free stream changes no in-vacuo frequency;
* classical sweep effects: sweep-back raises the divergence speed and forward sweep lowers
  it (within the independent Ritz-Galerkin model's accuracy), wash-out relieves the load.

Examples are few and derandomised (the same pseudo-random geometries on every machine), so
that CI stays fast (< 2 min together) and a failure is reproducible.
"""

import copy
import tomllib

import numpy as np
import pytest
import scipy.linalg as sl
from _wings import (
    Wing,
    in_vacuo,
    mirror_point,
    mirror_rotation,
    set_distance,
)
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from casgla import outputs
from casgla.aircraft import model_path, parse_aircraft
from casgla.beam.model import build_beam
from casgla.linearise import linearise
from casgla.model import build_coupled
from casgla.trim import static_equilibrium

RHO = 0.0889
# no shrinking: each example builds models (seconds); the failing example is printed as is
_NO_SHRINK = (Phase.explicit, Phase.reuse, Phase.generate)


def few(n: int):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    phases=_NO_SHRINK, suppress_health_check=[HealthCheck.too_slow])


FEW = few(3)

wings = st.builds(
    Wing,
    sweep_deg=st.floats(-20.0, 30.0), dihedral_deg=st.floats(-5.0, 10.0),
    taper=st.floats(0.4, 1.0), twist_deg=st.tuples(st.floats(-3.0, 3.0),
                                                   st.floats(-3.0, 3.0)),
    elastic_axis=st.floats(-0.3, 0.3), cg_aft=st.floats(-0.1, 0.1),
    flap=st.sampled_from([None, (0.5, 1.0), (0.2, 0.7)]), elements=st.just(6),
    EA=st.just(2e7),  # stiff (axial strain ~1e-6) but not so stiff that round-off of the
    # eigen-solutions, which grows with the largest frequency, hides a real difference
)
conditions = st.tuples(st.floats(10.0, 20.0), st.floats(0.5, 3.0))  # speed, aoa [deg]


def _state(w: Wing, speed: float, aoa_deg: float) -> dict:
    """Everything the laws compare, for one way of writing a wing."""
    from casgla.flutter import static_stiffness

    ac = w.aircraft()
    m = build_coupled(ac)
    tr = static_equilibrium(m, speed=speed, rho=RHO, aoa=np.deg2rad(aoa_deg), gravity=True,
                            steps=2)
    ax = outputs.wing_axes(ac)
    lin = linearise(m, tr)
    lam = lin.eigenvalues()  # every finite one: the stiff axial modes set |A|
    K = static_stiffness(m, tr)
    # K_ae is not symmetric: an eigenvalue moves by up to n eps |K| kappa under rounding,
    # kappa = 1 / |y^H x| its condition number (Golub & Van Loan, sec. 7.2.2)
    kae, Y, X = sl.eig(K, left=True, right=True)
    kappa = 1.0 / np.abs(np.einsum("ij,ij->j", Y.conj(), X))
    kae_tol = float(K.shape[0] * np.finfo(float).eps * np.linalg.norm(K, 2) * kappa.max())
    gain = None
    if m.n_surfaces:  # steady output per flap angle: C (-A)^-1 Bc
        gain = lin.C @ np.linalg.solve(lin.A.toarray(), -lin.Bc.toarray())
    eps = outputs.root_strains(m.beam, ax, tr.x[: m.n_q], tr.qr)
    low = lam[np.abs(lam) < 500.0]
    return {
        "tip": tr.positions[ax.tip_node] - ac.nodes[ax.tip_node],
        "tip_rotation": tr.rotations[ax.tip_node],
        "twist": outputs.tip_twist(ax, tr.rotations),
        "moment": float(outputs.root_moment(m.beam, ax, eps)[0]),
        "eig": low, "moduli": np.sort(np.abs(low)),
        # eigenvalue round-off of the dense QZ: n eps |A|, |A| ~ |lambda_max|^2 of the
        # pencil's second-order structure (Golub & Van Loan, sec. 7.7)
        "eig_tol": float(m.n_x * np.finfo(float).eps * np.abs(lam).max() ** 2),
        "kae": kae, "kae_tol": kae_tol,
        "gain": gain,
    }


def _same_wing(a: dict, b: dict, *, mirror: bool) -> None:
    # The two models are the same matrices with permuted/mirrored rows: they differ by
    # rounding, of the Newton solve (residual 1e-9 of the load: 1e-6 relative on the
    # static outputs, and on the steady gains, whose solve has cond(K_ae) eps ~ 1e-8) and
    # of the dense eigen-solutions (bounds from the conditioning, see _wings.py).
    tip_a = mirror_point(a["tip"]) if mirror else a["tip"]
    rot_a = mirror_rotation(a["tip_rotation"]) if mirror else a["tip_rotation"]
    assert np.allclose(b["tip"], tip_a, rtol=1e-6, atol=1e-9 * np.abs(a["tip"]).max())
    assert np.allclose(b["tip_rotation"], rot_a, rtol=1e-6, atol=1e-9)
    assert b["twist"] == pytest.approx(a["twist"], rel=1e-6, abs=1e-10)
    assert b["moment"] == pytest.approx(a["moment"], rel=1e-6)
    assert set_distance(b["eig"], a["eig"]) <= a["eig_tol"]
    assert set_distance(b["kae"], a["kae"]) <= a["kae_tol"]
    if a["gain"] is not None:
        assert np.allclose(b["gain"], a["gain"], rtol=1e-6,
                           atol=1e-9 * np.abs(a["gain"]).max(axis=0))


@FEW
@given(w=wings, cond=conditions)
def test_mirror_symmetry(w, cond):
    a, b = _state(w, *cond), _state(w.mirrored(), *cond)
    _same_wing(a, b, mirror=True)


@FEW
@given(w=wings, cond=conditions)
def test_reversal_invariance(w, cond):
    _same_wing(_state(w, *cond), _state(w.flipped(), *cond), mirror=False)


@few(2)
@given(w=wings, psi=st.floats(-40.0, 40.0))
def test_in_plane_rotation_changes_no_frequency_in_vacuo(w, psi):
    # a flat wing rotated in its plane (a change of sweep): in vacuo nothing changes
    flat = Wing(**{**w.__dict__, "dihedral_deg": 0.0})
    rotated = Wing(**{**flat.__dict__, "rotate_z_deg": psi})
    (om0, tol), (om1, _) = (in_vacuo(build_beam(v.aircraft())) for v in (flat, rotated))
    assert np.all(np.abs(om1[:8] - om0[:8]) <= tol[:8])


def _divergence(w: Wing) -> float | None:
    from casgla.flutter import linear_divergence_speed

    untwisted = Wing(**{**w.__dict__, "twist_deg": (0.0, 0.0)})  # undeformed at zero AoA
    return linear_divergence_speed(build_coupled(untwisted.aircraft(), profile_drag=False),
                                   rho=RHO)


@few(2)
@given(w=wings, cond=conditions, direction=st.floats(0.0, 2 * np.pi),
       delta=st.floats(0.2, 1.0))
def test_continuity_as_sweep_and_dihedral_vanish(w, cond, direction, delta):
    # along a ray (sweep, dihedral) = t (cos d, sin d): |f(t) - f(0)| must shrink with t
    # (at least linearly: a tenth of t gives at most a fifth of the change)
    def at(t):
        v = Wing(**{**w.__dict__, "sweep_deg": t * np.cos(direction),
                    "dihedral_deg": t * np.sin(direction)})
        s = _state(v, *cond)
        return np.array([s["tip"][2], s["twist"], s["moment"], *s["moduli"][:4]])

    f0, f1, f2 = at(0.0), at(delta / 10), at(delta)
    d1, d2 = np.abs(f1 - f0), np.abs(f2 - f0)
    assert np.all(d1 <= 0.2 * d2 + 1e-7 * np.abs(f0))


@few(3)
@given(w=wings, sweeps=st.tuples(st.floats(-20.0, 1.0), st.floats(-20.0, 1.0)))
def test_sweep_back_raises_divergence_forward_sweep_lowers_it(w, sweeps):
    lo, hi = sorted(sweeps)
    if hi - lo < 1.0:
        hi = lo + 1.0
    u = [_divergence(Wing(**{**w.__dict__, "sweep_deg": s, "elements": 8})) for s in (lo, hi)]
    assert u[0] is not None  # within [-20, 1] deg every such wing diverges
    assert u[1] is None or u[1] > u[0]


@few(2)
@given(w=wings, cond=conditions, washout=st.floats(1.0, 4.0))
def test_washout_relieves_the_load(w, cond, washout):
    root = w.twist_deg[0]
    plain = _state(Wing(**{**w.__dict__, "twist_deg": (root, root)}), *cond)
    washed = _state(Wing(**{**w.__dict__, "twist_deg": (root, root - washout)}), *cond)
    assert washed["moment"] < plain["moment"]
    assert washed["tip"][2] < plain["tip"][2]


# --------------------------------------------------------------------------------------
# the free-flying aircraft
_UAV = tomllib.loads(model_path("uav").read_text())


def _moved(doc: dict, shift, roll: float = 0.0) -> dict:
    """The aircraft translated by ``shift`` [m] and rolled by ``roll`` [rad] about x."""
    doc = copy.deepcopy(doc)
    c, s = np.cos(roll), np.sin(roll)
    R = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    d = np.asarray(shift, dtype=float)

    def mv(p):
        return (R @ np.asarray(p, dtype=float) + d).tolist()

    def rot(v):
        return (R @ np.asarray(v, dtype=float)).tolist()

    doc["boundary"]["node"] = mv(doc["boundary"]["node"])
    for b in doc["beams"]:
        b["up"] = rot(b["up"])
        for seg in b.get("segments", []):
            for k in ("start", "end", "center"):
                if k in seg:
                    seg[k] = mv(seg[k])
            if "axis" in seg:
                seg["axis"] = rot(seg["axis"])
    for lm in doc.get("lumped_masses", []):
        lm["position"] = mv(lm["position"])
        if "offset" in lm:
            lm["offset"] = rot(lm["offset"])
        if "inertia" in lm:
            J = np.asarray(lm["inertia"], dtype=float)
            J = np.diag(J) if J.ndim == 1 else J
            lm["inertia"] = (R @ J @ R.T).tolist()
    for t in doc.get("thrust", []):
        t["node"] = mv(t["node"])
        t["direction"] = rot(t["direction"])
    return doc


@few(1)
@given(shift=st.tuples(st.floats(-5.0, 5.0), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0)))
def test_translating_the_aircraft_changes_nothing(shift):
    from casgla.flight.model import build_free_flight
    from casgla.flight.modes import flight_modes
    from casgla.flight.trim import trim_flight

    res = []
    for doc in (_UAV, _moved(_UAV, shift)):
        ac = parse_aircraft(doc, elements_scale=0.25)
        m = build_free_flight(ac)
        tr = trim_flight(m, speed=ac.flight.speed, rho=ac.flight.rho)
        fm = flight_modes(m, tr, max_frequency=30.0)
        res.append((tr, fm))
    (a, fa), (b, fb) = res
    # trim tolerance 1e-9 of the weight; eigenvalues to the QZ's eps |A| (see above)
    assert b.aoa == pytest.approx(a.aoa, rel=1e-6)
    assert b.controls["elevator"] == pytest.approx(a.controls["elevator"], rel=1e-6)
    assert b.tip_deflection == pytest.approx(a.tip_deflection, rel=1e-6)
    assert set_distance(fb.eigenvalues, fa.eigenvalues) <= 1e-6 * np.abs(fa.eigenvalues).max()
    assert np.allclose(fb.linear.C, fa.linear.C, rtol=1e-6,
                       atol=1e-9 * np.abs(fa.linear.C).max(axis=1, keepdims=True))


@few(1)
@given(roll=st.floats(-np.pi, np.pi), shift=st.tuples(st.floats(-3.0, 3.0),
                                                      st.floats(-3.0, 3.0),
                                                      st.floats(-3.0, 3.0)))
def test_moving_the_aircraft_changes_no_frequency_in_vacuo(roll, shift):
    # a rigid motion of the whole structure (here a roll about the free stream, which keeps
    # every chord direction, and a translation) leaves its in-vacuo frequencies unchanged
    (om0, tol), (om1, _) = (in_vacuo(build_beam(parse_aircraft(doc, elements_scale=0.1)))
                            for doc in (_UAV, _moved(_UAV, shift, roll)))
    assert np.all(np.abs(om1[:10] - om0[:10]) <= tol[:10])
