"""The K_c trade-off (paper Sec. 3.4): load alleviation vs flap use vs rigid-body deviation.

One equilibrium, linearisation and ROM (:func:`casgla.gla.pipeline.prepare`); for each
weight ``K_c`` one design, its closed loops on the ROM and the full linear model, and on the
full nonlinear model for the weights in ``nonlinear_kcs`` (the nonlinear loops are built
once and reused). Each point records, per gust and model, the tip peak and RMS reductions,
the root-moment reduction, the flap's peak angle and rate and, for a free aircraft, the
rigid-body trajectory deviation (peak altitude, pitch and load-factor increments) of the
open and the closed loop.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from casgla.gla.pipeline import GLACase, evaluate, make_designs, prepare

__all__ = ["KcPoint", "KcTradeoff", "kc_tradeoff"]

#: Rigid-body deviations reported for a free aircraft.
RIGID = ("altitude", "pitch", "load_factor")


@dataclass(frozen=True)
class KcPoint:
    """One weight of the trade-off.

    Attributes
    ----------
    Kc : float
    gamma : float
        Verified H∞ norm of the design [-].
    results : dict
        ``"<gust>/<model>" -> {tip_peak_reduction, tip_rms_reduction,
        root_moment_peak_reduction, delta_max [rad], delta_dot_max [rad/s],
        <rigid>_open, <rigid>_closed}`` (reductions ``1 - closed/open``; rigid-body peaks in
        m, rad and -).
    """

    Kc: float
    gamma: float
    results: dict


@dataclass(frozen=True)
class KcTradeoff:
    """The trade-off table: ``points`` in increasing ``K_c``, the method, the setup's
    condition and ROM record."""

    method: str
    points: tuple[KcPoint, ...]
    condition: dict
    rom_info: dict
    warnings: tuple[str, ...]

    def as_dict(self) -> dict[str, Any]:
        return {"method": self.method, "condition": self.condition, "rom": self.rom_info,
                "warnings": list(self.warnings),
                "points": [{"Kc": p.Kc, "gamma": p.gamma, "results": p.results}
                           for p in self.points]}


def kc_tradeoff(case: GLACase, kcs: Sequence[float], *, method: str = "riccati",
                nonlinear_kcs: Sequence[float] = (), log: Callable[[str], None] = print
                ) -> KcTradeoff:
    """Sweep ``K_c`` (see the module docstring).

    Parameters
    ----------
    case : GLACase
        Model, condition, gusts, ROM and design-gust options (its ``Kc`` and ``methods``
        are not used).
    kcs : sequence of float
        Weights, each > 0.
    method : {"riccati", "lmi"}
    nonlinear_kcs : sequence of float
        Weights (members of ``kcs``) also simulated on the full nonlinear model.
    """
    kcs = sorted(float(k) for k in kcs)
    if not kcs or any(not (np.isfinite(k) and k > 0) for k in kcs):
        raise ValueError(f"kcs [-]: need weights > 0, got {kcs}")
    if method not in ("riccati", "lmi"):
        raise ValueError(f"method: 'riccati' or 'lmi' for a trade-off, got {method!r}")
    missing = [k for k in nonlinear_kcs if not any(np.isclose(k, c) for c in kcs)]
    if missing:
        raise ValueError(f"nonlinear_kcs: {missing} are not in kcs")
    setup = prepare(case, log=log)
    warns = list(setup.warnings)
    points = []
    for kc in kcs:
        d = make_designs(setup, (method,), Kc=kc, log=log)
        nl = any(np.isclose(kc, c) for c in nonlinear_kcs)
        responses, mets, w = evaluate(setup, d, nonlinear=nl, log=log)
        warns += [f"Kc {kc:g}: {m}" for m in w]
        res = {}
        for (g, m, k), mt in mets.items():
            row = {"tip_peak_reduction": mt.tip_peak_reduction,
                   "tip_rms_reduction": mt.tip_rms_reduction,
                   "root_moment_peak_reduction": mt.root_moment_peak_reduction,
                   "delta_max": mt.delta_max, "delta_dot_max": mt.delta_dot_max}
            o, c = responses[g, m, "open"].outputs, responses[g, m, k].outputs
            for nm in RIGID:
                if nm in c:
                    row[f"{nm}_open"] = float(np.max(np.abs(o[nm])))
                    row[f"{nm}_closed"] = float(np.max(np.abs(c[nm])))
            res[f"{g}/{m}"] = row
        points.append(KcPoint(kc, float(d[method].gamma), res))
        r = res.get("one_minus_cosine/linear", {})
        log(f"  Kc {kc:g}: gamma {d[method].gamma:.4g}; 1-cos tip reduction (full linear) "
            f"{100 * r.get('tip_peak_reduction', np.nan):.1f} %, max flap "
            f"{np.rad2deg(r.get('delta_max', np.nan)):.2f} deg")
    return KcTradeoff(method, tuple(points), dict(setup.condition), dict(setup.rom_info),
                      tuple(warns))
