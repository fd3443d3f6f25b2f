"""``casgla gla`` command line: argument checks that fail before any computation."""

from __future__ import annotations

from casgla.cli import main


def test_existing_output_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    assert main(["gla", "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err


def test_bad_kc_is_a_usage_error(tmp_path, capsys):
    assert main(["gla", "--out", str(tmp_path / "x"), "--kc", "0"]) == 2
    assert "--kc" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_bad_flap_limit_is_a_usage_error(tmp_path, capsys):
    assert main(["gla", "--out", str(tmp_path / "x"), "--delta-max", "-1"]) == 2
    assert "--delta-max" in capsys.readouterr().err


def test_bad_hinge_limit_is_a_usage_error(tmp_path, capsys):
    for args, match in ((["--hinge-max", "0"], "--hinge-max"),
                        (["--hinge-max", "nan"], "--hinge-max"),
                        (["--hinge-max", "5", "--method", "lmi"], "constrained"),
                        (["--delta-max", "120"], "< 90")):
        assert main(["gla", "patil_wing", "--out", str(tmp_path / "x")] + args) == 2
        err = capsys.readouterr().err
        assert match in err, (args, err)
        assert "N m" in err or "deg" in err or "constrained" in err
    assert not (tmp_path / "x").exists()


def test_hinge_limit_reaches_the_case():
    import argparse

    from casgla.cli_gla import _case, register

    ap = argparse.ArgumentParser()
    register(ap.add_subparsers())
    args = ap.parse_args(["gla", "patil_wing", "--out", "x", "--hinge-max", "2.5",
                          "--delta-max", "3", "--rate-max", "20"])
    case = _case(args)
    assert case.hinge_max == 2.5  # N m, SI on the API
    assert abs(case.delta_max - 3 * 3.141592653589793 / 180) < 1e-15
    assert "constrained" in case.methods


def test_help_lists_the_command(capsys):
    assert main(["gla", "--help"]) == 0
    assert "quick mode" in capsys.readouterr().out
