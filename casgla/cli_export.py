"""``casgla export DESIGN``: a saved GLA controller as JSON, .mat, discrete time and C
(docs/export.md). Registered by :mod:`casgla.cli` through :func:`register`."""

from __future__ import annotations

import argparse
import math
import textwrap
from pathlib import Path

_EPILOG = """\
DESIGN is the prefix given to GLADesign.save (DESIGN.json, DESIGN_controller.*,
DESIGN_plant.*), e.g. a sweep's DIR/designs/<key>/design.
writes into DIR:
  controller.json   continuous (and discrete) state space, named signals with units
  controller.mat    A, B, C, D (Ad, Bd, Cd, Dd, Ts), InputName, OutputName, StateName
  NAME.h, NAME.c    with --rate: C99 update y = C x + D u; x = A x + B u
discretisation:
  Tustin with prewarping at the frequency where the verified closed loop's H-infinity
  norm (gust to performance) is attained, or --prewarp HZ (0: none). The rate is refused
  if a controller pole's Tustin image is off by more than --pole-tolerance (default 1 %,
  about 2.9 |pole| Hz for the fastest pole in rad/s); the message gives the smallest
  rate that passes.
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``export`` subcommand."""
    p = sub.add_parser("export", help="export a GLA controller (JSON, .mat, discrete, C)",
                       description=textwrap.fill(
                           "Export a saved GLA design's controller: state space with named "
                           "signals as JSON and MATLAB .mat, and at --rate a Tustin "
                           "discretisation and a C function for the controller update.", 88),
                       epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("design", metavar="DESIGN", help="saved design (GLADesign.save prefix)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--rate", type=float, metavar="HZ", help="sampling rate [Hz]")
    p.add_argument("--prewarp", type=float, metavar="HZ",
                   help="prewarping frequency [Hz] (0: none; default: the closed-loop peak)")
    p.add_argument("--pole-tolerance", type=float, default=0.01, metavar="TOL",
                   help="largest relative error of a pole's image (default 0.01)")
    p.add_argument("--allow-pole-error", action="store_true",
                   help="write the discrete controller even if the rate check fails "
                   "(flagged in controller.json)")
    p.add_argument("--name", default="casgla_gla", help="C name prefix and file stem")
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.set_defaults(func=cmd_export)


def cmd_export(args: argparse.Namespace) -> int:
    from casgla.export import export_design

    if args.rate is not None and not (math.isfinite(args.rate) and args.rate > 0):
        raise ValueError(f"--rate [Hz]: must be > 0, got {args.rate}")
    if args.rate is None and args.prewarp is not None:
        raise ValueError("--prewarp: needs --rate")
    if args.prewarp is not None and not (math.isfinite(args.prewarp) and args.prewarp >= 0):
        raise ValueError(f"--prewarp [Hz]: must be >= 0, got {args.prewarp}")
    prewarp = "auto" if args.prewarp is None else (2 * math.pi * args.prewarp or None)
    res = export_design(args.design, args.out, rate=args.rate, prewarp=prewarp,
                        tolerance=args.pole_tolerance,
                        allow_pole_error=args.allow_pole_error, name=args.name,
                        force=args.force)
    dc = res.discrete
    if dc is not None:
        chk = dc.check
        pw = "none" if dc.prewarp is None else f"{dc.prewarp:.6g} rad/s ({res.prewarp_note})"
        print(f"discrete: Tustin at {dc.rate:g} Hz, prewarp {pw}; fastest pole "
              f"{chk.fastest_pole:.6g} rad/s, largest pole error {100 * chk.max_error:.3g} % "
              f"(tolerance {100 * chk.tolerance:g} %, met from {chk.min_rate:.6g} Hz)")
        if not chk.ok:
            print(f"casgla export: warning: the rate check FAILED (written because of "
                  f"--allow-pole-error; flagged in controller.json): use >= "
                  f"{chk.min_rate:.6g} Hz")
    else:
        print("continuous controller only (give --rate HZ for the discrete one and C code)")
    print(f"wrote {', '.join(str(f) for f in res.files)}")
    return 0
