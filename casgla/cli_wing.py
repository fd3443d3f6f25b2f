"""Command-line subcommands of the coupled aeroelastic wing: trim-static, flutter, gust.

Registered by :mod:`casgla.cli`; they call the same functions as the Python API
(:func:`casgla.trim.static_equilibrium`, :func:`casgla.flutter.flutter_sweep`,
:func:`casgla.simulate.simulate_wing`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from casgla.aircraft import load_aircraft
from casgla.io import Progress, check_writable, write_json

_FLIGHT = """\
flight condition:
  --speed U    free-stream speed [m/s] (> 0); --rho RHO air density [kg/m^3] (> 0);
  --aoa DEG    root angle of attack [deg], nose up (the free stream comes from below).
  Axes: x aft, y starboard, z up; displacements in m, twist in deg (nose up), root
  bending moment tip-up positive: a left wing reads like a right wing.
checks (printed as 'warning:' lines and written to the JSON 'warnings' list):
  stability of the equilibrium (eigenvalues of its linearisation), strip angles of attack
  beyond the attached-flow range (+-12 deg) or reverse flow; gust: growth of the response.
"""
_FLIGHT_SWEEP = _FLIGHT.replace(
    "  --speed U    free-stream speed [m/s] (> 0); --rho RHO",
    "  --speeds U0:U1:N  the swept speeds [m/s]; --rho RHO").split("checks (")[0]


def _warn(warnings: list[str]) -> None:
    """Print the checks' warnings (after the results, so that they are seen last)."""
    for w in warnings:
        print(f"warning: {w}")


def _checks(model, tr, speed: float) -> tuple:
    """Stability of the equilibrium ``tr`` and its strip angles of attack."""
    from casgla.diagnostics import equilibrium_stability, strip_incidence
    from casgla.linearise import linearise

    stab = equilibrium_stability(linearise(model, tr), what=f"the static aeroelastic "
                                 f"equilibrium at U = {speed:g} m/s")
    inc = strip_incidence(model, tr.x, u=tr.u, params=tr.params, qr=tr.qr,
                          what="equilibrium: ")
    return stab, inc


def _flight_args(p: argparse.ArgumentParser, *, speed: bool = True) -> None:
    p.add_argument("model", metavar="MODEL", help="embedded model name or TOML file")
    if speed:
        p.add_argument("--speed", type=float, required=True, metavar="U", help="[m/s]")
    p.add_argument("--rho", type=float, required=True, metavar="RHO", help="[kg/m^3]")
    p.add_argument("--aoa", type=float, default=0.0, metavar="DEG",
                   help="root angle of attack [deg] (default 0)")
    p.add_argument("--gravity", action="store_true", help="standard gravity along -z")
    p.add_argument("--no-drag", action="store_true",
                   help="leave out the profile drag (its preload couples bending and "
                        "torsion; classical linear flutter analyses omit it)")
    p.add_argument("--lift-axis", choices=("wind", "normal"), default="wind",
                   help="circulatory lift normal to the local relative wind with the drag "
                        "along it (default, as in free flight), or along the chord normal "
                        "with the drag along the chord")
    p.add_argument("--json", type=Path, metavar="OUT", help="write the results to this file")
    p.add_argument("--force", action="store_true", help="overwrite OUT if it exists")


def _model(args):
    from casgla.model import build_coupled

    aircraft = load_aircraft(args.model)
    return aircraft, build_coupled(aircraft, profile_drag=not args.no_drag,
                                   lift_axis=args.lift_axis)


def _trim(model, args, speed):
    from casgla.trim import static_equilibrium

    return static_equilibrium(model, speed=speed, rho=args.rho, aoa=np.deg2rad(args.aoa),
                              gravity=args.gravity, steps=4)


def add_trim_static(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("trim-static", help="static aeroelastic equilibrium of a clamped wing",
                       description="Nonlinear static aeroelastic equilibrium (Newton, exact "
                       "Jacobian): tip displacement, twist and root loads.", epilog=_FLIGHT,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    _flight_args(p)
    p.set_defaults(func=cmd_trim_static)


def cmd_trim_static(args: argparse.Namespace) -> int:
    from casgla import outputs
    from casgla.diagnostics import all_warnings

    if args.json is not None:
        check_writable([args.json], force=args.force)
    aircraft, model = _model(args)
    tr = _trim(model, args, args.speed)
    axes = outputs.wing_axes(aircraft)
    eps = outputs.root_strains(model.beam, axes, tr.x[: model.n_q], tr.qr)
    root_m = float(outputs.root_moment(model.beam, axes, eps)[0])
    stab, inc = _checks(model, tr, args.speed)
    warnings = all_warnings(stab, inc)
    tip = tr.tip_displacement(model)
    twist = float(np.rad2deg(outputs.tip_twist(axes, tr.rotations)))
    print(f"{aircraft.name}: static aeroelastic equilibrium at U = {args.speed:g} m/s, "
          f"rho = {args.rho:g} kg/m^3, aoa = {args.aoa:g} deg ({tr.iterations} Newton "
          f"iterations, residual {tr.residual_norm:.2e})")
    span = aircraft.lengths[aircraft.beam_elements(axes.beam)].sum()
    print(f"  tip displacement  x {tip[0]: .4f}  y {tip[1]: .4f}  z {tip[2]: .4f} m "
          f"({100 * tip[2] / span:.1f} % of the beam length)")
    print(f"  tip twist (nose up)  {twist: .4f} deg")
    print(f"  root bending moment (about the root chord, tip-up positive) {root_m: .1f} N m")
    print(f"  largest strip angle of attack {np.rad2deg(inc.max_alpha):.3g} deg (strip "
          f"{inc.strip})")
    print(f"  {stab.summary()}")
    _warn(warnings)
    if args.json is not None:
        rec = {"command": "trim-static", "model": args.model, "speed": args.speed,
               "rho": args.rho, "aoa_deg": args.aoa, "gravity": args.gravity,
               "profile_drag": not args.no_drag, "lift_axis": args.lift_axis,
               "tip_displacement": tip,
               "tip_twist_deg": twist, "root_bending_moment": root_m,
               "positions": tr.positions,
               "rotations": tr.rotations, "iterations": tr.iterations,
               "residual_norm": tr.residual_norm, "stability": stab.as_dict(),
               "strip_incidence": inc.as_dict(), "warnings": warnings}
        print(f"wrote {write_json(args.json, rec, force=args.force)}")
    return 0


def _speeds(text: str) -> np.ndarray:
    try:
        a, b, n = text.split(":")
        lo, hi, k = float(a), float(b), int(n)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected U0:U1:N, got {text!r}") from exc
    if not (0 < lo < hi and np.isfinite(hi) and k >= 2):
        raise argparse.ArgumentTypeError("need 0 < U0 < U1 [m/s] and N >= 2")
    return np.linspace(lo, hi, k)


def add_flutter(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("flutter", help="flutter and divergence speeds of a clamped wing",
                       description="Eigenvalues of the coupled Jacobian about the static "
                       "equilibrium at each speed; interpolated flutter and divergence "
                       "crossings.", epilog=_FLIGHT_SWEEP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    _flight_args(p, speed=False)
    p.add_argument("--speeds", type=_speeds, required=True, metavar="U0:U1:N",
                   help="N speeds from U0 to U1 [m/s]")
    p.add_argument("--on-failure", choices=("continue", "stop"), default="continue",
                   help="after a speed whose equilibrium fails (it is reported either way): "
                        "go on with the next speed (default) or stop the sweep")
    p.set_defaults(func=cmd_flutter)


def cmd_flutter(args: argparse.Namespace) -> int:
    from casgla.flutter import flutter_sweep

    if args.json is not None:
        check_writable([args.json], force=args.force)
    aircraft, model = _model(args)
    res = flutter_sweep(model, args.speeds, rho=args.rho, aoa=np.deg2rad(args.aoa),
                        gravity=args.gravity, on_failure=args.on_failure)
    print(f"{aircraft.name}: rho = {args.rho:g} kg/m^3, aoa = {args.aoa:g} deg, "
          f"{len(args.speeds)} speeds {args.speeds[0]:g}-{args.speeds[-1]:g} m/s")

    def show(c, what):
        if c is None:
            return "none in range"
        txt = (f"{'<= ' if c.bound_only else ''}{c.speed:.3f} m/s"
               + (f" at {c.frequency:.3f} rad/s" if c.kind == "flutter" else ""))
        shares = ", ".join(f"{k} {v:.2f}" for k, v in c.character.items() if v >= 0.01)
        return f"{txt} ({what}; {c.label} mode: {shares})"

    print(f"  flutter:    {show(res.flutter, 'complex pair crosses the imaginary axis')}")
    print(f"  divergence: {show(res.divergence, 'real static eigenvalue crosses zero')}")
    for f in res.failures:
        print(f"  equilibrium FAILED at {f.speed:g} m/s: {f.reason}")
    if res.failures:
        went = "went on" if res.on_failure == "continue" else "stopped"
        print(f"  after a failure the sweep {went} (--on-failure {res.on_failure})")
    print("  U [m/s]   least-damped eigenvalue [1/s]   tip z [m]")
    for U, ev, tz, okk in zip(res.speeds, res.eigenvalues, res.tip_deflection, res.converged,
                              strict=True):
        if not okk:
            print(f"  {U:7.3f}   (no equilibrium)")
            continue
        lam = ev[0]
        print(f"  {U:7.3f}   {lam.real: .4f} {lam.imag:+.4f}j   {tz: .4f}")
    if args.json is not None:
        rec = {"command": "flutter", "model": args.model, "rho": args.rho,
               "aoa_deg": args.aoa, "profile_drag": not args.no_drag,
               "lift_axis": args.lift_axis, **res.to_dict()}
        print(f"wrote {write_json(args.json, rec, force=args.force)}")
    return 0


def add_gust(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("gust", help="full nonlinear gust response of a clamped wing (IDAS)",
                       description="Nonlinear time simulation from the static equilibrium "
                       "under a 1-cos gust or Von Karman turbulence; each strip meets the gust "
                       "at its own time.", epilog=_FLIGHT,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    _flight_args(p)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--one-minus-cosine", nargs=2, type=float, metavar=("H", "AMPLITUDE"),
                   help="gust gradient H [m] (half length) and peak velocity [m/s]")
    g.add_argument("--von-karman", nargs=2, type=float, metavar=("L", "SIGMA"),
                   help="turbulence scale L [m] and intensity sigma [m/s]")
    p.add_argument("--duration", type=float, required=True, metavar="T",
                   help="simulated time [s]")
    p.add_argument("--seed", type=int, default=0, help="turbulence seed (default 0)")
    p.add_argument("--rtol", type=float, default=1e-5, help="IDAS relative tolerance")
    p.set_defaults(func=cmd_gust)


def cmd_gust(args: argparse.Namespace) -> int:
    from casgla.diagnostics import all_warnings, response_growth, strip_incidence
    from casgla.gust import GustField, OneMinusCosine, VonKarman
    from casgla.simulate import simulate_wing

    if not (np.isfinite(args.duration) and args.duration > 0):
        raise ValueError(f"--duration: must be > 0 s, got {args.duration}")
    if not (np.isfinite(args.rtol) and 0 < args.rtol < 1):
        raise ValueError(f"--rtol: IDAS relative tolerance must be in (0, 1), got {args.rtol}")
    if not (np.isfinite(args.speed) and args.speed > 0):
        raise ValueError(f"--speed: the free-stream speed must be > 0 m/s, got {args.speed}")
    if args.json is not None:
        check_writable([args.json], force=args.force)
    if args.one_minus_cosine is not None:
        H, amp = args.one_minus_cosine
        if not (np.isfinite(H) and H > 0):
            raise ValueError(f"--one-minus-cosine H: gust gradient must be > 0 m, got {H}")
        profile = OneMinusCosine.from_length(length=2 * H, amplitude=amp)
    else:
        L, sigma = args.von_karman
        profile = VonKarman(sigma=sigma, length_scale=L).generate(
            speed=args.speed, duration=args.duration + 5.0, dt=0.01, seed=args.seed)
    aircraft, model = _model(args)
    # after the gust has passed every strip the free response must decay
    x_le = model.strip_le_x
    t_pass = (float((x_le.max() - x_le.min() + 2 * args.one_minus_cosine[0]) / args.speed)
              if args.one_minus_cosine is not None else None)
    tr = _trim(model, args, args.speed)
    stab, inc0 = _checks(model, tr, args.speed)
    print(f"{aircraft.name}: {stab.summary()}")
    field = GustField(profile, speed=args.speed, x=model.strip_le_x,
                      t0=0.0, x_ref=float(model.strip_le_x.min()))
    t = np.linspace(0.0, args.duration, int(round(args.duration / 0.01)) + 1)
    sim = simulate_wing(model, tr, t, gust=field, rtol=args.rtol, atol=args.rtol * 0.1,
                        progress=Progress(args.duration, label="casgla gust"))
    dz = sim.tip_z_increment
    growth = [response_growth(sim.t, sim.tip_z, name="tip displacement", after=t_pass),
              response_growth(sim.t, sim.root_moment, name="root bending moment",
                              after=t_pass)]
    inc = strip_incidence(model, sim.x, u=tr.u, params=tr.params, qr=tr.qr, wg=sim.gust,
                          t=sim.t, what="gust response: ")
    warnings = all_warnings(stab, inc0, *growth, inc)
    print(f"{aircraft.name}: nonlinear gust response, {args.duration:g} s simulated in "
          f"{sim.wall_time:.1f} s ({sim.stats.get('nsteps', 0)} IDAS steps)")
    print(f"  equilibrium tip z {sim.tip_z_trim:.4f} m; increment max {dz.max():.4f} m, "
          f"min {dz.min():.4f} m, RMS {np.sqrt(np.mean(dz**2)):.4f} m")
    print(f"  root bending moment: {sim.root_moment.min():.1f} to {sim.root_moment.max():.1f} "
          f"N m (equilibrium {sim.root_moment[0]:.1f})")
    print(f"  largest strip angle of attack {np.rad2deg(inc.max_alpha):.3g} deg (strip "
          f"{inc.strip}, t = {inc.time:.3g} s)")
    _warn(warnings)
    if args.json is not None:
        rec = {"command": "gust", "model": args.model, "speed": args.speed, "rho": args.rho,
               "aoa_deg": args.aoa, "profile_drag": not args.no_drag,
               "lift_axis": args.lift_axis, "t": sim.t, "tip_z": sim.tip_z,
               "root_moment": sim.root_moment, "gust_root_strip": sim.gust[:, 0],
               "wall_time": sim.wall_time, "stability": stab.as_dict(),
               "growth": [g.as_dict() for g in growth], "strip_incidence": inc.as_dict(),
               "warnings": warnings}
        print(f"wrote {write_json(args.json, rec, force=args.force)}")
    return 0
