"""Command line of the free-flight stage: ``casgla trim`` (and the ``modes --trim`` path).

Registered by :mod:`casgla.cli` through :func:`register`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from casgla.aircraft import Aircraft, load_aircraft
from casgla.io import check_writable, write_json

__all__ = ["register", "cmd_trim", "trim_from_args", "modes_with_trim"]

_EPILOG = """\
axes: body x aft, y starboard, z up; the aircraft flies towards -x. Angles are printed in
deg and written to JSON in rad; deflections trailing edge down positive.
checks: stability of the trim (eigenvalues of its linearisation: an unstable phugoid or
spiral is reported) and strip angles of attack beyond the attached-flow range (+-12 deg),
as 'warning:' lines and in the JSON 'warnings' list.

example:
  casgla trim uav --speed 59 --rho 0.0789 --json trim.json
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "trim", help="trim of steady level flight of a free-flying aircraft",
        description="Steady symmetric level flight at (speed, rho): angle of attack, trim "
        "surface, thrust and the deformed shape (Newton with the exact Jacobian, load "
        "continuation). Defaults come from the model's [flight] table.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model", metavar="MODEL", help="embedded model name or TOML file")
    add_condition_arguments(p)
    p.add_argument("--json", type=Path, metavar="OUT", help="write the results to this file")
    p.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    p.set_defaults(func=cmd_trim)


def add_condition_arguments(p: argparse.ArgumentParser) -> None:
    """--speed, --rho, --steps, --lift-axis (shared with ``modes --trim``)."""
    p.add_argument("--speed", type=float, metavar="U", help="flight speed [m/s]")
    p.add_argument("--rho", type=float, metavar="RHO", help="air density [kg/m^3]")
    p.add_argument("--steps", type=_steps, default=4,
                   help="load-factor continuation steps (default 4)")
    p.add_argument("--lift-axis", choices=("wind", "normal"), default="wind",
                   help="strip lift normal to the local relative wind (default) or to the "
                   "chord (docs/flight.md)")


def _steps(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def _condition(aircraft: Aircraft, args: argparse.Namespace) -> tuple[float, float, float]:
    fc = getattr(aircraft, "flight", None)
    speed = args.speed if args.speed is not None else getattr(fc, "speed", None)
    rho = args.rho if args.rho is not None else getattr(fc, "rho", None)
    if speed is None or rho is None:
        raise ValueError("--speed [m/s] and --rho [kg/m^3] are required: the model has no "
                         "[flight] table")
    if not (np.isfinite(speed) and speed > 0):
        raise ValueError(f"--speed: flight speed must be > 0 m/s, got {speed}")
    if not (np.isfinite(rho) and rho > 0):
        raise ValueError(f"--rho: air density must be > 0 kg/m^3, got {rho}")
    g = float(getattr(fc, "gravity", 9.80665))
    return float(speed), float(rho), g


def trim_from_args(args: argparse.Namespace):
    """Load, build and trim the model named in ``args``; returns (aircraft, model, trim)."""
    from casgla.flight.model import build_free_flight
    from casgla.flight.trim import trim_flight

    aircraft = load_aircraft(args.model)
    speed, rho, g = _condition(aircraft, args)
    if not isinstance(args.steps, int) or args.steps < 1:
        raise ValueError(f"--steps: must be an integer >= 1, got {args.steps}")
    model = build_free_flight(aircraft, lift_axis=getattr(args, "lift_axis", "wind"))
    tr = trim_flight(model, speed=speed, rho=rho, gravity=g, steps=args.steps)
    return aircraft, model, tr


def trim_record(aircraft: Aircraft, tr) -> dict:
    """JSON-ready record of a trim (SI, rad)."""
    return {"speed": tr.speed, "rho": tr.rho, "gravity": tr.gravity, "aoa": tr.aoa,
            "pitch": tr.pitch, "controls": tr.controls, "trim_surface": tr.trim_surface,
            "thrust_per_point": tr.thrust, "tip_node": tr.tip_node,
            "tip_deflection": tr.tip_deflection, "positions": tr.positions.tolist(),
            "displacements": (tr.positions - aircraft.nodes).tolist(),
            "residual_norm": tr.residual_norm, "lateral_residual": tr.lateral_residual,
            "iterations": tr.iterations}


def trim_checks(model, tr) -> tuple:
    """Stability of the trim and its strip angles of attack (:mod:`casgla.diagnostics`)."""
    from casgla.diagnostics import equilibrium_stability, strip_incidence
    from casgla.flight.modes import linearise_flight

    stab = equilibrium_stability(linearise_flight(model, tr),
                                 what=f"the trim at U = {tr.speed:g} m/s")
    inc = strip_incidence(model, tr.x, u=tr.u, params=tr.params, qr=tr.qr, what="trim: ")
    return stab, inc


def cmd_trim(args: argparse.Namespace) -> int:
    from casgla.cli import _header
    from casgla.diagnostics import all_warnings

    if args.json is not None:
        check_writable([args.json], force=args.force)
    aircraft, model, tr = trim_from_args(args)
    stab, inc = trim_checks(model, tr)
    warnings = all_warnings(stab, inc)
    print(f"{aircraft.name}: level flight at U = {tr.speed:g} m/s, rho = {tr.rho:g} kg/m^3")
    print(f"  angle of attack  {np.rad2deg(tr.aoa):9.4f} deg")
    for name, d in tr.controls.items():
        print(f"  {name:<16} {np.rad2deg(d):9.4f} deg")
    print(f"  thrust           {tr.thrust:9.4g} N per thrust point")
    print(f"  tip deflection   {tr.tip_deflection:9.4g} m (node {tr.tip_node})")
    print(f"  residual {tr.residual_norm:.2e}, {tr.iterations} Newton iterations")
    print(f"  largest strip angle of attack {np.rad2deg(inc.max_alpha):.3g} deg (strip "
          f"{inc.strip})")
    print(f"  {stab.summary()}")
    for w in warnings:
        print(f"warning: {w}")
    if args.json is not None:
        rec = _header("trim", aircraft, args.model) | trim_record(aircraft, tr) | {
            "stability": stab.as_dict(), "strip_incidence": inc.as_dict(),
            "warnings": warnings}
        print(f"wrote {write_json(args.json, rec, force=args.force)}")
    return 0


def modes_with_trim(args: argparse.Namespace) -> int:
    """``casgla modes MODEL --trim``: flight and elastic modes of the trimmed aircraft."""
    from casgla.cli import _header
    from casgla.flight.modes import flight_modes

    if args.json is not None:
        check_writable([args.json], force=args.force)
    aircraft, model, tr = trim_from_args(args)
    fm = flight_modes(model, tr, n=args.n)
    print(f"{aircraft.name}: {fm.eigenvalues.size} modes about the trim at U = {tr.speed:g} "
          f"m/s (AoA {np.rad2deg(tr.aoa):.3f} deg)")
    print(f"{'mode':<20} {'Re [1/s]':>11} {'Im [rad/s]':>11} {'damping':>8} {'period [s]':>10}")
    for lam, lab, z, T in zip(fm.eigenvalues, fm.labels, fm.damping, fm.period, strict=True):
        print(f"{lab:<20} {lam.real:11.4f} {lam.imag:11.4f} {z:8.3f} {T:10.3f}")
    if args.json is not None:
        rec = _header("modes --trim", aircraft, args.model) | trim_record(aircraft, tr) | {
            "eigenvalues_real": fm.eigenvalues.real.tolist(),
            "eigenvalues_imag": fm.eigenvalues.imag.tolist(), "labels": list(fm.labels)}
        print(f"wrote {write_json(args.json, rec, force=args.force)}")
    return 0
