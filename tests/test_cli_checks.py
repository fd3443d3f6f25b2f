"""What the command line says about its results: unstable equilibria, growing responses,
strip angles of attack beyond attached flow, the stable static branch; and what it leaves
behind when a run fails or is interrupted (nothing)."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from casgla import cli

MODELS = Path(__file__).resolve().parents[1] / "models"


@pytest.fixture(scope="module")
def wing6(tmp_path_factory):
    """The Patil wing with 6 elements (flutter at 24.9 m/s, 1 deg: casgla flutter)."""
    path = tmp_path_factory.mktemp("models") / "wing6.toml"
    path.write_text((MODELS / "patil_wing.toml").read_text().replace("elements = 48",
                                                                     "elements = 6"))
    return path


def run(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_gust_above_the_flutter_speed_is_reported(capsys, wing6, tmp_path):
    out = tmp_path / "g.json"
    code, so, se = run(capsys, "gust", wing6, "--speed", 27.5, "--rho", 0.0889, "--aoa", 1,
                       "--one-minus-cosine", 10, 0.5, "--duration", 1, "--json", out)
    assert code == 0, se
    assert "warning: the static aeroelastic equilibrium at U = 27.5 m/s is UNSTABLE" in so
    rec = json.loads(out.read_text())
    assert rec["stability"]["stable"] is False
    # the reported growth rate is the rightmost eigenvalue of the linearisation about
    # that equilibrium: dense QZ here, the CLI's own solve and Newton tolerance there; the
    # two agree to ~1e-6 of the eigenvalue's modulus (a flutter pair: |lambda| >> Re)
    import numpy as np
    import scipy.linalg as sl

    from casgla.aircraft import load_aircraft
    from casgla.linearise import linearise
    from casgla.model import build_coupled
    from casgla.trim import static_equilibrium

    m = build_coupled(load_aircraft(wing6))
    tr = static_equilibrium(m, speed=27.5, rho=0.0889, aoa=np.deg2rad(1.0), steps=3)
    lin = linearise(m, tr)
    lam = sl.eigvals(lin.A.toarray(), lin.E.toarray())
    lam = lam[np.isfinite(lam)]
    top = lam[np.argmax(lam.real)]
    assert rec["stability"]["max_real"] == pytest.approx(float(top.real), abs=1e-6 * abs(top))
    assert rec["stability"]["max_real"] > 0
    assert any("UNSTABLE" in w for w in rec["warnings"])
    assert "casgla gust: t = 1 of 1 s simulated (100 %" in se  # progress on stderr


def test_gust_below_the_flutter_speed_has_no_warning(capsys, wing6, tmp_path):
    out = tmp_path / "g.json"
    code, so, se = run(capsys, "gust", wing6, "--speed", 20, "--rho", 0.0889, "--aoa", 1,
                       "--one-minus-cosine", 10, 0.5, "--duration", 1, "--json", out)
    assert code == 0, se
    rec = json.loads(out.read_text())
    assert rec["warnings"] == [] and "warning:" not in so
    assert rec["stability"]["stable"] is True
    assert [g["growing"] for g in rec["growth"]] == [False, False]
    assert rec["strip_incidence"]["max_alpha_deg"] < 12


def test_trim_static_beyond_attached_flow_is_reported(capsys, wing6, tmp_path):
    out = tmp_path / "t.json"
    code, so, se = run(capsys, "trim-static", wing6, "--speed", 20, "--rho", 0.0889, "--aoa",
                       25, "--json", out)
    assert code == 0, se
    assert "warning: equilibrium: strip angle of attack" in so
    rec = json.loads(out.read_text())
    assert any("attached-flow range" in w for w in rec["warnings"])
    assert rec["strip_incidence"]["max_alpha_deg"] > 12


@pytest.mark.parametrize(("exc", "code", "text"), [
    (RuntimeError("IDAS failed: IDA_CONV_FAIL"), 1, "casgla gla: error: IDAS failed"),
    (KeyboardInterrupt(), 130, "casgla gla: interrupted"),
])
def test_gla_failure_leaves_no_output(capsys, monkeypatch, tmp_path, exc, code, text):
    import casgla.gla.pipeline as pl

    def fail(case, **kw):
        raise exc

    monkeypatch.setattr(pl, "run_gla", fail)
    got, so, se = run(capsys, "gla", "--out", tmp_path / "run")
    assert got == code and text in se and "Traceback" not in se
    assert list(tmp_path.iterdir()) == []  # no folder, no temporary folder


@pytest.mark.slow
def test_gla_writes_results_and_the_designed_controllers(capsys, monkeypatch, tmp_path):
    # the command's output folder on a coarse wing (12 elements), reduced and linear loops
    import casgla.gla.pipeline as pl
    from casgla.gla.design import GLADesign

    real = pl.run_gla

    def small(case, **kw):
        from dataclasses import replace

        return real(replace(case, elements_scale=0.25, vk_duration=5.0), nonlinear=False)

    monkeypatch.setattr(pl, "run_gla", small)
    out = tmp_path / "run"
    code, so, se = run(capsys, "gla", "--out", out, "--method", "riccati")
    assert code == 0, se
    assert sorted(p.name for p in out.iterdir()) == [
        "designs", "one_minus_cosine.png", "responses.npz", "results.json", "von_karman.png"]
    res = json.loads((out / "results.json").read_text())
    d = GLADesign.load(out / "designs" / "riccati")
    assert d.gamma == pytest.approx(res["designs"]["riccati"]["gamma_verified"], rel=1e-12)


def test_sigint_during_a_simulation_exits_130_and_writes_nothing(wing6, tmp_path):
    out = tmp_path / "g.json"
    cmd = [sys.executable, "-m", "casgla.cli", "gust", str(wing6), "--speed", "20", "--rho",
           "0.0889", "--one-minus-cosine", "10", "0.5", "--duration", "600", "--json", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=os.environ | {"PYTHONUNBUFFERED": "1"})
    try:
        t0 = time.monotonic()
        line = ""
        while "simulated" not in line:  # wait until IDAS is running
            line = proc.stderr.readline()
            assert line or proc.poll() is None, "the simulation ended before the signal"
            assert time.monotonic() - t0 < 300
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "casgla gust: interrupted" in err
    assert "Traceback" not in err and "IDAS failed" not in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_uav_trim_reports_its_unstable_spiral():
    # the UAV at 59 m/s has a slowly divergent spiral (+0.0148 1/s, labelled by
    # casgla.flight.modes); the trim's stability check (casgla trim) must see it although
    # the stiff structural rows of A are 1e9 times larger (it used to call the trim stable)
    import argparse

    from casgla.cli_flight import trim_checks, trim_from_args
    from casgla.flight.modes import flight_modes

    _, model, tr = trim_from_args(argparse.Namespace(model="uav", speed=None, rho=None,
                                                     steps=4, lift_axis="wind"))
    stab, inc = trim_checks(model, tr)
    fm = flight_modes(model, tr, max_frequency=30.0)
    spiral = fm.eigenvalues[fm.find("spiral")]
    assert not stab.stable and "UNSTABLE" in stab.warnings[0]
    assert stab.unstable.real.max() == pytest.approx(spiral.real, rel=1e-6)
    assert inc.warnings == ()  # 4.1 deg at most


def test_help_and_readme_agree_on_the_main_job(capsys):
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    main_job = re.search(r"pip install -e \. && (casgla gla [^\n`]*)", readme).group(1)
    code, out, _ = run(capsys, "--help")
    assert code == 0
    assert "main job (the gust-load-alleviation loop" in out and main_job in out
    demo = [ln for ln in out.splitlines() if ln.strip().startswith("demo")][0]
    assert "main job" not in demo.split("(")[0]  # the demo is not the main job


def test_help_lists_only_real_options(capsys):
    code, out, _ = run(capsys, "flutter", "--help")
    assert code == 0 and "--speeds U0:U1:N" in out
    assert not re.search(r"--speed\b(?!s)", out)  # flutter has no --speed
    code, out, _ = run(capsys, "gla", "--help")
    flat = re.sub(r"-\s+", "-", " ".join(out.split()))  # argparse wraps at hyphens
    assert "bounded-real-lemma LMI" in flat and "--no-gravity" in out  # --method explained
    code, out, _ = run(capsys, "gust", "--help")
    assert "warning:" in out and "attached-flow" in out
