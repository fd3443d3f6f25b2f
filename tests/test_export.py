"""Controller export: Tustin with prewarping, the rate check, JSON/.mat files and the
generated C update compiled with the system compiler (tiny Patil wing design)."""

from __future__ import annotations

import json
import math
import shutil
import subprocess

import control as ct
import numpy as np
import pytest
import scipy.linalg as sl
from scipy.io import loadmat

from casgla.cli import main
from casgla.export import (
    RateTooLowError,
    c_source,
    discretise,
    export_design,
    load_design,
    pole_check,
    pole_mapping_error,
)
from casgla.sweep import Case, run_case


@pytest.fixture(scope="module")
def saved_design(tmp_path_factory):
    """A verified Riccati design on the tiny wing (3-mode ROM, Kc = 10), saved."""
    case = Case(aircraft="patil_wing", elements_scale=0.25, model="rom", loop="closed",
                gust_gradient=10.0, gust_amplitude=0.2, speed=20.0, rho=0.0889,
                aoa=math.radians(1.0), gravity=9.80665, surface="flap", Kc=10.0,
                method="riccati", n_structural=2, t_after=1.0)
    d = run_case(case).design
    path = tmp_path_factory.mktemp("design") / "riccati"
    d.save(path)
    return path


def _matrices(sys):
    return tuple(np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))


def _step_errors(K, rate, prewarp, t_final):
    """Discrete step response minus the continuous one, the predicted Tustin error and a
    bound on the rest.

    The discrete controller sees the samples u_k = 1 (k >= 0), u_{-1} = 0, which Tustin
    (the trapezoidal rule) treats as their linear interpolation: the continuous reference
    is the controller's exact response (matrix exponential) to a ramp from 0 at -T to 1 at
    0, then 1. For one mode x' = lam x + b u, mu = lam T, both responses have closed
    forms: x_k = -(b/lam) [1 - rho^k / (1 - mu/2)] with rho = (1 + mu/2)/(1 - mu/2) =
    exp(mu + mu^3/12 + ...), and x(kT) = -(b/lam) [1 - e^{mu k} (e^mu - 1)/mu]. Their
    difference is, with the time scaling T'/T - 1 = delta = (w_p T)^2/12 of prewarping,

        e(t) = (T^2/12) b [lam + (lam^2 + w_p^2) t] e^{lam t} (1 + O(mu) + O(delta)),

    the O(mu) rest being (T^2/12) b lam mu (1 + lam t/2) e^{lam t}, at most |mu| times the
    mode's peak leading term. Summed over the modes: |e - pred| <= (mu_max + delta)
    (1 + mu_max) sum_i max_t |pred_i(t)|.
    """
    A, B, C, D = _matrices(K)
    n = A.shape[0]
    dc = discretise(K, rate, prewarp=prewarp)
    T = dc.dt
    N = int(round(t_final / T)) + 1
    y = dc.simulate(np.ones((N, 1)))[:, 0]
    M = np.zeros((n + 2, n + 2))
    M[:n, :n], M[:n, n], M[n, n + 1] = A, B[:, 0], 1.0 / T
    z = np.r_[(sl.expm(M * T) @ np.r_[np.zeros(n), 0.0, 1.0])[:n], 1.0]
    M2 = np.zeros((n + 1, n + 1))
    M2[:n, :n], M2[:n, n] = A, B[:, 0]
    Phi = sl.expm(M2 * T)
    ref = np.empty(N)
    for k in range(N):
        ref[k] = C[0] @ z[:n] + D[0, 0]
        z = Phi @ z
    lam, V = np.linalg.eig(A)
    cb = (C @ V)[0] * np.linalg.solve(V, B)[:, 0]
    t = T * np.arange(N)
    wp2 = (prewarp or 0.0) ** 2
    modes = (T ** 2 / 12 * cb[:, None] * (lam[:, None] + (lam[:, None] ** 2 + wp2) * t)
             * np.exp(lam[:, None] * t))
    pred = modes.sum(axis=0).real
    mu = float(np.max(np.abs(lam))) * T
    rest = (mu + wp2 * T ** 2 / 12) * (1 + mu) * np.abs(modes).max(axis=1).sum()
    return y - ref, pred, rest, ref, dc


def test_step_response_within_tustin_error(saved_design):
    K = load_design(saved_design).controller.system
    rate = 2.0 * pole_check(np.linalg.eigvals(K.A), 1.0).min_rate  # twice the minimum
    for prewarp in (None, 0.05 * math.pi * rate):  # none, and 5 % of Nyquist
        err, pred, rest, ref, dc = _step_errors(K, rate, prewarp, t_final=2.0)
        # the error is the leading Tustin term, up to the bounded next-order rest
        assert np.max(np.abs(err - pred)) <= rest
        assert rest < 0.5 * np.max(np.abs(pred))  # (so the check has teeth)
        # and it is small: the continuous step response is reproduced
        assert np.max(np.abs(err)) < 0.01 * np.max(np.abs(ref))


def test_tustin_is_second_order(saved_design):
    K = load_design(saved_design).controller.system
    r0 = 2.0 * pole_check(np.linalg.eigvals(K.A), 1.0).min_rate
    e1 = np.max(np.abs(_step_errors(K, r0, None, 0.5)[0]))
    e2 = np.max(np.abs(_step_errors(K, 2 * r0, None, 0.5)[0]))
    lam_T = float(np.max(np.abs(np.linalg.eigvals(K.A)))) / r0
    # e ~ T^2 (1 + O(|lam| T)): the ratio is 4 up to the next-order term
    assert 4 * (1 - lam_T) <= e1 / e2 <= 4 * (1 + lam_T)


def test_prewarp_matches_the_continuous_response_at_its_frequency():
    rng = np.random.default_rng(3)
    M = rng.standard_normal((6, 6))
    A = M - (np.max(np.linalg.eigvals(M).real) + 0.5) * np.eye(6)  # stable
    K = ct.ss(A, rng.standard_normal((6, 1)), rng.standard_normal((1, 6)), [[0.3]])
    lam = float(np.max(np.abs(np.linalg.eigvals(K.A))))
    rate = 50 * lam
    wp = 0.4 * math.pi * rate  # well inside the band where plain Tustin is off
    # (so far up that the warping moves the poles beyond the rate check: allowed here)
    dc = discretise(K, rate, prewarp=wp, allow_pole_error=True)
    assert not dc.check.ok
    A, B, C, D = _matrices(K)
    g_c = C @ np.linalg.solve(1j * wp * np.eye(6) - A, B) + D
    zz = np.exp(1j * wp * dc.dt)
    g_d = dc.C @ np.linalg.solve(zz * np.eye(6) - dc.A, dc.B) + dc.D
    # exact up to the conditioning of the two resolvents (solves at 1e-16 each)
    assert abs(g_d - g_c).max() <= 1e-10 * abs(g_c).max()
    plain = discretise(K, rate, prewarp=None, allow_pole_error=True)
    g_p = plain.C @ np.linalg.solve(zz * np.eye(6) - plain.A, plain.B) + plain.D
    assert abs(g_p - g_c).max() > 1e3 * abs(g_d - g_c).max()


def test_pole_error_and_min_rate():
    lam = np.array([-1000.0, -50 + 300j, -50 - 300j])
    # small |lam| T: relative error (lam T)^2 / 12 (series of 2/T atanh(lam T/2) / lam)
    e = pole_mapping_error(lam, 1e6, None)
    assert e[0] == pytest.approx((1000 / 1e6) ** 2 / 12, rel=1e-4)
    chk = pole_check(lam, 100.0, tolerance=0.01)
    assert not chk.ok and chk.fastest_pole == pytest.approx(1000.0)
    # the minimum rate meets the tolerance, 1 % below it does not
    assert pole_check(lam, chk.min_rate * (1 + 1e-9)).ok
    assert not pole_check(lam, 0.99 * chk.min_rate).ok
    # the rule of thumb of docs/export.md: about 2.9 |lam|max for 1 %
    assert chk.min_rate == pytest.approx(1000 / math.sqrt(0.12), rel=0.05)
    K = ct.ss(np.diag([-1000.0, -10.0]), [[1.0], [1.0]], [[1.0, 1.0]], [[0.0]])
    with pytest.raises(RateTooLowError, match=r"rate \[Hz\]: 100 Hz .* use a rate >= "):
        discretise(K, 100.0)
    with pytest.raises(ValueError, match=r"prewarp \[rad/s\]: must be in \[0, "):
        discretise(K, 1e4, prewarp=math.pi * 1e4)
    with pytest.raises(ValueError, match=r"rate \[Hz\]: must be finite and > 0"):
        discretise(K, -1.0)


def _compile(tmp_path, src: dict[str, str], name: str, nu: int, ny: int):
    for fn, text in src.items():
        (tmp_path / fn).write_text(text)
    (tmp_path / "driver.c").write_text(f"""
#include <stdio.h>
#include "{name}.h"
int main(void) {{
    int n, k, i;
    double u[{nu}], y[{ny}];
    {name}_state s;
    {name}_init(&s);
    if (scanf("%d", &n) != 1) return 1;
    for (k = 0; k < n; ++k) {{
        for (i = 0; i < {nu}; ++i) if (scanf("%lf", &u[i]) != 1) return 1;
        {name}_step(&s, u, y);
        for (i = 0; i < {ny}; ++i) printf("%.17g\\n", y[i]);
    }}
    return 0;
}}
""")
    exe = tmp_path / "drv"
    subprocess.run(["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror",
                    str(tmp_path / f"{name}.c"), str(tmp_path / "driver.c"), "-o", str(exe)],
                   check=True, capture_output=True, text=True)
    return exe


def _run(exe, u: np.ndarray) -> np.ndarray:
    text = f"{u.shape[0]}\n" + "\n".join(" ".join(repr(float(v)) for v in row) for row in u)
    out = subprocess.run([str(exe)], input=text, check=True, capture_output=True, text=True)
    return np.array([float(v) for v in out.stdout.split()]).reshape(u.shape[0], -1)


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler 'cc' on PATH")
def test_generated_c_equals_python(saved_design, tmp_path):
    res = export_design(saved_design, tmp_path / "out", rate=10_000.0)
    dc = res.discrete
    src = {p.name: p.read_text() for p in res.files if p.suffix in (".c", ".h")}
    exe = _compile(tmp_path / "out", src, "casgla_gla", 1, 1)
    rng = np.random.default_rng(7)
    u = np.r_[np.ones(500), 1e-2 * rng.standard_normal(1500)][:, None]  # step, then noise
    y_c, y_py = _run(exe, u), dc.simulate(u)
    # the same products summed in the same order (bitwise equal unless the compiler
    # contracts to fused multiply-adds, which ISO C mode does not): round-off at most
    assert np.max(np.abs(y_c - y_py)) <= 1e-12 * np.max(np.abs(y_py))


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler 'cc' on PATH")
def test_generated_c_static_gain_and_mimo(tmp_path):
    # a static gain (no state) and a 2-in, 3-out controller compile and match
    for name, K in (("gain", ct.ss([], [], [], [[2.5, -1.0]])),
                    ("mimo", ct.ss(np.diag([-3.0, -40.0]), np.ones((2, 2)),
                                   [[1.0, 0.0], [0.0, 1.0], [1.0, -1.0]], np.zeros((3, 2))))):
        dc = discretise(K, 1000.0)
        d = tmp_path / name
        d.mkdir()
        exe = _compile(d, c_source(dc, name=name), name, K.ninputs, K.noutputs)
        u = np.random.default_rng(1).standard_normal((200, K.ninputs))
        y_py = dc.simulate(u)
        assert np.max(np.abs(_run(exe, u) - y_py)) <= 1e-12 * np.max(np.abs(y_py))


def test_cli_export_writes_named_signals_and_mat(saved_design, tmp_path, capsys):
    out = tmp_path / "exp"
    assert main(["export", str(saved_design), "--out", str(out), "--rate", "10000"]) == 0
    rec = json.loads((out / "controller.json").read_text())
    assert rec["signals"]["inputs"] == [{"name": "y_tip_z", "unit": "m"}]
    assert rec["signals"]["outputs"] == [{"name": "delta_ddot", "unit": "rad/s^2"}]
    d = load_design(saved_design)
    Ak = d.matrices()[0]
    assert np.array_equal(np.array(rec["continuous"]["A"]), Ak)
    assert rec["discrete"]["pole_check"]["ok"] is True
    assert rec["design"]["gamma_verified"] == d.gamma
    m = loadmat(out / "controller.mat")
    assert np.array_equal(m["A"], Ak)
    assert np.array_equal(m["Ad"], np.array(rec["discrete"]["A"]))
    assert str(m["InputName"].ravel()[0][0]) == "y_tip_z"
    assert (out / "casgla_gla.c").is_file() and (out / "casgla_gla.h").is_file()
    # never overwritten without --force
    assert main(["export", str(saved_design), "--out", str(out), "--rate", "10000"]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["export", str(saved_design), "--out", str(out), "--rate", "10000",
                 "--force"]) == 0
    # a rate below the check is refused (exit 2, nothing new written), unless allowed
    o2 = tmp_path / "slow"
    assert main(["export", str(saved_design), "--out", str(o2), "--rate", "500"]) == 2
    assert "use a rate >=" in capsys.readouterr().err
    assert not (o2 / "controller.json").exists()
    assert main(["export", str(saved_design), "--out", str(o2), "--rate", "500",
                 "--allow-pole-error"]) == 0
    assert "FAILED" in capsys.readouterr().out
    assert json.loads((o2 / "controller.json").read_text())["discrete"]["pole_check"][
        "ok"] is False
    # continuous only without --rate; bad input names the option
    assert main(["export", str(saved_design), "--out", str(tmp_path / "c")]) == 0
    assert not (tmp_path / "c" / "casgla_gla.c").exists()
    assert main(["export", str(saved_design), "--out", str(tmp_path / "d"), "--rate",
                 "-5"]) == 2
    assert "--rate [Hz]" in capsys.readouterr().err
    assert main(["export", str(tmp_path / "nothing"), "--out", str(tmp_path / "e")]) == 2
    assert "no design at" in capsys.readouterr().err
