"""Result types and errors shared by the synthesis strategies."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Protocol

import control as ct
import numpy as np


class SynthesisError(RuntimeError):
    """A synthesis failed; ``diagnostics`` says why (solver status, residuals, bounds)."""

    def __init__(self, message: str, diagnostics: Mapping[str, Any] | None = None):
        super().__init__(message)
        self.diagnostics = dict(diagnostics or {})


class VerificationError(SynthesisError):
    """The closed loop of a returned controller does not meet its reported γ.

    Attributes
    ----------
    method : str
        Strategy name.
    gamma_reported : float
        γ the method claimed [-].
    gamma_verified : float
        Closed-loop H∞ norm recomputed by :func:`casgla.control.norms.hinf_norm` [-]
        (inf when the loop is unstable).
    system : control.StateSpace
        The rejected controller, kept for inspection.
    """

    def __init__(self, message: str, *, method: str, gamma_reported: float,
                 gamma_verified: float, system: ct.StateSpace,
                 diagnostics: Mapping[str, Any] | None = None):
        super().__init__(message, diagnostics)
        self.method = method
        self.gamma_reported = float(gamma_reported)
        self.gamma_verified = float(gamma_verified)
        self.system = system


def frozen_mapping(d: Mapping[str, Any] | None) -> Mapping[str, Any]:
    """Read-only view of a copy of ``d`` (for diagnostics inside frozen dataclasses)."""
    return MappingProxyType(dict(d or {}))


@dataclass(frozen=True)
class RawDesign:
    """What a strategy returns before the common verification in ``synthesise``.

    Attributes
    ----------
    Ak, Bk, Ck, Dk : numpy.ndarray
        Controller matrices, shapes (k, k), (k, n_y), (n_u, k), (n_u, n_y); the controller
        input order is the plant's ``y`` names, its output order the plant's ``u`` names;
        ``u = K y`` (lower LFT, positive feedback).
    gamma : float
        γ the method claims for this controller on the verified channels [-].
    gamma_optimal : float or None
        The method's estimate of the optimal γ* (e.g. the bisection's feasible bound; the
        controller is built slightly above it for conditioning); default ``gamma``.
    diagnostics : Mapping
        Method-specific information (bounds, iterations, solver status).
    w, z : tuple of str or None
        Channels on which ``gamma`` is claimed (default: all of the plant's w and z).
    plant : GeneralisedPlant or None
        Plant on which ``gamma`` is claimed, when it differs from the one passed to
        ``synthesise`` (e.g. a weighted plant); the controller is then verified on it.
    certificate : tuple of numpy.ndarray or None
        The Riccati route's ``(X∞, Y∞)`` in the plant's state coordinates (of the
        regularised plant after an ε-continuation), used by the LMI to choose coordinates;
        not part of the verified result.
    """

    Ak: np.ndarray
    Bk: np.ndarray
    Ck: np.ndarray
    Dk: np.ndarray
    gamma: float
    diagnostics: Mapping[str, Any] = field(default_factory=dict)
    gamma_optimal: float | None = None
    w: tuple[str, ...] | None = None
    z: tuple[str, ...] | None = None
    plant: Any = None
    certificate: Any = None


class Strategy(Protocol):
    """A synthesis method: ``design(plant)`` returns a :class:`RawDesign` or raises."""

    method: str

    def design(self, plant: Any) -> RawDesign:  # pragma: no cover - protocol
        ...


@dataclass(frozen=True)
class Controller:
    """A verified H∞ controller.

    Attributes
    ----------
    system : control.StateSpace
        Controller ``u = K(s) y``; inputs named as the plant's measurements, outputs as
        its control inputs.
    gamma_reported : float
        Bound the method claims, ``||F_l(P, K)||∞ < gamma_reported`` [-].
    gamma_verified : float
        Closed-loop H∞ norm recomputed independently (Hamiltonian bisection with a grid
        cross-check) [-].
    gamma_optimal : float
        The method's estimate of the optimal γ* of the problem [-]; the controller is built
        at ``gamma_reported >= gamma_optimal`` (a small margin keeps it well conditioned).
    closed_loop : control.StateSpace
        ``F_l(P, K)`` on the verified channels (named w inputs, z outputs).
    closed_loop_poles : numpy.ndarray
        Closed-loop eigenvalues, shape (n + k,) [rad/s].
    solve_time : float
        Wall time of the design, excluding verification [s].
    method : str
        Strategy name (``"riccati"``, ``"hinfsyn"``, ``"lmi"``, ``"constrained-lmi"``, ...).
    diagnostics : Mapping
        Read-only method details (bounds, iterations, solver status, verification).
    """

    system: ct.StateSpace
    gamma_reported: float
    gamma_verified: float
    gamma_optimal: float
    closed_loop: ct.StateSpace
    closed_loop_poles: np.ndarray
    solve_time: float
    method: str
    diagnostics: Mapping[str, Any] = field(default_factory=lambda: frozen_mapping({}))

    @property
    def order(self) -> int:
        """Number of controller states."""
        return int(self.system.nstates)

    @property
    def inputs(self) -> tuple[str, ...]:
        """Measurement names the controller reads."""
        return tuple(self.system.input_labels)

    @property
    def outputs(self) -> tuple[str, ...]:
        """Control-input names the controller drives."""
        return tuple(self.system.output_labels)

    def save(self, path: str | Path) -> Path:
        """Write ``<path>.npz`` (matrices) and ``<path>.json`` (names, γ, diagnostics)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        K, L = self.system, self.closed_loop
        np.savez(path.with_suffix(".npz"), A=K.A, B=K.B, C=K.C, D=K.D, LA=L.A, LB=L.B,
                 LC=L.C, LD=L.D, poles=self.closed_loop_poles)
        meta = {"inputs": list(K.input_labels), "outputs": list(K.output_labels),
                "cl_inputs": list(L.input_labels), "cl_outputs": list(L.output_labels),
                "gamma_reported": self.gamma_reported, "gamma_verified": self.gamma_verified,
                "gamma_optimal": self.gamma_optimal,
                "solve_time": self.solve_time, "method": self.method,
                "diagnostics": _jsonable(dict(self.diagnostics))}
        js = path.with_suffix(".json")
        js.write_text(json.dumps(meta, indent=1))
        return js

    @classmethod
    def load(cls, path: str | Path) -> Controller:
        """Read a controller written by :meth:`save`."""
        path = Path(path)
        meta = json.loads(path.with_suffix(".json").read_text())
        d = np.load(path.with_suffix(".npz"))
        K = ct.ss(d["A"], d["B"], d["C"], d["D"], inputs=meta["inputs"],
                  outputs=meta["outputs"], name="K")
        L = ct.ss(d["LA"], d["LB"], d["LC"], d["LD"], inputs=meta["cl_inputs"],
                  outputs=meta["cl_outputs"], name="F_l(P,K)")
        return cls(K, float(meta["gamma_reported"]), float(meta["gamma_verified"]),
                   float(meta["gamma_optimal"]), L,
                   np.asarray(d["poles"]), float(meta["solve_time"]), meta["method"],
                   frozen_mapping(meta["diagnostics"]))


def _jsonable(x: Any) -> Any:
    """Convert diagnostics to JSON types (arrays to lists, non-finite floats to strings)."""
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        if np.iscomplexobj(x):
            return {"real": _jsonable(x.real.tolist()), "imag": _jsonable(x.imag.tolist())}
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if np.isfinite(v) else str(v)
    if isinstance(x, (np.integer, int, bool, np.bool_)):
        return x.item() if hasattr(x, "item") else x
    if isinstance(x, complex):
        return {"real": x.real, "imag": x.imag}
    if x is None or isinstance(x, str):
        return x
    return repr(x)
