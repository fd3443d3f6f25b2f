"""Validation of the eigenvector-projection ROM (``casgla.rom``) against the full model.

Cases
-----
``rom.eigenvalues``
    The eigenvalues of the reduced matrix ``A`` equal the selected full-order eigenvalues
    (relative 1e-8), and each selected full-order eigenpair is an eigenpair of the full
    pencil ``(A, E)`` (backward error <= 1e-12). Case: the wing at zero angle of attack
    without profile drag, undeformed, so that every strip has the same semichord and
    local speed and the Kuessner gust clusters are exactly degenerate (the input-driven
    gust mode is then an exact eigenvector, not an approximation).
``rom.biorthonormal``
    ``Psi^H E Phi = I`` to 1e-10 with the conjugates of the pairs, recomputed here from
    ``Phi`` and ``Psi``, and the real form ``W^T E V = I``; the raw biorthogonality of the
    computed eigenvectors before the oblique correction is reported as information.
``rom.frf``
    Tip-displacement frequency response to a uniform gust and to the GLA flap of the ROM
    against the full linear descriptor model, 0 ... 1.1 x the highest retained frequency,
    within 5 % of the band's peak ``|H|``.
``rom.quadratic``
    ``D_kij`` against central finite differences of ``W^T G(x0 + V eta, V A eta)``.

The FRF, quadratic and biorthonormality cases use the wing at its ``[flight]`` condition
(models/patil_wing.toml). Quick mode: 12 elements, else 24.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from casgla.aircraft import load_aircraft
from casgla.linearise import linearise
from casgla.model import build_coupled
from casgla.rom import _second_derivatives, full_flap_input, full_frf, reduce
from casgla.trim import static_equilibrium
from casgla.validation.report import Case, Record, record

__all__ = ["CASES", "frf_error", "finite_difference_quadratic"]

_SRC = "full-order model (casgla.linearise / casgla.model)"
_BASE_ELEMENTS = 48  # models/patil_wing.toml at elements_scale = 1


def _elements(quick: bool) -> int:
    return 12 if quick else 24


@lru_cache(maxsize=4)
def _setup(n_elements: int, flight: bool, quadratic: bool):
    """(model, linear model, ROM) of the Patil wing: at its [flight] condition, or at zero
    angle of attack without profile drag (``flight=False``)."""
    ac = load_aircraft("patil_wing", elements_scale=n_elements / _BASE_ELEMENTS)
    fc = ac.flight
    model = build_coupled(ac, profile_drag=flight)
    trim = static_equilibrium(model, speed=fc.speed, rho=fc.rho, aoa=fc.aoa if flight else 0.0)
    lin = linearise(model, trim)
    rom = reduce(lin, quadratic=quadratic, model=model if quadratic else None)
    return model, lin, rom


def _with_conjugates(rom, X: np.ndarray) -> np.ndarray:
    """Columns of ``X`` (one per mode) followed by the conjugates of the pairs' columns."""
    pairs = [i for i, mo in enumerate(rom.modes) if mo.real_states == 2]
    return np.hstack([X, X[:, pairs].conj()])


# ------------------------------------------------------------------------------------
def _eigenvalues(quick: bool) -> list[Record]:
    ne = _elements(quick)
    _, lin, rom = _setup(ne, False, False)
    A = sp.csc_matrix(lin.A)
    E = sp.csc_matrix(lin.E)
    na, ne1 = spla.norm(A, 1), spla.norm(E, 1)
    ev = np.linalg.eigvals(rom.A)
    out = []
    for mo in rom.modes:
        if mo.cluster_spread != 0.0:
            raise RuntimeError(f"gust cluster at {mo.eigenvalue:.6g} is not exactly degenerate "
                               f"(spread {mo.cluster_spread:.2e}): the case needs aoa 0")
    # ROM eigenvalue nearest each selected full-order eigenvalue (pairs: both members)
    for lam in rom.eigenvalues:
        near = ev[np.argmin(np.abs(ev - lam))]
        out.append(record("rom.eigenvalues", f"ROM eigenvalue near {lam:.6g} ({ne} el.)",
                          abs(near - lam) / abs(lam), 0.0, unit="-", tolerance=1e-8,
                          source=_SRC, absolute=True))
    # backward error of the full-order eigenpairs: 1e-12 is ~1e4 eps, the attainable scale
    # of a sparse LU solve with this pencil's conditioning
    for mo, phi in zip(rom.modes, rom.Phi.T, strict=True):
        lam = mo.eigenvalue
        res = np.linalg.norm(A @ phi - lam * (E @ phi))
        be = res / ((na + abs(lam) * ne1) * np.linalg.norm(phi))
        out.append(record("rom.eigenvalues", f"backward error {mo.kind} {lam:.6g}", be, 0.0,
                          unit="-", tolerance=1e-12, source=_SRC, absolute=True))
    return out


def _biorthonormal(quick: bool) -> list[Record]:
    ne = _elements(quick)
    _, lin, rom = _setup(ne, True, False)
    E = sp.csc_matrix(lin.E)
    phi = _with_conjugates(rom, rom.Phi)
    psi = _with_conjugates(rom, rom.Psi)
    G = psi.conj().T @ (E @ phi)
    err = float(np.abs(G - np.eye(G.shape[0])).max())
    err_real = float(np.abs(rom.W.T @ (E @ rom.V) - np.eye(rom.m)).max())
    src = "definition Psi^H E Phi = I"
    return [
        record("rom.biorthonormal", f"max |Psi^H E Phi - I| recomputed ({ne} el.)", err, 0.0,
               unit="-", tolerance=1e-10, source=src, absolute=True),
        record("rom.biorthonormal", "max |Psi^H E Phi - I| reported (biorthonormality_final)",
               rom.biorthonormality_final, 0.0, unit="-", tolerance=1e-10, source=src,
               absolute=True),
        record("rom.biorthonormal", "max |W^T E V - I| (real form)", err_real, 0.0, unit="-",
               tolerance=1e-10, source=src, absolute=True),
        # information: eigenvector accuracy before the oblique correction (no tolerance)
        record("rom.biorthonormal", "information: raw max |Psi^H E Phi - I| before the "
               "correction", rom.biorthonormality_error, 0.0, unit="-", tolerance=math.inf,
               source=src, absolute=True),
    ]


def frf_error(h_rom: np.ndarray, h_full: np.ndarray) -> float:
    """``max |H_rom - H_full| / max |H_full|`` over the band.

    Normalised by the band's peak, not pointwise: at an anti-resonance ``|H_full|`` is
    nearly zero and a pointwise relative error is meaningless there, while an error
    relative to the peak is what the response (and a controller) sees.
    """
    peak = float(np.abs(h_full).max())
    if not peak > 0:
        raise ValueError("h_full: the full-order response is zero over the band")
    return float(np.abs(h_rom - h_full).max() / peak)


def _frf(quick: bool) -> list[Record]:
    ne = _elements(quick)
    _, lin, rom = _setup(ne, True, False)
    w_max = max(mo.frequency for mo in rom.modes if mo.kind == "structural")
    omega = np.linspace(0.0, 1.1 * w_max, 120 if quick else 400)
    ac = load_aircraft("patil_wing", elements_scale=ne / _BASE_ELEMENTS)
    k = ac.aero.surface_names.index(ac.flight.gla_surface)
    row = rom.output_names.index("tip_z")
    bg = np.asarray(lin.Bg @ np.ones(lin.Bg.shape[1])).ravel()
    out = []
    for name, b_full, b_rom in (("uniform gust", bg, rom.gust_input()),
                                (f"flap '{ac.flight.gla_surface}'", full_flap_input(lin, k),
                                 rom.flap_input(k))):
        hf = full_frf(lin, omega, b_full)[:, row]
        hr = rom.frf(omega, b_rom)[:, row]
        out.append(record("rom.frf", f"tip_z FRF, {name}: max error / peak |H| over 0.."
                          f"{omega[-1]:.1f} rad/s ({ne} el., {rom.m} states)",
                          frf_error(hr, hf), 0.0, unit="-", tolerance=0.05,
                          source="full linear descriptor model", absolute=True))
    return out


def finite_difference_quadratic(model, lin, rom, h: float) -> np.ndarray:
    """``D_kij`` by central differences of ``g(eta) = W^T G(x0 + V eta, V A eta, 0)``:
    ``D = -1/2 d^2 g / d eta^2`` with the four-point mixed stencil
    ``[g(h(e_i + e_j)) - g(h(e_i - e_j)) - g(h(e_j - e_i)) + g(-h(e_i + e_j))] / (4 h^2)``
    (truncation ``O(h^2)``), shape (m, m, m)."""
    fG = _second_derivatives(model, lin)[0]
    x0 = lin.trim.x
    V, W, Ar = rom.V, rom.W, rom.A
    m = rom.m
    eye = np.eye(m)
    iu, ju = np.triu_indices(m)
    a, b = h * eye[iu], h * eye[ju]  # (n_pairs, m)
    etas = np.vstack([a + b, a - b, b - a, -a - b]).T  # (m, 4 n_pairs)
    npts = etas.shape[1]
    # one batched evaluation of the residual at every stencil point
    G = np.asarray(fG.map(npts)(x0[:, None] + V @ etas, V @ (Ar @ etas),
                                np.zeros((model.n_strips, npts))))
    g = (W.T @ G).reshape(m, 4, iu.size)
    v = (g[:, 0] - g[:, 1] - g[:, 2] + g[:, 3]) / (4 * h * h)
    H = np.zeros((m, m, m))
    H[:, iu, ju] = v
    H[:, ju, iu] = v
    return -0.5 * H


# Step in the modal coordinates: the basis vectors have unit-order norm, so eta = 3e-3 is a
# small physical perturbation. Measured on the 12-element wing, the error of the stencil
# falls as h^2 from h = 0.1 (1.5e-3 of max |D|) to 3e-3 (1.3e-6) and round-off takes over
# below ~1e-3; the truncation at h is estimated by Richardson, |D(2h) - D(h)| / 3.
_FD_STEP = 3e-3


def _quadratic(quick: bool) -> list[Record]:
    ne = _elements(quick)
    model, lin, rom = _setup(ne, True, True)
    d_h = finite_difference_quadratic(model, lin, rom, _FD_STEP)
    d_2h = finite_difference_quadratic(model, lin, rom, 2 * _FD_STEP)
    scale = float(np.abs(rom.D).max())
    err = float(np.abs(d_h - rom.D).max()) / scale
    trunc = float(np.abs(d_2h - d_h).max()) / 3 / scale
    src = "central finite differences of the CasADi residual"
    # 1e-4 of max |D|: ~100 x the expected truncation at this step, and far below the size
    # of any error in the coefficients (a wrong sign or factor is O(1))
    return [
        record("rom.quadratic", f"max |D - D_fd| / max |D|, h = {_FD_STEP:g} ({ne} el., "
               f"{rom.m} states)", err, 0.0, unit="-", tolerance=1e-4, source=src,
               absolute=True),
        record("rom.quadratic", "information: FD truncation estimate |D_fd(2h) - D_fd(h)| / 3 "
               "/ max |D|", trunc, 0.0, unit="-", tolerance=math.inf, source=src,
               absolute=True),
    ]


# the reduced model against the full model it reduces: consistency checks
CASES = (Case("rom.eigenvalues", _eigenvalues, kind="consistency"),
         Case("rom.biorthonormal", _biorthonormal, kind="consistency"),
         Case("rom.frf", _frf, kind="consistency"),
         Case("rom.quadratic", _quadratic, kind="consistency"))
