"""The clamped-wing family: a structure clamped at its root node, the air moving past it.

:class:`casgla.wing.system.WingSystem` meets :class:`casgla.system.AeroelasticSystem`;
its stages are :mod:`casgla.model` (coupled model), :mod:`casgla.trim` (static aeroelastic
equilibrium), :mod:`casgla.linearise` and :mod:`casgla.simulate`.
"""

from casgla.wing.system import WingSystem

__all__ = ["WingSystem"]
