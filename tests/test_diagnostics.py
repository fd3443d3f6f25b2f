"""casgla.diagnostics (stability, growth, strip incidence) and the output helpers of
casgla.io (atomic output folder, output checks, nullable JSON values, progress)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from casgla.diagnostics import (
    ATTACHED_FLOW_LIMIT,
    equilibrium_stability,
    response_growth,
    strip_incidence,
)
from casgla.io import (
    OutputExistsError,
    Progress,
    check_writable,
    nullable,
    output_dir,
    write_json,
)

MODELS = Path(__file__).resolve().parents[1] / "models"


class Pencil:
    def __init__(self, A, E):
        self.A, self.E = sp.csr_matrix(A), sp.csr_matrix(E)


def oscillators(pairs, *, scale=1.0, rng=None):
    """Block-diagonal pencil with eigenvalues sigma +- i omega, hidden by a random
    similarity transform (so that the eigenvalues carry round-off) and scaled by
    ``scale``."""
    blocks = [np.array([[s, w], [-w, s]]) for s, w in pairs]
    A = np.zeros((2 * len(blocks),) * 2)
    for k, b in enumerate(blocks):
        A[2 * k:2 * k + 2, 2 * k:2 * k + 2] = b
    rng = rng or np.random.default_rng(3)
    T = np.eye(A.shape[0]) + 0.1 * rng.standard_normal(A.shape)
    return Pencil(scale * T @ A, scale * T)


@pytest.mark.parametrize("dense_max", [10_000, 0], ids=["dense", "sparse"])
def test_stability_finds_the_unstable_pair_and_ignores_round_off(dense_max):
    # flutter-like pair +0.05 +- 13i next to stiff undamped pairs at 1e5 rad/s (their real
    # parts are round-off, |A| ~ 1e5): exactly one unstable pair, rate to 1e-8 relative
    pairs = [(-0.3, 2.0), (0.05, 13.0), (-1.0, 40.0)] + [(0.0, 1e5 * (1 + 0.01 * k))
                                                         for k in range(40)]
    chk = equilibrium_stability(oscillators(pairs), dense_max=dense_max, omega_max=1e3)
    assert not chk.stable and chk.unstable.size == 1
    assert chk.unstable[0] == pytest.approx(0.05 + 13j, rel=1e-8)
    assert chk.max_real == pytest.approx(0.05, rel=1e-6)
    assert "UNSTABLE" in chk.warnings[0] and "0.05" in chk.warnings[0]
    stable = equilibrium_stability(oscillators([(-s, w) if s > 0 else (s, w)
                                                for s, w in pairs]), dense_max=dense_max,
                                   omega_max=1e3)
    assert stable.stable and stable.warnings == ()
    assert stable.least_damped.real == pytest.approx(-0.05, rel=1e-6)


def test_stability_margin_follows_the_models_scale():
    # the same pencil scaled by 1e6: same eigenvalues, same verdict (a fixed absolute
    # margin would either miss the instability or flag the round-off of the stiff pairs)
    pairs = [(2e-3, 5.0), (-0.1, 30.0)] + [(0.0, 1e6 * (1 + 0.01 * k)) for k in range(30)]
    for scale in (1.0, 1e6):
        chk = equilibrium_stability(oscillators(pairs, scale=scale))
        assert chk.unstable.size == 1
        assert chk.unstable[0] == pytest.approx(2e-3 + 5j, rel=1e-7)
        assert np.all(chk.bounds > 0)


@pytest.fixture(scope="module")
def wing6():
    from casgla.aircraft import parse_aircraft
    from casgla.model import build_coupled

    try:
        import tomllib
    except ImportError:  # pragma: no cover
        import tomli as tomllib
    d = tomllib.loads((MODELS / "patil_wing.toml").read_text().replace("elements = 48",
                                                                          "elements = 6"))
    return build_coupled(parse_aircraft(d, source="wing6"))


def _trim(model, speed, aoa_deg, steps=2):
    from casgla.trim import static_equilibrium

    return static_equilibrium(model, speed=speed, rho=0.0889, aoa=np.deg2rad(aoa_deg),
                              steps=steps)


def test_patil_wing_flutter_boundary(wing6):
    # the 6-element Patil wing (1 deg, drag) is stable at 20 m/s and flutters at 27.5 m/s:
    # the unstable eigenvalue is an oscillatory pair, and it is the rightmost eigenvalue of
    # an independent dense QZ of the unequilibrated pencil, within the two solves' round-off
    # (the check's own bound on its eigenvalue, and as much again for the plain QZ)
    import scipy.linalg as sl

    from casgla.linearise import linearise

    lo = equilibrium_stability(linearise(wing6, _trim(wing6, 20.0, 1.0)))
    lin = linearise(wing6, _trim(wing6, 27.5, 1.0))
    hi = equilibrium_stability(lin)
    assert lo.stable and lo.warnings == ()
    assert not hi.stable
    lam = hi.unstable[np.argmax(hi.unstable.real)]
    assert abs(lam.imag) > 1.0  # flutter, not divergence
    ref = sl.eigvals(lin.A.toarray(), lin.E.toarray())
    ref = ref[np.isfinite(ref)]
    # the rightmost pair: which of its two conjugates an argmax of the real parts picks
    # is round-off, so the member in the upper half plane is compared
    top = ref[np.argmax(ref.real)]
    top, lam = complex(top.real, abs(top.imag)), complex(lam.real, abs(lam.imag))
    bound = hi.bounds[int(np.argmin(abs(hi.eigenvalues - lam)))]
    assert 0 < bound < 0.1 * lam.real  # resolved beyond round-off
    assert abs(lam - top) <= 2 * bound


def test_strip_incidence_of_a_static_equilibrium(wing6):
    # the undeformed wing at rest in a free stream at 7 deg: every strip at exactly 7 deg;
    # a static equilibrium at 25 deg is beyond the attached-flow range
    p = wing6.params(speed=20.0, rho=0.0889, aoa=np.deg2rad(7.0))
    inc = strip_incidence(wing6, wing6.x0(), u=np.zeros(wing6.n_u), params=p,
                          qr=wing6.beam.identity_ref())
    assert np.allclose(np.rad2deg(inc.alpha), 7.0, rtol=0, atol=1e-12)
    assert inc.warnings == () and not inc.reverse_flow
    tr = _trim(wing6, 20.0, 25.0, steps=4)
    inc = strip_incidence(wing6, tr.x, u=tr.u, params=tr.params, qr=tr.qr)
    assert inc.max_alpha > ATTACHED_FLOW_LIMIT
    assert "attached-flow range" in inc.warnings[0] and "+-12 deg" in inc.warnings[0]
    # a gust adds its angle: 20 m/s gust at 20 m/s is 45 deg on every strip of a wing at 0
    tr = _trim(wing6, 20.0, 0.0)
    inc = strip_incidence(wing6, np.vstack([tr.x, tr.x]), u=tr.u, params=tr.params,
                          qr=tr.qr, wg=np.array([np.zeros(wing6.n_strips),
                                                 np.full(wing6.n_strips, 20.0)]),
                          t=np.array([0.0, 1.0]))
    assert np.rad2deg(inc.max_alpha) == pytest.approx(45.0, abs=0.5) and inc.time == 1.0


def test_response_growth():
    t = np.linspace(0, 20, 2001)
    decay = np.exp(-0.3 * t) * np.sin(13 * t)
    grow = 1e-3 * np.exp(0.2 * t) * np.sin(13 * t)
    g = response_growth(t, grow, name="tip", reference=0.0)
    assert g.growing and g.rate == pytest.approx(0.2, rel=0.1)
    assert "tip GROWS" in g.warnings[0]
    assert not response_growth(t, decay, reference=0.0).growing
    # stationary random response (turbulence): not growing, for many seeds
    for seed in range(20):
        rng = np.random.default_rng(seed)
        y = np.convolve(rng.standard_normal(t.size), np.exp(-np.arange(200) / 30.0), "same")
        assert not response_growth(t, y, reference=0.0).growing
    # the README case: a gust response decaying first, then the unstable mode taking over
    late = np.exp(-0.3 * t) * np.sin(17 * t) + 2e-3 * np.exp(0.19 * t) * np.sin(13 * t)
    assert response_growth(t, late, reference=0.0, after=0.8).growing
    bad = grow.copy()
    bad[1500:] = np.nan
    g = response_growth(t, bad)
    assert g.growing and "not finite from t = 15" in g.warnings[0]
    with pytest.raises(ValueError, match="t, y"):
        response_growth(t, grow[:-1])


def test_output_dir_appears_complete_or_not_at_all(tmp_path):
    out = tmp_path / "run"
    with output_dir(out) as tmp:
        (tmp / "a.txt").write_text("a")
        assert not out.exists()
    assert (out / "a.txt").read_text() == "a"
    with pytest.raises(OutputExistsError):
        with output_dir(out):
            pass
    with pytest.raises(KeyboardInterrupt):
        with output_dir(out, force=True) as tmp:
            (tmp / "b.txt").write_text("b")
            raise KeyboardInterrupt
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no temporary left
    assert sorted(p.name for p in out.iterdir()) == ["a.txt"]  # the old one kept
    with output_dir(out, force=True) as tmp:
        (tmp / "c.txt").write_text("c")
    assert sorted(p.name for p in out.iterdir()) == ["c.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_check_writable(tmp_path):
    (tmp_path / "f").write_text("")
    check_writable([tmp_path / "new" / "deeper" / "x.json"])  # folders will be created
    with pytest.raises(OSError, match="f is not a folder"):
        check_writable([tmp_path / "f" / "x.json"])
    with pytest.raises(OutputExistsError):
        check_writable([tmp_path / "f"])
    with pytest.raises(OSError, match="it is a folder"):
        check_writable([tmp_path], force=True)


def test_nullable_values_become_null_others_raise(tmp_path):
    p = write_json(tmp_path / "r.json", {"speed": nullable(float("nan")),
                                         "eig": nullable(np.array([[1.0, np.nan]])),
                                         "ok": 2.0})
    assert json.loads(p.read_text()) == {"speed": None, "eig": [[1.0, None]], "ok": 2.0}
    with pytest.raises(ValueError, match="data.speed: non-finite"):
        write_json(tmp_path / "s.json", {"speed": float("nan")})


def test_progress_reports_the_time_reached():
    buf = io.StringIO()
    pr = Progress(10.0, label="run", stream=buf, interval=0.0)
    pr.update(2.5)
    pr.update(10.0)
    pr.close()
    lines = buf.getvalue().splitlines()
    assert lines[0].startswith("run: t = 2.5 of 10 s simulated (25 %")
    assert "(100 %" in lines[1]
    with pytest.raises(ValueError, match="total"):
        Progress(0.0)


def test_progress_reports_the_end_and_leaves_the_run_unchanged():
    # x'' + 2 zeta w x' + w^2 x = sin(3 t) as x' = v, v' = a, 0 = a + 2 zeta w v + w^2 x
    # - sin(3 t): a run with progress is the same single IDAS call (never split: a restart
    # in mid-run kicks the stiff modes, casgla.dae's docstring), told its start and end
    import casadi as ca

    from casgla.dae import integrate_dae

    w, zeta = 4.0, 0.1
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 2)
    z = ca.SX.sym("z", 1)
    p = ca.SX.sym("p", 0)
    ode = ca.vertcat(x[1], z[0])
    alg = z[0] + 2 * zeta * w * x[1] + w**2 * x[0] - ca.sin(3 * t)
    grid = np.linspace(0.0, 6.0, 601)
    args = (x, z, p, ode, alg, grid, np.zeros(2), np.zeros(1), np.zeros(0))
    one = integrate_dae(*args, rtol=1e-9, atol=1e-11, t=t)
    buf = io.StringIO()
    told = integrate_dae(*args, rtol=1e-9, atol=1e-11, t=t,
                         progress=Progress(6.0, stream=buf, interval=0.0))
    assert np.array_equal(told.x, one.x)
    assert told.stats["nsteps"] == one.stats["nsteps"]
    lines = buf.getvalue().splitlines()
    assert len(lines) == 2 and "t = 0 of 6 s" in lines[0] and "t = 6 of 6 s" in lines[1]
    # an independent integrator on the ODE form
    from scipy.integrate import solve_ivp

    ref = solve_ivp(lambda tt, y: [y[1], np.sin(3 * tt) - 2 * zeta * w * y[1] - w**2 * y[0]],
                    (0.0, 6.0), [0.0, 0.0], t_eval=grid, rtol=1e-11, atol=1e-13)
    assert np.abs(one.x - ref.y.T).max() < 1e-6


def test_collapsed_step_fails_fast_with_a_diagnosis():
    """An undamped 1e4 rad/s oscillator kicked by a kink in its forcing (like a beam's
    axial mode after an abrupt input): IDAS must resolve it step by step, ~1e5 steps per
    output interval of 1 s. The run must stop at MAX_STEPS_PER_OUTPUT with a message that
    says why, not crawl."""
    import time

    import casadi as ca

    from casgla.dae import MAX_STEPS_PER_OUTPUT, integrate_dae

    w = 1e4
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 2)
    z = ca.SX.sym("z", 1)
    # forced by a ramp from 0.5 s: the kink leaves a free oscillation of 1e-7 (> atol)
    ramp = w**2 * 1e-3 * ca.fmax(0.0, t - 0.5)
    t0 = time.perf_counter()
    with pytest.raises(RuntimeError, match="step size collapsed") as err:
        integrate_dae(x, z, ca.SX.sym("p", 0), ca.vertcat(x[1], z[0]),
                      z[0] + w**2 * x[0] - ramp, np.array([0.0, 1.0, 2.0]), np.zeros(2),
                      np.zeros(1), np.zeros(0), rtol=1e-6, atol=1e-9, t=t)
    # on the first line: the GLA pipeline records the first line of a failure
    assert "step size collapsed" in str(err.value).splitlines()[0]
    # the budget, not the clock, stops it: well under a minute on any machine
    assert MAX_STEPS_PER_OUTPUT <= 100_000 and time.perf_counter() - t0 < 60.0


def test_step_cap_is_read_when_the_integrator_is_built(monkeypatch):
    """``casgla.dae.MAX_STEPS_PER_OUTPUT`` is the cap a caller may change: an IDAS built
    after the change uses it (it used to be frozen into the options at import)."""
    import casadi as ca

    import casgla.dae as dae

    x = ca.MX.sym("x")
    f = ca.Function("f", [ca.MX.sym("t"), x, ca.MX.sym("z", 0), ca.MX.sym("p", 0),
                          ca.MX.sym("u", 0)], [-x, ca.MX(0, 1), ca.MX(0, 1), ca.MX(0, 1)],
                    ["t", "x", "z", "p", "u"], ["ode", "alg", "quad", "zero"])
    monkeypatch.setattr(dae, "MAX_STEPS_PER_OUTPUT", 7)
    assert dae.IDAS(f, rtol=1e-6, atol=1e-9)._opts()["max_num_steps"] == 7
