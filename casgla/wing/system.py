"""The clamped wing as an :class:`casgla.system.AeroelasticSystem`."""

from __future__ import annotations

from typing import Any

import numpy as np

from casgla.aircraft import Aircraft
from casgla.linearise import LinearModel, descriptor_form
from casgla.model import CoupledModel, build_coupled
from casgla.outputs import wing_axes
from casgla.system import (
    Equilibrium,
    Output,
    output_rows,
    root_moment_output,
    tip_z_output,
    twist_output,
)
from casgla.trim import TrimResult, static_equilibrium

__all__ = ["WingSystem"]


class WingSystem:
    """A clamped wing (any aircraft definition held at its boundary node).

    Parameters
    ----------
    aircraft : Aircraft
    **options
        :func:`casgla.model.build_coupled` options (``profile_drag``, ``lift_axis``,
        ``use_c``).
    """

    family = "wing"
    #: Names of :meth:`outputs` (known before a model is built).
    OUTPUT_NAMES = ("tip_z", "tip_twist", "root_moment")

    def __init__(self, aircraft: Aircraft, **options: Any):
        self.model: CoupledModel = build_coupled(aircraft, **options)
        self.aircraft = aircraft
        self.assembled = self.model.assembled
        self.strip_le_x = self.model.strip_le_x
        self.surface_names = tuple(aircraft.aero.surface_names)
        n = self.model.n_q
        self.rate_states = n + np.arange(n)

    def equilibrium(self, *, speed: float, rho: float, aoa: float = 0.0,
                    gravity: bool | float = False, flap: np.ndarray | None = None,
                    steps: int = 2, start: Equilibrium | None = None) -> Equilibrium:
        """Static aeroelastic equilibrium (:func:`casgla.trim.static_equilibrium`) at the
        root angle of attack ``aoa`` [rad], flaps held at ``flap`` [rad]."""
        tr = static_equilibrium(self.model, speed=speed, rho=rho, aoa=aoa, gravity=gravity,
                                flap=flap, steps=steps,
                                start=None if start is None else start.trim)
        return self._wrap(tr)

    def _wrap(self, tr: TrimResult) -> Equilibrium:
        m = self.model
        par = m.par(tr.params, tr.qr, tr.gravity)
        tip = m.aircraft.tip_node()
        return Equilibrium("wing", tr.x, tr.u, par, float(tr.params[0]), float(tr.params[1]),
                           float(tr.gravity), float(tr.params[2]), tr,
                           {"tip_deflection": float(tr.tip_displacement(m)[2]),
                            "tip_node": int(tip), "residual": float(tr.residual_norm)})

    def outputs(self, eq: Equilibrium) -> dict[str, Output]:
        """``tip_z`` [m], ``tip_twist`` [rad], ``root_moment`` [N m] of the first beam, in
        wing axes (:mod:`casgla.outputs`: a left wing reads like a right wing)."""
        m = self.model
        nx, npar = m.n_x, self.assembled.layout.n_par
        axes = wing_axes(self.aircraft)
        return {"tip_z": tip_z_output(m.beam, axes, nx, npar),
                "tip_twist": twist_output(m.beam, axes, eq.qr, nx, npar),
                "root_moment": root_moment_output(m.beam, axes, nx, npar)}

    def linearise(self, eq: Equilibrium) -> LinearModel:
        """Descriptor linearisation from the assembled Jacobian; outputs
        :meth:`outputs`."""
        asm = self.assembled
        lay = asm.layout
        J = asm.jacobian_csc(eq.x, np.zeros(lay.n_z), eq.u, np.zeros(lay.n_strips), eq.par)
        E, A, B, Bg = descriptor_form(J, lay.n_x, lay.n_z, lay.n_u, self.rate_states)
        outs = self.outputs(eq)
        ns = lay.n_surfaces
        return LinearModel(E, A, B[:, :ns], B[:, ns:2 * ns], B[:, 2 * ns:3 * ns], Bg,
                           output_rows(outs, eq), tuple(outs), eq.trim)
