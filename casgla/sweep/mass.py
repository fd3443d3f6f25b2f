"""Mass cases: a documented transformation of an :class:`~casgla.aircraft.Aircraft`.

A :class:`MassCase` turns the nominal aircraft into a variant (fuel, payload, a store at
the tip) by three operations, applied in this order:

1. every element's mass per length and section inertia per length are multiplied by
   ``structural_scale`` (a uniform change of density: centre-of-mass offsets are kept);
2. every existing lumped mass's mass and inertia are multiplied by ``lumped_scale``;
3. the ``added`` lumped masses are appended (node, mass, offset, principal inertia).

Stiffness, geometry and aerodynamics are untouched. The result is a new frozen
``Aircraft`` (:func:`dataclasses.replace`); the nominal case (all defaults) returns the
aircraft itself.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from casgla.aircraft import Aircraft, LumpedMass

__all__ = ["AddedMass", "MassCase"]

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.-]*$")


def _positive(value: Any, what: str, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"{what} [{unit}]: must be a finite number > 0, got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{what} [{unit}]: must be finite and > 0, got {value!r}")
    return v


def _triple(value: Any, what: str, unit: str) -> tuple[float, float, float]:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{what} [{unit}]: must be 3 finite numbers, got {value!r}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} [{unit}]: must be 3 finite numbers, got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


@dataclass(frozen=True)
class AddedMass:
    """A rigid point mass added to a node.

    Attributes
    ----------
    node : int or str
        Node index, ``"tip"`` (last node of the first beam) or ``"tip:BEAM"``.
    mass : float
        Mass [kg], > 0.
    offset : tuple of 3 float
        Centre of mass relative to the node, body axes [m].
    inertia : tuple of 3 float
        Principal moments of inertia about its own centre of mass along the body axes
        [kg m^2], >= 0 and satisfying the triangle inequality (a physical body).
    name : str
        Label.
    """

    node: int | str
    mass: float
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str = ""

    def __post_init__(self) -> None:
        node = self.node
        if isinstance(node, bool) or not isinstance(node, int | str | np.integer):
            raise ValueError(f"AddedMass.node: a node index, 'tip' or 'tip:BEAM', got {node!r}")
        if isinstance(node, str) and not (node == "tip" or node.startswith("tip:")):
            raise ValueError(f"AddedMass.node: a node index, 'tip' or 'tip:BEAM', got {node!r}")
        object.__setattr__(self, "node", node if isinstance(node, str) else int(node))
        object.__setattr__(self, "mass", _positive(self.mass, "AddedMass.mass", "kg"))
        object.__setattr__(self, "offset", _triple(self.offset, "AddedMass.offset", "m"))
        inertia = _triple(self.inertia, "AddedMass.inertia", "kg m^2")
        a, b, c = inertia
        tol = 1e-12 * max(a + b + c, 1e-300)
        if min(inertia) < 0 or a > b + c + tol or b > a + c + tol or c > a + b + tol:
            raise ValueError(f"AddedMass.inertia [kg m^2]: principal moments must be >= 0 "
                             f"and satisfy the triangle inequality, got {inertia}")
        object.__setattr__(self, "inertia", inertia)
        if not isinstance(self.name, str):
            raise ValueError(f"AddedMass.name: must be a string, got {self.name!r}")

    def resolve_node(self, aircraft: Aircraft) -> int:
        """Node index on ``aircraft`` (ValueError naming the valid range)."""
        node = self.node
        if isinstance(node, str):
            beam = node[4:] or None
            if beam is not None and beam not in aircraft.beam_names:
                raise ValueError(f"AddedMass.node: no beam {beam!r} in {aircraft.name} "
                                 f"(beams: {', '.join(aircraft.beam_names)})")
            return aircraft.tip_node(beam)
        if not 0 <= node < aircraft.n_nodes:
            raise ValueError(f"AddedMass.node: must be in 0..{aircraft.n_nodes - 1} for "
                             f"{aircraft.name}, got {node}")
        if aircraft.boundary == "clamped" and node == aircraft.root_node:
            raise ValueError(f"AddedMass.node: node {node} is the clamped root of "
                             f"{aircraft.name}; a mass there does nothing")
        return node


@dataclass(frozen=True)
class MassCase:
    """A named mass variant of an aircraft (see the module docstring).

    Attributes
    ----------
    name : str
        Label used in tables (letters, digits, ``_ . -``); ``"nominal"`` is the
        unchanged aircraft.
    structural_scale : float
        Factor on the beams' mass and inertia per length [-], > 0.
    lumped_scale : float
        Factor on the existing lumped masses' mass and inertia [-], > 0.
    added : tuple of AddedMass
        Point masses appended to the aircraft.
    """

    name: str = "nominal"
    structural_scale: float = 1.0
    lumped_scale: float = 1.0
    added: tuple[AddedMass, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME.match(self.name):
            raise ValueError(f"MassCase.name: letters, digits, '_', '.', '-' (starting with a "
                             f"letter or '_'), got {self.name!r}")
        object.__setattr__(self, "structural_scale",
                           _positive(self.structural_scale, "MassCase.structural_scale", "-"))
        object.__setattr__(self, "lumped_scale",
                           _positive(self.lumped_scale, "MassCase.lumped_scale", "-"))
        added = self.added
        if isinstance(added, AddedMass) or not isinstance(added, Sequence):
            raise ValueError(f"MassCase.added: a sequence of AddedMass, got {added!r}")
        added = tuple(added)
        for a in added:
            if not isinstance(a, AddedMass):
                raise ValueError(f"MassCase.added: items must be AddedMass, got {a!r}")
        object.__setattr__(self, "added", added)

    @property
    def is_nominal(self) -> bool:
        """True if the transformation changes nothing."""
        return self.structural_scale == 1.0 and self.lumped_scale == 1.0 and not self.added

    @classmethod
    def from_dict(cls, name: str, data: dict[str, Any]) -> MassCase:
        """From a ``[masses.NAME]`` table (keys as the attributes; ``added`` a list of
        tables with ``node, mass, offset, inertia, name``). Unknown keys are errors."""
        where = f"masses.{name}"
        if not isinstance(data, dict):
            raise ValueError(f"{where}: must be a table, got {data!r}")
        known = {"structural_scale", "lumped_scale", "added"}
        extra = sorted(set(data) - known)
        if extra:
            raise ValueError(f"{where}: unknown key(s) {extra}; known: {sorted(known)}")
        added = []
        for i, item in enumerate(data.get("added", [])):
            if not isinstance(item, dict):
                raise ValueError(f"{where}.added[{i}]: must be a table, got {item!r}")
            keys = {"node", "mass", "offset", "inertia", "name"}
            bad = sorted(set(item) - keys)
            if bad or "node" not in item or "mass" not in item:
                raise ValueError(f"{where}.added[{i}]: needs 'node' and 'mass' (optional "
                                 f"'offset', 'inertia', 'name'); unknown {bad}")
            try:
                added.append(AddedMass(**item))
            except ValueError as exc:
                raise ValueError(f"{where}.added[{i}]: {exc}") from None
        try:
            return cls(name=name, structural_scale=data.get("structural_scale", 1.0),
                       lumped_scale=data.get("lumped_scale", 1.0), added=tuple(added))
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None

    def apply(self, aircraft: Aircraft) -> Aircraft:
        """The transformed aircraft (``aircraft`` itself for the nominal case).

        Raises
        ------
        ValueError
            An added mass on a node the aircraft does not have (or on a clamped root).
        """
        if self.is_nominal:
            return aircraft
        s, ls = self.structural_scale, self.lumped_scale
        lumped = tuple(dataclasses.replace(m, mass=m.mass * ls, inertia=m.inertia * ls)
                       for m in aircraft.lumped)
        for i, a in enumerate(self.added):
            lumped += (LumpedMass(node=a.resolve_node(aircraft), mass=a.mass,
                                  offset=np.array(a.offset), inertia=np.diag(a.inertia),
                                  name=a.name or f"{self.name}_{i}"),)
        return dataclasses.replace(aircraft, mass=aircraft.mass * s,
                                   inertia=aircraft.inertia * s, lumped=lumped)
