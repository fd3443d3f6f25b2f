"""The ``casgla`` command line: results against closed forms and the Python API, JSON
output, refusal to overwrite, and clean errors (exit code 2, no traceback) on bad input."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from casgla import cli
from casgla.aircraft import load_aircraft
from casgla.beam import GRAVITY, build_beam
from casgla.beam.modal import modal_analysis
from casgla.beam.static import NodalLoads, solve_static

L, EI, MASS, NE = 2.0, 1.0e3, 1.0, 6  # m, N m^2, kg/m, elements

CANTILEVER = f"""\
name = "cli_cantilever"
description = "straight cantilever along +y for the CLI tests"
[boundary]
type = "clamped"
node = [0.0, 0.0, 0.0]
[[beams]]
name = "wing"
up = [0.0, 0.0, 1.0]
segments = [{{ start = [0.0, 0.0, 0.0], end = [0.0, {L}, 0.0], elements = {NE} }}]
EA = 1.0e9
GA2 = 1.0e9
GA3 = 1.0e9
GJ = 1.0e3
EI2 = {EI}
EI3 = 1.0e4
mass = {MASS}
I1 = 1.0e-2
I2 = 1.0e-5
I3 = 1.0e-5
"""


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("models") / "cantilever.toml"
    path.write_text(CANTILEVER)
    return path


def run(capsys, *argv):
    """``casgla argv`` in-process: (exit code, stdout, stderr)."""
    code = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def tip_load(fz, *, node="tip"):
    return ["--load", node, 0, 0, fz, 0, 0, 0]


def test_console_script_help():
    exe = shutil.which("casgla", path=os.pathsep.join([str(Path(sys.executable).parent),
                                                        os.environ.get("PATH", "")]))
    assert exe is not None, "console script 'casgla' not installed"
    proc = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    for command in ("static", "modes", "models", "demo"):
        assert command in proc.stdout
    assert "x aft" in proc.stdout and "y starboard" in proc.stdout and "z up" in proc.stdout


@pytest.mark.parametrize("command", ["static", "modes", "demo"])
def test_subcommand_help_explains_units_and_axes(capsys, command):
    code, out, _ = run(capsys, command, "--help")
    assert code == 0
    assert "SI: m, kg, s, N, N m" in out and "x aft" in out and "z up" in out


def test_static_tip_force_matches_discrete_closed_form(capsys, model_file, tmp_path):
    # Two-node elements with one-point quadrature give the tip deflection of a tip-loaded
    # cantilever as F L^3 / (3 EI) (1 - 1 / (4 n^2)) exactly in the linear limit (the
    # discrete error -1/(4 n^2) is 0.69 % here), and the tip rotation F L^2 / (2 EI)
    # exactly. At F = 1 N the tip moves 1.4e-3 L, so geometric nonlinearity is
    # ~(u/L)^2 = 2e-6 of the result: rtol 1e-5.
    F = 1.0
    out_json = tmp_path / "static.json"
    code, out, err = run(capsys, "static", model_file, *tip_load(F), "--json", out_json)
    assert code == 0, err
    assert "uz [m]" in out and "rx [deg]" in out
    rec = json.loads(out_json.read_text())
    uz = rec["tip"]["displacement"][2]
    assert uz == pytest.approx(F * L**3 / (3 * EI) * (1 - 1 / (4 * NE**2)), rel=1e-5)
    # upward force, wing along +y: the tip rotates about +x (right-handed, z up)
    assert rec["tip"]["rotation"][0] == pytest.approx(F * L**2 / (2 * EI), rel=1e-5)
    pos, disp = np.array(rec["positions"]), np.array(rec["displacements"])
    ac = load_aircraft(model_file)
    np.testing.assert_allclose(pos - ac.nodes, disp, atol=1e-15)
    assert rec["tip_node"] == ac.tip_node() == NE
    assert rec["units"]["rotations"] == "rad" and rec["iterations"] >= 1
    assert rec["residual"] <= 1e-6
    assert rec["loads"] == [{"node": NE, "kind": "dead", "load": [0, 0, F, 0, 0, 0]}]


def test_static_gravity_matches_uniform_load(capsys, model_file, tmp_path):
    # Uniform weight m g: tip deflection -m g L^4 / (8 EI). Measured discrete error 2e-5
    # with 6 elements; geometric nonlinearity ~(u/L)^2 = 1e-4: rtol 5e-4.
    out_json = tmp_path / "g.json"
    code, _, err = run(capsys, "static", model_file, "--gravity", "--json", out_json)
    assert code == 0, err
    uz = json.loads(out_json.read_text())["tip"]["displacement"][2]
    assert uz == pytest.approx(-MASS * GRAVITY * L**4 / (8 * EI), rel=5e-4)


def test_static_follower_and_summed_loads_equal_the_python_api(capsys, model_file, tmp_path):
    # large follower tip moment about x plus two loads on one node (they add up)
    args = ["--load", "tip", 0, 0, 0, 400, 0, 0, "--load", 3, 0, 0, -50, 0, 0, 0,
            "--load", 3, 0, 0, "-1e1", 0, 0, 0, "--follower", "--steps", 3]
    out_json = tmp_path / "f.json"
    code, _, err = run(capsys, "static", model_file, *args, "--json", out_json, "--all-nodes")
    assert code == 0, err
    rec = json.loads(out_json.read_text())
    ac = load_aircraft(model_file)
    loads = (NodalLoads.zeros(ac.n_nodes).add(NE, [0, 0, 0, 400, 0, 0], follower=True)
             .add(3, [0, 0, -60, 0, 0, 0], follower=True))
    ref = solve_static(build_beam(ac), loads, steps=3)
    np.testing.assert_allclose(rec["positions"], ref.positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec["rotations"], ref.rotations, rtol=0, atol=1e-12)
    assert {(d["node"], d["kind"]) for d in rec["loads"]} == {(NE, "follower"), (3, "follower")}


def test_modes_match_api_and_euler_bernoulli(capsys, model_file, tmp_path):
    out_json = tmp_path / "modes.json"
    code, out, err = run(capsys, "modes", model_file, "--n", 4, "--json", out_json)
    assert code == 0, err
    assert "omega [rad/s]" in out and "f [Hz]" in out
    rec = json.loads(out_json.read_text())
    ref = modal_analysis(build_beam(load_aircraft(model_file)), n_modes=4)
    np.testing.assert_allclose(rec["omega"], ref.omega, rtol=1e-12)
    np.testing.assert_allclose(rec["frequency_hz"], np.array(rec["omega"]) / (2 * np.pi),
                               rtol=1e-14)
    assert rec["labels"][0] == "bending-out 1"
    # first flap mode of a uniform cantilever: 1.8751^2 sqrt(EI / (m L^4)); two-node
    # elements converge as h^2, measured +0.33 % with 6 elements: rtol 0.5 %
    w1 = 1.8751040687**2 * np.sqrt(EI / (MASS * L**4))
    assert rec["omega"][0] == pytest.approx(w1, rel=5e-3)
    shapes = np.array(rec["shapes"])
    assert shapes.shape == (4, NE + 1, 6)
    assert np.all(shapes[:, 0, :] == 0)  # clamped root
    # first mode moves the tip mostly along z
    assert np.abs(shapes[0, -1, 2]) > 10 * np.abs(shapes[0, -1, [0, 1]]).max()


def test_models_lists_the_embedded_models(capsys):
    code, out, _ = run(capsys, "models")
    assert code == 0 and "patil_wing" in out


def test_existing_output_is_kept_without_force(capsys, model_file, tmp_path):
    out_json = tmp_path / "keep.json"
    out_json.write_text("{}")
    code, _, err = run(capsys, "static", model_file, *tip_load(1), "--json", out_json)
    assert code == 2 and "use --force" in err
    assert out_json.read_text() == "{}"
    code, _, err = run(capsys, "static", model_file, *tip_load(1), "--json", out_json,
                       "--force")
    assert code == 0, err
    assert json.loads(out_json.read_text())["command"] == "static"


BAD = [
    (["static", "no_such_model", *tip_load(1)], "neither a file nor an embedded model"),
    (["static", "{model}", *tip_load(1, node="foo")], "--load NODE: expected a node index"),
    (["static", "{model}", *tip_load(1, node=99)], "--load NODE: must be in 0..6"),
    (["static", "{model}", *tip_load(1, node=-1)], "--load NODE: must be in 0..6"),
    (["static", "{model}", *tip_load(1, node=0)], "clamped root node"),
    (["static", "{model}", *tip_load(1, node="tip:tail")], "no beam 'tail'"),
    (["static", "{model}", *tip_load("nan")], "--load FZ: must be finite [N]"),
    (["static", "{model}", *tip_load("-inf")], "--load FZ: must be finite [N]"),
    (["static", "{model}", "--load", "tip", 0, 0, 0, "1e400", 0, 0],
     "--load MX: must be finite [N m]"),
    (["static", "{model}", *tip_load("ten")], "--load FZ: expected a number [N]"),
    (["static", "{model}", "--load", "tip", 0, 0, 1], "expected 7 arguments"),
    (["static", "{model}", *tip_load(1), "--steps", 0], "--steps: must be >= 1"),
    (["static", "{model}", *tip_load(1), "--steps", "two"], "--steps: expected an integer"),
    (["static", "{model}"], "no load"),
    (["modes", "{model}", "--n", 1000], "--n: must be in 1..35"),
    (["modes", "{model}", "--n", 0], "--n: must be >= 1"),
    (["modes", "{bad_model}"], "EI2"),
    (["frobnicate"], "invalid choice"),
]


@pytest.mark.parametrize(("argv", "message"), BAD, ids=[m for _, m in BAD])
def test_bad_input_gives_one_clean_error_and_exit_code_2(capsys, model_file, tmp_path, argv,
                                                         message):
    bad_model = tmp_path / "bad.toml"
    bad_model.write_text(CANTILEVER.replace(f"EI2 = {EI}", "EI2 = -1.0"))
    argv = [str(a).format(model=model_file, bad_model=bad_model) for a in argv]
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert message in err
    assert "Traceback" not in err + out
    error_lines = [line for line in err.splitlines() if ": error: " in line]
    assert len(error_lines) == 1 and error_lines[0].startswith("casgla")


def test_failed_solve_exits_1_with_the_residual(capsys, model_file):
    # a tip force of 1e7 N (F L^2 / EI = 4e4): even the smallest adaptive load step (1/1024)
    # fails, and the message carries the residual and the advice
    code, _, err = run(capsys, "static", model_file, *tip_load("1e7"))
    assert code == 1
    assert "failed after 10 halvings" in err and "max|residual|" in err
    assert "Try more load steps" in err and "Traceback" not in err


def test_demo_writes_results_and_refuses_to_overwrite(capsys, model_file, tmp_path,
                                                      monkeypatch):
    # the demo's flow on the small model (the embedded wing is the slow test below)
    monkeypatch.setattr(cli, "DEMO_MODEL", str(model_file))
    out_dir = tmp_path / "demo"
    code, out, err = run(capsys, "demo", "--out", out_dir)
    assert code == 0, err
    static = json.loads((out_dir / "static.json").read_text())
    modes = json.loads((out_dir / "modes.json").read_text())
    assert static["gravity"] is True and len(modes["omega"]) == cli.DEMO_MODES
    stamp = (out_dir / "static.json").stat().st_mtime_ns
    code, _, err = run(capsys, "demo", "--out", out_dir)
    assert code == 2 and "use --force" in err
    assert (out_dir / "static.json").stat().st_mtime_ns == stamp
    code, _, err = run(capsys, "demo", "--out", out_dir, "--force")
    assert code == 0, err


@pytest.mark.slow
def test_demo_on_the_patil_wing(capsys, tmp_path):
    # Patil, Hodges & Cesnik (2001) first flap frequency 2.243 rad/s (REFERENCES.md
    # section 2); the 48-element model is within 0.35 % (models/patil_wing.toml): 0.5 %
    code, out, err = run(capsys, "demo", "--out", tmp_path / "d")
    assert code == 0, err
    modes = json.loads((tmp_path / "d" / "modes.json").read_text())
    assert modes["model"] == "patil_wing"
    assert modes["omega"][0] == pytest.approx(2.243, rel=5e-3)
    static = json.loads((tmp_path / "d" / "static.json").read_text())
    # net upward load at the tip is less than the weight, but acts at the tip: it wins
    assert static["tip"]["displacement"][2] > 0
    assert "bending-out 1" in out


def test_json_writer_converts_numpy_and_refuses_non_finite(tmp_path):
    from casgla.io import OutputExistsError, to_jsonable, write_json

    data = {"a": np.arange(3), "b": (np.float64(1.5), np.bool_(True)), "c": {"d": np.eye(2)}}
    path = write_json(tmp_path / "x" / "r.json", data)
    assert json.loads(path.read_text()) == {"a": [0, 1, 2], "b": [1.5, True],
                                            "c": {"d": [[1.0, 0.0], [0.0, 1.0]]}}
    with pytest.raises(OutputExistsError, match="use --force"):
        write_json(path, data)
    with pytest.raises(ValueError, match=r"data\.c\.d\[1, 0\]: non-finite"):
        to_jsonable({"c": {"d": np.array([[1.0, 2.0], [np.nan, 0.0]])}})
    with pytest.raises(ValueError, match=r"data\.v\[1\]: non-finite value inf"):
        write_json(tmp_path / "bad.json", {"v": [1.0, float("inf")]})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x"]  # nothing half-written


def test_unwritable_output_exits_1_naming_the_file(capsys, model_file, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, _, err = run(capsys, "static", model_file, *tip_load(1), "--json",
                       blocker / "out.json")
    assert code == 1
    assert f"cannot write {blocker / 'out.json'}" in err and "Traceback" not in err
