"""Generated clamped wings of any sweep, dihedral, taper, side and line direction.

The same physical wing can be written in several ways (a right wing or its mirror image,
its line root to tip or tip to root); the property tests compare them. Section data are
the Patil wing's (REFERENCES.md section 2) scaled with the chord, so the wings are of the
same family but no test or embedded model contains them.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from casgla.aircraft import parse_aircraft


@dataclass(frozen=True)
class Wing:
    """A clamped wing: geometry in degrees and metres, distributions root -> tip."""

    span: float = 16.0  # length of the reference line [m]
    sweep_deg: float = 0.0  # positive: tip aft (swept back)
    dihedral_deg: float = 0.0  # positive: tip up
    taper: float = 1.0  # tip chord / root chord
    chord: float = 1.0  # root chord (streamwise) [m]
    twist_deg: tuple[float, float] = (0.0, 0.0)  # root, tip (nose up)
    elastic_axis: float = 0.0
    cg_aft: float = 0.0
    flap: tuple[float, float] | None = (0.5, 1.0)
    side: int = 1  # +1 right wing, -1 left wing (mirror image in y)
    reversed: bool = False  # line given tip -> root
    elements: int = 16
    rotate_z_deg: float = 0.0  # rotate the whole wing about z (no change of section data)
    GJ: float = 1.0e4
    EI2: float = 2.0e4
    EA: float = 1.0e9  # axial and shear stiffness [N]: effectively rigid

    def mirrored(self) -> Wing:
        return replace(self, side=-self.side)

    def flipped(self) -> Wing:
        return replace(self, reversed=not self.reversed)

    def direction(self) -> np.ndarray:
        lam, gam = np.deg2rad(self.sweep_deg), np.deg2rad(self.dihedral_deg)
        e = np.array([np.sin(lam), self.side * np.cos(lam) * np.cos(gam),
                      np.cos(lam) * np.sin(gam)])
        psi = self.side * np.deg2rad(self.rotate_z_deg)
        Rz = np.array([[np.cos(psi), -np.sin(psi), 0.0], [np.sin(psi), np.cos(psi), 0.0],
                       [0.0, 0.0, 1.0]])
        return Rz @ e

    def document(self) -> dict:
        tip = (self.span * self.direction()).tolist()
        root = [0.0, 0.0, 0.0]
        t = self.taper

        def dist(r, tp):
            vals = [r, tp] if not self.reversed else [tp, r]
            return {"eta": [0.0, 1.0], "value": vals}

        # stiffness and inertia scale with the chord (thickness ~ chord): EI, GJ ~ c^3..c^4
        aero = {"chord": dist(self.chord, self.chord * t), "elastic_axis": self.elastic_axis,
                "cl_alpha": 2 * np.pi, "cm0": 0.0, "cd0": 0.01}
        if self.flap is not None:
            a, b = self.flap
            eta = [a, b] if not self.reversed else [1.0 - b, 1.0 - a]
            aero["control_surfaces"] = [{"name": "flap", "eta": eta, "hinge": 0.5}]
        beam = {
            "name": "wing", "up": [0.0, 0.0, 1.0],
            "segments": [{"start": tip if self.reversed else root,
                          "end": root if self.reversed else tip, "elements": self.elements}],
            "twist_deg": dist(*self.twist_deg),
            "EA": self.EA, "GA2": self.EA, "GA3": self.EA, "GJ": dist(self.GJ, self.GJ * t**3),
            "EI2": dist(self.EI2, self.EI2 * t**3), "EI3": dist(4e6, 4e6 * t**3),
            "mass": dist(0.75, 0.75 * t**2), "cg_aft": dist(self.cg_aft, self.cg_aft * t),
            "I1": dist(0.1, 0.1 * t**4), "I2": 1e-4, "I3": 1e-4, "aero": aero,
        }
        return {"name": "generated_wing", "boundary": {"type": "clamped", "node": root},
                "beams": [beam]}

    def aircraft(self):
        return parse_aircraft(self.document(), source="<generated wing>")


def mirror_rotation(rot: np.ndarray) -> np.ndarray:
    """Rotation vectors (axial vectors) under the mirror y -> -y."""
    return np.asarray(rot) * np.array([-1.0, 1.0, -1.0])


def mirror_point(p: np.ndarray) -> np.ndarray:
    return np.asarray(p) * np.array([1.0, -1.0, 1.0])


def _toml_value(v) -> str:
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return '"' + v.replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(float(v)) if isinstance(v, float | np.floating) else str(v)


def to_toml(doc: dict) -> str:
    """A model document as TOML text (tables and arrays of tables, inline values)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in doc.items()
             if not isinstance(v, dict | list) or (isinstance(v, list) and v
                                                   and not isinstance(v[0], dict))]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines += [f"[{k}]"] + [f"{a} = {_toml_value(b)}" for a, b in v.items()]
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                lines += [f"[[{k}]]"] + [f"{a} = {_toml_value(b)}" for a, b in item.items()]
    return "\n".join(lines) + "\n"


def set_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Hausdorff distance between two sets of complex numbers."""
    a, b = np.asarray(a).ravel(), np.asarray(b).ravel()
    d = np.abs(a[:, None] - b[None, :])
    return float(max(d.min(axis=1).max(), d.min(axis=0).max()))


def in_vacuo(beam_model) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies [rad/s] in vacuo (all, ascending, dense) and their round-off
    bound: a dense symmetric-definite eigen-solution has |d omega^2| <= n eps
    omega_max^2 (Golub & Van Loan, sec. 8.7), so |d omega| <= n eps omega_max^2 /
    (2 omega); the stiff axial and shear modes set omega_max."""
    import scipy.linalg as sl

    from casgla.beam.modal import structural_matrices

    K, M = structural_matrices(beam_model)
    w2 = sl.eigvalsh(K.toarray(), M.toarray())
    omega = np.sqrt(np.clip(w2, 0.0, None))
    return omega, K.shape[0] * np.finfo(float).eps * w2.max() / (2.0 * omega)


def swept_gla_case(speed: float = 20.0):
    """The coarse swept wing of the sweep and robustness tests (8 elements, 20 deg: its
    strips meet a gust at different times) at ``speed`` [m/s], 1 deg, no gravity, with its
    linearisation, a modal ROM and a Riccati design: ``(system, eq, lin, rom, design)``."""
    from casgla.control import Riccati
    from casgla.gla import design, modal_model
    from casgla.system import build_system

    system = build_system(parse_aircraft(Wing(sweep_deg=20.0, elements=8).document()))
    eq = system.equilibrium(speed=speed, rho=0.0889, aoa=np.deg2rad(1.0), gravity=0.0)
    lin = system.linearise(eq)
    rom = modal_model(lin, n_structural=4, n_gust=2)
    d = design(rom, surface=0, surface_names=system.surface_names, method=Riccati())
    return system, eq, lin, rom, d
