"""``casgla worst-gust`` and ``casgla robustness`` on the coarse Patil wing: exit codes,
the JSON written, refusal to overwrite, bad input named before any work."""

from __future__ import annotations

import json

import pytest

from casgla import cli

BASE = ["patil_wing", "--elements-scale", "0.25", "--n-structural", "3"]


def test_worst_gust_command(tmp_path, capsys):
    out = tmp_path / "w.json"
    argv = ["worst-gust", *BASE, "--n", "11", "--amplitude", "0.1", "--no-nonlinear",
            "--t-after", "2", "--out", str(out)]
    assert cli.main(argv) == 0
    data = json.loads(out.read_text())
    assert set(data["sweeps"]) == {"rom/open", "rom/closed", "linear/open", "linear/closed"}
    assert len(data["gradients"]) == 11 and len(data["worst"]) == 4
    assert data["amplitude"]["kind"] == "fixed"
    text = capsys.readouterr().out
    assert "ROM H" in text and f"wrote {out}" in text
    # never replaced without --force
    assert cli.main(argv) == 2
    assert "exists" in capsys.readouterr().err


@pytest.mark.parametrize("extra, match", [
    (["--n", "1"], "--n"),
    (["--h-min", "50", "--h-max", "20"], "--h-min"),
    (["--amplitude", "strong"], "--amplitude"),
    (["--Kc", "0"], "--Kc"),
    (["--confirm", "0"], "--confirm"),
    (["--dt", "-1"], "--dt"),
])
def test_worst_gust_bad_input(tmp_path, capsys, extra, match):
    argv = ["worst-gust", *BASE, "--out", str(tmp_path / "w.json"), *extra]
    assert cli.main(argv) == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "w.json").exists()


def test_robustness_command(tmp_path, capsys):
    masses = tmp_path / "m.toml"
    masses.write_text("[masses.heavy]\nstructural_scale = 1.1\n")
    out = tmp_path / "r.json"
    assert cli.main(["robustness", *BASE, "--speeds", "18", "20", "--masses", str(masses),
                     "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert [p["label"] for p in data["points"]] == ["U=18", "U=20", "mass=heavy"]
    for p in data["points"]:
        assert p["closed_loop"]["stable"] and p["disk_margin"]["alpha"] > 0
        assert p["closed_loop"]["unstable"] == []
        assert p["gamma"] > 0 and p["peaks"]["closed"]["tip_z"] > 0
    assert "mass_x" not in capsys.readouterr().err


def test_robustness_bad_masses(tmp_path, capsys):
    m = tmp_path / "m.toml"
    m.write_text("[other]\nx = 1\n")
    assert cli.main(["robustness", *BASE, "--masses", str(m), "--out",
                     str(tmp_path / "r.json")]) == 2
    assert "[masses.NAME]" in capsys.readouterr().err
