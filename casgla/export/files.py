"""``export_design``: a saved GLA design as JSON (named signals), MATLAB ``.mat``, a
discrete controller and C code (docs/export.md)."""

from __future__ import annotations

import datetime
import io
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import control as ct
import numpy as np

from casgla import __version__
from casgla.export.ccode import c_identifier, c_source
from casgla.export.discrete import (
    DEFAULT_POLE_TOLERANCE,
    DiscreteController,
    discretise,
)
from casgla.io import check_new, write_bytes, write_json

__all__ = ["CONTROLLER_FORMAT", "DesignNotFoundError", "ExportResult", "default_prewarp",
           "design_path", "export_design", "load_design"]

CONTROLLER_FORMAT = "casgla.controller/1"
#: Units of the GLA controller's signals by name.
UNITS = {"y_tip_z": "m", "y_root_moment": "N m", "delta_ddot": "rad/s^2"}


class DesignNotFoundError(FileNotFoundError, ValueError):
    """No saved design at the path (also a ``ValueError``: bad input)."""


def design_path(path: str | Path) -> Path:
    """The prefix :meth:`GLADesign.save` was given, from it or from its ``.json``."""
    p = Path(path)
    if p.suffix == ".json":
        p = p.with_suffix("")
    if not p.with_suffix(".json").is_file() or not p.with_name(
            p.name + "_controller.npz").is_file():
        raise DesignNotFoundError(f"DESIGN: no design at {path} (need {p}.json and "
                                f"{p}_controller.npz/.json as written by GLADesign.save)")
    return p


def load_design(path: str | Path):
    """The :class:`casgla.gla.design.GLADesign` saved at ``path``."""
    from casgla.gla.design import GLADesign

    return GLADesign.load(design_path(path))


def default_prewarp(design: Any) -> tuple[float | None, str]:
    """Frequency [rad/s] at which the verified closed loop's H∞ norm from the design gust
    ``w_g`` to the performance outputs is attained (where the bound gamma is set), and a
    note. None (plain Tustin) if the peak is at 0 or infinity."""
    from casgla.control import hinf_norm

    L = design.controller.closed_loop
    names = list(L.input_labels)
    cols = [names.index("w_g")] if "w_g" in names else list(range(len(names)))
    sub = ct.ss(L.A, np.asarray(L.B)[:, cols], L.C, np.asarray(L.D)[:, cols])
    w = float(hinf_norm(sub).frequency)
    if not (math.isfinite(w) and w > 0):
        return None, f"closed-loop peak at {w:g} rad/s: no prewarping"
    return w, "closed-loop H-infinity peak (gust to performance)"


def _check_writable(out: Path) -> None:
    """Raise OSError now if ``out`` could not be created or written."""
    p = out
    while not p.exists() and p != p.parent:
        p = p.parent
    if not p.is_dir() or not os.access(p, os.W_OK | os.X_OK):
        raise OSError(f"cannot write {out}: {p} is not a writable folder")


def _units(names) -> tuple[str, ...]:
    return tuple(UNITS.get(n, "") for n in names)


def _ss(A, B, C, D) -> dict:
    return {"A": np.asarray(A), "B": np.asarray(B), "C": np.asarray(C), "D": np.asarray(D)}


@dataclass(frozen=True)
class ExportResult:
    """Files written by :func:`export_design` and the discrete controller (or None)."""

    files: tuple[Path, ...]
    discrete: DiscreteController | None
    prewarp_note: str


def export_design(design: str | Path, out: str | Path, *, rate: float | None = None,
                  prewarp: float | str | None = "auto",
                  tolerance: float = DEFAULT_POLE_TOLERANCE, allow_pole_error: bool = False,
                  name: str = "casgla_gla", force: bool = False) -> ExportResult:
    """Write a saved design's controller for use outside casgla.

    Parameters
    ----------
    design : path
        Prefix given to :meth:`GLADesign.save` (or its ``.json``).
    out : path
        Output folder: ``controller.json``, ``controller.mat`` and, with ``rate``,
        ``<name>.h`` and ``<name>.c``.
    rate : float or None
        Sampling rate of the discrete controller [Hz].
    prewarp : "auto", float or None
        Prewarping frequency [rad/s]; ``"auto"``: :func:`default_prewarp`; None: none.
    tolerance, allow_pole_error
        Rate check (:func:`casgla.export.discrete.discretise`).
    name : str
        C identifier prefix and file stem.
    force : bool
        Overwrite existing files.

    Raises
    ------
    OutputExistsError
        An output exists and ``force`` is false (checked before anything is computed).
    RateTooLowError
        The rate check failed (nothing is written).
    """
    name = c_identifier(name)
    out = Path(out)
    files = [out / "controller.json", out / "controller.mat"]
    if rate is not None:
        files += [out / f"{name}.h", out / f"{name}.c"]
    check_new(files, force=force)
    _check_writable(out)
    d = load_design(design)
    K = d.controller.system
    ins, outs = tuple(K.input_labels), tuple(K.output_labels)
    states = tuple(f"xk_{i}" for i in range(K.nstates))
    dc, note = None, ""
    if rate is not None:
        if prewarp == "auto":
            prewarp, note = default_prewarp(d)
            nyq = math.pi * float(rate)
            if prewarp is not None and prewarp >= nyq:
                prewarp, note = None, (f"closed-loop peak {prewarp:g} rad/s above the "
                                       f"Nyquist frequency: no prewarping")
        elif prewarp is not None:
            note = "given"
        else:
            note = "none"
        dc = discretise(K, rate, prewarp=prewarp, tolerance=tolerance,
                        allow_pole_error=allow_pole_error, names=(ins, outs, states))
    A, B, C, D = d.matrices()
    poles = np.linalg.eigvals(A) if A.size else np.zeros(0, dtype=complex)
    rec: dict[str, Any] = {
        "format": CONTROLLER_FORMAT, "casgla_version": __version__,
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "source": str(design_path(design)),
        "feedback": "positive: u = K y (the controller output is added to the plant input)",
        "design": {"method": d.method, "gamma_verified": d.gamma,
                   "gamma_reported": d.controller.gamma_reported, "Kc": d.Kc,
                   "measurement": d.measurement, "surface": d.surface,
                   "performance": list(d.performance), "limits": list(d.limits)},
        "signals": {"inputs": [{"name": n, "unit": u} for n, u in zip(ins, _units(ins),
                                                                        strict=True)],
                    "outputs": [{"name": n, "unit": u} for n, u in zip(outs, _units(outs),
                                                                         strict=True)],
                    "states": list(states)},
        "continuous": _ss(A, B, C, D) | {"poles_real": poles.real, "poles_imag": poles.imag},
    }
    mat: dict[str, Any] = _ss(A, B, C, D) | {
        "InputName": np.array(ins, dtype=object), "OutputName": np.array(outs, dtype=object),
        "StateName": np.array(states, dtype=object),
        "InputUnit": np.array(_units(ins), dtype=object),
        "OutputUnit": np.array(_units(outs), dtype=object), "gamma": d.gamma}
    if dc is not None:
        rec["discrete"] = _ss(dc.A, dc.B, dc.C, dc.D) | {
            "method": "tustin", "rate_hz": dc.rate, "dt_s": dc.dt,
            "prewarp_rad_s": dc.prewarp, "prewarp_source": note,
            "update": "y[k] = C x[k] + D u[k]; x[k+1] = A x[k] + B u[k]",
            "pole_check": dc.check.record()}
        mat |= {"Ad": dc.A, "Bd": dc.B, "Cd": dc.C, "Dd": dc.D, "Ts": dc.dt,
                "prewarp": np.nan if dc.prewarp is None else dc.prewarp}
    from scipy.io import savemat

    buf = io.BytesIO()
    savemat(buf, mat, oned_as="column")
    written = [write_json(files[0], rec, force=force),
               write_bytes(files[1], buf.getvalue(), force=force)]
    if dc is not None:
        src = c_source(dc, name=name, units=(_units(ins), _units(outs)),
                       description=f"GLA controller ({d.method}, gamma {d.gamma:.6g}, "
                       f"Kc {d.Kc:g}, measurement {d.measurement})")
        for fn, text in src.items():
            written.append(write_bytes(out / fn, text.encode(), force=force))
    return ExportResult(tuple(written), dc, note)
