"""Study: three ways to meet flap magnitude, rate and hinge-moment limits (issue 16).

On one plant (the clamped Patil wing, ROM of the GLA pipeline, 1-cos gust of 1 % of U over
4 s, K_c = 1) the unconstrained LMI design sets the reference peaks ``δ_p``, ``δ̇_p`` of its
reduced closed loop under the gust; on a grid ``δ_max = f δ_p``, ``δ̇_max = g δ̇_p``
(f, g in ``FRACTIONS``) three controllers meet the limits:

* ``lmi_e2p`` — :class:`casgla.control.ConstrainedLMI`: min γ subject to energy-to-peak
  bounds on δ, δ̇ for every gust of the 1-cos gust's energy (hard, worst-case);
* ``weighted`` — :class:`casgla.control.WeightedLimits`: H∞ with the weights
  ``ρ √E / limit`` on δ, δ̇ appended to z, ρ by bisection (log scale) until the same
  worst-case peaks meet the limits (the weights are constant over frequency);
* ``saturated`` / ``saturated_aw`` — the unconstrained LMI controller with the actuator
  saturated in the loop (:func:`casgla.control.simulate_saturated`), without and with the
  observer anti-windup of :func:`casgla.control.observer_antiwindup`.

Every controller is simulated with the limits applied as saturation (for the first two
they should never engage). Parts:

* ``grid``: fronts of peak / RMS tip and peak root-moment reduction, γ, limit slack,
  worst-input check of the energy-to-peak bound;
* ``hinge``: hinge-moment limits (``ConstrainedLMI`` with the hinge bound alone);
* ``nonlinear``: selected grid points on the full nonlinear model (IDAS, the limiter of
  :mod:`casgla.gla.nonlinear`; for ``saturated_aw`` the observer with its poles capped at
  ``AW_POLE_CAP`` times the controller's, on the nonlinear model and its ROM alike):
  limits never exceeded, none latched, reductions vs ROM; a run that fails is recorded.

Usage: ``python studies/constrained_actuator/run.py [--part grid|hinge|nonlinear]
[--grid N | --fractions F ...] [--model patil_wing|uav] [--points F,G ...] [--skip NAME ...]
[--hinge-fractions H ...] [--jobs N] [--resume] [--force]`` (results in
``studies/constrained_actuator/results/``, the UAV's in ``results/uav/``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import control as ct
import numpy as np
from scipy.signal import lsim

from casgla.control import (
    LMI,
    ConstrainedLMI,
    SynthesisError,
    antiwindup_speeds,
    observer_antiwindup,
    one_minus_cosine,
    plant_from_matrices,
    simulate_saturated,
)
from casgla.control.constrained import _peak_rows, worst_case_peak, worst_peaks
from casgla.control.norms import controller_matrices, energy_to_peak
from casgla.gla.design import design, hinge_plant_row
from casgla.gla.nonlinear import NonlinearLoop
from casgla.gla.pipeline import GLACase, prepare
from casgla.io import write_json

OUT = Path(__file__).resolve().parent / "results"
FRACTIONS = (0.25, 0.4, 0.55, 0.7, 0.85, 1.0)
HINGE_FRACTIONS = (0.3, 0.6)
#: Grid points (f, g) confirmed on the full nonlinear model.
NONLINEAR_POINTS = ((0.4, 0.4), (0.7, 0.55), (0.25, 1.0), (1.0, 0.25))
#: Relaxation steps of ConstrainedLMI (its default is 3; 1 halves the design time on the
#: shared machine, at the price of more slack: each point's slack is reported).
MAX_RELAX = 1
#: Approaches the nonlinear part leaves out (``--skip``).
SKIP: frozenset = frozenset()
#: Anti-windup weight (observer_antiwindup): 1, its scale-invariant default, not tuned.
AW_WEIGHT = 1.0
#: The nonlinear part caps the observer's poles at this multiple of the controller's
#: fastest pole (observer_antiwindup max_pole): at weight 1 the observer is ~100 times
#: faster than the controller and IDAS's step collapses at the limiter at some points
#: ((0.25, 1.0) in one run, (0.7, 0.7) in another; docs/performance.md). The ROM grid
#: keeps weight 1 (its hard-limiter ODE has no such trouble).
AW_POLE_CAP = 10.0
#: The study's plants: the clamped Patil wing (default) and the free-flying UAV of the
#: main job (halved mesh, the paper's 1-cos gust of 14 % of U, flat design gust, K_c = 1).
CASES = {"patil_wing": GLACase(model="patil_wing", elements_scale=0.5,
                               amplitude_fraction=0.01, n_structural=3,
                               methods=("lmi", "constrained")),
         "uav": GLACase(model="uav", elements_scale=0.5, amplitude_fraction=0.14,
                        methods=("lmi", "constrained"))}
CASE = CASES["patil_wing"]
T_ON = 0.5
#: Weight scales of approach (b) [-] (factors of 2 over five decades).
RHO_SCAN = tuple(1e-2 * 2.0 ** np.arange(17))


def _setup():
    warnings.simplefilter("ignore", UserWarning)
    setup = prepare(CASE, log=print)
    return setup


def _eval_plant(d, setup):
    """The design plant with root moment and hinge moment appended to z (for reporting;
    they do not change the loop)."""
    P = d.plant
    b = P.blocks()
    m = setup.rom.m
    names = list(setup.rom.output_names)
    c_root = np.zeros(P.n_states)
    c_root[:m] = np.asarray(setup.rom.C)[names.index("root_moment")]
    c_h, d_h = hinge_plant_row(P, setup.hinge_rom, d.surface, speed=setup.eq.speed)
    C1 = np.vstack([b.C1, c_root, c_h])
    D12 = np.vstack([b.D12, [[0.0]], d_h[None, :]])
    D11 = np.vstack([b.D11, np.zeros((2, len(P.w)))])
    return plant_from_matrices(b.A, b.B1, b.B2, C1, b.C2, D11, D12, b.D21, b.D22, w=P.w,
                               u=P.u, z=P.z + ("z_root", "z_hinge"), y=P.y, states=P.states)


def _simulate(Pe, K, setup, *, delta_max=None, rate_max=None, aw=None):
    """1-cos response of the saturated linear loop (event location can fail where the
    command is tangent to zero at a release: the next integrator is tried then)."""
    c = setup.condition
    g = {Pe.w[0]: one_minus_cosine(c["amplitude"], c["duration"], T_ON)}
    t_final = T_ON + c["duration"] + CASE.settle
    err = None
    for method in ("LSODA", "Radau", "BDF"):
        try:
            s = simulate_saturated(Pe, K, g, t_final=t_final, rtol=1e-7, atol=1e-10,
                                   delta_max=delta_max, rate_max=rate_max, n_samples=2001,
                                   max_step=0.01, antiwindup=aw, method=method)
        except ValueError as exc:
            err = exc
            continue
        if s.status == "ok":
            return s
        err = RuntimeError(s.status)
    raise RuntimeError(f"saturated simulation failed with every integrator: {err}")


def _weighted(ref, setup, Pe, dm, rm):
    """Approach (b): H∞ (Riccati, ε-continuation to the singular optimum) on the plant with
    constant weights ``ρ/δ_max`` on δ and ``ρ/δ̇_max`` on δ̇ appended to z. The flap peaks
    are not monotone in ρ (the controller must move the flap to stabilise its own
    double-integrator actuator from the tip measurement, so the δ channel's H∞ gain has a
    floor and γ grows like ρ once it dominates), so ρ is scanned over RHO_SCAN and, of the
    designs whose unsaturated 1-cos peaks meet both limits, the one with the largest 1-cos
    tip-peak reduction is kept. Returns the design (a GLADesign) and its record."""
    from casgla.control import Riccati, closed_loop, hinf_norm, synthesise
    from casgla.control.constrained import _with_output_weights

    P = ref.plant
    specs = []
    for st, lim in (("delta", dm), ("delta_dot", rm)):
        c = np.zeros(P.n_states)
        c[P.state_index(st)] = 1.0
        specs.append((st, c, np.zeros(1), lim))
    rows = np.vstack([sp[1] for sp in specs] + [np.eye(P.n_states)[0] * 0.0])
    names = list(setup.rom.output_names)
    rows[2, :setup.rom.m] = np.asarray(setup.rom.C)[names.index("tip_z")]
    c = setup.condition
    tt = np.linspace(0.0, T_ON + c["duration"] + CASE.settle, 4001)
    wt = np.array([one_minus_cosine(c["amplitude"], c["duration"], T_ON)(x) for x in tt])
    sub = P.select(w=P.w, z=P.z[:1])
    log, best = [], None
    for rho in RHO_SCAN:
        Pw = _with_output_weights(P, specs, [rho / lim for *_, lim in specs])
        try:
            ctrl = synthesise(Pw, Riccati())
        except SynthesisError as exc:
            log.append({"rho": rho, "failed": str(exc)[:100]})
            continue
        # unsaturated 1-cos peaks of δ, δ̇, tip (lsim: exact for the piecewise-linear gust)
        A, B, Ce, De = _peak_rows(sub.blocks(), controller_matrices(P, ctrl.system), rows,
                                  np.zeros((3, 1)))
        _, e, _ = lsim((A, B, Ce, De), wt, tt)
        pk = np.max(np.abs(e), axis=0)
        ok = bool(pk[0] <= dm and pk[1] <= rm)
        log.append({"rho": rho, "ok": ok, "delta_ratio": pk[0] / dm, "rate_ratio": pk[1] / rm,
                    "tip_peak": pk[2], "gamma": float(ctrl.gamma_verified)})
        if ok and (best is None or pk[2] < best[2]):
            best = (rho, ctrl, pk[2])
    if best is None:
        worst = min(max(r["delta_ratio"], r["rate_ratio"]) for r in log if "ok" in r)
        return None, {"failed": "no rho meets both limits under the 1-cos gust",
                      "best_max_ratio": worst, "rho_log": log}
    rho, ctrl, _ = best
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g_orig = hinf_norm(closed_loop(P, ctrl.system)).value
    d = dataclasses.replace(ref, controller=ctrl, gamma=float(g_orig),
                            method="weighted-riccati", limits=(dm, rm))
    return d, {"gamma": float(g_orig), "gamma_weighted": float(ctrl.gamma_verified),
               "rho": float(rho), "rho_log": log, "order": ctrl.order}


def _rms(a, t):
    return float(np.sqrt(np.trapezoid(a * a, t) / (t[-1] - t[0])))


def _figures(s, open_s):
    t = s.t
    tip, tip0 = s["z_tip_z"], open_s["z_tip_z"]
    return {"tip_peak_reduction": 1 - np.abs(tip).max() / np.abs(tip0).max(),
            "tip_rms_reduction": 1 - _rms(tip, t) / _rms(tip0, t),
            "root_peak_reduction": 1 - np.abs(s["z_root"]).max()
            / np.abs(open_s["z_root"]).max(),
            "delta_peak": s.peak_delta, "rate_peak": s.peak_rate,
            "hinge_peak": float(np.abs(s["z_hinge"]).max()),
            "limited_fraction": s.limited_fraction, "n_events": s.n_events,
            "status": s.status}


def _worst_input_check(d, c, dd, energy):
    """Worst-case peak of ``e = c x + d u`` by the Gramian and by simulating the worst
    input of energy ``E`` (the time-reversed adjoint impulse response, Wilson 1989)."""
    P = d.plant
    sub = P.select(w=P.w, z=P.z[:1])
    K = controller_matrices(P, d.controller.system)
    A, B, Ce, De = _peak_rows(sub.blocks(), K, np.atleast_2d(c), np.atleast_2d(dd))
    lam = np.linalg.eigvals(A)
    decay = float(np.min(-lam.real))
    T = min(60.0, 12.0 / decay)
    # the worst input is smooth except near t = T; 0.1 ms resolves the loop's poles up to
    # 5e3 rad/s (faster controller poles are resolved only in the Gramian value)
    dt = max(1e-4, min(1e-3, 0.5 / float(np.max(np.abs(lam)))))
    tt = np.arange(0.0, T + 0.5 * dt, dt)
    # v(tau) = B^T exp(A^T tau) Ce^T by one lsim of the adjoint from its initial state
    _, v, _ = lsim((A.T, np.zeros((A.shape[0], 1)), B.T, np.zeros((B.shape[1], 1))),
                   np.zeros(tt.size), tt, X0=Ce.ravel())
    v = np.atleast_2d(v.T).T if v.ndim == 1 else v
    w = v[::-1]  # w(t) = v(T - t)
    en = float(np.trapezoid(np.sum(w * w, axis=1), tt))
    w = w * np.sqrt(energy / en)
    _, e, _ = lsim((A, B, Ce, De), w, tt)
    # the library's Gramian (Cholesky factor): a plain Lyapunov solve loses the diagonal to
    # cancellation on the UAV's loops, whose slowest poles are near -1e-4 1/s
    gram = float(np.sqrt(energy) * energy_to_peak((A, B, Ce, np.zeros((1, B.shape[1]))))[0])
    return {"gramian_peak": gram, "simulated_peak": float(np.max(np.abs(e))),
            "horizon_s": T, "dt_s": dt}


def _limit_checks(d, energy):
    P = d.plant
    out = {}
    for st in ("delta", "delta_dot"):
        c = np.zeros(P.n_states)
        c[P.state_index(st)] = 1.0
        out[st] = _worst_input_check(d, c, np.zeros(1), energy)
    return out


def _design_record(d, setup, energy):
    diag = dict(d.controller.diagnostics) if hasattr(d.controller, "diagnostics") else {}
    lims = diag.get("limits") or []
    return {"gamma": d.gamma, "order": d.controller.order,
            "limits": [{"output": r.state, "limit": r.limit, "worst_peak": r.worst_peak,
                        "slack": r.slack, "active": r.active} for r in lims],
            "formulation": diag.get("formulation"), "rho": diag.get("rho"),
            "gamma_unweighted": diag.get("gamma_unweighted")}


def _grid_point(setup, ref, Pe, open_s, aw, f: float, g: float, dm: float, rm: float) -> dict:
    """One grid point: the three approaches at ``δ_max = dm``, ``δ̇_max = rm``."""
    E = setup.condition["gust_energy"]
    opts = setup.design_options
    K0 = ref.controller.system
    pt = {"f": f, "g": g, "delta_max": dm, "rate_max": rm}
    t1 = time.perf_counter()
    try:
        d = design(setup.rom, method=ConstrainedLMI(delta_max=dm, rate_max=rm,
                                                    gust_energy=E,
                                                    max_relax=MAX_RELAX), **opts)
    except SynthesisError as exc:
        pt["lmi_e2p"] = {"failed": str(exc)[:300]}
        print(f"  ({f:.2f}, {g:.2f}) lmi_e2p: failed: {str(exc)[:120]}", flush=True)
    else:
        s = _simulate(Pe, d.controller.system, setup, delta_max=dm, rate_max=rm)
        pt["lmi_e2p"] = {**_design_record(d, setup, E), **_figures(s, open_s),
                         "worst_input": _limit_checks(d, E),
                         "design_time_s": time.perf_counter() - t1}
    t1 = time.perf_counter()
    dw, rec = _weighted(ref, setup, Pe, dm, rm)
    if dw is not None:
        s = _simulate(Pe, dw.controller.system, setup, delta_max=dm, rate_max=rm)
        rec.update(_figures(s, open_s))
        wp = worst_peaks(dw.plant, dw.controller.system, ["delta", "delta_dot"],
                         dw.plant.w, E)
        rec["worst"] = {"delta": float(wp[0]), "delta_dot": float(wp[1])}
    rec["design_time_s"] = time.perf_counter() - t1
    pt["weighted"] = rec
    for name in ("lmi_e2p", "weighted"):
        r = pt[name]
        if "tip_peak_reduction" in r:
            print(f"  ({f:.2f}, {g:.2f}) {name}: gamma {r['gamma']:.4f}, tip peak "
                  f"{100 * r['tip_peak_reduction']:.1f} %, {r['design_time_s']:.1f} s",
                  flush=True)
    for name, L in (("saturated", None), ("saturated_aw", aw)):
        s = _simulate(Pe, K0, setup, delta_max=dm, rate_max=rm, aw=L)
        pt[name] = {"gamma": ref.gamma, **_figures(s, open_s)}
    return pt


def _reference(setup):
    """The unconstrained LMI design and what the grid measures against: ``(ref, Pe,
    open_s, free, aw)`` (its evaluation plant, the open and closed ROM loops, the
    anti-windup gain)."""
    ref = design(setup.rom, method=LMI(), **setup.design_options)
    Pe = _eval_plant(ref, setup)
    Kz = ct.ss(np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)),
               inputs=list(ref.plant.y), outputs=list(ref.plant.u))
    open_s = _simulate(Pe, Kz, setup)
    free = _simulate(Pe, ref.controller.system, setup)
    return ref, Pe, open_s, free, observer_antiwindup(ref.controller.system, weight=AW_WEIGHT)


#: A grid worker's own setup and reference (built by _pool_init in each worker process).
_POOL: dict = {}


def _pool_init(model: str, gamma: float) -> None:
    global CASE
    warnings.simplefilter("ignore", UserWarning)
    CASE = CASES[model]
    setup = prepare(CASE, log=lambda *a, **k: None)
    ref, Pe, open_s, _, aw = _reference(setup)
    if not np.isclose(ref.gamma, gamma, rtol=1e-9):
        raise RuntimeError(f"grid worker: reference gamma {ref.gamma} differs from the "
                           f"parent's {gamma}")
    _POOL.update(setup=setup, ref=ref, Pe=Pe, open_s=open_s, aw=aw)


def _pool_point(fg: tuple[float, float, float, float]) -> dict:
    s = _POOL
    return _grid_point(s["setup"], s["ref"], s["Pe"], s["open_s"], s["aw"], *fg)


def part_grid(setup, n_grid: int | tuple, out: Path, force: bool, resume: bool = False,
              jobs: int = 1):
    """The grid: ``n_grid`` points per axis, or the given fractions (a tuple); ``jobs``
    worker processes (points are independent)."""
    E = setup.condition["gust_energy"]
    t0 = time.perf_counter()
    ref, Pe, open_s, free, aw = _reference(setup)
    dp, rp = free.peak_delta, free.peak_rate
    if isinstance(n_grid, tuple):
        fr = n_grid
    else:
        fr = FRACTIONS if n_grid == len(FRACTIONS) else tuple(np.linspace(0.25, 1.0, n_grid))
    res = {"case": CASE, "condition": setup.condition, "rom_m": setup.rom.m,
           "gust_energy": E, "reference": {"gamma": ref.gamma, **_figures(free, open_s),
                                           "worst": _limit_checks(ref, E)},
           "open": {"tip_peak": float(np.abs(open_s["z_tip_z"]).max()),
                    "hinge_peak": float(np.abs(open_s["z_hinge"]).max())},
           "fractions": list(fr), "aw_weight": AW_WEIGHT, "points": []}
    done = set()
    if resume and (out / "grid.json").exists():
        old = json.loads((out / "grid.json").read_text())
        # the reference peaks must be those of the interrupted run (the fractions are
        # relative to them)
        if not np.isclose(old["reference"]["delta_peak"], dp, rtol=1e-6):
            raise RuntimeError("resume: the reference design differs from the stored one")
        res["points"] = old["points"]
        res["resumed"] = len(old["points"])
        done = {(p["f"], p["g"]) for p in old["points"]}
    print(f"reference LMI: gamma {ref.gamma:.4f}, 1-cos peaks delta {np.rad2deg(dp):.3f} deg, "
          f"rate {np.rad2deg(rp):.3f} deg/s ({time.perf_counter() - t0:.1f} s)", flush=True)
    todo = [(f, g, f * dp, g * rp) for f in fr for g in fr if (f, g) not in done]

    def keep(pt):
        res["points"].append(pt)
        res["points"].sort(key=lambda q: (q["f"], q["g"]))
        write_json(out / "grid.json", res, force=True)

    if jobs <= 1:
        for fg in todo:
            keep(_grid_point(setup, ref, Pe, open_s, aw, *fg))
    else:
        # independent points in fresh worker processes, each building its own setup and
        # reference (a forked copy of this process can deadlock on the locks of its
        # BLAS and compiler threads); each result is saved as it comes, so --resume works
        # as in a serial run
        model = next(k for k, v in CASES.items() if v == CASE)
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_pool_init,
                                 initargs=(model, float(ref.gamma))) as ex:
            for fut in as_completed([ex.submit(_pool_point, fg) for fg in todo]):
                keep(fut.result())
        res["jobs"] = jobs
    res["wall_time_s"] = time.perf_counter() - t0
    write_json(out / "grid.json", res, force=True)
    return res


def part_hinge(setup, out: Path, force: bool, fractions: tuple = HINGE_FRACTIONS):
    E = setup.condition["gust_energy"]
    opts = setup.design_options
    ref = design(setup.rom, method=LMI(), **opts)
    Pe = _eval_plant(ref, setup)
    c, dd = hinge_plant_row(ref.plant, setup.hinge_rom, ref.surface,
                            speed=setup.eq.speed)
    worst = worst_case_peak(ref.plant, ref.controller.system, c, dd, energy=E)
    Kz = ct.ss(np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)),
               inputs=list(ref.plant.y), outputs=list(ref.plant.u))
    open_s = _simulate(Pe, Kz, setup)
    free = _simulate(Pe, ref.controller.system, setup)
    res = {"reference": {"gamma": ref.gamma, "hinge_worst": worst,
                         "hinge_worst_input": _worst_input_check(ref, c, dd, E),
                         **_figures(free, open_s)}, "points": []}
    # the flap limits far away (10x the reference worst-case peaks): only the hinge bound
    big = 10.0
    for h in fractions:
        t1 = time.perf_counter()
        strat = ConstrainedLMI(delta_max=big, rate_max=None, gust_energy=E)
        try:
            d = design(setup.rom, method=strat, **opts, hinge=setup.hinge_rom,
                       hinge_max=h * worst)
        except SynthesisError as exc:
            res["points"].append({"fraction": h, "failed": str(exc)[:300]})
            continue
        s = _simulate(Pe, d.controller.system, setup)
        c2, d2 = hinge_plant_row(d.plant, setup.hinge_rom, d.surface,
                                 speed=setup.eq.speed)
        res["points"].append({"fraction": h, "hinge_max": h * worst,
                              **_design_record(d, setup, E), **_figures(s, open_s),
                              "worst_input": _worst_input_check(d, c2, d2, E),
                              "design_time_s": time.perf_counter() - t1})
        print(f"  hinge {h:.2f} x worst: gamma {d.gamma:.4f} ({time.perf_counter() - t1:.1f} "
              f"s)", flush=True)
        write_json(out / "hinge.json", res, force=True)
    write_json(out / "hinge.json", res, force=True)
    return res


def part_nonlinear(setup, out: Path, force: bool):
    """Selected grid points on the full nonlinear model, limits applied as saturation."""
    E = setup.condition["gust_energy"]
    opts = setup.design_options
    ref = design(setup.rom, method=LMI(), **opts)
    Pe = _eval_plant(ref, setup)
    free = _simulate(Pe, ref.controller.system, setup)
    dp, rp = free.peak_delta, free.peak_rate
    fld, tt, _ = setup.gusts["one_minus_cosine"]
    K0 = ref.controller.system
    cap = AW_POLE_CAP * antiwindup_speeds(K0, np.zeros(K0.nstates))[1]
    aw = observer_antiwindup(K0, weight=AW_WEIGHT, max_pole=cap)
    res = {"points": [], "aw_weight": AW_WEIGHT, "aw_max_pole": cap,
           "aw_fastest_pole": antiwindup_speeds(K0, aw)[0]}
    designs = {}
    for f, g in NONLINEAR_POINTS:
        dm, rm = f * dp, g * rp
        designs[(f, g)] = {"saturated": ref}
        try:
            designs[(f, g)]["lmi_e2p"] = design(setup.rom, method=ConstrainedLMI(
                delta_max=dm, rate_max=rm, gust_energy=E, max_relax=MAX_RELAX), **opts)
        except SynthesisError as exc:
            print(f"  ({f}, {g}) lmi_e2p: failed: {exc}", flush=True)
        dw, _ = _weighted(ref, setup, Pe, dm, rm)
        if dw is not None:
            designs[(f, g)]["weighted"] = dw
    order = max(d.controller.order for v in designs.values() for d in v.values())
    loop = NonlinearLoop(setup.system, setup.eq, order=order, measurement=ref.measurement,
                         surface=ref.surface, gust="one_minus_cosine", rtol=CASE.rtol,
                         atol=CASE.atol)
    t1 = time.perf_counter()
    open_r = loop.run(tt, None, gust=fld)
    print(f"  open loop: {time.perf_counter() - t1:.1f} s", flush=True)

    def figs(r):
        return {"tip_peak_reduction": 1 - np.abs(r.tip_z).max() / np.abs(open_r.tip_z).max(),
                "tip_rms_reduction": 1 - _rms(r.tip_z, tt) / _rms(open_r.tip_z, tt),
                "root_peak_reduction": 1 - np.abs(r.root_moment).max()
                / np.abs(open_r.root_moment).max(),
                "delta_peak": float(np.abs(r.delta).max()),
                "rate_peak": float(np.abs(r.delta_dot).max()),
                "hinge_peak": float(np.abs(r.outputs["hinge_moment"]).max()),
                "delta_final": float(abs(r.delta[-1])), "rate_final": float(abs(r.delta_dot[-1]))}

    for (f, g), dd in designs.items():
        dm, rm = f * dp, g * rp
        pt = {"f": f, "g": g, "delta_max": dm, "rate_max": rm}
        runs = [(name, d, None) for name, d in dd.items()]
        # (c) with the anti-windup of the grid's ROM runs, now in the nonlinear loop
        runs.append(("saturated_aw", ref, aw))
        runs = [r for r in runs if r[0] not in SKIP]
        for name, d, L in runs:
            t2 = time.perf_counter()
            try:
                r = loop.run(tt, d, gust=fld, delta_max=dm, rate_max=rm, antiwindup=L)
            except RuntimeError as exc:
                # kept in the results: e.g. the fast anti-windup observer can make the
                # step collapse (casgla.dae.MAX_STEPS_PER_OUTPUT)
                pt[name] = {"failed": str(exc)[:600], "wall_s": time.perf_counter() - t2}
                print(f"  ({f}, {g}) {name}: FAILED after {pt[name]['wall_s']:.1f} s: "
                      f"{str(exc)[-300:]}", flush=True)
                continue
            fg = figs(r)
            # latched: the flap still at a limit (or its rate) once the gust has passed
            fg["exceeds"] = bool(fg["delta_peak"] > dm * (1 + 1e-3)
                                 or fg["rate_peak"] > rm * (1 + 1e-3))
            fg["latched"] = bool(fg["delta_final"] > 0.5 * dm or fg["rate_final"] > 0.5 * rm)
            fg["wall_s"] = time.perf_counter() - t2
            rs = _simulate(Pe, d.controller.system, setup, delta_max=dm, rate_max=rm, aw=L)
            fg["rom"] = _figures(rs, _simulate(Pe, ct.ss(np.zeros((1, 1)), np.zeros((1, 1)),
                                                         np.zeros((1, 1)), np.zeros((1, 1)),
                                                         inputs=list(ref.plant.y),
                                                         outputs=list(ref.plant.u)), setup))
            pt[name] = fg
            print(f"  ({f}, {g}) {name}: tip peak {100 * fg['tip_peak_reduction']:.1f} % "
                  f"(ROM {100 * fg['rom']['tip_peak_reduction']:.1f} %), exceeds "
                  f"{fg['exceeds']}, latched {fg['latched']}, {fg['wall_s']:.1f} s",
                  flush=True)
        res["points"].append(pt)
        write_json(out / "nonlinear.json", res, force=True)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("grid", "hinge", "nonlinear", "all"), default="all")
    ap.add_argument("--grid", type=int, default=len(FRACTIONS), help="points per axis (>= 2)")
    ap.add_argument("--fractions", nargs="+", type=float, metavar="F",
                    help="grid: these fractions of the reference peaks on both axes instead "
                         "of --grid")
    ap.add_argument("--model", choices=tuple(CASES), default="patil_wing",
                    help="plant (default patil_wing; uav: results in results/uav/)")
    ap.add_argument("--out", type=Path, default=None,
                    help="results folder (default results/, results/uav/ for the UAV)")
    ap.add_argument("--force", action="store_true", help="overwrite existing results")
    ap.add_argument("--points", nargs="+", metavar="F,G",
                    help="nonlinear: grid points (fractions of δ_p, δ̇_p) instead of "
                         "NONLINEAR_POINTS")
    ap.add_argument("--skip", nargs="+", default=(), metavar="NAME",
                    choices=("lmi_e2p", "weighted", "saturated", "saturated_aw"),
                    help="nonlinear: approaches not run (e.g. saturated_aw, whose fast "
                         "observer can stall IDAS)")
    ap.add_argument("--hinge-fractions", nargs="+", type=float, metavar="H",
                    help="hinge: limits as fractions of the unconstrained worst-case hinge "
                         "peak (default 0.3 0.6)")
    ap.add_argument("--jobs", type=int, default=1,
                    help="grid: worker processes (default 1; each takes one core)")
    ap.add_argument("--resume", action="store_true",
                    help="grid: keep the points of results/grid.json, compute the others")
    a = ap.parse_args(argv)
    if a.hinge_fractions and not all(h > 0 for h in a.hinge_fractions):
        ap.error(f"--hinge-fractions: need fractions > 0, got {a.hinge_fractions}")
    if a.jobs < 1:
        ap.error(f"--jobs: at least 1 worker, got {a.jobs}")
    if a.grid < 2:
        ap.error(f"--grid: at least 2 points per axis, got {a.grid}")
    if a.fractions and not all(0 < f for f in a.fractions):
        ap.error(f"--fractions: need fractions > 0, got {a.fractions}")
    global NONLINEAR_POINTS, CASE, SKIP
    SKIP = frozenset(a.skip)
    CASE = CASES[a.model]
    if a.out is None:
        a.out = OUT if a.model == "patil_wing" else OUT / a.model
    if a.points:
        try:
            pts = tuple(tuple(float(v) for v in q.split(",")) for q in a.points)
        except ValueError:
            ap.error(f"--points: need F,G pairs of numbers, got {a.points}")
        if not all(len(q) == 2 and 0 < q[0] and 0 < q[1] for q in pts):
            ap.error(f"--points: need F,G pairs of fractions > 0, got {a.points}")
        NONLINEAR_POINTS = pts
    parts = ("grid", "nonlinear", "hinge") if a.part == "all" else (a.part,)
    for p in parts:
        f = a.out / f"{p}.json"
        if f.exists() and not a.force and not (a.resume and p == "grid"):
            ap.error(f"{f} exists; --force to overwrite")
    setup = _setup()
    for p in parts:
        t0 = time.perf_counter()
        {"grid": lambda: part_grid(setup, tuple(a.fractions) if a.fractions else a.grid,
                                   a.out, a.force, a.resume, a.jobs),
         "hinge": lambda: part_hinge(setup, a.out, a.force,
                                     tuple(a.hinge_fractions or HINGE_FRACTIONS)),
         "nonlinear": lambda: part_nonlinear(setup, a.out, a.force)}[p]()
        print(f"{p}: {time.perf_counter() - t0:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
