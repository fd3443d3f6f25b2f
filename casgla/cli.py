"""The ``casgla`` command line (see ``casgla --help``).

Each subcommand is one ``_add_<name>`` function that registers its subparser and sets
``func`` to a ``cmd_<name>(args) -> int`` function; :func:`build_parser` calls them in
:data:`SUBCOMMANDS`. Bad input (a ``ValueError``, an existing output) prints a one-line
``casgla <command>: error: ...`` and returns 2, like argparse; a failed solve or an
unwritable output returns 1; Ctrl-C (SIGINT) prints ``casgla <command>: interrupted``
and returns 130, leaving no partial output (outputs are written atomically at the end).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import math
import signal
import sys
import textwrap
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from casgla import __version__, _interrupt, cli_wing
from casgla.aircraft import Aircraft, list_models, load_aircraft, model_path
from casgla.beam import build_beam
from casgla.beam.modal import ModalResult, modal_analysis
from casgla.beam.static import NodalLoads, StaticResult, solve_static
from casgla.io import OutputExistsError, check_writable, write_json

CONVENTIONS = """\
conventions:
  units     SI: m, kg, s, N, N m. Loads are nodal forces [N] and moments [N m].
  axes      body axes, for a clamped wing also inertial: x aft (along the free stream),
            y starboard (right wing along +y), z up. Gravity (--gravity) is 9.80665 m/s^2
            along -z.
  rotations rotation vectors [rad in JSON, deg in the printed tables]: the direction is the
            axis, the length the angle of the node's rotation from the reference state.
  nodes     0-based indices into the model's node list; 'tip' is the last node of the
            first beam, 'tip:BEAM' that of beam BEAM. The clamped root node carries no load.
  models    an embedded model name (see 'casgla models') or a path to a TOML file
            (format: docs/model-format.md).
"""

DOF_ORDER = ("x", "y", "z", "psi_x", "psi_y", "psi_z")
LOAD_FIELDS = (("FX", "N"), ("FY", "N"), ("FZ", "N"), ("MX", "N m"), ("MY", "N m"),
               ("MZ", "N m"))


# --------------------------------------------------------------------------------------
# shared helpers
# --------------------------------------------------------------------------------------
def _wrap(text: str) -> str:
    """Wrap a description for the raw help formatter (which keeps the epilog's layout)."""
    return textwrap.fill(text, 88)


def _node(aircraft: Aircraft, token: str) -> int:
    """Node index of ``token``: an integer, ``tip`` or ``tip:BEAM``."""
    if token == "tip" or token.startswith("tip:"):
        beam = token[4:] or None
        if beam is not None and beam not in aircraft.beam_names:
            raise ValueError(f"--load NODE: no beam {beam!r} in {aircraft.name} (beams: "
                             f"{', '.join(aircraft.beam_names)})")
        node = aircraft.tip_node(beam)
    else:
        try:
            node = int(token.strip())
        except ValueError:
            raise ValueError(f"--load NODE: expected a node index or 'tip', got {token!r}"
                             ) from None
    if not 0 <= node < aircraft.n_nodes:
        raise ValueError(f"--load NODE: must be in 0..{aircraft.n_nodes - 1} for "
                         f"{aircraft.name}, got {node}")
    if node == aircraft.root_node:
        raise ValueError(f"--load NODE: node {node} is the clamped root node; a load there "
                         f"does nothing")
    return node


def _load_values(tokens: Sequence[str]) -> np.ndarray:
    vals = []
    for tok, (name, unit) in zip(tokens, LOAD_FIELDS, strict=True):
        tok = tok.strip()
        try:
            x = float(tok)
        except ValueError:
            raise ValueError(f"--load {name}: expected a number [{unit}], got {tok!r}") from None
        if not math.isfinite(x):
            raise ValueError(f"--load {name}: must be finite [{unit}], got {tok!r}")
        vals.append(x)
    return np.array(vals)


def parse_loads(aircraft: Aircraft, specs: Sequence[Sequence[str]], *, follower: bool
                ) -> NodalLoads:
    """Nodal loads from ``--load NODE FX FY FZ MX MY MZ`` specifications (summed per node)."""
    loads = NodalLoads.zeros(aircraft.n_nodes)
    for spec in specs:
        loads = loads.add(_node(aircraft, spec[0]), _load_values(spec[1:]), follower=follower)
    return loads


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def _header(command: str, aircraft: Aircraft, name: str) -> dict:
    return {"command": command, "casgla_version": __version__, "model": aircraft.name,
            "source": str(model_path(name).resolve()),
            "axes": "body: x aft, y starboard, z up",
            "n_nodes": aircraft.n_nodes, "n_elements": aircraft.n_elements}


# --------------------------------------------------------------------------------------
# static
# --------------------------------------------------------------------------------------
def static_record(aircraft: Aircraft, result: StaticResult, loads: NodalLoads, *,
                  gravity: bool, steps: int) -> dict:
    """JSON-ready record of a static solution (SI units, rotations in rad)."""
    disp = result.positions - aircraft.nodes
    tip = aircraft.tip_node()
    applied = [{"node": int(i), "kind": kind, "load": arr[i]}
               for kind, arr in (("dead", loads.dead), ("follower", loads.follower))
               for i in np.flatnonzero(np.any(arr != 0, axis=1))]
    return {
        "units": {"positions": "m", "displacements": "m", "rotations": "rad",
                  "load": "[FX, FY, FZ] N, [MX, MY, MZ] N m", "residual": "N or N m"},
        "gravity": gravity, "steps": steps, "loads": applied, "tip_node": tip,
        "tip": {"position": result.positions[tip], "displacement": disp[tip],
                "rotation": result.rotations[tip]},
        "positions": result.positions, "displacements": disp, "rotations": result.rotations,
        "residual": result.residual_norm, "iterations": result.iterations,
        "residual_history": result.history, "load_factors": result.load_factors,
        "warnings": [],
    }


def format_static(aircraft: Aircraft, result: StaticResult, *, all_nodes: bool) -> str:
    """Table of node displacements [m] and rotation vectors [deg]."""
    disp = result.positions - aircraft.nodes
    rot = np.degrees(result.rotations)
    nodes = range(aircraft.n_nodes) if all_nodes else [aircraft.tip_node()]
    lines = [f"{'node':>6} {'ux [m]':>11} {'uy [m]':>11} {'uz [m]':>11} "
             f"{'rx [deg]':>10} {'ry [deg]':>10} {'rz [deg]':>10}"]
    for i in nodes:
        tag = f"{i}{'*' if i == aircraft.tip_node() else ''}"
        lines.append(f"{tag:>6} " + " ".join(f"{v:11.5g}" for v in disp[i]) + " "
                     + " ".join(f"{v:10.4g}" for v in rot[i]))
    lines.append(f"(* tip node) residual {result.residual_norm:.2e}, "
                 f"{result.iterations} Newton iterations, {len(result.load_factors)} load "
                 f"steps")
    return "\n".join(lines)


def _add_static(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "static", help="nonlinear static deflection under nodal loads",
        description=_wrap("Nonlinear static equilibrium of the structure (Newton, exact Jacobian, "
        "load stepping) under nodal loads and optionally gravity. Prints the tip (or every "
        "node's) displacement and rotation."),
        epilog=CONVENTIONS + """
example:
  casgla static patil_wing --load tip 0 0 50 0 0 0 --gravity --steps 4 --json out.json
""", formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model", metavar="MODEL", help="embedded model name or TOML file")
    p.add_argument("--load", nargs=7, action="append", default=[],
                   metavar=("NODE", "FX", "FY", "FZ", "MX", "MY", "MZ"),
                   help="nodal load: forces [N] and moments [N m] in body axes on NODE "
                   "(an index, 'tip' or 'tip:BEAM'); repeatable, loads on one node add up")
    p.add_argument("--follower", action="store_true",
                   help="loads rotate with their node (given in the reference configuration); "
                   "default: dead loads fixed in body axes")
    p.add_argument("--gravity", action="store_true", help="add standard gravity along -z")
    p.add_argument("--steps", type=_positive_int, default=1,
                   help="largest load step 1/STEPS of the continuation (default 1); steps "
                   "are halved where Newton fails, a node turns by more than 0.5 rad or "
                   "the equilibrium leaves the stable branch")
    p.add_argument("--all-nodes", action="store_true", help="print every node, not only the tip")
    p.add_argument("--json", type=Path, metavar="OUT", help="write the results to this file")
    p.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    p.set_defaults(func=cmd_static)


def cmd_static(args: argparse.Namespace) -> int:
    aircraft = load_aircraft(args.model)
    loads = parse_loads(aircraft, args.load, follower=args.follower)
    if args.json is not None:
        check_writable([args.json], force=args.force)
    if not args.load and not args.gravity:
        raise ValueError("no load: give --load and/or --gravity")
    result = solve_static(build_beam(aircraft), loads, gravity=args.gravity, steps=args.steps)
    print(f"{aircraft.name}: static equilibrium, {aircraft.n_elements} elements"
          f"{', gravity' if args.gravity else ''}, {len(args.load)} nodal load(s) "
          f"({'follower' if args.follower else 'dead'})")
    print(format_static(aircraft, result, all_nodes=args.all_nodes))
    if args.json is not None:
        rec = _header("static", aircraft, args.model) | static_record(
            aircraft, result, loads, gravity=args.gravity, steps=args.steps)
        print(f"wrote {write_json(args.json, rec, force=args.force)}")
    return 0


# --------------------------------------------------------------------------------------
# modes
# --------------------------------------------------------------------------------------
def modes_record(aircraft: Aircraft, free_nodes: np.ndarray, modes: ModalResult) -> dict:
    """JSON-ready record of a modal analysis; shapes per node, root (clamped) rows zero."""
    k = modes.omega.size
    shapes = np.zeros((k, aircraft.n_nodes, 6))
    shapes[:, free_nodes, :] = modes.shapes.T.reshape(k, -1, 6)
    return {
        "units": {"omega": "rad/s", "frequency": "Hz",
                  "shapes": "m and rad per unit modal coordinate, mass-normalised "
                  "(phi^T M phi = 1)"},
        "omega": modes.omega, "frequency_hz": modes.frequency_hz, "labels": modes.labels,
        "energy_share_order": ["axial", "shear", "torsion", "bending-out", "bending-in"],
        "energy_share": modes.energy_share, "dof_order": DOF_ORDER, "shapes": shapes,
    }


def format_modes(modes: ModalResult) -> str:
    lines = [f"{'mode':>4} {'omega [rad/s]':>14} {'f [Hz]':>10}  kind"]
    for i, (w, f, lab) in enumerate(zip(modes.omega, modes.frequency_hz, modes.labels,
                                        strict=True), start=1):
        lines.append(f"{i:4d} {w:14.5f} {f:10.5f}  {lab}")
    return "\n".join(lines)


def _check_n_modes(aircraft: Aircraft, n: int) -> None:
    n_free = 6 * (aircraft.n_nodes - 1)
    if n >= n_free:
        raise ValueError(f"--n: must be in 1..{n_free - 1} for {aircraft.name} "
                         f"({n_free} free DOF), got {n}")


def _add_modes(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "modes", help="natural frequencies and mode shapes",
        description=_wrap("Natural frequencies and mass-normalised mode shapes of the structure "
        "about its undeformed state, held at the root node. Labels name the dominant "
        "strain energy: bending-out (flap), bending-in (chord), torsion, axial, shear."),
        epilog=CONVENTIONS + """\
  frequencies omega in rad/s and f = omega / (2 pi) in Hz.
  shapes    JSON 'shapes' has shape (n_modes, n_nodes, 6): per node [x, y, z] [m] and the
            rotation vector [rad] per unit modal coordinate.

example:
  casgla modes patil_wing --n 6 --json modes.json
""", formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model", metavar="MODEL", help="embedded model name or TOML file")
    p.add_argument("--n", type=_positive_int, default=10, help="number of modes (default 10)")
    p.add_argument("--json", type=Path, metavar="OUT", help="write the results to this file")
    p.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    from casgla import cli_flight  # the free-flight stage owns its options

    p.add_argument("--trim", action="store_true",
                   help="free-flying aircraft: trim in level flight (--speed, --rho or the "
                   "model's [flight] table) and list its flight and elastic modes")
    cli_flight.add_condition_arguments(p)
    p.set_defaults(func=cmd_modes)


def cmd_modes(args: argparse.Namespace) -> int:
    if args.trim:
        from casgla import cli_flight

        return cli_flight.modes_with_trim(args)
    aircraft = load_aircraft(args.model)
    _check_n_modes(aircraft, args.n)
    if args.json is not None:
        check_writable([args.json], force=args.force)
    model = build_beam(aircraft)
    modes = modal_analysis(model, n_modes=args.n)
    print(f"{aircraft.name}: {args.n} modes, {aircraft.n_elements} elements")
    print(format_modes(modes))
    if args.json is not None:
        rec = _header("modes", aircraft, args.model) | modes_record(
            aircraft, model.dofs.free_nodes, modes)
        print(f"wrote {write_json(args.json, rec, force=args.force)}")
    return 0


# --------------------------------------------------------------------------------------
# models, demo
# --------------------------------------------------------------------------------------
def _add_models(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("models", help="list the embedded models",
                       description="List the embedded models (usable by name as MODEL).")
    p.set_defaults(func=cmd_models)


def cmd_models(args: argparse.Namespace) -> int:
    for name in list_models():
        ac = load_aircraft(name)
        print(f"{name:<20} {ac.n_elements:4d} elements, {ac.boundary:<7}  {ac.description}")
    return 0


DEMO_MODEL = "patil_wing"
DEMO_TIP_LOAD = (0.0, 0.0, 50.0, 0.0, 0.0, 0.0)  # N: upward tip force, ~40 % of the weight
DEMO_STEPS = 4
DEMO_MODES = 6


def _add_demo(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo", help="a first look at the structure: static deflection and modes of the "
        "embedded Patil wing (seconds; the main job is 'casgla gla')",
        description=_wrap(f"Static deflection of the embedded {DEMO_MODEL} under gravity plus an "
        f"upward tip force of {DEMO_TIP_LOAD[2]:g} N, and its first {DEMO_MODES} modes "
        "(undeformed). Writes DIR/static.json and DIR/modes.json. The main job, the "
        "gust-load-alleviation loop, is 'casgla gla --out DIR'."),
        epilog=CONVENTIONS, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--force", action="store_true", help="overwrite results in DIR")
    p.set_defaults(func=cmd_demo)


def cmd_demo(args: argparse.Namespace) -> int:
    files = {"static": args.out / "static.json", "modes": args.out / "modes.json"}
    check_writable(files.values(), force=args.force)
    aircraft = load_aircraft(DEMO_MODEL)
    model = build_beam(aircraft)
    loads = NodalLoads.zeros(aircraft.n_nodes).add(aircraft.tip_node(), DEMO_TIP_LOAD)
    print(f"{aircraft.name}: {aircraft.description}")
    print(f"static: gravity + tip force FZ = {DEMO_TIP_LOAD[2]:g} N ({DEMO_STEPS} load steps)")
    result = solve_static(model, loads, gravity=True, steps=DEMO_STEPS)
    print(format_static(aircraft, result, all_nodes=False))
    modes = modal_analysis(model, n_modes=DEMO_MODES)
    print(f"modes (undeformed, clamped):\n{format_modes(modes)}")
    head = _header("demo", aircraft, DEMO_MODEL)
    write_json(files["static"], head | static_record(aircraft, result, loads, gravity=True,
                                                      steps=DEMO_STEPS), force=args.force)
    write_json(files["modes"], head | modes_record(aircraft, model.dofs.free_nodes, modes),
               force=args.force)
    print(f"wrote {files['static']}, {files['modes']}")
    return 0


# --------------------------------------------------------------------------------------
# entry point
# --------------------------------------------------------------------------------------
SUBCOMMANDS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (
    _add_demo, _add_models, _add_static, _add_modes,
    cli_wing.add_trim_static, cli_wing.add_flutter, cli_wing.add_gust,
)
# Stage modules that register their own subcommands through ``register(subparsers)``.
STAGE_MODULES = ("casgla.cli_gla", "casgla.cli_flight", "casgla.cli_sweep", "casgla.cli_export",
                 "casgla.cli_worst")


def _stage_registrars() -> list[Callable[[argparse._SubParsersAction], None]]:
    out = []
    for name in STAGE_MODULES:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # stage not part of this installation
                continue
            raise
        out.append(mod.register)
    return out


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="casgla", allow_abbrev=False, description=_wrap(
            "Gust load alleviation of very flexible aircraft. 'casgla COMMAND --help' "
            "explains each command."),
        epilog=CONVENTIONS + "\nmain job (the gust-load-alleviation loop, about 2 minutes):\n"
        "  casgla gla --out casgla-gla\ncommand reference: docs/cli.md",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--version", action="version", version=f"casgla {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in (*SUBCOMMANDS, *_stage_registrars()):
        add(sub)
    # no abbreviated options: 'flutter --speed 20' must not be read as '--speeds 20'
    ap.allow_abbrev = False
    for p in sub.choices.values():
        p.allow_abbrev = False
    return ap


def _numbers_as_values(argv: Sequence[str]) -> list[str]:
    """Mark negative numbers in exponent form ('-1e3', '-inf') as values: argparse takes
    them for options. A leading space is ignored by float() and int()."""
    out = []
    for tok in argv:
        try:
            float(tok)
            out.append(" " + tok if tok.startswith("-") else tok)
        except ValueError:
            out.append(tok)
    return out


class _Interrupt:
    """SIGINT handler that remembers it fired: CasADi turns a KeyboardInterrupt raised
    inside IDAS into a failed residual (``IDAS failed ... IDA_RES_FAIL``), which reaches
    the command as a RuntimeError; the flag tells it was the user."""

    def __init__(self) -> None:
        self.fired = False

    def _handler(self, signum, frame):
        self.fired = True
        _interrupt.FIRED.set()
        raise KeyboardInterrupt

    @contextlib.contextmanager
    def installed(self):
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        old = signal.signal(signal.SIGINT, self._handler)
        _interrupt.FIRED.clear()
        try:
            yield self
        finally:
            signal.signal(signal.SIGINT, old)


#: Exit code of an interrupted command (128 + SIGINT, as a shell reports it).
EXIT_INTERRUPTED = 130


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 1 failed solve or unwritable
    output, 2 bad input, 130 interrupted)."""
    argv = _numbers_as_values(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, --version, argparse usage errors
        return exc.code if isinstance(exc.code, int) else 0 if exc.code is None else 2
    prog = f"casgla {args.command}"
    stop = _Interrupt()
    try:
        with stop.installed():
            code = int(args.func(args) or 0)
    except KeyboardInterrupt:
        code = EXIT_INTERRUPTED
    except (ValueError, OutputExistsError) as exc:
        if not stop.fired:
            _error(prog, exc)
            return 2
        code = EXIT_INTERRUPTED
    except (RuntimeError, OSError) as exc:  # failed solve (Newton, IDAS), unwritable output
        if not stop.fired:
            _error(prog, exc)
            return 1
        code = EXIT_INTERRUPTED
    if stop.fired or code == EXIT_INTERRUPTED:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    return code


def _error(prog: str, exc: Exception) -> None:
    print(f"{prog}: error: {' '.join(str(exc).split())}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
