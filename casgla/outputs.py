"""Named outputs of a beam in wing axes: tip vertical displacement, tip twist, root moment.

One definition for the clamped wing (:mod:`casgla.linearise`, :mod:`casgla.simulate`,
the command line) and for a beam of a free-flying aircraft (:mod:`casgla.flight.modes`).
The outputs are defined by the physical wing, not by the way its reference line is
written, so a left wing reads like a right wing and a line given tip to root reads like
one given root to tip:

* **span** ``s``: unit vector from the beam's root (the end nearer the reference node
  ``Aircraft.root_node``) to its tip, undeformed, body axes.
* **tip vertical displacement**: body z displacement of the tip node [m] (up positive on
  either wing).
* **tip twist**: rotation of the tip section about its nose-up axis ``normal x aft``
  (body +y on a right *and* on a left wing) [rad], nose up positive. Without strips the
  nose-up axis is the outward span axis.
* **root bending moment**: section moment of the root element about the root section's
  chord axis ``s x n`` (``n`` its lift normal, e3 without strips) [N m], positive when
  the wing bends tip up (the outer wing pulled up), on either wing.

Linear rows are exact Jacobians about an equilibrium ``(q, qr)`` (the nodal rotations
re-based to ``qr``, rotation increments ``psi = 0``), in the beam's free coordinates
(``BeamModel.n``): the caller places them in its own state vector.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from casgla.aircraft import Aircraft
from casgla.beam.model import BeamModel

__all__ = ["WingAxes", "wing_axes", "beam_of_node", "tip_z_row", "tip_twist_row",
           "root_moment_row", "root_moment_map", "output_rows", "OUTPUT_NAMES", "root_strains",
           "root_moment", "tip_twist", "tip_z"]

#: Names of the rows of :func:`output_rows`, in order.
OUTPUT_NAMES = ("tip_z", "tip_twist", "root_moment")


@dataclass(frozen=True)
class WingAxes:
    """Root, tip and axes of one beam, independent of the direction its line is given in.

    Attributes
    ----------
    beam : str
        Beam name.
    root_node, tip_node : int
        Beam end nearer the reference node, and the other end.
    root_element, tip_element : int
        Elements of the beam at its root and at its tip.
    outward : int
        +1 where the beam's line is given root to tip (e1 points outward), -1 where it is
        given tip to root.
    span : ndarray (3,)
        Unit root-to-tip direction, body axes (undeformed).
    nose_up : ndarray (3,)
        Nose-up axis of the tip section, body axes (``normal x aft``; ``span`` without
        strips).
    bending_axis : ndarray (3,)
        Chord axis of the root section ``span x normal``, body axes: a moment about it is
        tip-up bending.
    """

    beam: str
    root_node: int
    tip_node: int
    root_element: int
    tip_element: int
    outward: int
    span: np.ndarray
    nose_up: np.ndarray
    bending_axis: np.ndarray


def beam_of_node(aircraft: Aircraft, node: int) -> str:
    """Name of the first beam (in model order) whose line ends at ``node``, else the first
    beam containing it."""
    for name in aircraft.beam_names:
        nodes = aircraft.beam_nodes(name)
        if node in (nodes[0], nodes[-1]):
            return name
    for name in aircraft.beam_names:
        if node in aircraft.beam_nodes(name):
            return name
    raise ValueError(f"node: {node} is not a node of the mesh (0..{aircraft.n_nodes - 1})")


def _section_normal(aircraft: Aircraft, e: int) -> tuple[np.ndarray, np.ndarray | None]:
    """Lift normal and aft chord direction of element ``e`` in body axes (e3 and None
    without a strip)."""
    F = aircraft.frames[e]
    strips = aircraft.aero
    if strips is not None:
        k = np.flatnonzero(strips.element == e)
        if k.size:
            return F @ strips.normal[k[0]], F @ strips.aft[k[0]]
    return F[:, 2], None


def wing_axes(aircraft: Aircraft, beam: str | None = None) -> WingAxes:
    """Root, tip and wing axes of ``beam`` (default: the first beam)."""
    name = beam or aircraft.beam_names[0]
    nodes = aircraft.beam_nodes(name)
    elems = aircraft.beam_elements(name)
    tip = aircraft.tip_node(name)
    forward = tip == nodes[-1]
    root = int(nodes[0] if forward else nodes[-1])
    e_root, e_tip = (int(elems[0]), int(elems[-1])) if forward else (int(elems[-1]),
                                                                      int(elems[0]))
    span = aircraft.nodes[tip] - aircraft.nodes[root]
    if np.linalg.norm(span) == 0.0:  # a closed ring: no root-to-tip direction
        raise ValueError(f"beam {name!r}: its ends coincide, so it has no span direction")
    span = span / np.linalg.norm(span)
    n_tip, aft_tip = _section_normal(aircraft, e_tip)
    nose_up = np.cross(n_tip, aft_tip) if aft_tip is not None else span
    n_root, _ = _section_normal(aircraft, e_root)
    b = np.cross(span, n_root)
    nb = np.linalg.norm(b)
    if nb < 1e-9:
        raise ValueError(f"beam {name!r}: the root section's normal lies along the span, "
                         f"so the root bending moment has no axis")
    return WingAxes(name, root, int(tip), e_root, e_tip, 1 if forward else -1, span,
                    nose_up / np.linalg.norm(nose_up), b / nb)


def _rotmat(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def tip_z_row(model: BeamModel, axes: WingAxes) -> np.ndarray:
    """Row (n_free,) of the tip's body z displacement [m] (zero if the tip is clamped)."""
    row = np.zeros(model.n)
    if axes.tip_node != model.dofs.root:
        row[model.dofs.node_slice(axes.tip_node).start + 2] = 1.0
    return row


def tip_twist_row(model: BeamModel, axes: WingAxes, qr: np.ndarray) -> np.ndarray:
    """Row (n_free,) of the tip twist increment [rad], nose up, about the equilibrium
    nodal rotations ``qr`` (4 n_nodes,): the rotation increment about the deformed
    nose-up axis."""
    row = np.zeros(model.n)
    if axes.tip_node != model.dofs.root:
        R = _rotmat(np.asarray(qr, dtype=float).reshape(-1, 4)[axes.tip_node])
        st = model.dofs.node_slice(axes.tip_node).start
        row[st + 3: st + 6] = R @ axes.nose_up
    return row


def root_moment_map(model: BeamModel, axes: WingAxes) -> np.ndarray:
    """(6,) row mapping the root element's strains ``[gamma; kappa]`` to the root bending
    moment [N m] (for symbolic use: ``ca.DM(row).T @ eps``)."""
    ac = model.aircraft
    e = axes.root_element
    return axes.outward * (axes.bending_axis @ ac.frames[e] @ ac.stiffness[e, 3:6, :])


def root_moment_row(model: BeamModel, axes: WingAxes, q: np.ndarray,
                    qr: np.ndarray) -> np.ndarray:
    """Row (n_free,) of the root bending moment [N m] about the equilibrium ``(q, qr)``."""
    qs = ca.MX.sym("q", model.n)
    gam, kap = model.strains(qs, qr)
    e = axes.root_element
    eps = ca.vertcat(gam[:, e], kap[:, e])
    B = np.asarray(ca.Function("B", [qs], [ca.jacobian(eps, qs)])(q))
    return root_moment_map(model, axes) @ B


def output_rows(model: BeamModel, axes: WingAxes, q: np.ndarray,
                qr: np.ndarray) -> np.ndarray:
    """Rows (3, n_free) of :data:`OUTPUT_NAMES`: tip z [m], tip twist [rad], root bending
    moment [N m], about the equilibrium ``(q, qr)``."""
    return np.vstack([tip_z_row(model, axes), tip_twist_row(model, axes, qr),
                      root_moment_row(model, axes, q, qr)])


def root_strains(model: BeamModel, axes: WingAxes, Q: np.ndarray,
                 qr: np.ndarray) -> np.ndarray:
    """Strains [gamma; kappa] (6, nt) of the root element for coordinates ``Q``
    (nt, n_free) or (n_free,) measured from the nodal rotations ``qr``."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    gam, kap = model.strains.map(Q.shape[0])(Q.T, qr)
    ne, e = model.aircraft.n_elements, axes.root_element
    return np.vstack([np.asarray(gam)[:, e::ne], np.asarray(kap)[:, e::ne]])


def root_moment(model: BeamModel, axes: WingAxes, eps: np.ndarray) -> np.ndarray:
    """Root bending moment [N m] (nt,) from the root element's strains ``eps`` (6, nt),
    positive tip up on either wing, whichever way the line is given."""
    return root_moment_map(model, axes) @ np.asarray(eps, dtype=float).reshape(6, -1)


def tip_twist(axes: WingAxes, rotations: np.ndarray) -> float:
    """Tip twist [rad], nose up, from the nodal rotation vectors (n_nodes, 3) [rad]
    measured from the undeformed frames: their component about the nose-up axis."""
    return float(np.asarray(rotations)[axes.tip_node] @ axes.nose_up)


def tip_z(aircraft: Aircraft, axes: WingAxes, positions: np.ndarray) -> float:
    """Tip body z displacement [m] from the deformed node positions (n_nodes, 3)."""
    return float(positions[axes.tip_node, 2] - aircraft.nodes[axes.tip_node, 2])
