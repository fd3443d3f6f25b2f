"""One interface for both model families: the clamped wing and the free-flying aircraft.

Both are a DAE assembled from the same kernels (:mod:`casgla.assembly`), with named
states, inputs (control surfaces, a gust per strip), named outputs, an equilibrium and a
linearisation. Everything downstream (ROM, H∞ design, closed loops, sweeps) takes an
:class:`AeroelasticSystem` and an :class:`Equilibrium` and never asks which family it has::

    system = build_system(load_aircraft("uav"))        # or "patil_wing", a user's TOML
    eq = system.equilibrium(speed=59.0, rho=0.0789)
    lin = system.linearise(eq)                          # casgla.linearise.LinearModel
    outs = system.outputs(eq)                           # named nonlinear outputs

The families live side by side: :class:`casgla.wing.system.WingSystem` (the structure
clamped at its root node, the air moving past it at a root angle of attack) and
:class:`casgla.flight.system.FlightSystem` (level-flight trim, thrust and the trim surface
held at their trim values).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import casadi as ca
import numpy as np

from casgla.aircraft import Aircraft
from casgla.assembly import AssembledDAE
from casgla.linearise import LinearModel

__all__ = ["AeroelasticSystem", "Equilibrium", "Output", "build_system", "family_of",
           "output_names", "output_rows"]


@dataclass(frozen=True)
class Output:
    """A named nonlinear output of the model.

    Attributes
    ----------
    name : str
    unit : str
    description : str
    function : casadi.Function
        ``(x, par) -> value`` (absolute value; SX, callable with MX).
    """

    name: str
    unit: str
    description: str
    function: ca.Function

    def value(self, x: np.ndarray, par: np.ndarray) -> float:
        return float(self.function(x, par))

    def series(self, X: np.ndarray, par: np.ndarray) -> np.ndarray:
        """Values along a trajectory ``X`` (nt, n_x)."""
        f = self.function.map(X.shape[0])
        return np.asarray(f(X.T, np.repeat(np.asarray(par)[:, None], X.shape[0], axis=1))
                          ).ravel()

    def row(self, x: np.ndarray, par: np.ndarray) -> np.ndarray:
        """Linear output row ``d value / dx`` at ``x`` (n_x,)."""
        xs = ca.SX.sym("x", x.size)
        ps = ca.SX.sym("p", np.size(par))
        jac = ca.Function("row", [xs, ps], [ca.jacobian(self.function(xs, ps), xs)])
        return np.asarray(jac(x, par)).ravel()


@dataclass(frozen=True)
class Equilibrium:
    """An equilibrium of either family.

    Attributes
    ----------
    family : str
        ``"wing"`` or ``"flight"``.
    x : ndarray (n_x,)
        State (nodal rotations re-based: ``psi = 0``).
    u : ndarray (n_u,)
        Held inputs: surface angles (rates and accelerations 0), thrust (flight).
    par : ndarray
        Assembly parameters (:meth:`casgla.assembly.DAELayout.par`).
    speed, rho, gravity, aoa : float
        Flight condition [m/s, kg/m^3, m/s^2, rad] (``aoa``: root angle of attack of a
        clamped wing, trimmed body angle of attack in free flight).
    trim : TrimResult or FlightTrim
        The family's own result (residuals, iterations, continuation).
    info : dict
        Family-specific figures (trim-surface angle, thrust, static tip deflection).
    """

    family: str
    x: np.ndarray
    u: np.ndarray
    par: np.ndarray
    speed: float
    rho: float
    gravity: float
    aoa: float
    trim: Any
    info: dict = field(default_factory=dict)

    @property
    def qr(self) -> np.ndarray:
        return self.trim.qr


@runtime_checkable
class AeroelasticSystem(Protocol):
    """What the GLA loop needs of a model family."""

    family: str
    aircraft: Aircraft
    assembled: AssembledDAE
    strip_le_x: np.ndarray
    surface_names: tuple[str, ...]
    rate_states: np.ndarray
    model: Any

    def equilibrium(self, **condition: Any) -> Equilibrium: ...

    def linearise(self, eq: Equilibrium) -> LinearModel: ...

    def outputs(self, eq: Equilibrium) -> dict[str, Output]: ...


def output_rows(outputs: dict[str, Output], eq: Equilibrium) -> np.ndarray:
    """Linear output rows (n_outputs, n_x) of named outputs at ``eq``, in their order."""
    return np.vstack([o.row(eq.x, eq.par) for o in outputs.values()])


def family_of(aircraft: Aircraft) -> str:
    """``"flight"`` for a free aircraft (``[boundary] type = "free"``) with thrust, else
    ``"wing"`` (clamped at its boundary node)."""
    return "flight" if aircraft.boundary == "free" and aircraft.thrust else "wing"


def output_names(family: str) -> tuple[str, ...]:
    """Names of the outputs of a family's systems (``AeroelasticSystem.outputs``)."""
    if family == "wing":
        from casgla.wing.system import WingSystem

        return WingSystem.OUTPUT_NAMES
    if family == "flight":
        from casgla.flight.system import FlightSystem

        return FlightSystem.OUTPUT_NAMES
    raise ValueError(f"family: must be 'wing' or 'flight', got {family!r}")


def build_system(aircraft: Aircraft, *, family: str | None = None, **options: Any
                 ) -> AeroelasticSystem:
    """The system of ``aircraft`` in its family (default :func:`family_of`).

    Parameters
    ----------
    aircraft : Aircraft
    family : {"wing", "flight"}, optional
        ``"wing"`` clamps any definition at its boundary node (a free aircraft's reference
        node held fixed); ``"flight"`` needs a free definition with thrust.
    **options
        Passed to the family's model builder (``profile_drag``, ``lift_axis``, ``use_c``).
    """
    fam = family_of(aircraft) if family is None else family
    if fam == "wing":
        from casgla.wing.system import WingSystem

        return WingSystem(aircraft, **options)
    if fam == "flight":
        if not aircraft.thrust:
            raise ValueError(f"family: 'flight' needs thrust points; model {aircraft.name!r} "
                             f"has none (use family='wing' to clamp it)")
        from casgla.flight.system import FlightSystem

        return FlightSystem(aircraft, **options)
    raise ValueError(f"family: must be 'wing' or 'flight', got {family!r}")


# --------------------------------------------------------------------------------------
# output builders shared by the families
# --------------------------------------------------------------------------------------
def _syms(n_x: int, n_par: int) -> tuple[ca.SX, ca.SX]:
    return ca.SX.sym("x", n_x), ca.SX.sym("p", n_par)


def expression_output(name: str, unit: str, description: str, n_x: int, n_par: int,
                      expr) -> Output:
    """An output ``expr(x, par)`` (a callable building an SX expression)."""
    x, p = _syms(n_x, n_par)
    return Output(name, unit, description,
                  ca.Function(name, [x, p], [expr(x, p)], ["x", "par"], ["value"]))


def state_output(name: str, unit: str, description: str, n_x: int, n_par: int,
                 index: int) -> Output:
    """The state ``x[index]``."""
    return expression_output(name, unit, description, n_x, n_par, lambda x, p: x[index])


def tip_z_output(beam, axes, n_x: int, n_par: int) -> Output:
    """Vertical (body z) position of the tip of the wing ``axes``
    (:class:`casgla.outputs.WingAxes`) [m]: relative to the body in free flight (the
    structural coordinates are body-frame coordinates)."""
    return state_output("tip_z", "m", f"vertical position of the tip of {axes.beam} (node "
                        f"{axes.tip_node}), body axes", n_x, n_par,
                        beam.dofs.node_slice(axes.tip_node).start + 2)


def twist_output(beam, axes, qr: np.ndarray, n_x: int, n_par: int) -> Output:
    """Tip twist of the wing ``axes`` [rad], nose up, measured from the equilibrium's nodal
    frames ``qr`` (whose rotation vectors are zero): the rotation increment about the
    deformed nose-up axis (:func:`casgla.outputs.tip_twist_row`)."""
    from casgla.outputs import tip_twist_row

    row = ca.DM(tip_twist_row(beam, axes, qr))
    return expression_output("tip_twist", "rad", f"tip twist of {axes.beam} about its "
                             f"deformed nose-up axis, from the equilibrium", n_x, n_par,
                             lambda x, p: ca.dot(row, x[: beam.n]))


def root_moment_output(beam, axes, n_x: int, n_par: int) -> Output:
    """Root bending moment of the wing ``axes`` [N m] from its root element's strains, about
    the root chord axis, tip-up positive on either wing (:mod:`casgla.outputs`)."""
    from casgla.outputs import root_moment_map

    ac = beam.aircraft
    row = ca.DM(root_moment_map(beam, axes)).T
    e = axes.root_element

    def expr(x, p):
        gam, kap = beam.strains(x[: beam.n], p[: 4 * ac.n_nodes])
        return row @ ca.vertcat(gam[:, e], kap[:, e])

    return expression_output("root_moment", "N m", f"root bending moment of {axes.beam} "
                             f"(about the root chord axis, tip up positive)", n_x, n_par,
                             expr)
