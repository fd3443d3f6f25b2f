"""Typed, validated aircraft definitions, loaded from TOML.

An :class:`Aircraft` is pure data in SI units and radians: a finite-element mesh of one or
more beams (nodes shared where beams meet are rigid joints), section properties per
element, lumped masses, the boundary condition (a clamped node, or the body reference node
of a free-flying aircraft) and, optionally, aerodynamic strips and control surfaces, thrust
inputs and a nominal flight condition. The TOML format is documented in
``docs/model-format.md`` and the axes and signs in ``docs/conventions.md``.

Axes (body frame, also the inertial frame of a clamped wing): x aft along the free stream,
y starboard, z up. Each element carries a section frame ``frames[e] = [e1 e2 e3]`` (columns,
body axes): e1 along the element, e3 normal to e1 and to the chord (the free stream
projected normal to e1) on the side of the beam's ``up`` vector (``section_axes = "up"``:
``up`` projected normal to e1), e2 = e3 x e1, then rotated about the beam by the pretwist.
Section quantities are written in that frame; stiffness rows are ordered ``[gamma1
(axial), gamma2, gamma3 (shear), kappa1 (torsion), kappa2 (bending about e2:
out-of-plane/flap for a wing), kappa3 (bending about e3: in-plane/chord)]``.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "Aircraft",
    "AeroStrips",
    "FlightCondition",
    "LumpedMass",
    "MassProperties",
    "Thrust",
    "ModelNotFoundError",
    "load_aircraft",
    "parse_aircraft",
    "model_path",
    "list_models",
]

_JOIN_TOL = 1e-6  # m: nodes closer than this are one node (rigid joint between beams)
_PARALLEL_TOL = 1e-6  # sine of the angle below which two directions count as parallel
# Relative asymmetry of a 6x6 stiffness accepted as rounding of the input data; the matrix
# is then symmetrised so that the strain energy is exactly quadratic.
_SYM_RTOL = 1e-10
_ORTHO_TOL = 1e-9  # orthonormality of a section frame built directly (not by the loader)
_UNIT_TOL = 1e-9  # |norm - 1| accepted for a unit direction built directly (not by the loader)
STANDARD_GRAVITY = 9.80665  # m/s^2


class ModelNotFoundError(FileNotFoundError, ValueError):
    """Neither a model file nor an embedded model name (also a ``ValueError``: bad input)."""


# --------------------------------------------------------------------------------------
# result types
# --------------------------------------------------------------------------------------
def _frozen(value: Any, dtype: type, shape: tuple[int, ...], what: str,
            *, finite: bool = True) -> np.ndarray:
    """A read-only copy of ``value`` with the given dtype and shape (results are immutable)."""
    arr = np.array(value, dtype=dtype)
    if arr.shape != shape:
        raise ValueError(f"{what}: expected shape {shape}, got {arr.shape}")
    if finite and dtype is float and not np.all(np.isfinite(arr)):
        raise ValueError(f"{what}: must be finite")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True)
class LumpedMass:
    """A rigid point mass attached to a node.

    Attributes
    ----------
    node : int
        Index of the node it is attached to.
    mass : float
        Mass [kg].
    offset : ndarray, shape (3,)
        Position of its centre of mass relative to the node, body axes [m].
    inertia : ndarray, shape (3, 3)
        Inertia tensor about its own centre of mass, body axes [kg m^2].
    name : str
        Label.
    """

    node: int
    mass: float
    offset: np.ndarray
    inertia: np.ndarray
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "offset", _frozen(self.offset, float, (3,), "LumpedMass.offset"))
        object.__setattr__(
            self, "inertia", _frozen(self.inertia, float, (3, 3), "LumpedMass.inertia")
        )
        if not (math.isfinite(self.mass) and self.mass > 0):
            raise ValueError(f"LumpedMass.mass: must be > 0 [kg], got {self.mass!r}")


@dataclass(frozen=True)
class AeroStrips:
    """Aerodynamic strips, one per lifting element (arrays of shape ``(n_strips,)``).

    Attributes
    ----------
    element : ndarray of int
        Element index of each strip.
    chord : ndarray
        Chord c = 2b, measured in the section plane (normal to the beam) [m]: a
        streamwise chord (the format's default) times the cosine of the sweep.
    a : ndarray
        Position of the reference line (elastic axis) in semichords aft of mid-chord [-],
        in [-1, 1].
    cl_alpha, cm0, cd0 : ndarray
        Lift-curve slope [1/rad], zero-lift moment and profile drag coefficients [-].
    aft : ndarray, shape (n_strips, 3)
        Unit chordwise direction towards the trailing edge, in the section frame (it turns
        with the section, pretwist included).
    surface : ndarray of int
        Control surface index of each strip (-1: none).
    hinge : ndarray
        Flap hinge position c_h in semichords aft of mid-chord [-] (nan where no flap).
    surface_names : tuple of str
        Names of the control surfaces, indexed by ``surface``.
    """

    element: np.ndarray
    chord: np.ndarray
    a: np.ndarray
    cl_alpha: np.ndarray
    cm0: np.ndarray
    cd0: np.ndarray
    aft: np.ndarray
    surface: np.ndarray
    hinge: np.ndarray
    surface_names: tuple[str, ...]

    def __post_init__(self) -> None:
        n = int(np.size(self.element))
        for key, dtype, shape in (
            ("element", int, (n,)), ("chord", float, (n,)), ("a", float, (n,)),
            ("cl_alpha", float, (n,)), ("cm0", float, (n,)), ("cd0", float, (n,)),
            ("aft", float, (n, 3)), ("surface", int, (n,)),
        ):
            object.__setattr__(self, key, _frozen(getattr(self, key), dtype, shape,
                                                  f"AeroStrips.{key}"))
        # nan marks strips without a flap
        object.__setattr__(self, "hinge", _frozen(self.hinge, float, (n,), "AeroStrips.hinge",
                                                  finite=False))
        object.__setattr__(self, "surface_names", tuple(self.surface_names))
        if np.any(self.surface >= len(self.surface_names)) or np.any(self.surface < -1):
            raise ValueError("AeroStrips.surface: must be -1 or index surface_names")
        if not np.all(np.isfinite(self.hinge[self.surface >= 0])):
            raise ValueError("AeroStrips.hinge: must be finite on every flapped strip")

    @property
    def n(self) -> int:
        """Number of strips."""
        return int(self.element.size)

    @property
    def normal(self) -> np.ndarray:
        """Unit chord normal in the section frame, shape (n_strips, 3).

        Perpendicular to e1 and ``aft``, on the side of e3 (the beam's ``up``): the
        direction of positive lift at zero angle of attack. ``normal x aft`` is the
        nose-up rotation axis (+e1 on a right wing, -e1 on a left wing).
        """
        a2, a3 = self.aft[:, 1], self.aft[:, 2]
        s = np.where(a2 > 0, -1.0, 1.0)
        return np.column_stack([np.zeros_like(a2), s * a3, -s * a2])


@dataclass(frozen=True)
class Thrust:
    """A thrust line: a follower force on one node, magnitude set by the thrust input.

    Attributes
    ----------
    name : str
        Name of the thrust input (non-empty).
    node : int
        Index of the node it acts on.
    direction : ndarray, shape (3,)
        Unit direction of the force in body axes of the undeformed (reference)
        configuration. It is a follower force: it turns with the rotation of ``node``.
        ``[-1, 0, 0]`` pushes forward (the aircraft flies towards -x).
    """

    name: str
    node: int
    direction: np.ndarray

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"Thrust.name: must be a non-empty string, got {self.name!r}")
        d = _frozen(self.direction, float, (3,), "Thrust.direction")
        if abs(np.linalg.norm(d) - 1.0) > _UNIT_TOL:
            raise ValueError(f"Thrust.direction: must be a unit vector [-], got norm "
                             f"{np.linalg.norm(d):.6g}")
        object.__setattr__(self, "direction", d)


@dataclass(frozen=True)
class FlightCondition:
    """The nominal flight condition of a model (``[flight]`` table).

    Attributes
    ----------
    speed : float
        Flight speed U [m/s], > 0.
    rho : float
        Air density [kg/m^3], > 0.
    aoa : float
        Nominal angle of attack [rad], |aoa| < pi/2: the initial guess of a free-flight
        trim, or the root angle of attack of a clamped wing. Default 0.
    gravity : float
        Magnitude of the gravitational acceleration [m/s^2], >= 0.
    trim_surface : str or None
        Control surface (``AeroStrips.surface_names``) used for pitch trim.
    gla_surface : str or None
        Control surface used for gust load alleviation.
    """

    speed: float
    rho: float
    aoa: float = 0.0
    gravity: float = STANDARD_GRAVITY
    trim_surface: str | None = None
    gla_surface: str | None = None

    def __post_init__(self) -> None:
        for key, unit, rng, ok in (
            ("speed", "m/s", "> 0", lambda x: x > 0),
            ("rho", "kg/m^3", "> 0", lambda x: x > 0),
            ("aoa", "rad", "in (-pi/2, pi/2)", lambda x: abs(x) < 0.5 * math.pi),
            ("gravity", "m/s^2", ">= 0", lambda x: x >= 0),
        ):
            v = getattr(self, key)
            if (isinstance(v, bool) or not isinstance(v, int | float)
                    or not math.isfinite(v) or not ok(v)):
                raise ValueError(f"FlightCondition.{key}: must be {rng} [{unit}], got {v!r}")
            object.__setattr__(self, key, float(v))
        for key in ("trim_surface", "gla_surface"):
            v = getattr(self, key)
            if v is not None and (not isinstance(v, str) or not v.strip()):
                raise ValueError(f"FlightCondition.{key}: must be None or a non-empty control "
                                 f"surface name [-], got {v!r}")

    @property
    def dynamic_pressure(self) -> float:
        """q = rho U^2 / 2 [Pa]."""
        return 0.5 * self.rho * self.speed ** 2


@dataclass(frozen=True)
class MassProperties:
    """Rigid-body mass properties of the undeformed aircraft (body axes).

    Attributes
    ----------
    mass : float
        Total mass [kg].
    cg : ndarray, shape (3,)
        Centre of mass relative to the reference node [m].
    inertia : ndarray, shape (3, 3)
        Inertia tensor about the reference node [kg m^2].
    inertia_cg : ndarray, shape (3, 3)
        Inertia tensor about the centre of mass [kg m^2].
    """

    mass: float
    cg: np.ndarray
    inertia: np.ndarray
    inertia_cg: np.ndarray

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass) and self.mass > 0):
            raise ValueError(f"MassProperties.mass: must be > 0 [kg], got {self.mass!r}")
        object.__setattr__(self, "cg", _frozen(self.cg, float, (3,), "MassProperties.cg"))
        for key in ("inertia", "inertia_cg"):
            object.__setattr__(self, key, _frozen(getattr(self, key), float, (3, 3),
                                                  f"MassProperties.{key}"))


def _point_inertia(m: float | np.ndarray, r: np.ndarray) -> np.ndarray:
    """Inertia tensor m (|r|^2 I - r r^T) of point masses about the origin [kg m^2]."""
    r = np.atleast_2d(r)
    m = np.broadcast_to(np.asarray(m, float), r.shape[:1])
    rr = np.einsum("n,ni,nj->ij", m, r, r)
    return np.trace(rr) * np.eye(3) - rr


@dataclass(frozen=True)
class Aircraft:
    """A validated structural (and aerodynamic) definition in SI units.

    All arrays are read-only; derive a variant with :func:`dataclasses.replace`.

    Attributes
    ----------
    name, description : str
    nodes : ndarray, shape (n_nodes, 3)
        Reference-line node positions, body axes [m].
    elements : ndarray of int, shape (n_elements, 2)
        Node indices of each two-node element.
    frames : ndarray, shape (n_elements, 3, 3)
        Section frame of each element (columns e1, e2, e3 in body axes; orthonormal and
        right-handed).
    stiffness : ndarray, shape (n_elements, 6, 6)
        Section stiffness [N, N m, N m^2], strain order documented in the module.
    mass : ndarray, shape (n_elements,)
        Mass per unit length [kg/m].
    cg : ndarray, shape (n_elements, 3)
        Centre-of-mass offset from the reference line, section frame [m].
    inertia : ndarray, shape (n_elements, 3, 3)
        Mass moment of inertia per unit length about the centre of mass, section frame
        [kg m].
    beam_of_element : ndarray of int, shape (n_elements,)
        Index into ``beam_names`` of each element.
    beam_names : tuple of str
    lumped : tuple of LumpedMass
    boundary : {"clamped", "free"}
    root_node : int
        The clamped node, or the body reference node of a free aircraft (origin of the
        body frame, clamped to it).
    aero : AeroStrips or None
    thrust : tuple of Thrust
        Thrust inputs, each a follower force on one node.
    flight : FlightCondition or None
        Nominal flight condition; its surfaces name entries of ``aero.surface_names``.
    damping : ndarray, shape (n_elements, 2), optional
        Strain-rate (Kelvin-Voigt) damping times ``[beta_f, beta_m]`` of the force and
        moment strains [s] (:mod:`casgla.beam.element`); zero (undamped) by default.
    """

    name: str
    description: str
    nodes: np.ndarray
    elements: np.ndarray
    frames: np.ndarray
    stiffness: np.ndarray
    mass: np.ndarray
    cg: np.ndarray
    inertia: np.ndarray
    beam_of_element: np.ndarray
    beam_names: tuple[str, ...]
    lumped: tuple[LumpedMass, ...] = field(default_factory=tuple)
    boundary: str = "clamped"
    root_node: int = 0
    aero: AeroStrips | None = None
    thrust: tuple[Thrust, ...] = field(default_factory=tuple)
    flight: FlightCondition | None = None
    damping: np.ndarray | None = None

    def __post_init__(self) -> None:
        # Structural consistency only; physical ranges are checked by the loader, which
        # can name the TOML field.
        nn = int(np.shape(self.nodes)[0])
        ne = int(np.shape(self.elements)[0])
        put = object.__setattr__
        for key, dtype, shape in (
            ("nodes", float, (nn, 3)), ("elements", int, (ne, 2)), ("frames", float, (ne, 3, 3)),
            ("stiffness", float, (ne, 6, 6)), ("mass", float, (ne,)), ("cg", float, (ne, 3)),
            ("inertia", float, (ne, 3, 3)), ("beam_of_element", int, (ne,)),
        ):
            put(self, key, _frozen(getattr(self, key), dtype, shape, f"Aircraft.{key}"))
        if self.damping is None:
            put(self, "damping", np.zeros((ne, 2)))
        put(self, "damping", _frozen(self.damping, float, (ne, 2), "Aircraft.damping"))
        if not np.all(np.isfinite(self.damping)) or np.any(self.damping < 0):
            raise ValueError("Aircraft.damping: strain-rate damping times [s] must be finite "
                             "and >= 0")
        put(self, "beam_names", tuple(self.beam_names))
        put(self, "lumped", tuple(self.lumped))
        if ne == 0 or np.any(self.elements < 0) or np.any(self.elements >= nn):
            raise ValueError(f"Aircraft.elements: need >= 1 element with node indices in "
                             f"[0, {nn - 1}]")
        if np.any(self.beam_of_element < 0) or np.any(
                self.beam_of_element >= len(self.beam_names)):
            raise ValueError("Aircraft.beam_of_element: must index beam_names")
        gram = np.einsum("eji,ejk->eik", self.frames, self.frames)
        if (np.abs(gram - np.eye(3)).max() > _ORTHO_TOL
                or np.any(np.linalg.det(self.frames) < 0)):
            raise ValueError("Aircraft.frames: every frame must be orthonormal and right-handed")
        if self.boundary not in ("clamped", "free"):
            raise ValueError(f"Aircraft.boundary: must be 'clamped' or 'free', "
                             f"got {self.boundary!r}")
        if not 0 <= self.root_node < nn:
            raise ValueError(f"Aircraft.root_node: must be in [0, {nn - 1}], "
                             f"got {self.root_node}")
        if any(not 0 <= m.node < nn for m in self.lumped):
            raise ValueError(f"Aircraft.lumped: node indices must be in [0, {nn - 1}]")
        if self.aero is not None and (np.any(self.aero.element < 0)
                                      or np.any(self.aero.element >= ne)):
            raise ValueError(f"Aircraft.aero.element: must be in [0, {ne - 1}]")
        put(self, "thrust", tuple(self.thrust))
        if any(not 0 <= t.node < nn for t in self.thrust):
            raise ValueError(f"Aircraft.thrust: node indices must be in [0, {nn - 1}]")
        names = [t.name for t in self.thrust]
        if len(set(names)) != len(names):
            raise ValueError(f"Aircraft.thrust: names must be unique, got {names}")
        if self.flight is not None:
            known = self.aero.surface_names if self.aero is not None else ()
            for key in ("trim_surface", "gla_surface"):
                sname = getattr(self.flight, key)
                if sname is not None and sname not in known:
                    raise ValueError(f"Aircraft.flight.{key}: {sname!r} is not a control "
                                     f"surface of the model; surfaces are {known}")

    @property
    def n_nodes(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def n_elements(self) -> int:
        return int(self.elements.shape[0])

    @property
    def lengths(self) -> np.ndarray:
        """Element lengths [m], shape (n_elements,)."""
        d = self.nodes[self.elements[:, 1]] - self.nodes[self.elements[:, 0]]
        return np.linalg.norm(d, axis=1)

    def beam_elements(self, name: str) -> np.ndarray:
        """Indices of the elements of beam ``name`` (in reference-line order)."""
        if name not in self.beam_names:
            raise ValueError(f"beam {name!r} not in model; beams are {self.beam_names}")
        return np.flatnonzero(self.beam_of_element == self.beam_names.index(name))

    def beam_nodes(self, name: str) -> np.ndarray:
        """Node indices of beam ``name`` from its first to its last node."""
        el = self.elements[self.beam_elements(name)]
        return np.concatenate([el[:1, 0], el[:, 1]])

    def tip_node(self, beam: str | None = None) -> int:
        """Free end of ``beam`` (default: the first beam).

        The end node of the beam farther from the reference node ``root_node`` (on equal
        distance, its last node): the wing tip whichever way a wing's line is given.
        """
        nodes = self.beam_nodes(beam or self.beam_names[0])
        ref = self.nodes[self.root_node]
        d0, d1 = (np.linalg.norm(self.nodes[n] - ref) for n in (nodes[0], nodes[-1]))
        return int(nodes[0] if d0 > d1 + _JOIN_TOL else nodes[-1])

    def surface_index(self, name: str) -> int:
        """Index of control surface ``name`` in ``aero.surface_names`` (one input).

        Surfaces with the same name on several beams (both wings' flaps) share the index.
        """
        known = self.aero.surface_names if self.aero is not None else ()
        if name not in known:
            raise ValueError(f"control surface {name!r} not in model; surfaces are {known}")
        return known.index(name)

    def surface_strips(self, name: str) -> np.ndarray:
        """Indices of the strips (``aero`` rows) deflected by control surface ``name``."""
        return np.flatnonzero(self.aero.surface == self.surface_index(name))

    def thrust_index(self, name: str) -> int:
        """Index of thrust input ``name`` in ``thrust``."""
        names = tuple(t.name for t in self.thrust)
        if name not in names:
            raise ValueError(f"thrust {name!r} not in model; thrust inputs are {names}")
        return names.index(name)

    def mass_properties(self) -> MassProperties:
        """Mass, centre of mass and inertia of the undeformed aircraft, body axes.

        Exact for the element model: each element is a straight line of uniform mass per
        length with its centre-of-mass line offset by ``frames[e] @ cg[e]`` and section
        inertia ``frames[e] @ inertia[e] @ frames[e].T`` per length (the two-point Gauss
        rule of the beam's kinetic energy integrates this exactly); lumped masses add their
        point mass at ``node + offset`` and their own inertia. Inertias are about the
        reference node ``root_node``.
        """
        ref = self.nodes[self.root_node]
        x1, x2 = self.nodes[self.elements[:, 0]], self.nodes[self.elements[:, 1]]
        d = x2 - x1
        me = self.mass * self.lengths
        c = 0.5 * (x1 + x2) + np.einsum("eij,ej->ei", self.frames, self.cg) - ref
        # a uniform segment r(s) = c + (s - 1/2) d has int r r^T ds = c c^T + d d^T / 12
        rr = np.einsum("e,ei,ej->ij", me, c, c) + np.einsum("e,ei,ej->ij", me / 12.0, d, d)
        inertia = np.trace(rr) * np.eye(3) - rr
        inertia += np.einsum("e,eij,ejk,elk->il", self.lengths, self.frames, self.inertia,
                             self.frames)
        mass, first = float(me.sum()), me @ c
        for lm in self.lumped:
            r = self.nodes[lm.node] + lm.offset - ref
            mass += lm.mass
            first = first + lm.mass * r
            inertia = inertia + lm.inertia + _point_inertia(lm.mass, r)
        cg = first / mass
        inertia = 0.5 * (inertia + inertia.T)
        return MassProperties(mass, cg, inertia, inertia - _point_inertia(mass, cg))

    def strip_geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """Span and mid-point of every strip in the undeformed aircraft.

        Returns
        -------
        span : ndarray, shape (n_strips,)
            Strip width: the length of its element [m] (the chord is normal to the beam).
        midpoint : ndarray, shape (n_strips, 3)
            Mid-point of its element on the reference line, body axes [m].
        """
        if self.aero is None:
            raise ValueError("strip_geometry: the model has no aerodynamic strips ([beams.aero])")
        el = self.elements[self.aero.element]
        return self.lengths[self.aero.element], 0.5 * (self.nodes[el[:, 0]]
                                                         + self.nodes[el[:, 1]])

    def reference_area(self, beams: tuple[str, ...] | None = None) -> tuple[float, float]:
        """Lifting area and mean aerodynamic chord of the strips of ``beams``.

        Parameters
        ----------
        beams : tuple of str, optional
            Beams to include (default: every beam with strips).

        Returns
        -------
        area : float
            Sum of chord x strip width [m^2].
        mac : float
            Mean aerodynamic chord, sum(c^2 ds) / sum(c ds) [m].
        """
        span, _ = self.strip_geometry()
        sel = np.ones(self.aero.n, dtype=bool)
        if beams is not None:
            ids = [self.beam_names.index(b) for b in beams if b in self.beam_names]
            if len(ids) != len(beams):
                raise ValueError(f"reference_area: beams {beams} not all in model; beams are "
                                 f"{self.beam_names}")
            sel = np.isin(self.beam_of_element[self.aero.element], ids)
        if not np.any(sel):
            raise ValueError(f"reference_area: beams {beams} carry no strips")
        c, ds = self.aero.chord[sel], span[sel]
        return float(c @ ds), float((c * c) @ ds / (c @ ds))

    def total_mass(self) -> float:
        """Total structural plus lumped mass [kg]."""
        return float(self.mass @ self.lengths + sum(m.mass for m in self.lumped))


# --------------------------------------------------------------------------------------
# model files
# --------------------------------------------------------------------------------------
def _models_dir() -> Path:
    """Folder of the embedded models (inside the wheel, or the repository's models/)."""
    try:
        packaged = Path(str(resources.files("casgla") / "_models"))
        # an editable install may leave an empty placeholder: only a folder with models counts
        if packaged.is_dir() and any(packaged.glob("*.toml")):
            return packaged
    except (ModuleNotFoundError, FileNotFoundError):
        pass
    return Path(__file__).resolve().parent.parent / "models"


def list_models() -> list[str]:
    """Names of the embedded models (``models/*.toml``), sorted."""
    return sorted(p.stem for p in _models_dir().glob("*.toml"))


def model_path(name_or_path: str | Path) -> Path:
    """Resolve a model file path, or the bare name of an embedded model.

    An existing file always wins. Otherwise a bare name (``"patil_wing"`` or
    ``"patil_wing.toml"``, no folder) resolves to the embedded model; a path with folders
    never falls back to an embedded model.

    Raises
    ------
    ModelNotFoundError
        (a ``FileNotFoundError`` and a ``ValueError``) naming the embedded models.
    """
    p = Path(name_or_path)
    if p.is_file():
        return p
    bare = p.parent == Path(".") and p.suffix in ("", ".toml")
    cand = _models_dir() / f"{p.stem}.toml"
    if bare and cand.is_file():
        return cand
    raise ModelNotFoundError(
        f"model {str(name_or_path)!r} is neither a file nor an embedded model "
        f"(embedded: {', '.join(list_models()) or 'none'})"
    )


def load_aircraft(name_or_path: str | Path, *, elements_scale: float = 1.0) -> Aircraft:
    """Load and validate an aircraft from a TOML file or an embedded model name.

    Parameters
    ----------
    name_or_path : str or Path
        A path to a ``.toml`` file, or the name of an embedded model (see
        :func:`list_models`).
    elements_scale : float, optional
        Multiplies the element count of every generated segment (mesh studies), > 0;
        explicit node lists are not refined.

    Returns
    -------
    Aircraft

    Raises
    ------
    ModelNotFoundError
        If the file does not exist and is no embedded model.
    ValueError
        Naming the field, its unit and its valid range, on any invalid input (invalid TOML
        included).
    """
    path = model_path(name_or_path)
    with open(path, "rb") as fh:
        try:
            data = tomllib.load(fh)
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"{path}: not valid TOML: {exc}") from exc
    return parse_aircraft(data, source=str(path), elements_scale=elements_scale)


# --------------------------------------------------------------------------------------
# field specifications: unit and valid range of every key (mirrored in model-format.md)
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Field:
    unit: str
    rng: str
    ok: Callable[[np.ndarray], np.ndarray] = np.isfinite


def _pos(a: np.ndarray) -> np.ndarray:
    return a > 0


def _nonneg(a: np.ndarray) -> np.ndarray:
    return a >= 0


_S = _Field("-", "a non-empty string")
_TOP = {
    "name": _S,
    "description": _Field("-", "a string"),
    "notes": _Field("-", "any value (ignored)"),
    "beams": _Field("-", "a non-empty array of tables [[beams]]"),
    "boundary": _Field("-", "a table {type, node}"),
    "lumped_masses": _Field("-", "an array of tables [[lumped_masses]]"),
    "thrust": _Field("-", "an array of tables [[thrust]]"),
    "flight": _Field("-", "a table [flight]"),
}
_STIFF_KEYS = {"EA": "N", "GA2": "N", "GA3": "N", "GJ": "N m^2", "EI2": "N m^2", "EI3": "N m^2"}
_BEAM = {
    "name": _S,
    "nodes": _Field("m", "a list of >= 2 finite [x, y, z] points"),
    "segments": _Field("-", "a non-empty list of line/arc tables"),
    "up": _Field("-", "a non-zero [x, y, z] vector (or one per element) not parallel to the "
                      "beam"),
    "twist_deg": _Field("deg", "in [-180, 180]", lambda a: np.abs(a) <= 180),
    **{k: _Field(u, "> 0", _pos) for k, u in _STIFF_KEYS.items()},
    "stiffness": _Field("N, N m, N m^2", "a finite symmetric positive-definite 6x6 matrix "
                                         "(or one per element)"),
    "mass": _Field("kg/m", "> 0", _pos),
    "cg_aft": _Field("m", "finite"),
    "cg_up": _Field("m", "finite"),
    "I1": _Field("kg m", "> 0", _pos),
    "I2": _Field("kg m", "> 0", _pos),
    "I3": _Field("kg m", "> 0", _pos),
    "damping_force": _Field("s", ">= 0", _nonneg),
    "damping_moment": _Field("s", ">= 0", _nonneg),
    "section_axes": _Field("-", "'chord' (default: e2 along the chord, e3 normal to it on "
                                "the side of 'up') or 'up' (e3 = 'up' made normal to the "
                                "beam)"),
    "aero": _Field("-", "a table [beams.aero]"),
}
_AERO = {
    "chord": _Field("m", "> 0", _pos),
    "chord_direction": _Field("-", "'streamwise' (default: the chord along the free stream, "
                                   "x) or 'normal' (the chord in the section plane, normal "
                                   "to the beam)"),
    "elastic_axis": _Field("semichords aft of mid-chord", "in [-1, 1]",
                           lambda a: np.abs(a) <= 1),
    "cl_alpha": _Field("1/rad", "> 0", _pos),
    "cm0": _Field("-", "finite"),
    "cd0": _Field("-", ">= 0", _nonneg),
    "control_surfaces": _Field("-", "a list of {name, eta, hinge} tables"),
}
_SURF = {
    "name": _S,
    "eta": _Field("fraction of beam arc length", "[start, end] with 0 <= start < end <= 1"),
    "hinge": _Field("semichords aft of mid-chord", "in (-1, 1)", lambda a: np.abs(a) < 1),
}
_NODE = _Field("m", "the [x, y, z] position of a mesh node (within 1e-6 m)")
_LUMPED = {
    "name": _Field("-", "a string"),
    "position": _NODE,
    "mass": _Field("kg", "> 0", _pos),
    "offset": _Field("m", "a finite [x, y, z] vector, body axes"),
    "inertia": _Field("kg m^2", "3 principal values or a symmetric positive semi-definite "
                                "3x3 matrix, body axes"),
}
_BOUNDARY = {"type": _Field("-", "'clamped' or 'free'"), "node": _NODE}
_THRUST = {
    "name": _S,
    "node": _NODE,
    "direction": _Field("-", "a finite non-zero [x, y, z] vector, body axes (normalised)"),
}
_SURFNAME = _Field("-", "the name of a control surface of the model")
_FLIGHT = {
    "speed": _Field("m/s", "> 0", _pos),
    "rho": _Field("kg/m^3", "> 0", _pos),
    "aoa_deg": _Field("deg", "in (-90, 90)", lambda a: np.abs(a) < 90),
    "gravity": _Field("m/s^2", ">= 0", _nonneg),
    "trim_surface": _SURFNAME,
    "gla_surface": _SURFNAME,
}
_POINT = _Field("m", "a finite [x, y, z] point")
_ELEMS = _Field("-", "an integer >= 1")
_LINE = {
    "type": _Field("-", "'line' or 'arc'"),
    "start": _Field("m", "a finite [x, y, z] point (default: end of the previous segment)"),
    "end": _POINT,
    "elements": _ELEMS,
}
_ARC = {
    "type": _LINE["type"],
    "start": _LINE["start"],
    "center": _POINT,
    "axis": _Field("-", "a non-zero [x, y, z] vector"),
    "angle_deg": _Field("deg", "0 < |angle| <= 360", lambda a: (np.abs(a) > 0)
                        & (np.abs(a) <= 360)),
    "elements": _ELEMS,
}
_ETA = _Field("fraction of beam arc length", "strictly increasing, from <= 0 to >= 1")


# --------------------------------------------------------------------------------------
# checking helpers
# --------------------------------------------------------------------------------------
def _show(value: Any) -> str:
    s = repr(value)
    return s if len(s) <= 80 else s[:77] + "..."


def _fail(where: str, f: _Field, got: Any) -> ValueError:
    return ValueError(f"{where}: must be {f.rng} [{f.unit}], got {got}")


def _check_keys(tab: Any, spec: dict[str, _Field], required: set[str], where: str) -> None:
    if not isinstance(tab, dict):
        raise ValueError(f"{where}: expected a table, got {type(tab).__name__} {_show(tab)}")
    for key in tab:
        if key not in spec:
            close = difflib.get_close_matches(key, list(spec), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"{where}: unknown key {key!r}{hint}; allowed: {sorted(spec)}")
    for key in sorted(required - set(tab)):
        f = spec[key]
        raise ValueError(f"{where}: missing required key {key!r} [{f.unit}], "
                         f"must be {f.rng}")


def _has_bool(value: Any) -> bool:
    if isinstance(value, bool):
        return True
    return isinstance(value, list) and any(_has_bool(v) for v in value)


def _floats(value: Any, where: str, f: _Field) -> np.ndarray:
    """Numbers (nested lists allowed) as a float array; booleans and strings rejected."""
    if _has_bool(value) or isinstance(value, str | dict):
        raise _fail(where, f, _show(value))
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise _fail(where, f, _show(value)) from exc


def _scalar(value: Any, where: str, f: _Field) -> float:
    if not isinstance(value, int | float) or isinstance(value, bool):
        raise _fail(where, f, _show(value))
    x = float(value)
    if not (math.isfinite(x) and bool(f.ok(np.asarray(x)))):
        raise _fail(where, f, _show(value))
    return x


def _vec(value: Any, n: int, where: str, f: _Field) -> np.ndarray:
    arr = _floats(value, where, f)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise _fail(where, f, _show(value))
    return arr


def _check(arr: np.ndarray, where: str, f: _Field) -> np.ndarray:
    """Every value finite and in ``f``'s range; report the first offender by element."""
    good = np.isfinite(arr) & f.ok(arr)
    if not np.all(good):
        i = int(np.flatnonzero(~good.reshape(-1))[0])
        raise _fail(where, f, f"{arr.reshape(-1)[i]:g} (entry {i})")
    return arr


def _string(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise _fail(where, _S, _show(value))
    return value


def _distribution(spec: Any, s_mid: np.ndarray, where: str, f: _Field) -> np.ndarray:
    """Evaluate a spanwise distribution at element mid-points, shape (n_elements,).

    ``spec`` is a number (uniform), a list of one value per element, or a table
    ``{eta = [...], value = [...]}`` interpolated linearly in the normalised arc length
    ``s_mid`` (0 at the beam's first node, 1 at its last).
    """
    ne = s_mid.size
    if isinstance(spec, dict):
        _check_keys(spec, {"eta": _ETA, "value": f}, {"eta", "value"}, where)
        xp = _floats(spec["eta"], f"{where}.eta", _ETA)
        fp = _floats(spec["value"], f"{where}.value", f)
        if xp.ndim != 1 or xp.size < 2 or not np.all(np.isfinite(xp)):
            raise _fail(f"{where}.eta", _ETA, _show(spec["eta"]))
        if np.any(np.diff(xp) <= 0) or xp[0] > 0 or xp[-1] < 1:
            raise _fail(f"{where}.eta", _ETA, _show(spec["eta"]))
        if fp.shape != xp.shape:
            raise ValueError(f"{where}.value: needs one value per eta ({xp.size}) [{f.unit}], "
                             f"got shape {fp.shape}")
        # the knots are checked too: a bad value must not hide between mid-points
        _check(fp, f"{where}.value", f)
        return np.interp(s_mid, xp, fp)
    if isinstance(spec, list):
        out = _floats(spec, where, f)
        if out.shape != (ne,):
            raise ValueError(
                f"{where}: a list needs one value per element ({ne}) [{f.unit}], got shape "
                f"{out.shape}; an {{eta, value}} table works for any mesh"
            )
        return _check(out, where, f)
    return np.full(ne, _scalar(spec, where, f))


# --------------------------------------------------------------------------------------
# geometry
# --------------------------------------------------------------------------------------
def _segment_points(seg: Any, cur: np.ndarray | None, w: str, scale: float) -> np.ndarray:
    """Points of one line or arc segment, its start included, shape (n + 1, 3)."""
    if not isinstance(seg, dict):
        raise ValueError(f"{w}: expected a table {{start, end, elements}} or an arc table, "
                         f"got {_show(seg)}")
    kind = seg.get("type", "line")
    if kind not in ("line", "arc"):
        raise _fail(f"{w}.type", _LINE["type"], _show(kind))
    spec = _LINE if kind == "line" else _ARC
    _check_keys(seg, spec, set(spec) - {"type", "start"}, w)
    if "start" in seg:
        start = _vec(seg["start"], 3, f"{w}.start", spec["start"])
        if cur is not None and np.linalg.norm(start - cur) > _JOIN_TOL:
            raise ValueError(f"{w}.start: must continue from the previous segment's end "
                             f"{cur.tolist()} [m] (within {_JOIN_TOL} m)")
    elif cur is None:
        raise ValueError(f"{w}: the first segment needs 'start' [m], {_POINT.rng}")
    else:
        start = cur
    n = seg["elements"]
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise _fail(f"{w}.elements", _ELEMS, _show(n))
    n = max(1, int(round(n * scale)))
    if kind == "line":
        end = _vec(seg["end"], 3, f"{w}.end", _POINT)
        if np.linalg.norm(end - start) <= _JOIN_TOL:
            raise ValueError(f"{w}: zero-length segment, |end - start| must be > {_JOIN_TOL} m")
        return start + np.linspace(0.0, 1.0, n + 1)[:, None] * (end - start)
    centre = _vec(seg["center"], 3, f"{w}.center", _POINT)
    axis = _vec(seg["axis"], 3, f"{w}.axis", _ARC["axis"])
    if np.linalg.norm(axis) == 0:
        raise _fail(f"{w}.axis", _ARC["axis"], _show(seg["axis"]))
    axis = axis / np.linalg.norm(axis)
    ang = _scalar(seg["angle_deg"], f"{w}.angle_deg", _ARC["angle_deg"])
    r0 = start - centre
    r0 = r0 - axis * (axis @ r0)
    if np.linalg.norm(r0) <= _JOIN_TOL:
        raise ValueError(f"{w}: 'start' lies on the arc axis through 'center' (zero radius); "
                         f"the radius must be > {_JOIN_TOL} m")
    # right-handed about 'axis'; equal angular steps give equal chord lengths
    th = np.deg2rad(ang) * np.linspace(0.0, 1.0, n + 1)
    k = np.cross(axis, r0)
    return centre + axis * (axis @ (start - centre)) + (
        np.cos(th)[:, None] * r0 + np.sin(th)[:, None] * k
    )


def _reference_line(beam: dict, where: str, scale: float) -> np.ndarray:
    """Node coordinates of a beam from explicit nodes, straight segments or arcs."""
    has = [k for k in ("nodes", "segments") if k in beam]
    if len(has) != 1:
        raise ValueError(f"{where}: give exactly one of 'nodes' [m] ({_BEAM['nodes'].rng}) or "
                         f"'segments' ({_BEAM['segments'].rng})")
    if "nodes" in beam:
        pts = _floats(beam["nodes"], f"{where}.nodes", _BEAM["nodes"])
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 2 or not np.all(
                np.isfinite(pts)):
            raise _fail(f"{where}.nodes", _BEAM["nodes"], _show(beam["nodes"]))
        return pts
    segs = beam["segments"]
    if not isinstance(segs, list) or not segs:
        raise _fail(f"{where}.segments", _BEAM["segments"], _show(segs))
    pts: list[np.ndarray] = []
    cur = None
    for i, seg in enumerate(segs):
        new = _segment_points(seg, cur, f"{where}.segments[{i}]", scale)
        pts.extend(new if not pts else new[1:])
        cur = new[-1]
    return np.asarray(pts)


def _up_vectors(value: Any, ne: int, where: str) -> np.ndarray:
    """The beam's 'up' vector(s) as unit vectors, shape (ne, 3)."""
    f = _BEAM["up"]
    arr = _floats(value, where, f)
    if arr.shape == (3,):
        arr = np.repeat(arr[None], ne, axis=0)
    if arr.shape != (ne, 3) or not np.all(np.isfinite(arr)):
        raise _fail(where, f, f"{_show(value)} (one vector or {ne})")
    norm = np.linalg.norm(arr, axis=1)
    if np.any(norm == 0):
        raise _fail(where, f, _show(value))
    return arr / norm[:, None]


def _stiffness(beam: dict, s_mid: np.ndarray, where: str) -> np.ndarray:
    """6x6 section stiffness of each element, shape (ne, 6, 6)."""
    ne = s_mid.size
    if "stiffness" in beam:
        given = [k for k in _STIFF_KEYS if k in beam]
        if given:
            raise ValueError(f"{where}: give either 'stiffness' (6x6) or EA..EI3, not both "
                             f"(also given: {given})")
        f = _BEAM["stiffness"]
        w = f"{where}.stiffness"
        k6 = _floats(beam["stiffness"], w, f)
        if k6.shape == (6, 6):
            k6 = np.repeat(k6[None], ne, axis=0)
        if k6.shape != (ne, 6, 6) or not np.all(np.isfinite(k6)):
            raise _fail(w, f, f"shape {k6.shape} (need (6, 6) or ({ne}, 6, 6))")
        scale = np.abs(k6).max(axis=(1, 2))
        asym = np.abs(k6 - k6.transpose(0, 2, 1)).max(axis=(1, 2))
        if np.any(asym > _SYM_RTOL * scale):
            e = int(np.argmax(asym / np.maximum(scale, 1e-300)))
            raise _fail(w, f, f"a non-symmetric matrix (element {e}, max |K - K^T| = "
                              f"{asym[e]:.3g})")
        k6 = 0.5 * (k6 + k6.transpose(0, 2, 1))
        lam = np.linalg.eigvalsh(k6).min(axis=1)
        if np.any(lam <= 0):
            e = int(np.argmin(lam))
            raise _fail(w, f, f"an indefinite matrix (element {e}, smallest eigenvalue "
                              f"{lam[e]:.3g})")
        return k6
    kk = np.zeros((ne, 6, 6))
    for i, (key, unit) in enumerate(_STIFF_KEYS.items()):
        if key not in beam:
            raise ValueError(f"{where}: missing required key {key!r} [{unit}], must be > 0 "
                             f"(or give the 6x6 'stiffness' instead of EA..EI3)")
        kk[:, i, i] = _distribution(beam[key], s_mid, f"{where}.{key}", _BEAM[key])
    return kk


def _control_surfaces(aero: dict, s_mid: np.ndarray, where: str,
                      surface_names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Control surface index and hinge position per element of one beam.

    A surface covers the elements whose mid-points lie in its ``eta`` range. The hinge may
    sit anywhere on the chord, ahead of or behind the elastic axis. Surfaces with the same
    name (e.g. on the left and right wings) are one control input.
    """
    ne = s_mid.size
    surf_of = np.full(ne, -1)
    hinge_of = np.full(ne, np.nan)
    owner = [""] * ne
    surfaces = aero.get("control_surfaces", [])
    if not isinstance(surfaces, list):
        raise _fail(f"{where}.control_surfaces", _AERO["control_surfaces"], _show(surfaces))
    for isf, surf in enumerate(surfaces):
        w = f"{where}.control_surfaces[{isf}]"
        _check_keys(surf, _SURF, set(_SURF), w)
        sname = _string(surf["name"], f"{w}.name")
        eta = _vec(surf["eta"], 2, f"{w}.eta", _SURF["eta"])
        if not (0 <= eta[0] < eta[1] <= 1):
            raise _fail(f"{w}.eta", _SURF["eta"], eta.tolist())
        hinge = _scalar(surf["hinge"], f"{w}.hinge", _SURF["hinge"])
        sel = (s_mid >= eta[0]) & (s_mid <= eta[1])
        if not np.any(sel):
            raise ValueError(f"{w}.eta: {eta.tolist()} covers no element mid-point "
                             f"[fraction of beam arc length]; widen it or refine the mesh")
        clash = np.flatnonzero(sel & (surf_of >= 0))
        if clash.size:
            e = int(clash[0])
            raise ValueError(f"{w}: overlaps control surface {owner[e]!r} at element {e} "
                             f"(mid-point eta = {s_mid[e]:.4g}); each strip has at most one "
                             f"surface")
        if sname not in surface_names:
            surface_names.append(sname)
        surf_of[sel] = surface_names.index(sname)
        hinge_of[sel] = hinge
        for e in np.flatnonzero(sel):
            owner[e] = f"{sname} (control_surfaces[{isf}])"
    return surf_of, hinge_of


# --------------------------------------------------------------------------------------
# the loader
# --------------------------------------------------------------------------------------
def _section_frames(e1: np.ndarray, ups: np.ndarray, twist: np.ndarray,
                    where: str, axes: str = "chord") -> tuple[np.ndarray, np.ndarray]:
    """Section frames and chordwise aft directions of one beam's elements.

    Parameters
    ----------
    e1 : ndarray, shape (ne, 3)
        Unit element directions, body axes.
    ups : ndarray, shape (ne, 3)
        Unit 'up' vectors, body axes.
    twist : ndarray, shape (ne,)
        Pretwist, nose-up positive [rad].
    axes : {"chord", "up"}
        ``"chord"``: e3 normal to the beam and to the chord (the free stream projected on
        the section plane), on the side of 'up', so that the chord lies along e2; where
        the beam runs along x (no chord) as ``"up"``. ``"up"``: e3 is 'up' projected
        normal to the beam.

    Returns
    -------
    frames : ndarray, shape (ne, 3, 3)
        Columns e1, e2, e3 in body axes, twisted.
    aft : ndarray, shape (ne, 3)
        Unit aft chord direction in section axes (zero where the beam runs along x).
    """
    u = ups - np.einsum("ei,ei->e", ups, e1)[:, None] * e1
    nu = np.linalg.norm(u, axis=1)
    if np.any(nu < _PARALLEL_TOL):
        e = int(np.argmax(nu < _PARALLEL_TOL))
        raise _fail(f"{where}.up", _BEAM["up"], f"{ups[e].tolist()}, parallel to element {e} "
                                                f"(direction {np.round(e1[e], 6).tolist()})")
    e3 = u / nu[:, None]
    # the chord: the free stream (body x) projected on the section plane, body axes
    xb = np.array([1.0, 0.0, 0.0]) - e1[:, 0:1] * e1
    nx = np.linalg.norm(xb, axis=1)
    has_chord = nx > _PARALLEL_TOL
    if axes == "chord":
        n_c = np.cross(e1, xb / np.maximum(nx, 1e-300)[:, None])  # normal to beam and chord
        side = np.einsum("ei,ei->e", n_c, e3)
        bad = has_chord & (np.abs(side) < _PARALLEL_TOL)
        if np.any(bad):
            e = int(np.argmax(bad))
            raise ValueError(f"{where}.up: lies along the chord at element {e} "
                             f"({ups[e].tolist()}), so it gives no side for the section normal "
                             f"(section_axes = 'chord'); 'up' must be normal to the free stream")
        e3 = np.where(has_chord[:, None], np.sign(side)[:, None] * n_c, e3)
    frames = np.stack([e1, np.cross(e3, e1), e3], axis=2)
    # chordwise aft direction in section axes (row x of each frame); undefined where the
    # beam runs along x (fuselage)
    xs = frames[:, 0, :].copy()
    xs[:, 0] = 0.0
    nxs = np.linalg.norm(xs, axis=1)
    aft = np.where((nxs > _PARALLEL_TOL)[:, None], xs / np.maximum(nxs, 1e-300)[:, None], 0.0)
    # nose-up positive on either wing: about +e1 where the chord runs along -e2 (right
    # wing), about -e1 where it runs along +e2 (left wing); the chord turns with the frame
    angle = np.where(aft[:, 1] > 0, -twist, twist)
    k = np.zeros((e1.shape[0], 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -e1[:, 2], e1[:, 1], -e1[:, 0]
    k -= k.transpose(0, 2, 1)
    rot = (np.eye(3) + np.sin(angle)[:, None, None] * k
           + (1 - np.cos(angle))[:, None, None] * (k @ k))  # Rodrigues
    return rot @ frames, aft


def _parse_beam(beam: Any, where: str, scale: float, surface_names: list[str]) -> dict:
    """Geometry, frames and section properties of one ``[[beams]]`` table."""
    _check_keys(beam, _BEAM, {"name", "up", "mass", "I1", "I2", "I3"}, where)
    pts = _reference_line(beam, where, scale)
    seg = np.diff(pts, axis=0)
    lens = np.linalg.norm(seg, axis=1)
    if np.any(lens <= _JOIN_TOL):
        raise ValueError(f"{where}: element {int(np.argmin(lens))} has zero length (coincident "
                         f"nodes); element lengths must be > {_JOIN_TOL} m")
    ne = seg.shape[0]
    s_mid = (np.concatenate([[0.0], np.cumsum(lens)])[:-1] + 0.5 * lens) / lens.sum()

    def dist(key: str, default: Any = None, tab: dict = beam, spec: dict = _BEAM,
             prefix: str = where) -> np.ndarray:
        return _distribution(tab.get(key, default), s_mid, f"{prefix}.{key}", spec[key])

    ups = _up_vectors(beam["up"], ne, f"{where}.up")
    sec_axes = beam.get("section_axes", "chord")
    if sec_axes not in ("chord", "up"):
        raise _fail(f"{where}.section_axes", _BEAM["section_axes"], _show(sec_axes))
    frames, aft = _section_frames(seg / lens[:, None], ups, np.deg2rad(dist("twist_deg", 0.0)),
                                  where, sec_axes)
    no_chord = ~np.any(aft != 0, axis=1)
    cga = dist("cg_aft", 0.0)
    for key, bad in (("cg_aft", no_chord & (cga != 0)), ("aero", no_chord & ("aero" in beam))):
        if np.any(bad):
            raise ValueError(f"{where}.{key}: element {int(np.argmax(bad))} runs along the free "
                             f"stream (body x), so it has no chordwise direction; '{key}' "
                             f"needs a beam at an angle to x")
    out = {
        "pts": pts, "frames": frames, "stiffness": _stiffness(beam, s_mid, where),
        "mass": dist("mass"),
        "cg": cga[:, None] * aft + dist("cg_up", 0.0)[:, None] * np.array([0.0, 0.0, 1.0]),
        "inertia": np.stack([dist(k) for k in ("I1", "I2", "I3")], axis=1)[:, :, None]
        * np.eye(3),
        "damping": np.stack([dist("damping_force", 0.0), dist("damping_moment", 0.0)], axis=1),
        "strips": None,
    }
    aero = beam.get("aero")
    if aero is not None:
        wa = f"{where}.aero"
        _check_keys(aero, _AERO, set(_AERO) - {"control_surfaces", "chord_direction"}, wa)
        if np.any(np.abs(aft[:, 1]) < _PARALLEL_TOL):
            raise ValueError(f"{where}.up: lies along the chord at element "
                             f"{int(np.argmax(np.abs(aft[:, 1]) < _PARALLEL_TOL))}, so lift has "
                             f"no direction; 'up' must be normal to the free stream")
        strips = {k: dist(k, tab=aero, spec=_AERO, prefix=wa)
                  for k in ("chord", "elastic_axis", "cl_alpha", "cm0", "cd0")}
        cdir = aero.get("chord_direction", "streamwise")
        if cdir not in ("streamwise", "normal"):
            raise _fail(f"{wa}.chord_direction", _AERO["chord_direction"], _show(cdir))
        if cdir == "streamwise":
            # the strips carry the chord in the section plane: a streamwise chord c
            # spans c cos(sweep) normal to the beam (cos(sweep) = |x made normal to e1|)
            e1 = seg / lens[:, None]
            strips["chord"] = strips["chord"] * np.sqrt(np.clip(1.0 - e1[:, 0] ** 2, 0.0, 1.0))
        strips["a"] = strips.pop("elastic_axis")
        strips["surface"], strips["hinge"] = _control_surfaces(aero, s_mid, wa, surface_names)
        strips["aft"] = aft
        out["strips"] = strips
    return out


class _Nodes:
    """Node list that merges points closer than ``_JOIN_TOL`` (rigid joints)."""

    def __init__(self) -> None:
        self.pts = np.zeros((0, 3))

    def index(self, p: np.ndarray) -> int:
        if self.pts.shape[0]:
            d = np.linalg.norm(self.pts - p, axis=1)
            i = int(np.argmin(d))
            if d[i] <= _JOIN_TOL:
                return i
        self.pts = np.vstack([self.pts, p])
        return self.pts.shape[0] - 1


def _node_at(nodes: np.ndarray, value: Any, where: str, f: _Field) -> int:
    pos = _vec(value, 3, where, f)
    d = np.linalg.norm(nodes - pos, axis=1)
    i = int(np.argmin(d))
    if d[i] > _JOIN_TOL:
        raise _fail(where, f, f"{pos.tolist()}, nearest node {nodes[i].tolist()} is "
                              f"{d[i]:.3g} m away")
    return i


def _lumped_masses(lms: Any, nodes: np.ndarray, source: str) -> tuple[LumpedMass, ...]:
    if not isinstance(lms, list):
        raise _fail(f"{source}: lumped_masses", _TOP["lumped_masses"], _show(lms))
    out = []
    for il, lm in enumerate(lms):
        w = f"{source}: lumped_masses[{il}]"
        _check_keys(lm, _LUMPED, {"position", "mass"}, w)
        node = _node_at(nodes, lm["position"], f"{w}.position", _LUMPED["position"])
        mval = _scalar(lm["mass"], f"{w}.mass", _LUMPED["mass"])
        off = _vec(lm.get("offset", [0.0, 0.0, 0.0]), 3, f"{w}.offset", _LUMPED["offset"])
        jj = _floats(lm.get("inertia", [0.0, 0.0, 0.0]), f"{w}.inertia", _LUMPED["inertia"])
        if jj.shape == (3,):
            jj = np.diag(jj)
        if jj.shape != (3, 3) or not np.all(np.isfinite(jj)):
            raise _fail(f"{w}.inertia", _LUMPED["inertia"], _show(lm["inertia"]))
        scale = max(np.abs(jj).max(), 1e-300)
        if (np.abs(jj - jj.T).max() > _SYM_RTOL * scale
                or np.linalg.eigvalsh(0.5 * (jj + jj.T)).min() < -_SYM_RTOL * scale):
            raise _fail(f"{w}.inertia", _LUMPED["inertia"], _show(lm["inertia"]))
        lname = lm.get("name", "")
        if not isinstance(lname, str):
            raise _fail(f"{w}.name", _LUMPED["name"], _show(lname))
        out.append(LumpedMass(node, mval, off, 0.5 * (jj + jj.T), lname))
    return tuple(out)


def _thrusts(tab: Any, nodes: np.ndarray, source: str) -> tuple[Thrust, ...]:
    if not isinstance(tab, list):
        raise _fail(f"{source}: thrust", _TOP["thrust"], _show(tab))
    out: list[Thrust] = []
    for it, th in enumerate(tab):
        w = f"{source}: thrust[{it}]"
        _check_keys(th, _THRUST, set(_THRUST), w)
        tname = _string(th["name"], f"{w}.name")
        if tname in (t.name for t in out):
            raise ValueError(f"{w}.name: duplicate thrust name {tname!r}; names must be unique")
        node = _node_at(nodes, th["node"], f"{w}.node", _THRUST["node"])
        d = _vec(th["direction"], 3, f"{w}.direction", _THRUST["direction"])
        if np.linalg.norm(d) == 0:
            raise _fail(f"{w}.direction", _THRUST["direction"], _show(th["direction"]))
        out.append(Thrust(tname, node, d / np.linalg.norm(d)))
    return tuple(out)


def _flight(tab: Any, surface_names: list[str], source: str) -> FlightCondition:
    w = f"{source}: flight"
    _check_keys(tab, _FLIGHT, {"speed", "rho"}, w)
    vals = {k: _scalar(tab[k], f"{w}.{k}", _FLIGHT[k])
            for k in ("speed", "rho", "aoa_deg", "gravity") if k in tab}
    surf: dict[str, str | None] = {}
    for key in ("trim_surface", "gla_surface"):
        if key not in tab:
            surf[key] = None
            continue
        sname = tab[key]
        if not isinstance(sname, str) or sname not in surface_names:
            raise ValueError(f"{w}.{key}: must be {_SURFNAME.rng} {tuple(surface_names)} "
                             f"[-], got {_show(sname)}")
        surf[key] = sname
    return FlightCondition(
        speed=vals["speed"], rho=vals["rho"], aoa=math.radians(vals.get("aoa_deg", 0.0)),
        gravity=vals.get("gravity", STANDARD_GRAVITY), **surf,
    )


def _check_topology(elements: np.ndarray, n_nodes: int, root: int, beam_of: np.ndarray,
                    beam_names: list[str], source: str) -> None:
    """No element twice; every node connected to the root through elements."""
    pairs: dict[tuple[int, int], int] = {}
    for e, (a0, a1) in enumerate(elements):
        key = (int(min(a0, a1)), int(max(a0, a1)))
        if key in pairs:
            raise ValueError(f"{source}: beam {beam_names[beam_of[e]]!r} repeats an element of "
                             f"beam {beam_names[beam_of[pairs[key]]]!r} (nodes {key}); beams "
                             f"may share nodes but not elements")
        pairs[key] = e
    adj: list[list[int]] = [[] for _ in range(n_nodes)]
    for a0, a1 in elements:
        adj[a0].append(a1)
        adj[a1].append(a0)
    seen, stack = {root}, [root]
    while stack:
        for nb in adj[stack.pop()]:
            if nb not in seen:
                seen.add(nb)
                stack.append(nb)
    if len(seen) != n_nodes:
        lost = sorted({beam_names[beam_of[e]] for e, (a0, _) in enumerate(elements)
                       if a0 not in seen})
        raise ValueError(f"{source}: beams {lost} are not connected to the boundary node (a "
                         f"beam must start at, or pass through, a node of another beam, "
                         f"within {_JOIN_TOL} m)")


def parse_aircraft(data: dict, *, source: str = "<dict>", elements_scale: float = 1.0) -> Aircraft:
    """Validate a parsed TOML document and build an :class:`Aircraft`.

    Parameters
    ----------
    data : dict
        The document, as returned by :func:`tomllib.load`.
    source : str, optional
        Label used as the prefix of every error message (the file path).
    elements_scale : float, optional
        See :func:`load_aircraft`.

    Raises
    ------
    ValueError
        Naming the field, its unit and its valid range, on any invalid input.
    """
    if isinstance(elements_scale, bool) or not (
            isinstance(elements_scale, int | float) and math.isfinite(elements_scale)
            and elements_scale > 0):
        raise ValueError(f"elements_scale: must be > 0 [-], got {elements_scale!r}")
    _check_keys(data, _TOP, {"name", "beams", "boundary"}, source)
    name = _string(data["name"], f"{source}: name")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise _fail(f"{source}: description", _TOP["description"], _show(description))
    if not isinstance(data["beams"], list) or not data["beams"]:
        raise _fail(f"{source}: beams", _TOP["beams"], _show(data["beams"]))

    nodes = _Nodes()
    beam_names: list[str] = []
    surface_names: list[str] = []
    parts, elements, beam_of, strip_parts = [], [], [], []
    for ib, beam in enumerate(data["beams"]):
        where = f"{source}: beams[{ib}]"
        if isinstance(beam, dict) and "name" in beam:
            bname = _string(beam["name"], f"{where}.name")
            if bname in beam_names:
                raise ValueError(f"{where}.name: duplicate beam name {bname!r}; names must be "
                                 f"unique")
            where = f"{source}: beam {bname!r}"
        part = _parse_beam(beam, where, elements_scale, surface_names)
        beam_names.append(beam["name"])
        idx = [nodes.index(p) for p in part["pts"]]
        first = len(elements)
        elements += list(zip(idx[:-1], idx[1:], strict=True))
        beam_of += [ib] * (len(idx) - 1)
        if part["strips"] is not None:
            part["strips"]["element"] = np.arange(first, len(elements))
            strip_parts.append(part["strips"])
        parts.append(part)

    node_arr = nodes.pts
    el_arr = np.asarray(elements, dtype=int)
    lumped = _lumped_masses(data.get("lumped_masses", []), node_arr, source)
    bc = data["boundary"]
    _check_keys(bc, _BOUNDARY, {"type", "node"}, f"{source}: boundary")
    if bc["type"] not in ("clamped", "free"):
        raise _fail(f"{source}: boundary.type", _BOUNDARY["type"], _show(bc["type"]))
    root = _node_at(node_arr, bc["node"], f"{source}: boundary.node", _BOUNDARY["node"])
    _check_topology(el_arr, node_arr.shape[0], root, np.asarray(beam_of), beam_names, source)

    def cat(key: str) -> np.ndarray:
        return np.concatenate([p[key] for p in parts])

    aero = None
    if strip_parts:
        aero = AeroStrips(**{k: np.concatenate([s[k] for s in strip_parts])
                             for k in strip_parts[0]}, surface_names=tuple(surface_names))
    thrust = _thrusts(data.get("thrust", []), node_arr, source)
    flight = _flight(data["flight"], surface_names, source) if "flight" in data else None
    return Aircraft(
        name=name, description=description, nodes=node_arr, elements=el_arr,
        frames=cat("frames"), stiffness=cat("stiffness"), mass=cat("mass"), cg=cat("cg"),
        inertia=cat("inertia"), beam_of_element=np.asarray(beam_of, dtype=int),
        beam_names=tuple(beam_names), lumped=lumped, boundary=str(bc["type"]),
        root_node=root, aero=aero, thrust=thrust, flight=flight, damping=cat("damping"),
    )
