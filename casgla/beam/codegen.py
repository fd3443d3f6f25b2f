"""Optional C code generation of CasADi functions, cached, with the CasADi VM as fallback.

:func:`compiled` writes a function's C code (``casadi.CodeGenerator``), compiles it with
the system C compiler into a shared library in a cache folder, keyed by a hash of the
function's serialized form, and loads it with ``casadi.external``. If there is no compiler
or the build fails, it warns (:class:`CodegenWarning`) and returns the VM function.

Why :func:`beam_functions`: the beam model's expanded SX residual inlines every element,
so its Jacobian is one straight-line program of ~17 000 operations per element. C
compilers spend super-linear time allocating registers in such a function (measured: about
2 minutes at -O1 for 20 elements), so code generation of the expanded graph does not scale.
:func:`beam_functions` builds the same residual and its sparse Jacobians as MX functions
that ``map`` one per-element SX kernel (value and element Jacobian) over the elements and
scatter-add the blocks. Their C code holds each kernel once, inside a loop, so the compile
time does not grow with the element count.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import threading
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np
import scipy.sparse as sp

from casgla.beam.element import N_ENV, N_PROP, element_functions, node_functions
from casgla.beam.model import BeamModel

__all__ = ["CodegenError", "CodegenWarning", "Library", "BeamFunctions", "build_library",
           "compile_function", "compiled", "default_cache_dir", "beam_functions",
           "compiled_beam_functions"]

# -O1: measured on the 80-element static Jacobian (studies/bench/beam_residual.py, flag
# sweep; CPU time per evaluation / compile time): -O0 1.25 ms / 1.5 s, -O1 0.54 ms / 4.5 s,
# -O2 0.54 ms / 8.6 s, -O3 0.54 ms / 9.8 s. -O2 and -O3 are no faster than -O1 on these
# straight-line kernels and compile twice as long.
DEFAULT_FLAGS = ("-O1",)


class CodegenError(RuntimeError):
    """Code generation, compilation or loading of a shared library failed."""


class CodegenWarning(UserWarning):
    """Compilation failed; the CasADi VM function is used instead."""


@dataclass(frozen=True)
class Library:
    """A compiled shared library of one CasADi function.

    Attributes
    ----------
    path : Path
        The shared library.
    key : str
        Hex SHA-256 of the serialized function, the compiler and its flags.
    seconds : float
        Wall time of code generation and compilation [s]; 0 when found in the cache.
    cached : bool
        True if the library was already in the cache.
    """

    path: Path
    key: str
    seconds: float
    cached: bool


def default_cache_dir() -> Path:
    """``$CASGLA_CACHE`` if set, else ``~/.cache/casgla``."""
    env = os.environ.get("CASGLA_CACHE")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "casgla"


def _check_flags(flags: Sequence[str]) -> tuple[str, ...]:
    # a bare string would be split into characters by tuple()
    if isinstance(flags, str) or not all(isinstance(f, str) for f in flags):
        raise ValueError(f"flags: must be a sequence of compiler flag strings, e.g. ('-O1',), "
                         f"got {flags!r}")
    return tuple(flags)


def _function_key(fun: ca.Function, cc: str, flags: tuple[str, ...]) -> str:
    h = hashlib.sha256()
    try:
        h.update(fun.serialize().encode())
    except RuntimeError:
        # not serializable (e.g. an external or a callback): hash the generated C instead
        h.update(_c_source(fun).encode())
    for part in (ca.__version__, platform.machine(), cc, *flags):
        h.update(b"\0" + part.encode())
    return h.hexdigest()


def _c_source(fun: ca.Function) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        return Path(_generate(fun, Path(tmp))).read_text()


#: Code generation runs one at a time (CasADi objects are not shared across threads);
#: the compiler processes of concurrent builds run in parallel.
_GENERATE_LOCK = threading.Lock()


def _generate(fun: ca.Function, folder: Path) -> str:
    with _GENERATE_LOCK:
        cg = ca.CodeGenerator(f"{fun.name()}.c", {"with_header": False})
        cg.add(fun)
        return cg.generate(str(folder) + os.sep)


def build_library(fun: ca.Function, *, cache_dir: str | Path | None = None,
                  flags: Sequence[str] = DEFAULT_FLAGS, cc: str | None = None) -> Library:
    """Generate C code for ``fun`` and compile it into a cached shared library.

    Parameters
    ----------
    fun : casadi.Function
        Any function CasADi can generate code for (SX, MX with maps, ...).
    cache_dir : str or Path, optional
        Cache folder; default :func:`default_cache_dir`. Created if missing.
    flags : sequence of str
        Compiler flags, e.g. ``("-O1",)``; ``-fPIC -shared`` are always added.
    cc : str, optional
        Compiler command; default ``$CC`` or ``cc``.

    Returns
    -------
    Library

    Raises
    ------
    CodegenError
        If the compiler is not found, code generation or compilation fails.
    """
    flags = _check_flags(flags)
    cc = cc or os.environ.get("CC") or "cc"
    exe = shutil.which(cc)
    if exe is None:
        raise CodegenError(f"C compiler {cc!r} not found on PATH")
    folder = Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    key = _function_key(fun, cc, flags)
    target = folder / f"{fun.name()}_{key[:20]}.so"
    if target.is_file():
        return Library(target, key, 0.0, True)
    t0 = time.perf_counter()
    # build in a private folder and rename into place, so that concurrent builds of the
    # same function never load a half-written library
    with tempfile.TemporaryDirectory(dir=folder, prefix="build_") as tmp:
        try:
            src = _generate(fun, Path(tmp))
        except RuntimeError as exc:
            raise CodegenError(f"code generation of {fun.name()} failed: {exc}") from exc
        lib = Path(tmp) / target.name
        cmd = [exe, *flags, "-fPIC", "-shared", src, "-o", str(lib), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            msg = (proc.stderr or proc.stdout).strip().splitlines()
            raise CodegenError(f"{' '.join(cmd[:1 + len(flags)])} failed with exit code "
                               f"{proc.returncode}: {msg[-1] if msg else 'no output'}")
        os.replace(lib, target)
    return Library(target, key, time.perf_counter() - t0, False)


def compile_function(fun: ca.Function, target: Path, *,
                     flags: Sequence[str] = DEFAULT_FLAGS, cc: str | None = None) -> float:
    """Generate C for ``fun`` and compile it into the shared library ``target`` (built in a
    private folder next to it and renamed into place, so concurrent builds never load a
    half-written library). Returns the build time [s].

    Raises
    ------
    CodegenError
        If the compiler is missing or code generation or compilation fails.
    """
    flags = _check_flags(flags)
    cc = cc or os.environ.get("CC") or "cc"
    exe = shutil.which(cc)
    if exe is None:
        raise CodegenError(f"C compiler {cc!r} not found on PATH")
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(dir=target.parent, prefix="build_") as tmp:
        try:
            src = _generate(fun, Path(tmp))
        except RuntimeError as exc:
            raise CodegenError(f"code generation of {fun.name()} failed: {exc}") from exc
        lib = Path(tmp) / target.name
        cmd = [exe, *flags, "-fPIC", "-shared", src, "-o", str(lib), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            msg = (proc.stderr or proc.stdout).strip().splitlines()
            raise CodegenError(f"{' '.join(cmd[:1 + len(flags)])} failed with exit code "
                               f"{proc.returncode}: {msg[-1] if msg else 'no output'}")
        os.replace(lib, target)
    return time.perf_counter() - t0


def _same_signature(a: ca.Function, b: ca.Function) -> bool:
    return (a.n_in() == b.n_in() and a.n_out() == b.n_out()
            and all(a.sparsity_in(i) == b.sparsity_in(i) for i in range(a.n_in()))
            and all(a.sparsity_out(i) == b.sparsity_out(i) for i in range(a.n_out())))


def compiled(fun: ca.Function, *, cache_dir: str | Path | None = None,
             flags: Sequence[str] = DEFAULT_FLAGS, cc: str | None = None) -> ca.Function:
    """The code-generated, compiled version of ``fun``, or ``fun`` itself as fallback.

    Parameters
    ----------
    fun : casadi.Function
    cache_dir : str or Path, optional
        Cache folder (default ``$CASGLA_CACHE`` or ``~/.cache/casgla``).
    flags : sequence of str
        Compiler flags (default ``("-O1",)``; see :data:`DEFAULT_FLAGS`).
    cc : str, optional
        Compiler command (default ``$CC`` or ``cc``).

    Returns
    -------
    casadi.Function
        Same inputs, outputs, names and sparsity as ``fun``.

    Warns
    -----
    CodegenWarning
        When no compiler is found or the build or loading fails; ``fun`` is returned.
    """
    flags = _check_flags(flags)
    try:
        lib = build_library(fun, cache_dir=cache_dir, flags=flags, cc=cc)
        ext = ca.external(fun.name(), str(lib.path))
        if not _same_signature(ext, fun):
            raise CodegenError(f"{lib.path} does not match the signature of {fun.name()}")
    except (CodegenError, RuntimeError, OSError) as exc:
        warnings.warn(f"C code generation of {fun.name()} unavailable ({exc}); using the "
                      f"CasADi VM function", CodegenWarning, stacklevel=2)
        return fun
    return ext


# --------------------------------------------------------------------------------------
# beam residual and Jacobians assembled from per-element kernels
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BeamFunctions:
    """Beam residual and sparse Jacobians built for code generation.

    Same equations as :attr:`BeamModel.residual` (tested to round-off), assembled from
    per-element and per-node kernels mapped over the mesh.

    Attributes
    ----------
    residual : casadi.Function
        ``(q, qd, qdd, qr, env, f_dead, f_fol) -> r`` (n_free,), the signature of
        :attr:`BeamModel.residual`.
    static_jacobian : casadi.Function
        ``(q, qr, env, f_dead, f_fol) -> (r, J)``: the static residual ``r(q)`` at
        ``qd = qdd = 0`` and its sparse tangent ``J = dr/dq`` (n_free, n_free).
    dae_jacobian : casadi.Function
        ``(q, qd, qdd, qr, env, f_dead, f_fol) -> (r, J)``: the residual and
        ``J = dr/d[q; qd; qdd]`` (n_free, 3 n_free), i.e. ``[K_t, C_t, M]``.
    """

    residual: ca.Function
    static_jacobian: ca.Function
    dae_jacobian: ca.Function


def _kernel(name: str, inputs: list[ca.SX], wrt: ca.SX, r: ca.SX
            ) -> tuple[ca.Function, np.ndarray, np.ndarray]:
    """Kernel ``inputs -> (r, nz(dr/dwrt))`` and the rows/cols of those nonzeros."""
    jac = ca.jacobian(r, wrt)
    rows, cols = jac.sparsity().get_triplet()
    f = ca.Function(name, inputs, [r, ca.vertcat(*jac.nonzeros())], {"cse": True})
    return f, np.asarray(rows, dtype=int), np.asarray(cols, dtype=int)


def _dm_sparse(a: sp.spmatrix) -> ca.DM:
    a = sp.csc_matrix(a)
    return ca.DM(ca.Sparsity(a.shape[0], a.shape[1], a.indptr.tolist(), a.indices.tolist()),
                 a.data.tolist())


def _scatter(n_rows: int, ids: np.ndarray) -> ca.DM:
    """Constant sparse matrix adding the entries ``ids`` (free indices, -1 dropped) of a
    flattened block vector into a vector of length ``n_rows``."""
    keep = np.flatnonzero(ids >= 0)
    return _dm_sparse(sp.csc_matrix((np.ones(keep.size), (ids[keep], keep)),
                                    shape=(n_rows, ids.size)))


def _pattern(shape: tuple[int, int], rows: np.ndarray, cols: np.ndarray
             ) -> tuple[ca.Sparsity, ca.DM]:
    """Sparsity of the sum of entries ``(rows, cols)`` (-1: dropped) and the constant matrix
    mapping the flattened entry vector onto its nonzeros (CSC order)."""
    keep = (rows >= 0) & (cols >= 0)
    # column-major key: np.unique then orders the nonzeros as CSC does
    key = cols[keep].astype(np.int64) * shape[0] + rows[keep]
    uniq, inv = np.unique(key, return_inverse=True)
    S = sp.csc_matrix((np.ones(inv.size), (inv, np.flatnonzero(keep))),
                      shape=(uniq.size, rows.size))
    pattern = ca.Sparsity.triplet(shape[0], shape[1], (uniq % shape[0]).tolist(),
                                  (uniq // shape[0]).tolist())
    return pattern, _dm_sparse(S)


@dataclass(frozen=True)
class _Mapped:
    """One kernel mapped over mesh entities: its value and Jacobian-nonzero outputs
    (MX, one column per entity) and the global row and column of every entry."""

    value: ca.MX
    jac_nz: ca.MX
    rows: np.ndarray  # (n_entities * 12 or 6,) free row index of each value entry
    jac_rows: np.ndarray  # (nnz * n_entities,)
    jac_cols: np.ndarray


def _mapped(kernel: ca.Function, local: tuple[np.ndarray, np.ndarray], args: list,
            dofs: np.ndarray, free_of: np.ndarray, n: int) -> _Mapped:
    """Map ``kernel`` over the columns of ``args`` (entity DOFs ``dofs``, (k, n_ent));
    its Jacobian columns are ``[d/dq, d/dqd, d/dqdd][:n_blocks]`` of k each."""
    value, jnz = kernel.map(dofs.shape[1])(*args)
    lr, lc = local
    f = free_of[dofs]  # (k, n_ent)
    k = dofs.shape[0]
    rows = f[lr, :]
    block, loc = np.divmod(lc, k)
    cols = np.where(f[loc, :] >= 0, f[loc, :] + n * block[:, None], -1)
    return _Mapped(value, jnz, f.ravel(order="F"), rows.ravel(order="F"),
                   cols.ravel(order="F"))


def _assemble(parts: list[_Mapped], n: int, n_cols: int) -> tuple[ca.MX, ca.MX]:
    """Sum residual blocks into ``r`` (n,) and Jacobian blocks into sparse ``J``."""
    r = 0
    for p in parts:
        r = r + ca.mtimes(_scatter(n, p.rows), ca.vec(p.value))
    pattern, S = _pattern((n, n_cols), np.concatenate([p.jac_rows for p in parts]),
                          np.concatenate([p.jac_cols for p in parts]))
    J = ca.MX(pattern, ca.mtimes(S, ca.vertcat(*[ca.vec(p.jac_nz) for p in parts])))
    return r, J


@cache
def _kernels() -> dict[str, tuple[ca.Function, np.ndarray, np.ndarray]]:
    """Per-element and per-node SX kernels (independent of the mesh: built once).

    ``"*_r"`` entries compute the residual block; the others return ``(r, nz(J))`` with
    the local rows and columns of the Jacobian nonzeros. The static kernels get
    ``qd = qdd = 0`` at build time, so that the inertial terms vanish from their code.
    """
    ef, nf = element_functions(), node_functions()
    qe, qde, qdde = ca.SX.sym("qe", 12), ca.SX.sym("qde", 12), ca.SX.sym("qdde", 12)
    qre, prop, env = ca.SX.sym("qr", 8), ca.SX.sym("prop", N_PROP), ca.SX.sym("env", N_ENV)
    qn, qdn, qddn = ca.SX.sym("qn", 6), ca.SX.sym("qdn", 6), ca.SX.sym("qddn", 6)
    qrn, fd, ff = ca.SX.sym("qr", 4), ca.SX.sym("fd", 6), ca.SX.sym("ff", 6)
    lm = ca.SX.sym("lm", 13)
    z12, z6 = ca.SX.zeros(12), ca.SX.zeros(6)
    r_ed = ef["residual"](qe, qde, qdde, qre, prop, env)
    r_ld = nf["lumped"](qn, qdn, qddn, qrn, lm, env)
    r_load = -nf["loads"](qn, qrn, fd, ff)  # the residual is internal minus applied
    none = np.zeros(0, dtype=int)
    cse = {"cse": True}
    return {
        "elem_r": (ca.Function("elem_r", [qe, qde, qdde, qre, prop, env], [r_ed], cse),
                   none, none),
        "load_r": (ca.Function("node_load_r", [qn, qrn, fd, ff], [r_load], cse), none, none),
        "lumped_r": (ca.Function("lumped_r", [qn, qdn, qddn, qrn, lm, env], [r_ld], cse),
                     none, none),
        "elem_static": _kernel("elem_static", [qe, qre, prop, env], qe,
                               ef["residual"](qe, z12, z12, qre, prop, env)),
        "elem_dae": _kernel("elem_dae", [qe, qde, qdde, qre, prop, env],
                            ca.vertcat(qe, qde, qdde), r_ed),
        "load": _kernel("node_load", [qn, qrn, fd, ff], qn, r_load),
        "lumped_static": _kernel("lumped_static", [qn, qrn, lm, env], qn,
                                 nf["lumped"](qn, z6, z6, qrn, lm, env)),
        "lumped_dae": _kernel("lumped_dae", [qn, qdn, qddn, qrn, lm, env],
                              ca.vertcat(qn, qdn, qddn), r_ld),
    }


def beam_functions(model: BeamModel) -> BeamFunctions:
    """Residual and sparse Jacobians of ``model`` as mapped per-element kernels.

    Parameters
    ----------
    model : BeamModel

    Returns
    -------
    BeamFunctions
        MX functions; evaluate them in the VM or pass them to :func:`compiled`.
    """
    ac = model.aircraft
    n, nn, ne = model.n, ac.n_nodes, ac.n_elements
    ker = _kernels()
    coo = model.dofs.P.tocoo()
    free_of = -np.ones(6 * nn, dtype=int)  # full nodal DOF -> free coordinate (-1: clamped)
    free_of[coo.row] = coo.col

    # MX inputs and gathers, in the DOF layout of casgla.beam.model
    q, qd, qdd = ca.MX.sym("q", n), ca.MX.sym("qd", n), ca.MX.sym("qdd", n)
    qr, env = ca.MX.sym("qr", 4 * nn), ca.MX.sym("env", 9)
    f_dead, f_fol = ca.MX.sym("f_dead", 6 * nn), ca.MX.sym("f_fol", 6 * nn)
    P = _dm_sparse(model.dofs.P)
    qf = ca.mtimes(P, q) + ca.DM(model.dofs.q_fixed)
    qdf, qddf = ca.mtimes(P, qd), ca.mtimes(P, qdd)

    def gather(v, ids: np.ndarray) -> ca.MX:
        return ca.reshape(v[ids.ravel(order="F").tolist()], ids.shape[0], ids.shape[1])

    def node_ids(nodes: np.ndarray, k: int) -> np.ndarray:
        return k * nodes[None, :] + np.arange(k)[:, None]

    el = ac.elements
    edofs = model.element_dofs()  # (12, ne)
    eqr = np.vstack([node_ids(el[:, 0], 4), node_ids(el[:, 1], 4)])
    E = [gather(qf, edofs), gather(qdf, edofs), gather(qddf, edofs), gather(qr, eqr),
         ca.DM(model.props), ca.repmat(env, 1, ne)]
    nodes = np.arange(nn)
    ndofs = node_ids(nodes, 6)
    N = [gather(qf, ndofs), gather(qr, node_ids(nodes, 4)), ca.reshape(f_dead, 6, nn),
         ca.reshape(f_fol, 6, nn)]
    lnodes = np.array([m.node for m in ac.lumped], dtype=int)
    ldofs = node_ids(lnodes, 6)
    L = [gather(qf, ldofs), gather(qdf, ldofs), gather(qddf, ldofs),
         gather(qr, node_ids(lnodes, 4)), ca.DM(model.lumped), ca.repmat(env, 1, lnodes.size)
         ] if lnodes.size else []

    def mapped(name, args, dofs):
        kernel, lr, lc = ker[name]
        return _mapped(kernel, (lr, lc), args, dofs, free_of, n)

    def summed(name, args, dofs):
        value = ker[name][0].map(dofs.shape[1])(*args)
        return ca.mtimes(_scatter(n, free_of[dofs].ravel(order="F")), ca.vec(value))

    names = ["q", "qd", "qdd", "qr", "env", "f_dead", "f_fol"]
    # residual
    r = summed("elem_r", E, edofs) + summed("load_r", N, ndofs)
    if L:
        r += summed("lumped_r", L, ldofs)
    residual = ca.Function("beam_residual_el", [q, qd, qdd, qr, env, f_dead, f_fol], [r],
                           names, ["r"])
    # static Jacobian
    parts = [mapped("elem_static", [E[0], E[3], E[4], E[5]], edofs), mapped("load", N, ndofs)]
    if L:
        parts.append(mapped("lumped_static", [L[0], L[3], L[4], L[5]], ldofs))
    r_s, J_s = _assemble(parts, n, n)
    static_jacobian = ca.Function("beam_static_jac_el", [q, qr, env, f_dead, f_fol], [r_s, J_s],
                                  ["q", "qr", "env", "f_dead", "f_fol"], ["r", "J"])
    # DAE Jacobian w.r.t. [q; qd; qdd]
    parts = [mapped("elem_dae", E, edofs), mapped("load", N, ndofs)]
    if L:
        parts.append(mapped("lumped_dae", L, ldofs))
    r_d, J_d = _assemble(parts, n, 3 * n)
    dae_jacobian = ca.Function("beam_dae_jac_el", [q, qd, qdd, qr, env, f_dead, f_fol],
                               [r_d, J_d], names, ["r", "J"])
    return BeamFunctions(residual, static_jacobian, dae_jacobian)


def compiled_beam_functions(model: BeamModel, *, cache_dir: str | Path | None = None,
                            flags: Sequence[str] = DEFAULT_FLAGS, cc: str | None = None
                            ) -> BeamFunctions:
    """:func:`beam_functions` with every function passed through :func:`compiled`
    (each falls back to the VM with a :class:`CodegenWarning`)."""
    bf = beam_functions(model)
    kw = {"cache_dir": cache_dir, "flags": flags, "cc": cc}
    return BeamFunctions(compiled(bf.residual, **kw), compiled(bf.static_jacobian, **kw),
                         compiled(bf.dae_jacobian, **kw))
