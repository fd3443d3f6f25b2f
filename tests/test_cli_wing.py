"""Command line of the coupled wing: trim-static, flutter, gust (in-process)."""

import json

import pytest

from casgla.cli import main


def test_trim_static_writes_json(tmp_path, capsys):
    out = tmp_path / "trim.json"
    rc = main(["trim-static", "patil_wing", "--speed", "20", "--rho", "0.0889", "--aoa", "1",
               "--json", str(out)])
    assert rc == 0
    rec = json.loads(out.read_text())
    assert rec["tip_displacement"][2] > 0.1  # positive AoA bends the tip up
    assert rec["root_bending_moment"] > 0  # tip-up positive
    # never overwrite without --force
    assert main(["trim-static", "patil_wing", "--speed", "20", "--rho", "0.0889",
                 "--json", str(out)]) == 2
    assert "exists" in capsys.readouterr().err


def test_trim_static_lift_axis(tmp_path, capsys):
    # --lift-axis reaches the model and the JSON. The Patil wing on 12 elements (a copy of
    # the model file) at 4 deg and 20 m/s: the chord-normal lift (no leading-edge suction)
    # bends the tip 8 % more than the default wind-axis lift (4.3 vs 4.0 m on 24 elements,
    # docs/aerodynamics.md section 2a); the check needs the sign and a clear margin only
    from casgla.aircraft import model_path

    toml = model_path("patil_wing.toml").read_text()
    assert "elements = 48" in toml
    path = tmp_path / "wing12.toml"
    path.write_text(toml.replace("elements = 48", "elements = 12"))
    tip = {}
    for axis in ("wind", "normal"):
        out = tmp_path / f"{axis}.json"
        assert main(["trim-static", str(path), "--speed", "20", "--rho", "0.0889", "--aoa",
                     "4", "--lift-axis", axis, "--json", str(out)]) == 0
        rec = json.loads(out.read_text())
        assert rec["lift_axis"] == axis
        tip[axis] = rec["tip_displacement"][2]
    assert tip["normal"] > 1.04 * tip["wind"]
    assert main(["trim-static", str(path), "--speed", "20", "--rho", "0.0889", "--lift-axis",
                 "body"]) == 2
    assert "--lift-axis" in capsys.readouterr().err


@pytest.mark.parametrize("argv, fragment", [
    (["trim-static", "patil_wing", "--speed", "-3", "--rho", "0.0889"], "speed"),
    (["trim-static", "patil_wing", "--speed", "20", "--rho", "0"], "rho"),
    (["gust", "patil_wing", "--speed", "20", "--rho", "0.0889", "--duration", "-1",
      "--one-minus-cosine", "10", "1"], "duration"),
])
def test_bad_input_exits_2(argv, fragment, capsys):
    assert main(argv) == 2
    assert fragment in capsys.readouterr().err


def test_flutter_speeds_format(capsys):
    assert main(["flutter", "patil_wing", "--rho", "0.0889", "--speeds", "30:20:3"]) == 2
