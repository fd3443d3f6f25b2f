"""Index-1 DAE time integration with CasADi IDAS.

Second-order structural systems ``R(q, qd, qdd, t) = 0`` are integrated in the semi-explicit
form ``x = [q, qd, aero...]``, ``q' = qd``, ``qd' = a``, with the accelerations ``a`` as
algebraic states and ``0 = R(q, qd, a, t)`` as the algebraic equation: the mass matrix
stays an operator, never inverted (DESIGN.md section 2).

**A run is one IDAS call, never split** (not even to report progress). A restart in the
middle of a run starts BDF at order 1 from the state derivatives CasADi is given (zeros,
``init_xdot``), inconsistent wherever the state moves; the kick excites the stiff, almost
undamped axial/shear modes of the beams, which IDAS then resolves step by step. Measured
with pieces of 100 samples: the 48-element Patil wing, 10 s open loop, takes 495 steps and
1.5 s in one run and had not finished after 13 min in pieces; with consistent
``init_xdot`` at every restart the fifth piece still took 50 000 steps; a 6-element swept
wing took 449k steps after its first restart, 80 in one run.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["DAEResult", "integrate_dae"]


@dataclass(frozen=True)
class DAEResult:
    """States on the output grid.

    Attributes
    ----------
    t : ndarray, shape (nt,)
    x : ndarray, shape (nt, nx)
        Differential states.
    z : ndarray, shape (nt, nz)
        Algebraic states.
    stats : dict
        Integrator statistics (steps, residual evaluations, ...).
    """

    t: np.ndarray
    x: np.ndarray
    z: np.ndarray
    stats: dict


def integrate_dae(x: ca.SX | ca.MX, z: ca.SX | ca.MX, p: ca.SX | ca.MX, ode, alg,
                  t_grid: np.ndarray, x0: np.ndarray, z0: np.ndarray, p_val: np.ndarray, *,
                  rtol: float, atol: float, t: ca.SX | ca.MX | None = None,
                  max_step: float | None = None, linear_solver: str = "csparse",
                  calc_ic: bool = False, max_order: int = 2, jit: bool = False,
                  progress=None) -> DAEResult:
    """Integrate ``x' = ode(t, x, z, p)``, ``0 = alg(t, x, z, p)`` with IDAS.

    Parameters
    ----------
    x, z, p, t : casadi symbols
        Differential, algebraic states, parameters, and time (optional).
    ode, alg : casadi expressions
    t_grid : ndarray, shape (nt,)
        Output times [s], increasing, ``t_grid[0]`` the initial time.
    x0, z0 : ndarray
        Initial differential states and consistent algebraic states (IDAS refines them;
        the row of the output at ``t_grid[0]`` repeats the values given).
    p_val : ndarray
        Parameter values.
    rtol, atol : float
        Relative and absolute tolerances (required: they set the accuracy).
    max_step : float, optional
        Largest internal step [s] (use to resolve short inputs such as gusts).
    max_order : int
        Largest BDF order (1..5); 2 keeps the method A-stable.
    jit : bool
        Just-in-time compile the DAE functions with the system C compiler (``cc``).
    calc_ic : bool
        Let IDAS correct ``z0``; off by default because callers pass consistent values.
    progress : casgla.io.Progress, optional
        Told the start and the end of the run. The run is one IDAS call: a restart in the
        middle costs far more than the run (module docstring).

    Raises
    ------
    RuntimeError
        If IDAS fails or the solution contains non-finite values.
    """
    t_grid = np.asarray(t_grid, dtype=float)
    if t_grid.ndim != 1 or t_grid.size < 2 or np.any(np.diff(t_grid) <= 0):
        raise ValueError("t_grid: need >= 2 strictly increasing times [s]")
    for name, v in (("rtol", rtol), ("atol", atol)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name}: must be > 0, got {v}")
    dae = {"x": x, "z": z, "p": p, "ode": ode, "alg": alg}
    if t is not None:
        dae["t"] = t
    opts = {"abstol": atol, "reltol": rtol, "linear_solver": linear_solver,
            "max_num_steps": MAX_STEPS_PER_OUTPUT, "calc_ic": calc_ic,
            # accelerations are algebraic: keep them out of the local error test (their
            # scale is set by stiff axial/shear modes and would stall the step size)
            "suppress_algebraic": True,
            # BDF orders > 2 are not A-stable: undamped stiff axial/shear modes near the
            # imaginary axis would force tiny steps; BDF2 is A-stable
            "max_order": max_order}
    if jit:
        # compile the DAE residual and its Jacobians with the system C compiler
        opts.update({"jit": True, "compiler": "shell",
                     "jit_options": {"flags": ["-O1"], "verbose": False}})
    if max_step is not None:
        opts["max_step_size"] = float(max_step)
    F = ca.integrator("idas", "idas", dae, float(t_grid[0]), t_grid[1:].tolist(), opts)
    xf, zf, stats = _call(F, t_grid, x0, z0, p_val, progress, "IDAS failed")
    if not (np.all(np.isfinite(xf)) and np.all(np.isfinite(zf))):
        raise RuntimeError("IDAS returned non-finite states")
    xs = np.vstack([np.asarray(x0, dtype=float).ravel(), xf])
    zs = np.vstack([np.asarray(z0, dtype=float).ravel(), zf])
    return DAEResult(t_grid, xs, zs, stats)


# --------------------------------------------------------------------------------------
# DAEs built on an assembled model, with an explicit sparse Jacobian
# --------------------------------------------------------------------------------------
#: Most IDAS steps between two output times. A healthy run takes a few to a few hundred;
#: when the step collapses (a fast stiff part resolved step by step, e.g. a fast
#: anti-windup observer at the limiter, at steps of ~1e-8 s) the run fails with a diagnosis
#: after this many steps instead of crawling for hours. Read when an integrator is built.
MAX_STEPS_PER_OUTPUT = 50_000

#: IDAS options shared by every integrator of the project (see :func:`integrate_dae`).
IDAS_OPTIONS = {"linear_solver": "csparse", "max_num_steps": MAX_STEPS_PER_OUTPUT,
                "calc_ic": False,
                # accelerations are algebraic: keep them out of the local error test (their
                # scale is set by stiff axial/shear modes and would stall the step size)
                "suppress_algebraic": True,
                # BDF orders > 2 are not A-stable: undamped stiff axial/shear modes near the
                # imaginary axis would force tiny steps; BDF2 is A-stable
                "max_order": 2,
                # differentiate the DAE in one sweep of all directions: the assembled
                # residual's custom Jacobian is then evaluated once per IDAS Jacobian (with
                # CasADi's default of 64 directions per sweep it was evaluated 9 times on the
                # UAV: 158 ms instead of 18 ms)
                "common_options": {"helper_options": {"max_num_dir": 1 << 20}}}


def _call(F: ca.Function, t_grid: np.ndarray, x0, z0, p, progress, failed: str):
    """One IDAS call on the whole grid: ``(xf, zf, stats)``, the progress told the start
    and the end, a failure raised as ``RuntimeError(failed ...)`` with its diagnosis."""
    if progress is not None:
        progress.update(float(t_grid[0]), force=True)  # the start: IDAS is running
    try:
        out = F(x0=x0, z0=z0, p=p)
    except RuntimeError as exc:
        raise RuntimeError(f"{failed}{_diagnosis(exc)}: {exc}") from exc
    _honour_interrupt()
    if progress is not None:
        progress.update(float(t_grid[-1]), force=True)
        progress.close()
    return np.asarray(out["xf"]).T, np.asarray(out["zf"]).T, dict(F.stats())


def _honour_interrupt() -> None:
    """Raise KeyboardInterrupt if the command line's SIGINT handler fired during the run:
    CasADi turns the KeyboardInterrupt into a failed residual, which IDAS may treat as
    recoverable and step past, so a Ctrl-C can end in a completed run."""
    from casgla import _interrupt

    if _interrupt.FIRED.is_set():
        raise KeyboardInterrupt


def _diagnosis(exc: Exception) -> str:
    if "TOO_MUCH_WORK" not in str(exc):
        return ""
    return (f" [more than {MAX_STEPS_PER_OUTPUT} steps between two output times: the step "
            f"size collapsed on a fast, stiff part of the model resolved step by step, e.g. "
            f"an anti-windup observer far faster than its controller switching at the flap "
            f"limiter, or the beam's stiff axial/shear modes excited by an abrupt input "
            f"(docs/performance.md, 'What stalls the step size')]")


def wrapped_dae(inner, *, t: ca.MX, X: ca.MX, z: ca.MX, p: ca.MX, x, u, wg, par,
                extra_ode: ca.MX | None = None, name: str = "dae") -> ca.Function:
    """A DAE ``(t, x=X, z, p, u) -> (ode, alg, quad, zero)`` around an assembled model.

    ``X = [x, extra]`` are the differential states (the model's first), the model is
    evaluated at ``(x, z, u, wg, par)`` (MX expressions of ``t, X, z, p``) and
    ``extra' = extra_ode``. The model's residual carries its assembled sparse Jacobian
    (``custom_jacobian``), so IDAS differentiates only the small outer expressions and
    calls the model's Jacobian once per Jacobian evaluation (with :data:`IDAS_OPTIONS`:
    one sweep of all directions).

    Parameters
    ----------
    inner : casgla.assembly.AssembledDAE
    t, X, z, p : casadi.MX
        Symbols: time, differential states, algebraic states, parameters.
    x, u, wg, par : casadi.MX
        Arguments of the model as expressions of ``(t, X, z, p)``.
    extra_ode : casadi.MX, optional
        Rates of ``X[n_x:]``.
    """
    n_extra = X.numel() - inner.layout.n_x
    if extra_ode is None:
        extra_ode = ca.MX(0, 1)
    if extra_ode.numel() != n_extra:
        raise ValueError(f"extra_ode: {n_extra} rates needed, got {extra_ode.numel()}")
    ode_m, alg_m = inner.residual(x, z, u, wg, par)
    uu = ca.MX.sym("u", 0)
    ins, in_names = [t, X, z, p, uu], ["t", "x", "z", "p", "u"]
    outs = [ca.vertcat(ode_m, extra_ode), alg_m, ca.MX(0, 1), ca.MX(0, 1)]
    out_names = ["ode", "alg", "quad", "zero"]
    # The DAE's own Jacobian, by the chain rule through the model's assembled one. IDAS
    # differentiates its DAE in forward mode with one direction per state (the body's
    # dense rows and columns leave nothing to colour); without this Jacobian every
    # direction passes every node of the outer graph (18k operations per Jacobian on the
    # UAV, 3k with it; IDAS builds on a call of this function, :meth:`IDAS.integrator`)
    nx = inner.layout.n_x
    J = inner.jacobian(x, z, u, wg, par)   # d(ode_m, alg_m) / d(x, z, u, wg)
    V = ca.vertcat(x, z, u, wg)            # the model's arguments, outer expressions
    dV = [ca.jacobian(V, a) if a.numel() else None for a in ins]
    blocks, bnames = [], []
    for o, (out, onm) in enumerate(zip(outs, out_names, strict=True)):
        for a, anm, da in zip(ins, in_names, dV, strict=True):
            if o > 1 or da is None:
                blocks.append(ca.MX(out.numel(), a.numel()))
            elif o == 0:
                blocks.append(ca.vertcat(ca.mtimes(J[:nx, :], da),
                                         ca.jacobian(extra_ode, a)))
            else:
                blocks.append(ca.mtimes(J[nx:, :], da))
            bnames.append(f"jac_{onm}_{anm}")
    osyms = [ca.MX.sym(nm, out.sparsity()) for out, nm in zip(outs, out_names, strict=True)]
    cj = ca.Function(f"jac_{name}", ins + osyms, blocks, in_names + out_names, bnames)
    return ca.Function(name, ins, outs, in_names, out_names,
                       {"custom_jacobian": cj, "jac_penalty": 0, "never_inline": True})


class IDAS:
    """IDAS on a DAE function, built once per output grid and reused across runs.

    Parameters
    ----------
    dae : casadi.Function
        ``(t, x, z, p, u) -> (ode, alg, quad, zero)`` (e.g. :func:`wrapped_dae`).
    rtol, atol : float
        Tolerances (required: they set the accuracy).
    max_step : float, optional
        Largest internal step [s].
    max_order : int
        Largest BDF order (2: A-stable, the default).
    """

    def __init__(self, dae: ca.Function, *, rtol: float, atol: float,
                 max_step: float | None = None, name: str = "idas", max_order: int = 2):
        for nm, v in (("rtol", rtol), ("atol", atol)):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{nm} [-]: integrator tolerance must be finite and > 0, got "
                                 f"{v!r}")
        if max_order not in (1, 2, 3, 4, 5):
            raise ValueError(f"max_order: BDF order must be 1..5, got {max_order!r}")
        self.dae, self.rtol, self.atol, self.max_step = dae, float(rtol), float(atol), max_step
        self.name, self.max_order = name, int(max_order)
        self._cache: dict[tuple, ca.Function] = {}

    def integrator(self, t_grid: np.ndarray) -> ca.Function:
        t_grid = np.asarray(t_grid, dtype=float)
        key = ("grid", t_grid.size, float(t_grid[0]), float(t_grid[-1]),
               hash(t_grid.tobytes()))
        if key not in self._cache:
            self._cache.clear()  # one grid at a time: integrators hold IDAS memory
            self._cache[key] = ca.integrator(self.name, "idas", self._expressions(),
                                             float(t_grid[0]), t_grid[1:].tolist(),
                                             self._opts())
        return self._cache[key]

    def _expressions(self) -> dict:
        """The DAE as expressions of one call of :attr:`dae`: IDAS then differentiates the
        call, through the function's own Jacobian (given as a function, IDAS works on its
        inlined graph and ignores it)."""
        f = self.dae
        t, x = ca.MX.sym("t"), ca.MX.sym("x", f.sparsity_in(1))
        z, p = ca.MX.sym("z", f.sparsity_in(2)), ca.MX.sym("p", f.sparsity_in(3))
        ode, alg, *_ = f(t, x, z, p, ca.MX(f.sparsity_in(4)))
        return {"t": t, "x": x, "z": z, "p": p, "ode": ode, "alg": alg}

    def _opts(self) -> dict:
        # the step cap as it is now (a module setting a caller may change)
        opts = dict(IDAS_OPTIONS, abstol=self.atol, reltol=self.rtol, max_order=self.max_order,
                    max_num_steps=MAX_STEPS_PER_OUTPUT)
        if self.max_step is not None:
            opts["max_step_size"] = float(self.max_step)
        return opts

    def run(self, t_grid: np.ndarray, x0: np.ndarray, z0: np.ndarray, p: np.ndarray, *,
            progress=None) -> DAEResult:
        """Integrate from ``(x0, z0)`` (consistent) with parameters ``p``.

        ``progress`` (a :class:`casgla.io.Progress`): told the start and the end of the
        run. The run is one IDAS call (a restart in the middle costs far more than the
        run: module docstring).

        Raises
        ------
        RuntimeError
            If IDAS fails or returns non-finite states.
        """
        t_grid = np.asarray(t_grid, dtype=float)
        if t_grid.ndim != 1 or t_grid.size < 2 or np.any(np.diff(t_grid) <= 0):
            raise ValueError("t_grid [s]: need >= 2 strictly increasing times")
        x0 = np.asarray(x0, dtype=float).ravel()
        z0 = np.asarray(z0, dtype=float).ravel()
        xf, zf, stats = _call(self.integrator(t_grid), t_grid, x0, z0, p, progress,
                              f"IDAS failed ({self.name})")
        if not (np.all(np.isfinite(xf)) and np.all(np.isfinite(zf))):
            raise RuntimeError(f"IDAS returned non-finite states ({self.name})")
        return DAEResult(t_grid, np.vstack([x0, xf]), np.vstack([z0, zf]), stats)
