"""``casgla sweep SPEC``: a grid of GLA gust responses on Dask (docs/sweep.md).

Registered by :mod:`casgla.cli` through :func:`register`.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path

import numpy as np

_EPILOG = """\
spec file (TOML, SI units; a list is an axis, every combination is a case):
  [sweep]
  aircraft = "patil_wing"            # embedded name or TOML path (relative to SPEC)
  elements_scale = 0.5
  model = ["rom", "linear"]          # rom | linear | nonlinear
  loop = ["open", "closed"]
  gust_gradient = [5.0, 10.0, 20.0]  # 1-cos gradient H [m] (gust length 2H)
  gust_amplitude = 0.2               # peak [m/s]
  speed = 20.0                       # [m/s]; rho [kg/m^3], aoa_deg [deg], gravity
                                     # [m/s^2]: default the model's [flight] table
  Kc = [1.0, 10.0]                   # weight on the flap acceleration
  method = "riccati"                 # riccati | lmi
  n_structural = 3                   # ROM oscillatory modes
  mass = ["nominal", "store"]
  [masses.store]                     # scale / add lumped masses
  added = [{ node = "tip", mass = 0.5, offset = [0.0, 0.0, 0.0] }]
output folder DIR:
  cases/<id>.json + .npz (one per case, written as it finishes), designs/, index.json,
  table.csv. Rerunning the same command resumes: finished cases are skipped, failed
  ones retried. A failed case is retried once per run (--retries).
cluster:
  default a local cluster of single-threaded worker processes (--workers, default the
  machine's cores); --scheduler tcp://HOST:PORT uses a running 'dask scheduler' and its
  'dask worker' processes (started with --nthreads 1), which must see the same model
  files and casgla version.
exit code: 0 every case ok, 1 a case failed (recorded) or the sweep stalled, 2 bad input,
  130 interrupted (rerun to resume).
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` subcommand."""
    p = sub.add_parser("sweep", help="sweep of gust responses on Dask (resumable)",
                       description=textwrap.fill(
                           "Run a grid of gust-response cases (gust gradient and amplitude, "
                           "speed, mass case, Kc; ROM, full linear or full nonlinear model; "
                           "open or closed loop) on a Dask cluster, one result file per "
                           "case.", 88), epilog=_EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", metavar="SPEC", type=Path, help="sweep spec (TOML)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="sweep folder (resumed if it holds this sweep)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="address of a running Dask scheduler (default: a local cluster)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes (default: the machine's cores)")
    p.add_argument("--retries", type=int, default=1, metavar="N",
                   help="resubmissions of a failed case (default 1)")
    p.add_argument("--prepare", action="store_true",
                   help="build every condition's trim, ROM and designs on every worker "
                   "first (few conditions, many cases)")
    p.add_argument("--idle-timeout", type=float, metavar="S",
                   help="give up when no case finishes for S seconds (default: wait)")
    p.add_argument("--dry-run", action="store_true", help="list the cases; compute nothing")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--force", action="store_true",
                   help="delete DIR's contents and start afresh")
    p.set_defaults(func=cmd_sweep)


def _fmt(v: float | None, scale: float = 1.0, width: int = 9, fmt: str = ".4g") -> str:
    return "-".rjust(width) if v is None else format(scale * v, f"{width}{fmt}")


def format_table(rows) -> str:
    """Compact text table of sweep rows (peaks, reductions in %)."""
    lines = [f"{'id':<16} {'model':<9} {'loop':<6} {'mass':<10} {'U':>6} {'H':>7} "
             f"{'w':>7} {'Kc':>7} {'tip pk':>9} {'root M pk':>9} {'tip red':>7} "
             f"{'M red':>7}",
             f"{'':<16} {'':<9} {'':<6} {'':<10} {'[m/s]':>6} {'[m]':>7} {'[m/s]':>7} "
             f"{'[-]':>7} {'[m]':>9} {'[N m]':>9} {'[%]':>7} {'[%]':>7}"]
    for r in rows:
        if r["status"] != "ok":
            tail = f"{r['status']:>9}"
        else:
            tail = (f"{_fmt(r['tip_peak'])} {_fmt(r['root_moment_peak'])} "
                    f"{_fmt(r['tip_peak_reduction'], 100, 7, '.2f')} "
                    f"{_fmt(r['root_moment_peak_reduction'], 100, 7, '.2f')}")
        kc = "-" if r["Kc"] is None else f"{r['Kc']:.4g}"
        lines.append(f"{r['id']:<16} {r['model']:<9} {r['loop']:<6} {r['mass']:<10} "
                     f"{r['speed']:6.3g} {r['gust_gradient']:7.4g} {r['gust_amplitude']:7.3g} "
                     f"{kc:>7} {tail}")
    return "\n".join(lines)


def cmd_sweep(args: argparse.Namespace) -> int:
    from casgla.io import OutputExistsError
    from casgla.sweep import SweepSession, SweepStalledError, load_spec
    from casgla.sweep.store import SweepStore

    for nm, v, lo in (("--workers", args.workers, 1), ("--retries", args.retries, 0)):
        if v is not None and v < lo:
            raise ValueError(f"{nm}: must be an integer >= {lo}, got {v}")
    if args.scheduler is not None and args.workers is not None:
        raise ValueError("--workers: sets the local cluster's size; the workers of "
                         "--scheduler are started with 'dask worker'")
    if args.idle_timeout is not None and not (np.isfinite(args.idle_timeout)
                                              and args.idle_timeout > 0):
        raise ValueError(f"--idle-timeout [s]: must be > 0, got {args.idle_timeout}")
    cases = load_spec(args.spec).cases()
    if args.dry_run:
        for c in cases:
            print(f"{c.id}  {c.label}")
        print(f"{len(cases)} cases")
        return 0
    meta = args.out / "sweep.json"
    if meta.is_file() and not args.force:
        other = set(SweepStore(args.out).case_ids) - {c.id for c in cases}
        if other:
            raise OutputExistsError(f"{args.out} holds another sweep ({len(other)} of its "
                                    f"cases are not in {args.spec}); choose a new --out or "
                                    f"pass --force to start afresh")
    print(f"{args.spec}: {len(cases)} cases -> {args.out}")
    try:
        with SweepSession(args.out, scheduler=args.scheduler, n_workers=args.workers,
                          retries=args.retries, progress=not args.no_progress,
                          idle_timeout=args.idle_timeout, force=args.force) as s:
            if args.prepare:
                print(f"prepared the shared stages on every worker in {s.prepare(cases):.1f} s")
            res = s.run(cases)
    except KeyboardInterrupt:
        print(f"casgla sweep: interrupted; finished cases are in {args.out}; rerun the same "
              f"command to resume", file=sys.stderr)
        return 130
    except SweepStalledError as exc:
        print(f"casgla sweep: error: {exc}; finished cases are in {args.out}",
              file=sys.stderr)
        return 1
    rows = res.table()
    if len(rows) <= 60:
        print(format_table(rows))
    print(f"{len(res.computed)} computed, {len(res.skipped)} already finished, "
          f"{len(res.failed)} failed, {len(res.pending)} pending; {res.wall_time:.1f} s; "
          f"wrote {args.out / 'table.csv'}, {args.out / 'index.json'}")
    for cid in res.failed:
        r = res.results[cid]
        print(f"casgla sweep: case {cid} ({r.case.label}) failed after {r.attempt} "
              f"attempt(s): {r.error} (traceback in {args.out / 'cases' / (cid + '.json')})",
              file=sys.stderr)
    return 0 if res.complete else 1
