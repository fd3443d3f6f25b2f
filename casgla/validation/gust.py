"""Validation of the gust models (``casgla.gust``).

Cases
-----
``gust.cs25``
    Design gust velocity U_ds of CS 25.341(a) against hand-computed values.
``gust.von_karman``
    sigma and Welch PSD of a long exact-spectrum record against the Von Karman formula
    (L = 750 m, V = 59 m/s, the paper's case), and the rational filter's low-frequency fit.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import welch

from casgla.gust import OneMinusCosine, VonKarman
from casgla.validation.report import Case, Record, record

__all__ = ["CASES"]

_SRC_CS25 = "CS 25.341(a); REFERENCES.md s.4"
_SRC_VK = "REFERENCES.md s.4 (Von Karman PSD)"


def _case_cs25(quick: bool) -> list[Record]:
    name = "gust.cs25"
    # (H [m], altitude [m], F_g, rho/rho0) -> U_ds [m/s TAS], computed by hand:
    #  107 m, 0 m: U_ref = 17.07;  9 m, 0 m: 17.07 (9/107)^(1/6) = 11.2991;
    #  50 m, 6000 m, F_g 0.8, sigma 0.5389: 12.67601 * 0.8 * 0.880909 / sqrt(0.5389) = 12.1688
    cases = [(107.0, 0.0, 1.0, 1.0, 17.07), (9.0, 0.0, 1.0, 1.0, 11.2991),
             (50.0, 6000.0, 0.8, 0.5389, 12.1688)]
    recs = []
    for h, alt, fg, sig, ref in cases:
        g = OneMinusCosine.cs25(gradient=h, altitude=alt, fg=fg, density_ratio=sig)
        # hand values carry 6 significant digits
        recs.append(record(name, f"U_ds(H={h:g} m, z={alt:g} m, Fg={fg:g}, sigma={sig:g})",
                           g.amplitude, ref, unit="m/s", tolerance=2e-5, source=_SRC_CS25))
    paper = OneMinusCosine.from_duration(duration=4.0, speed=59.0, amplitude=0.14 * 59.0)
    recs.append(record(name, "paper user gust: peak w_g (4 s at 59 m/s, 14 % U)",
                       float(paper.velocity(paper.gradient)), 8.26, unit="m/s",
                       tolerance=1e-9, source="paper Sec. 4; REFERENCES.md s.5"))
    return recs


def _case_von_karman(quick: bool) -> list[Record]:
    name = "gust.von_karman"
    vk, speed = VonKarman(sigma=1.0, length_scale=750.0), 59.0
    duration = 5000.0 if quick else 20000.0  # >> L/V = 12.7 s
    rec = vk.generate(speed=speed, duration=duration, dt=0.02, seed=20260)
    f, p = welch(rec.w, fs=50.0, nperseg=4096)
    om, p_om = 2 * np.pi * f, p / (2 * np.pi)
    edges = np.geomspace(0.5, 30.0, 13)  # the band of the wing modes
    errs = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        band = (om >= lo) & (om < hi)
        errs.append(abs(p_om[band].mean() / vk.psd(om[band], speed).mean() - 1))
    flt = vk.rational_filter(speed)
    low = np.geomspace(1e-3, 1.0, 31)
    fit = np.max(np.abs(flt.psd(low) / vk.psd(low, speed) - 1))
    return [
        record(name, "sigma of generated record", rec.sigma, 1.0, unit="m/s", tolerance=0.05,
               source=_SRC_VK),
        record(name, "max band error of Welch PSD, 0.5-30 rad/s (12 log bands)", max(errs), 0.0,
               unit="-", tolerance=0.10, source=_SRC_VK),
        record(name, "rational filter max abs(H^2/Phi - 1), 0.001-1 rad/s", fit, 0.0,
               unit="-", tolerance=0.05, source="REFERENCES.md s.4 (derived)"),
    ]


CASES = (
    Case("gust.cs25", _case_cs25),
    Case("gust.von_karman", _case_von_karman, kind="closed-form"),
)
