"""What a sweep computes: :class:`Case` (one gust response) and :class:`SweepSpec` (a grid
of cases, from the API or a TOML file).

A case's id is a stable content hash: SHA-256 of its canonical JSON (every field, floats
by their shortest round-trip repr, the model file by the SHA-256 of its bytes instead of
its path), 16 hex digits. The same physics gives the same id on any machine and in any
run, so a sweep resumes by skipping the ids it has, and an edited model file gives new
ids (its old results are never taken for the new model).

Fields that do not matter for a case are normalised to None before hashing (open loop:
no ``Kc``, ``method``; no ROM size for an open-loop full-order case; ``substeps`` only
for ``linear``, ``rtol``/``atol`` only for ``nonlinear``), so a grid never computes the
same response twice.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from casgla.aircraft import load_aircraft, model_path
from casgla.io import to_jsonable
from casgla.sweep.mass import AddedMass, MassCase

__all__ = ["CASE_FORMAT", "LOOPS", "MEASUREMENTS", "METHODS", "MODELS", "Case", "Condition",
           "DesignPoint", "SweepSpec", "load_spec", "model_digest"]

#: Version tag hashed into every case id (bump it when a runner's physics changes).
CASE_FORMAT = "casgla.sweep.case/1"
#: Case runners (see :func:`casgla.sweep.runners.run_case`).
MODELS = ("rom", "linear", "nonlinear")
#: Open loop (flap held at trim) or with the H∞ controller.
LOOPS = ("open", "closed")
#: Synthesis methods: Riccati on the regularised plant, exact LMI (docs/gla.md).
METHODS = ("riccati", "lmi")
#: Measured outputs the controller can read (the nonlinear loop computes both).
MEASUREMENTS = ("tip_z", "root_moment")


@functools.lru_cache(maxsize=64)
def _digest(path: str, mtime_ns: int, size: int) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def model_digest(aircraft: str) -> str:
    """SHA-256 (16 hex digits) of the bytes of the model file ``aircraft`` resolves to."""
    p = model_path(aircraft).resolve()
    st = p.stat()
    return _digest(str(p), st.st_mtime_ns, st.st_size)


def _real(v: Any, what: str, unit: str, *, lo: float = -math.inf, hi: float = math.inf,
          open_lo: bool = False, nonzero: bool = False, optional: bool = False
          ) -> float | None:
    if v is None and optional:
        return None
    if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating):
        raise ValueError(f"{what} [{unit}]: must be a finite number, got {v!r}")
    x = float(v)
    bad = (not math.isfinite(x) or x < lo or (open_lo and x == lo) or x > hi
           or (nonzero and x == 0.0))
    if bad:
        rng = []
        if math.isfinite(lo):
            rng.append(f"{'>' if open_lo else '>='} {lo:g}")
        if math.isfinite(hi):
            rng.append(f"<= {hi:g}")
        if nonzero:
            rng.append("!= 0")
        raise ValueError(f"{what} [{unit}]: must be finite{''.join(', ' + r for r in rng)}"
                         f", got {v!r}")
    return x


def _int(v: Any, what: str, *, lo: int, optional: bool = False) -> int | None:
    if v is None and optional:
        return None
    if isinstance(v, bool) or not isinstance(v, int | np.integer) or int(v) < lo:
        raise ValueError(f"{what} [-]: must be an integer >= {lo}, got {v!r}")
    return int(v)


def _choice(v: Any, what: str, options: tuple[str, ...]) -> str:
    if v not in options:
        raise ValueError(f"{what}: must be one of {options}, got {v!r}")
    return v


@dataclass(frozen=True)
class Condition:
    """The part of a case that fixes the trimmed, linearised model (the key of the
    workers' cache of shared stages)."""

    aircraft: str
    aircraft_digest: str
    elements_scale: float
    mass: MassCase
    speed: float
    rho: float
    aoa: float
    gravity: float


@dataclass(frozen=True)
class DesignPoint:
    """Where a closed-loop case's controller was designed, when not at the case's own
    condition: a fixed controller flown across the envelope (robustness studies).

    Attributes
    ----------
    speed, rho, aoa, gravity : float
        Flight condition of the design [m/s, kg/m^3, rad, m/s^2] (ranges as in
        :class:`Case`).
    mass : MassCase
        Mass case of the design.
    """

    speed: float
    rho: float
    aoa: float
    gravity: float
    mass: MassCase = field(default_factory=MassCase)

    def __post_init__(self) -> None:
        put = functools.partial(object.__setattr__, self)
        put("speed", _real(self.speed, "design_point.speed", "m/s", lo=0.0, open_lo=True))
        put("rho", _real(self.rho, "design_point.rho", "kg/m^3", lo=0.0, open_lo=True))
        put("aoa", _real(self.aoa, "design_point.aoa", "rad", lo=-0.5 * math.pi,
                         hi=0.5 * math.pi))
        put("gravity", _real(self.gravity, "design_point.gravity", "m/s^2", lo=0.0))
        if not isinstance(self.mass, MassCase):
            raise ValueError(f"design_point.mass: a MassCase, got {self.mass!r}")


def _mass_from_record(m: Mapping[str, Any]) -> MassCase:
    m = dict(m)
    m["added"] = tuple(AddedMass(**{**a, "offset": tuple(a["offset"]),
                                    "inertia": tuple(a["inertia"])})
                       for a in m.get("added", ()))
    return MassCase(**m)


@dataclass(frozen=True)
class Case:
    """One gust response: a 1-cos gust on a trimmed clamped wing, open or closed loop.

    Attributes
    ----------
    aircraft : str
        Embedded model name or path of a model TOML file (a path should be absolute when
        workers run elsewhere; :meth:`SweepSpec.cases` makes it so).
    model : {"rom", "linear", "nonlinear"}
        Simulation model: the reduced model (``lsim``), the full-order linear descriptor
        model (BDF2) or the full nonlinear model (IDAS).
    loop : {"open", "closed"}
        Flap held at trim, or the H∞ controller designed on the ROM in the loop.
    gust_gradient : float
        1-cos gust gradient H [m] (half the gust length), > 0.
    gust_amplitude : float
        Peak gust velocity U_ds [m/s], != 0 (positive up).
    speed, rho, aoa, gravity : float
        Flight speed [m/s] (> 0), air density [kg/m^3] (> 0), root angle of attack [rad]
        (|aoa| < pi/2), gravity [m/s^2] (>= 0).
    surface : str
        Control surface of the GLA controller (and of the open loop's held flap).
    elements_scale : float
        Mesh factor for :func:`casgla.aircraft.load_aircraft` (> 0).
    mass : MassCase
        Mass variant of the aircraft (default nominal).
    Kc : float or None
        Weight on the flap acceleration [-] (> 0; closed loop only).
    method : {"riccati", "lmi"} or None
        Synthesis method (closed loop only). ``riccati`` designs on the regularised plant
        (eps = :data:`casgla.gla.pipeline.RICCATI_EPS`), ``lmi`` solves the singular one.
    n_structural, n_gust : int or None
        ROM size: oscillatory modes, real gust modes (None: the reducer's default). Used
        by ROM cases and by every closed loop (the controller is designed on the ROM).
    measurement : {"tip_z", "root_moment"}
        Controller input.
    dt : float
        Output sample time [s], > 0.
    t_before : float
        Time before the gust front reaches the most forward strip [s], >= 0.
    t_after : float
        Time simulated after the gust has passed it [s], >= 0; the grid is
        ``0 .. t_before + 2 H / U + t_after``.
    substeps : int or None
        BDF2 steps per output interval (``linear`` only), >= 1.
    rtol, atol : float or None
        IDAS tolerances (``nonlinear`` only), > 0.
    design_point : DesignPoint or None
        Condition and mass case the controller is designed at (closed loop; None: the
        case's own). The ROM simulated is the case's; the controller comes from the ROM
        at the design point.
    aircraft_digest : str
        SHA-256 (16 hex) of the model file; computed when empty.
    """

    aircraft: str
    model: str
    loop: str
    gust_gradient: float
    gust_amplitude: float
    speed: float
    rho: float
    aoa: float
    gravity: float
    surface: str
    elements_scale: float = 1.0
    mass: MassCase = field(default_factory=MassCase)
    Kc: float | None = 1.0
    method: str | None = "riccati"
    n_structural: int | None = 5
    n_gust: int | None = None
    measurement: str = "tip_z"
    dt: float = 0.01
    t_before: float = 0.5
    t_after: float = 6.0
    substeps: int | None = 2
    rtol: float | None = 1e-5
    atol: float | None = 1e-6
    design_point: DesignPoint | None = None
    aircraft_digest: str = ""

    def __post_init__(self) -> None:
        put = functools.partial(object.__setattr__, self)
        if not isinstance(self.aircraft, str | Path) or not str(self.aircraft):
            raise ValueError(f"aircraft: a model name or TOML path, got {self.aircraft!r}")
        put("aircraft", str(self.aircraft))
        _choice(self.model, "model", MODELS)
        _choice(self.loop, "loop", LOOPS)
        put("gust_gradient", _real(self.gust_gradient, "gust_gradient H", "m", lo=0.0,
                                   open_lo=True))
        put("gust_amplitude", _real(self.gust_amplitude, "gust_amplitude", "m/s",
                                    nonzero=True))
        put("speed", _real(self.speed, "speed", "m/s", lo=0.0, open_lo=True))
        put("rho", _real(self.rho, "rho", "kg/m^3", lo=0.0, open_lo=True))
        put("aoa", _real(self.aoa, "aoa", "rad", lo=-0.5 * math.pi, hi=0.5 * math.pi))
        put("gravity", _real(self.gravity, "gravity", "m/s^2", lo=0.0))
        if not isinstance(self.surface, str) or not self.surface:
            raise ValueError(f"surface: a control surface name, got {self.surface!r}")
        put("elements_scale", _real(self.elements_scale, "elements_scale", "-", lo=0.0,
                                    open_lo=True))
        if not isinstance(self.mass, MassCase):
            raise ValueError(f"mass: a MassCase, got {self.mass!r}")
        _choice(self.measurement, "measurement", MEASUREMENTS)
        put("dt", _real(self.dt, "dt", "s", lo=0.0, open_lo=True))
        put("t_before", _real(self.t_before, "t_before", "s", lo=0.0))
        put("t_after", _real(self.t_after, "t_after", "s", lo=0.0))
        closed = self.loop == "closed"
        needs_rom = closed or self.model == "rom"
        if closed:
            put("Kc", _real(self.Kc, "Kc", "-", lo=0.0, open_lo=True))
            _choice(self.method, "method", METHODS)
            dp = self.design_point
            if dp is not None and not isinstance(dp, DesignPoint):
                raise ValueError(f"design_point: a DesignPoint or None, got {dp!r}")
            if dp is not None and (dp.speed, dp.rho, dp.aoa, dp.gravity, dp.mass) == (
                    self.speed, self.rho, self.aoa, self.gravity, self.mass):
                put("design_point", None)  # designed at its own condition
        else:
            put("Kc", None)
            put("method", None)
            put("design_point", None)
        if needs_rom:
            put("n_structural", _int(self.n_structural, "n_structural", lo=1))
            put("n_gust", _int(self.n_gust, "n_gust", lo=0, optional=True))
        else:
            put("n_structural", None)
            put("n_gust", None)
        put("substeps", _int(self.substeps, "substeps", lo=1)
            if self.model == "linear" else None)
        if self.model == "nonlinear":
            put("rtol", _real(self.rtol, "rtol", "-", lo=0.0, open_lo=True))
            put("atol", _real(self.atol, "atol", "-", lo=0.0, open_lo=True))
        else:
            put("rtol", None)
            put("atol", None)
        if self.duration / self.dt < 2:
            raise ValueError(f"dt [s]: the time grid 0..{self.duration:g} s needs >= 3 "
                             f"samples, got dt = {self.dt:g}")
        if not self.aircraft_digest:
            put("aircraft_digest", model_digest(self.aircraft))

    # ---- derived -----------------------------------------------------------------
    @property
    def duration(self) -> float:
        """Simulated time ``t_before + 2 H / U + t_after`` [s]."""
        return self.t_before + 2.0 * self.gust_gradient / self.speed + self.t_after

    @property
    def time_grid(self) -> np.ndarray:
        """Output times [s], uniform with step ``dt``."""
        n = int(math.floor(self.duration / self.dt + 1e-9)) + 1
        return self.dt * np.arange(n)

    @property
    def condition(self) -> Condition:
        """The trim/linearisation key."""
        return Condition(self.aircraft, self.aircraft_digest, self.elements_scale, self.mass,
                         self.speed, self.rho, self.aoa, self.gravity)

    @property
    def design_condition(self) -> Condition:
        """The condition the controller is designed at (closed loop)."""
        dp = self.design_point
        if dp is None:
            return self.condition
        return Condition(self.aircraft, self.aircraft_digest, self.elements_scale, dp.mass,
                         dp.speed, dp.rho, dp.aoa, dp.gravity)

    def record(self) -> dict[str, Any]:
        """JSON-ready fields (:func:`casgla.io.to_jsonable`)."""
        return to_jsonable(self, "case")

    @functools.cached_property
    def id(self) -> str:
        """Stable content hash (16 hex digits; see the module docstring)."""
        rec = self.record()
        rec.pop("aircraft")  # the file is identified by its content, not its path
        text = json.dumps({"format": CASE_FORMAT, **rec}, sort_keys=True,
                          separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def open_loop(self) -> Case:
        """The open-loop twin (same gust, condition and model)."""
        return dataclasses.replace(self, loop="open")

    @property
    def label(self) -> str:
        """Short human-readable description."""
        s = (f"{self.model} {self.loop} {Path(self.aircraft).stem}/{self.mass.name} "
             f"U={self.speed:g} H={self.gust_gradient:g} m w={self.gust_amplitude:g} m/s")
        if self.loop == "closed":
            s += f" Kc={self.Kc:g} {self.method}"
            if self.design_point is not None:
                s += (f" designed at U={self.design_point.speed:g}/"
                      f"{self.design_point.mass.name}")
        return s

    @classmethod
    def from_record(cls, rec: Mapping[str, Any]) -> Case:
        """Inverse of :meth:`record`."""
        rec = dict(rec)
        mass = _mass_from_record(rec.pop("mass"))
        dp = rec.pop("design_point", None)
        if dp is not None:
            dp = DesignPoint(**{**dp, "mass": _mass_from_record(dp["mass"])})
        return cls(mass=mass, design_point=dp, **rec)


# --------------------------------------------------------------------------------------
# grids
# --------------------------------------------------------------------------------------
_CASE_FIELDS = tuple(f.name for f in dataclasses.fields(Case) if f.name != "aircraft_digest")
_FLIGHT_KEYS = ("speed", "rho", "aoa", "gravity")


def _axis(v: Any) -> tuple:
    if isinstance(v, list | tuple):
        return tuple(v)
    return (v,)


@dataclass(frozen=True)
class SweepSpec:
    """A grid of cases: every field is a value or a sequence of values (an axis).

    :meth:`cases` forms the Cartesian product of the axes in field order (the last
    varies fastest), fills ``speed``, ``rho``, ``aoa``, ``gravity`` and ``surface`` given
    as None from the model's ``[flight]`` table, normalises each case (see
    :class:`Case`) and drops duplicates. The attributes are those of :class:`Case` (which
    see for units and ranges), each a scalar or a tuple; ``design_point`` may also be a
    mapping with some of ``speed, rho, aoa, gravity, mass`` (the rest from the model's
    ``[flight]`` table and the nominal mass).
    """

    aircraft: Any
    gust_gradient: Any
    gust_amplitude: Any
    model: Any = "rom"
    loop: Any = ("open", "closed")
    speed: Any = None
    rho: Any = None
    aoa: Any = None
    gravity: Any = None
    surface: Any = None
    elements_scale: Any = 1.0
    mass: Any = field(default_factory=MassCase)
    Kc: Any = 1.0
    method: Any = "riccati"
    n_structural: Any = 5
    n_gust: Any = None
    measurement: Any = "tip_z"
    dt: Any = 0.01
    t_before: Any = 0.5
    t_after: Any = 6.0
    substeps: Any = 2
    rtol: Any = 1e-5
    atol: Any = 1e-6
    design_point: Any = None

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            vals = _axis(getattr(self, f.name))
            if not vals:
                raise ValueError(f"{f.name}: an empty list of values")
            object.__setattr__(self, f.name, vals if len(vals) > 1 else vals[0])
        for m in _axis(self.mass):
            if not isinstance(m, MassCase):
                raise ValueError(f"mass: MassCase values, got {m!r}")
        names = [m.name for m in _axis(self.mass)]
        if len(set(names)) != len(names):
            raise ValueError(f"mass: names must be unique, got {names}")

    @property
    def axes(self) -> dict[str, tuple]:
        """The fields given as more than one value."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if isinstance(getattr(self, f.name), tuple)}

    def cases(self) -> tuple[Case, ...]:
        """The distinct cases of the grid, in grid order.

        Raises
        ------
        ValueError
            An invalid value (naming the field), a model without the flight condition or
            GLA surface that was left out, an unknown surface, a free-flying aircraft
            (sweeps run clamped wings until the unified free-flight GLA loop lands), a
            mass case that does not fit the aircraft.
        """
        names = [f.name for f in dataclasses.fields(self)]
        grids = [_axis(getattr(self, n)) for n in names]
        out: dict[str, Case] = {}
        checked: dict[tuple, Any] = {}
        for combo in itertools.product(*grids):
            kw = dict(zip(names, combo, strict=True))
            key = (kw["aircraft"], kw["elements_scale"])
            if key not in checked:
                checked[key] = _aircraft_defaults(*key)
            ac, fc, path = checked[key]
            kw["aircraft"] = path
            for k in _FLIGHT_KEYS:
                if kw[k] is None:
                    if fc is None:
                        raise ValueError(f"{k}: model {ac.name!r} has no [flight] table; "
                                         f"give {k}")
                    kw[k] = getattr(fc, k)
            if kw["surface"] is None:
                if fc is None or fc.gla_surface is None:
                    raise ValueError(f"surface: model {ac.name!r} names no GLA surface; "
                                     f"give one")
                kw["surface"] = fc.gla_surface
            if kw["surface"] not in ac.aero.surface_names:
                raise ValueError(f"surface: {kw['surface']!r} is not a control surface of "
                                 f"{ac.name} (surfaces: {ac.aero.surface_names})")
            dp = kw["design_point"]
            if isinstance(dp, Mapping):
                bad = sorted(set(dp) - {"speed", "rho", "aoa", "gravity", "mass"})
                if bad:
                    raise ValueError(f"design_point: unknown key(s) {bad}; known: speed, "
                                     f"rho, aoa, gravity, mass")
                vals = {}
                for k in _FLIGHT_KEYS:
                    vals[k] = dp.get(k)
                    if vals[k] is None:
                        if fc is None:
                            raise ValueError(f"design_point.{k}: model {ac.name!r} has no "
                                             f"[flight] table; give it")
                        vals[k] = getattr(fc, k)
                kw["design_point"] = DesignPoint(mass=dp.get("mass", MassCase()), **vals)
            if kw["design_point"] is not None:
                kw["design_point"].mass.apply(ac)
            mkey = (key, kw["mass"])
            if mkey not in checked:
                kw["mass"].apply(ac)  # validates the added nodes
                checked[mkey] = True
            c = Case(**kw)
            out.setdefault(c.id, c)
        return tuple(out.values())

    @classmethod
    def from_toml(cls, path: str | Path) -> SweepSpec:
        """Read a spec file (format: docs/sweep.md).

        The ``[sweep]`` table holds the fields (``aoa_deg`` [deg] instead of ``aoa``
        [rad]; ``mass`` names mass cases: ``"nominal"`` or tables ``[masses.NAME]``). A
        relative ``aircraft`` path is taken relative to the spec file. Unknown keys are
        errors.
        """
        path = Path(path)
        try:
            with open(path, "rb") as fh:
                data = tomllib.load(fh)
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"{path}: not valid TOML: {exc}") from exc
        extra = sorted(set(data) - {"sweep", "masses"})
        if extra or "sweep" not in data:
            raise ValueError(f"{path}: needs a [sweep] table (and optional [masses.NAME] "
                             f"tables); unknown top-level key(s) {extra}")
        sw = dict(data["sweep"])
        known = set(_CASE_FIELDS) - {"aoa", "design_point"} | {"aoa_deg", "design"}
        bad = sorted(set(sw) - known)
        if bad:
            raise ValueError(f"{path}: [sweep]: unknown key(s) {bad}; known: {sorted(known)}")
        if "aoa_deg" in sw:
            deg = sw.pop("aoa_deg")
            vals = _axis(deg)
            for v in vals:
                _real(v, "aoa_deg", "deg", lo=-90.0, hi=90.0)
            rad = tuple(math.radians(v) for v in vals)
            sw["aoa"] = rad if isinstance(deg, list) else rad[0]
        masses = {"nominal": MassCase()}
        for name, tab in data.get("masses", {}).items():
            if name == "nominal":
                raise ValueError(f"{path}: [masses.nominal]: 'nominal' is the unchanged "
                                 f"aircraft; choose another name")
            masses[name] = MassCase.from_dict(name, tab)
        if "mass" in sw:
            sel = []
            for nm in _axis(sw["mass"]):
                if nm not in masses:
                    raise ValueError(f"{path}: mass: unknown mass case {nm!r}; defined: "
                                     f"{sorted(masses)}")
                sel.append(masses[nm])
            sw["mass"] = tuple(sel)
        if "design" in sw:
            designs = []
            for d in _axis(sw.pop("design")):
                if not isinstance(d, dict):
                    raise ValueError(f"{path}: design: a table {{speed, rho, aoa_deg, "
                                     f"gravity, mass}} (or a list of them), got {d!r}")
                d = dict(d)
                bad = sorted(set(d) - {"speed", "rho", "aoa_deg", "gravity", "mass"})
                if bad:
                    raise ValueError(f"{path}: design: unknown key(s) {bad}; known: speed, "
                                     f"rho, aoa_deg, gravity, mass")
                if "aoa_deg" in d:
                    d["aoa"] = math.radians(_real(d.pop("aoa_deg"), "design.aoa_deg", "deg",
                                                  lo=-90.0, hi=90.0))
                if "mass" in d:
                    if d["mass"] not in masses:
                        raise ValueError(f"{path}: design.mass: unknown mass case "
                                         f"{d['mass']!r}; defined: {sorted(masses)}")
                    d["mass"] = masses[d["mass"]]
                designs.append(d)
            sw["design_point"] = tuple(designs) if len(designs) > 1 else designs[0]
        if "aircraft" in sw:
            def resolve(a: Any) -> Any:
                if isinstance(a, str) and (path.parent / a).is_file():
                    return str((path.parent / a).resolve())
                return a
            sw["aircraft"] = (tuple(resolve(a) for a in sw["aircraft"])
                              if isinstance(sw["aircraft"], list) else resolve(sw["aircraft"]))
        missing = [k for k in ("aircraft", "gust_gradient", "gust_amplitude") if k not in sw]
        if missing:
            raise ValueError(f"{path}: [sweep]: missing required key(s) {missing}")
        try:
            return cls(**sw)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None


def _aircraft_defaults(aircraft: Any, elements_scale: Any):
    if not isinstance(aircraft, str | Path):
        raise ValueError(f"aircraft: a model name or TOML path, got {aircraft!r}")
    scale = _real(elements_scale, "elements_scale", "-", lo=0.0, open_lo=True)
    ac = load_aircraft(aircraft, elements_scale=scale)
    if ac.boundary != "clamped":
        raise ValueError(f"aircraft: {ac.name!r} is a free-flying aircraft; sweeps run "
                         f"clamped wings until the free-flight GLA loop is in casgla")
    if ac.aero is None or not ac.aero.surface_names:
        raise ValueError(f"aircraft: {ac.name!r} has no control surface to alleviate with")
    p = Path(aircraft)
    path = str(p.resolve()) if p.is_file() else str(aircraft)
    return ac, ac.flight, path


def load_spec(path: str | Path) -> SweepSpec:
    """:meth:`SweepSpec.from_toml`."""
    return SweepSpec.from_toml(path)
