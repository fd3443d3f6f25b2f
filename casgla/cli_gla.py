"""``casgla gla``: the ROM-based H∞ gust-load-alleviation loop of any model: a clamped
wing or a free-flying aircraft (the main job: ``casgla gla uav``).

Registered by :mod:`casgla.cli` through :func:`register`; runs
:func:`casgla.gla.pipeline.run_gla` and writes ``results.json``, ``responses.npz``, the
figures and the designed controllers (``designs/``) into a new output folder. Options are
checked before any computation, and the folder appears only when everything in it is
written (:func:`casgla.io.output_dir`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from casgla.io import output_dir, write_json

#: Quick mode per model family: mesh factor, 1-cos amplitude as a fraction of U,
#: turbulence record [s]. A clamped very flexible wing leaves its range at the paper's
#: 14 % (see the epilog); a free aircraft rides the gust and takes it.
QUICK = {"wing": {"elements_scale": 0.5, "amplitude_fraction": 0.01, "vk_duration": 15.0},
         "flight": {"elements_scale": 0.5, "amplitude_fraction": 0.14, "vk_duration": 15.0}}

_EPILOG = """\
what it does:
  equilibrium (a clamped wing: static aeroelastic equilibrium; a free aircraft with
  thrust: level-flight trim, thrust and trim surface then held) -> linearise ->
  eigenvector-projection ROM (free flight: with the short period and phugoid) -> H-infinity
  designs on the ROM (Riccati on the explicitly regularised plant, exact LMI, and the LMI
  with flap magnitude/rate limits) -> closed loops with the ROM, the full linear model and
  the full nonlinear model (IDAS) under a 1-cos gust (4 s) and a seeded Von Karman record
  (L = 750 m, sigma = a quarter of the 1-cos peak).
quick mode (default):
  mesh halved (elements_scale 0.5), 15 s of turbulence; 1-cos peak 14 % of U for a free
  aircraft (the paper's), 1 % for a clamped wing (the paper's 14 % is outside the range of
  a clamped very flexible wing at a 1 deg trim: it would raise the angle of attack by
  8 deg, eight times the trim lift). --full: the model's mesh, 14 % of U (unless
  --amplitude), 30 s of turbulence.
design gust:
  --gust-weight none (default, the paper's: every frequency alike) or von_karman (the
  turbulence spectrum's shape); the design plant gives each strip its gust arrival delay
  (Pade) unless --no-gust-delays.
units:
  --speed m/s, --rho kg/m^3, --aoa deg, --amplitude m/s, --delta-max deg,
  --rate-max deg/s, --hinge-max N m. Table: reductions 1 - closed/open in %.
constrained design (docs/control.md, "Actuator limits"):
  --delta-max, --rate-max and --hinge-max are energy-to-peak bounds: they hold for every
  gust whose energy (integral of w_g^2) is at most that of the 1-cos gust, on the design
  ROM. The nonlinear loop applies --delta-max and --rate-max as saturation as well; the
  hinge moment (increment from the equilibrium) is reported, not saturated.
output folder DIR (docs/cli.md has the schemas):
  results.json    condition, ROM, designs (verified gamma), metrics per gust/model/method
  responses.npz   time histories, keys GUST__MODEL__METHOD__FIELD
  designs/        each controller and its design plant (casgla.gla.GLADesign.load)
  *.png           tip deflection and flap histories of the nonlinear (or linear) loops
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``gla`` subcommand."""
    p = sub.add_parser("gla", help="ROM-based H-infinity GLA loop on the full nonlinear model "
                       "(main job: casgla gla uav)",
                       description="Design H-infinity gust-load-alleviation controllers on "
                       "the reduced model and validate them on the full nonlinear model.",
                       epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model", metavar="MODEL", nargs="?", default="uav",
                   help="embedded model name or TOML file (default uav, the main job)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="new output folder")
    p.add_argument("--force", action="store_true", help="write into DIR even if it exists")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true", help="quick mode (the default)")
    mode.add_argument("--full", action="store_true", help="model mesh, paper gust amplitude")
    p.add_argument("--kc", type=float, default=1.0, metavar="KC",
                   help="weight on the flap acceleration (default 1, the paper's)")
    p.add_argument("--method", choices=("riccati", "lmi", "constrained", "all"), default="all",
                   help="H-infinity synthesis: 'riccati' (two-Riccati gamma iteration on "
                   "the regularised plant), 'lmi' (bounded-real-lemma LMI), 'constrained' "
                   "(LMI with flap magnitude and rate limits; runs 'lmi' too, whose peaks "
                   "set the default limits), or 'all' (default)")
    p.add_argument("--speed", type=float, metavar="U", help="[m/s] (default: model [flight])")
    p.add_argument("--rho", type=float, metavar="RHO", help="[kg/m^3]")
    p.add_argument("--aoa", type=float, metavar="DEG", help="root angle of attack [deg]")
    grav = p.add_mutually_exclusive_group()
    grav.add_argument("--gravity", action="store_true",
                      help="standard gravity along -z (default: the model's [flight] table)")
    grav.add_argument("--no-gravity", action="store_true", help="no gravity")
    p.add_argument("--amplitude", type=float, metavar="W", help="1-cos peak [m/s]")
    p.add_argument("--delta-max", type=float, metavar="DEG",
                   help="flap limit of the constrained design (default 60 %% of the LMI "
                        "design's ROM peak); only with --method constrained or all")
    p.add_argument("--rate-max", type=float, metavar="DEG_S",
                   help="flap-rate limit of the constrained design (same default rule); "
                        "only with --method constrained or all")
    p.add_argument("--hinge-max", type=float, metavar="NM",
                   help="hinge-moment limit of the constrained design [N m] (increment of "
                        "the GLA surface's hinge moment; default: not limited); only with "
                        "--method constrained or all")
    p.add_argument("--performance", nargs="+", metavar="NAME[:W]", default=None,
                   help="regulated outputs of the H-infinity criterion with optional weights "
                   "[m per output unit] (default tip_z, the paper's); e.g. 'tip_z pitch:2' "
                   "also penalises the pitch deviation (rad). Outputs: tip_z, root_moment; "
                   "free flight also pitch, pitch_rate, v_z, climb_rate")
    p.add_argument("--riccati-continuation", action="store_true",
                   help="Riccati design by eps-continuation to the given (singular) plant's "
                   "optimum instead of the fixed regularisation eps = 1e-4")
    p.add_argument("--seed", type=int, default=0, help="turbulence seed (default 0)")
    p.add_argument("--gust-weight", choices=("none", "von_karman"), default="none",
                   help="spectral weight of the design gust (default none, the paper's)")
    p.add_argument("--no-gust-delays", action="store_true",
                   help="design as if every strip met the gust at once")
    p.add_argument("--n-structural", type=int, metavar="N",
                   help="ROM: oscillatory modes (default 5)")
    p.add_argument("--n-gust", type=int, metavar="N",
                   help="ROM: gust modes (default: every participating one)")
    p.add_argument("--n-aero", type=int, metavar="N",
                   help="ROM: aerodynamic-lag modes (default: every participating one)")
    p.add_argument("--no-rigid-modes", action="store_true",
                   help="free flight: do not force the short period and phugoid into the ROM")
    p.set_defaults(func=cmd_gla)


def _performance(items: list[str] | None) -> tuple[tuple[str, ...], tuple[float, ...] | None]:
    """``["tip_z", "pitch:2"]`` → ``(("tip_z", "pitch"), (1.0, 2.0))``."""
    if not items:
        return ("tip_z",), None
    names, weights = [], []
    for it in items:
        nm, _, w = it.partition(":")
        try:
            wv = float(w) if w else 1.0
        except ValueError:
            wv = float("nan")
        if not nm or not (np.isfinite(wv) and wv >= 0):
            raise ValueError(f"--performance: NAME[:WEIGHT] with a weight >= 0 [m per output "
                             f"unit], got {it!r}")
        if nm in names:
            raise ValueError(f"--performance: {nm!r} given twice")
        names.append(nm)
        weights.append(wv)
    if not any(w > 0 for w in weights):
        raise ValueError("--performance: at least one weight must be > 0")
    return tuple(names), tuple(weights)


def _case(args: argparse.Namespace):
    from casgla.gla.pipeline import METHODS, RICCATI_EPS, GLACase

    try:
        float(args.model)
    except ValueError:
        pass
    else:
        raise ValueError(f"MODEL: {args.model!r} is a number, not a model; --gravity takes no "
                         f"value (standard gravity; --no-gravity for none)")
    from casgla.aircraft import load_aircraft
    from casgla.system import family_of

    family = family_of(load_aircraft(args.model))  # an unknown model: before the work
    kw = {} if args.full else dict(QUICK[family])
    if args.full:
        kw["vk_duration"] = 30.0
    if family == "flight" and args.aoa is not None:
        raise ValueError("--aoa: a free-flying aircraft trims its own angle of attack; give "
                         "--speed and --rho only")
    for nm in ("n_structural", "n_gust", "n_aero"):
        v = getattr(args, nm)
        if v is not None and v < 0:
            raise ValueError(f"--{nm.replace('_', '-')}: number of modes must be >= 0, got {v}")
    methods = METHODS if args.method == "all" else (args.method,)
    if args.method == "constrained":
        methods = ("lmi", "constrained")  # its default limits come from the LMI design
    if not (np.isfinite(args.kc) and args.kc > 0):
        raise ValueError(f"--kc: the weight on the flap acceleration must be > 0, got "
                         f"{args.kc}")
    for nm, unit in (("delta_max", "deg"), ("rate_max", "deg/s"), ("hinge_max", "N m")):
        v = getattr(args, nm)
        if v is None:
            continue
        if "constrained" not in methods:
            raise ValueError(f"--{nm.replace('_', '-')}: a flap limit of the constrained "
                             f"design; it does not apply to --method {args.method} (use "
                             f"--method constrained or all)")
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"--{nm.replace('_', '-')}: must be > 0 {unit}, got {v}")
    for nm in ("delta_max", "rate_max"):
        v = getattr(args, nm)
        # a flap limit of 90 deg or more is no limit of a trailing-edge flap: a unit slip
        # (radians given) is far likelier
        if v is not None and nm == "delta_max" and v >= 90.0:
            raise ValueError(f"--delta-max: flap limit in degrees must be < 90, got {v}")
    for nm, v, unit in (("speed", args.speed, "m/s"), ("rho", args.rho, "kg/m^3"),
                        ("amplitude", args.amplitude, "m/s")):
        if v is not None and not (np.isfinite(v) and v > 0):
            raise ValueError(f"--{nm}: must be > 0 {unit}, got {v}")
    if args.aoa is not None and not (np.isfinite(args.aoa) and abs(args.aoa) < 90):
        raise ValueError(f"--aoa: root angle of attack must be in (-90, 90) deg, got "
                         f"{args.aoa}")
    if args.riccati_continuation and "riccati" not in methods:
        raise ValueError(f"--riccati-continuation: applies to the Riccati design; it does not "
                         f"apply to --method {args.method}")
    perf, wz = _performance(args.performance)
    from casgla.system import output_names

    known = output_names(family)
    bad = [nm for nm in perf if nm not in known]
    if bad:
        raise ValueError(f"--performance: unknown output(s) {bad}; a {family} model has "
                         f"{list(known)}")
    gravity = 9.80665 if args.gravity else 0.0 if args.no_gravity else None
    return GLACase(model=args.model, speed=args.speed, rho=args.rho,
                   aoa=None if args.aoa is None else float(np.deg2rad(args.aoa)),
                   riccati_eps=None if args.riccati_continuation else RICCATI_EPS,
                   gravity=gravity, Kc=args.kc, methods=methods, performance=perf,
                   performance_weights=wz,
                   amplitude=args.amplitude, seed=args.seed,
                   delta_max=None if args.delta_max is None else float(np.deg2rad(
                       args.delta_max)),
                   rate_max=None if args.rate_max is None else float(np.deg2rad(
                       args.rate_max)), hinge_max=args.hinge_max,
                   gust_weight=args.gust_weight,
                   gust_delays=not args.no_gust_delays, n_structural=args.n_structural,
                   n_gust=args.n_gust, n_aero=args.n_aero,
                   rigid_modes=not args.no_rigid_modes, **kw)


def cmd_gla(args: argparse.Namespace) -> int:
    """Run the loop; 0 on success, 1 if a design or simulation failed (the designs that
    succeeded are still validated and written)."""
    from casgla.gla.pipeline import run_gla, summary, table
    from casgla.gla.plots import plot_gust_case

    case = _case(args)  # every option and the model file checked before the work
    out: Path = args.out
    with output_dir(out, force=args.force) as tmp:
        run = run_gla(case)
        data = summary(run)
        data["mode"] = "full" if args.full else "quick"
        names = ["results.json", "responses.npz"]
        write_json(tmp / "results.json", data)
        arrays = {f"{g}__{m}__{k}__{f}": v for (g, m, k), r in run.responses.items()
                  for f, v in r.as_dict().items()}
        np.savez_compressed(tmp / "responses.npz", **arrays)
        (tmp / "designs").mkdir()
        for meth, d in run.designs.items():
            d.save(tmp / "designs" / meth)
        names.append("designs/")
        titles = {"one_minus_cosine": f"1-cos gust, {run.condition['amplitude']:.3g} m/s "
                                      f"peak, {run.condition['duration']:g} s",
                  "von_karman": f"Von Karman, sigma {run.condition['sigma']:.3g} m/s, L = "
                                f"{run.condition['length_scale']:g} m"}
        model = "nonlinear" if any(k[1] == "nonlinear" for k in run.responses) else "linear"
        for g, title in titles.items():
            rs = {k: r for (gg, m, k), r in run.responses.items() if gg == g and m == model}
            fig = plot_gust_case(rs, tmp / f"{g}.png", title=f"{title} ({model} model)",
                                 delta_max=run.condition.get("delta_max"))
            names.append(Path(fig).name)
    print(table(run))
    c = run.condition
    print(f"gust: 1-cos peak {c['amplitude']:.4g} m/s over {c['duration']:g} s; Von Karman "
          f"sigma {c['sigma']:.4g} m/s (record {c['sigma_record']:.4g} m/s), L = "
          f"{c['length_scale']:g} m, {c['vk_duration']:g} s, seed {c['seed']}")
    if c.get("delta_max") is not None and c.get("rate_max") is not None:
        hm = c.get("hinge_max")
        print(f"constrained design limits: |delta| <= {np.rad2deg(c['delta_max']):.4g} deg, "
              f"|delta_dot| <= {np.rad2deg(c['rate_max']):.4g} deg/s"
              + ("" if hm is None else f", |hinge moment| <= {hm:.4g} N m")
              + " (energy-to-peak, for gusts of the 1-cos energy)")
    cons = run.designs.get("constrained")
    if cons is not None:
        for r in (getattr(cons.controller, "diagnostics", {}) or {}).get("limits", []):
            print(f"  {r.state}: worst-case peak {r.worst_peak:.4g} of limit {r.limit:.4g} "
                  f"(slack {100 * r.slack:.1f} %{', active' if r.active else ''})")
    for w in run.warnings:
        print(f"warning: {w}")
    for note in run.rom_info.get("notes", []):
        print(f"note: {note}")
    print(f"total {run.timings['total']:.1f} s; wrote {out}/: {', '.join(names)}")
    failed = c.get("failed_designs") or {}
    sims = c.get("failed_simulations") or {}
    if failed:
        print(f"casgla gla: error: design(s) failed: {', '.join(failed)} (the others' results "
              f"are written)", file=sys.stderr)
    if sims:
        print(f"casgla gla: error: simulation(s) failed: {', '.join(sims)} (the others' "
              f"results are written)", file=sys.stderr)
    return 1 if failed or sims else 0
