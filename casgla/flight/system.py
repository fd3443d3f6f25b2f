"""The free-flying aircraft as an :class:`casgla.system.AeroelasticSystem`."""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from casgla.aircraft import Aircraft
from casgla.beam.rotations import quat_normalised, rotmat_from_quat
from casgla.flight.model import FreeFlightModel, build_free_flight
from casgla.flight.trim import FlightTrim, trim_flight, wing_tip_node
from casgla.linearise import LinearModel, descriptor_form
from casgla.outputs import beam_of_node, wing_axes
from casgla.system import (
    Equilibrium,
    Output,
    expression_output,
    output_rows,
    root_moment_output,
    state_output,
    tip_z_output,
)

__all__ = ["FlightSystem"]


class FlightSystem:
    """A free-flying flexible aircraft in level flight.

    The equilibrium is the level-flight trim (:func:`casgla.flight.trim.trim_flight`):
    thrust and the trim surface are held at their trim values; the other surfaces (the GLA
    flaps) at zero unless given.

    Parameters
    ----------
    aircraft : Aircraft
        A free definition with thrust and a trim surface.
    **options
        :func:`casgla.flight.model.build_free_flight` options (``profile_drag``,
        ``lift_axis``, ``use_c``, ``quat_stabilisation``).
    """

    family = "flight"
    #: Names of :meth:`outputs` (known before a model is built).
    OUTPUT_NAMES = ("tip_z", "root_moment", "pitch_rate", "v_z", "climb_rate", "pitch")

    def __init__(self, aircraft: Aircraft, **options: Any):
        self.model: FreeFlightModel = build_free_flight(aircraft, **options)
        self.aircraft = aircraft
        self.assembled = self.model.assembled
        self.strip_le_x = self.model.strip_le_x
        self.surface_names = tuple(aircraft.aero.surface_names)
        s = self.model.slices()
        self.rate_states = np.concatenate([np.arange(s["qd"].start, s["qd"].stop),
                                           np.arange(s["v"].start, s["w"].stop)])

    def equilibrium(self, *, speed: float, rho: float, gravity: bool | float = True,
                    aoa: float | None = None, trim_surface: str | None = None,
                    controls: dict | None = None, steps: int = 2,
                    start: Equilibrium | None = None) -> Equilibrium:
        """Level-flight trim at ``speed`` [m/s], ``rho`` [kg/m^3]. ``aoa`` is not an input in
        free flight (the trim finds it); given, it is only the initial guess's check."""
        del aoa
        tr = trim_flight(self.model, speed=speed, rho=rho, gravity=gravity,
                         trim_surface=trim_surface, controls=controls, steps=steps,
                         start=None if start is None else start.trim)
        return self._wrap(tr)

    def _wrap(self, tr: FlightTrim) -> Equilibrium:
        par = self.model.par(tr.params, tr.qr)
        return Equilibrium("flight", tr.x, tr.u, par, tr.speed, tr.rho, tr.gravity, tr.aoa,
                           tr, {"tip_deflection": tr.tip_deflection, "tip_node": tr.tip_node,
                                "thrust": tr.thrust, "controls": dict(tr.controls),
                                "trim_surface": tr.trim_surface,
                                "residual": float(tr.residual_norm)})

    def outputs(self, eq: Equilibrium) -> dict[str, Output]:
        """``tip_z`` (wing tip relative to the body) [m], ``root_moment`` [N m],
        ``pitch_rate`` [rad/s], ``v_z`` (body z velocity of the origin) [m/s],
        ``climb_rate`` (inertial vertical velocity of the origin, up positive) [m/s],
        ``pitch`` (attitude, nose up) [rad]. The altitude is the integral of the climb rate
        (the inertial position feeds nothing and is left out of the reduced models)."""
        m, ac = self.model, self.aircraft
        nx, npar = m.n_x, self.assembled.layout.n_par
        s = m.slices()
        axes = wing_axes(ac, beam_of_node(ac, wing_tip_node(m)))
        q0 = s["quat"].start

        v0 = s["v"].start

        def pitch(x, p):
            qq = x[q0:q0 + 4]
            return ca.asin(2 * (qq[0] * qq[2] - qq[1] * qq[3]) / ca.dot(qq, qq))

        def climb(x, p):
            qq = x[q0:q0 + 4]
            return (rotmat_from_quat(quat_normalised(qq)) @ x[v0:v0 + 3])[2]

        return {"tip_z": tip_z_output(m.beam, axes, nx, npar),
                "root_moment": root_moment_output(m.beam, axes, nx, npar),
                "pitch_rate": state_output("pitch_rate", "rad/s", "body pitch rate", nx, npar,
                                           s["w"].start + 1),
                "v_z": state_output("v_z", "m/s", "body z velocity of the origin", nx, npar,
                                    s["v"].start + 2),
                "climb_rate": expression_output("climb_rate", "m/s", "inertial vertical "
                                                "velocity of the body origin (up)", nx, npar,
                                                climb),
                "pitch": expression_output("pitch", "rad", "pitch attitude (nose up)", nx,
                                           npar, pitch)}

    def linearise(self, eq: Equilibrium) -> LinearModel:
        """Descriptor linearisation from the assembled Jacobian (control columns: surfaces;
        the thrust is held); outputs :meth:`outputs`."""
        asm = self.assembled
        lay = asm.layout
        J = asm.jacobian_csc(eq.x, np.zeros(lay.n_z), eq.u, np.zeros(lay.n_strips), eq.par)
        E, A, B, Bg = descriptor_form(J, lay.n_x, lay.n_z, lay.n_u, self.rate_states)
        outs = self.outputs(eq)
        ns = lay.n_surfaces
        return LinearModel(E, A, B[:, :ns], B[:, ns:2 * ns], B[:, 2 * ns:3 * ns], Bg,
                           output_rows(outs, eq), tuple(outs), eq.trim)
