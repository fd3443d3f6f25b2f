"""``casgla worst-gust MODEL`` (worst-case 1-cos search) and ``casgla robustness MODEL``
(the design-point controller over the envelope), docs/cli.md. Registered by
:mod:`casgla.cli` through :func:`register`."""

from __future__ import annotations

import argparse
import math
import textwrap
from pathlib import Path

_WORST_EPILOG = """\
search (casgla.sweep.worst_case):
  1. ROM sweep: peak tip deflection and root bending moment for every H of the grid, open
     loop (flap at trim) and closed loop (the design-point controller of 'casgla gla');
  2. the ROM's grid maximum refined between its neighbours (bounded Brent);
  3. full linear sweep of every H (unless --no-linear);
  4. the ROM's worst --confirm gradients of each metric run on the full nonlinear model
     (unless --no-nonlinear), with up to --max-extra grid neighbours of the nonlinear
     maximum until it is bracketed;
  5. check: the ROM's worst H within one grid step of the full-order worst H.
amplitude:
  cs25 (default): U_ds = U_ref F_g (H/107)^(1/6) EAS, TAS at the flight density's ISA
  altitude (above 18288 m: U_ref of 18288 m, 6.36 m/s EAS); or a peak gust velocity
  [m/s TAS] for every H.
output FILE (JSON, written atomically): the peaks per H of every model and loop, the worst
  cases, the worst gust as GLA case arguments, timings and warnings.
exit code: 0 done (read the warnings), 1 a failed solve, 2 bad input, 130 interrupted.
"""

_ROBUST_EPILOG = """\
at each point (casgla.sweep.robustness), the controller designed at the model's [flight]
condition (nominal mass) in the loop of the full linear model:
  stability of the closed loop (finite eigenvalues of the descriptor pencil), the
  closed-loop H-infinity norm gamma of the design's channel (gust with the strips' exact
  delays -> [tip; Kc flap acceleration]) from the frequency response, the disk margin at
  the flap input (balanced), and the peaks of the full linear loop for 21 CS-25 1-cos
  gusts (H 9-107 m), open and closed loop.
mass cases (--masses FILE.toml): tables [masses.NAME] with structural_scale, lumped_scale
  and added = [{ node = ..., mass = ..., offset = [...] }] (as in a sweep spec).
output FILE (JSON, written atomically).
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``worst-gust`` and ``robustness`` subcommands."""
    p = sub.add_parser("worst-gust", help="worst-case 1-cos gust over the CS-25 gradients",
                       description=textwrap.fill(
                           "Search the worst 1-cos gust over the gust gradients H (CS-25: "
                           "9-107 m) on the ROM, check it on the full linear model and "
                           "confirm the worst few on the full nonlinear model, open and "
                           "closed loop.", 88), epilog=_WORST_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model", metavar="MODEL", nargs="?", default="uav",
                   help="embedded model or TOML file (default uav)")
    p.add_argument("--out", type=Path, required=True, metavar="FILE", help="results (JSON)")
    p.add_argument("--n", type=int, default=81, help="gust gradients (default 81)")
    p.add_argument("--h-min", type=float, default=9.0, metavar="M", help="smallest H [m]")
    p.add_argument("--h-max", type=float, default=107.0, metavar="M", help="largest H [m]")
    p.add_argument("--amplitude", default="cs25",
                   help="'cs25' or a peak gust velocity [m/s TAS]")
    p.add_argument("--fg", type=float, default=1.0, help="CS-25 F_g in (0, 1] (default 1)")
    _design_args(p)
    p.add_argument("--loops", nargs="+", default=["open", "closed"],
                   choices=["open", "closed"])
    p.add_argument("--rank-by", nargs="+", default=["tip_z", "root_moment"],
                   choices=["tip_z", "root_moment"])
    p.add_argument("--confirm", type=int, default=5,
                   help="nonlinear confirmations per metric and loop (default 5)")
    p.add_argument("--max-extra", type=int, default=4,
                   help="extra neighbours to bracket the nonlinear maximum (default 4)")
    p.add_argument("--no-linear", action="store_true", help="skip the full linear sweep")
    p.add_argument("--no-nonlinear", action="store_true",
                   help="skip the nonlinear confirmation")
    p.add_argument("--dt", type=float, default=0.01, metavar="S", help="sample time [s]")
    p.add_argument("--t-after", type=float, default=4.0, metavar="S",
                   help="simulated time after the gust [s] (default 4)")
    p.add_argument("--force", action="store_true", help="overwrite FILE")
    p.set_defaults(func=cmd_worst_gust)

    q = sub.add_parser("robustness", help="design-point controller over the envelope",
                       description=textwrap.fill(
                           "Put the design-point GLA controller in the loop of the full "
                           "linear model at off-design speeds and mass cases: stability, "
                           "gamma, disk margins at the flap input, gust peaks.", 88),
                       epilog=_ROBUST_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    q.add_argument("model", metavar="MODEL", nargs="?", default="uav",
                   help="embedded model or TOML file (default uav)")
    q.add_argument("--out", type=Path, required=True, metavar="FILE", help="results (JSON)")
    q.add_argument("--speeds", type=float, nargs="+", metavar="U",
                   help="speeds [m/s] (default 0.85, 1 and 1.19 of the design speed)")
    q.add_argument("--masses", type=Path, metavar="FILE",
                   help="TOML file of [masses.NAME] tables (evaluated at the design speed)")
    _design_args(q)
    q.add_argument("--force", action="store_true", help="overwrite FILE")
    q.set_defaults(func=cmd_robustness)


def _design_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--method", default="riccati", choices=["riccati", "lmi"],
                   help="design of the controller (default riccati)")
    p.add_argument("--Kc", type=float, default=1.0, help="weight on the flap acceleration")
    p.add_argument("--n-structural", type=int, metavar="N",
                   help="ROM oscillatory modes (default: the family's)")
    p.add_argument("--elements-scale", type=float, default=1.0, metavar="F",
                   help="mesh refinement factor (default 1)")


def _check_design_args(args) -> None:
    if not (math.isfinite(args.Kc) and args.Kc > 0):
        raise ValueError(f"--Kc [-]: must be finite and > 0, got {args.Kc}")
    if not (math.isfinite(args.elements_scale) and args.elements_scale > 0):
        raise ValueError(f"--elements-scale [-]: must be > 0, got {args.elements_scale}")
    if args.n_structural is not None and args.n_structural < 0:
        raise ValueError(f"--n-structural: must be >= 0, got {args.n_structural}")


def cmd_worst_gust(args: argparse.Namespace) -> int:
    import numpy as np

    from casgla.io import check_writable, write_json
    from casgla.sweep.worst_case import worst_gust

    _check_design_args(args)
    if args.n < 2:
        raise ValueError(f"--n: need >= 2 gust gradients, got {args.n}")
    if not (0 < args.h_min < args.h_max and math.isfinite(args.h_max)):
        raise ValueError(f"--h-min, --h-max [m]: need 0 < h_min < h_max, got {args.h_min}, "
                         f"{args.h_max}")
    for nm, v in (("--dt", args.dt), ("--t-after", args.t_after)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{nm} [s]: must be finite and > 0, got {v}")
    for nm, v, lo in (("--confirm", args.confirm, 1), ("--max-extra", args.max_extra, 0)):
        if v < lo:
            raise ValueError(f"{nm}: must be an integer >= {lo}, got {v}")
    amp: str | float = args.amplitude
    if amp != "cs25":
        try:
            amp = float(amp)
        except ValueError:
            raise ValueError(f"--amplitude: 'cs25' or a peak gust velocity [m/s], got "
                             f"{args.amplitude!r}") from None
    check_writable([args.out], force=args.force)
    res = worst_gust(args.model, elements_scale=args.elements_scale,
                     gradients=np.linspace(args.h_min, args.h_max, args.n), amplitude=amp,
                     fg=args.fg, method=args.method, Kc=args.Kc,
                     n_structural=args.n_structural, loops=tuple(args.loops),
                     rank_by=tuple(args.rank_by), confirm=args.confirm,
                     max_extra=args.max_extra, linear=not args.no_linear,
                     nonlinear=not args.no_nonlinear, dt=args.dt, t_after=args.t_after)
    print(f"{'loop':<7} {'metric':<12} {'ROM H':>7} {'ROM peak':>10} {'refined H':>9} "
          f"{'linear H':>8} {'lin peak':>10} {'NL H':>7} {'NL peak':>10} {'1 step':>6}")
    for w in res.worst:
        def f(v, fmt):
            return "-" if v is None else format(v, fmt)

        ok = [x for x in (w.within_one_step_linear, w.within_one_step_nonlinear)
              if x is not None]
        print(f"{w.loop:<7} {w.metric:<12} {w.rom_gradient:7.2f} {w.rom_peak:10.4g} "
              f"{w.rom_refined_gradient:9.2f} {f(w.linear_gradient, '8.2f')} "
              f"{f(w.linear_peak, '10.4g')} {f(w.nonlinear_gradient, '7.2f')} "
              f"{f(w.nonlinear_peak, '10.4g')} "
              f"{'-' if not ok else ('yes' if all(ok) else 'NO'):>6}")
    t = res.timings
    print("timings: " + ", ".join(f"{k} {v:.2f} s" for k, v in t.items()))
    for msg in res.warnings:
        print(f"WARNING: {msg}")
    write_json(args.out, res.summary(), force=args.force)
    print(f"wrote {args.out}")
    return 0


def cmd_robustness(args: argparse.Namespace) -> int:
    from casgla.io import check_writable, write_json
    from casgla.sweep.robustness import envelope

    _check_design_args(args)
    masses = []
    if args.masses is not None:
        import tomllib

        from casgla.sweep.mass import MassCase

        try:
            data = tomllib.loads(args.masses.read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ValueError(f"--masses: cannot read {args.masses}: {exc}") from None
        tabs = data.get("masses")
        if not isinstance(tabs, dict) or not tabs:
            raise ValueError(f"--masses: {args.masses} needs [masses.NAME] tables")
        masses = [MassCase.from_dict(k, v) for k, v in tabs.items()]
    check_writable([args.out], force=args.force)
    res = envelope(args.model, speeds=args.speeds, masses=masses,
                   elements_scale=args.elements_scale, method=args.method, Kc=args.Kc,
                   n_structural=args.n_structural)
    print(res.table())
    for msg in res.warnings:
        print(f"WARNING: {msg}")
    write_json(args.out, res.summary(), force=args.force)
    print(f"wrote {args.out}")
    return 0
