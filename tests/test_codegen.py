"""C code generation: compiled functions equal the VM, caching, fallback; mapped kernels
equal the model's own residual and Jacobians."""

import shutil

import casadi as ca
import numpy as np
import pytest

from casgla.aircraft import parse_aircraft
from casgla.beam import build_beam
from casgla.beam.codegen import (
    CodegenWarning,
    beam_functions,
    build_library,
    compiled,
    default_cache_dir,
)

needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")

# Round-off bound for the same arithmetic in another order (kernels with common
# subexpressions eliminated, compiled code, scatter-add order): values are O(1e5) sums of
# O(1e4) terms, so 1e-12 relative to the largest entry is ~1e4 ulps of headroom and far
# below any modelling error (a wrong term or sign shows up at O(1)).
RTOL = 1e-12


def crooked_beam(ne_per_segment: int = 2):
    """Swept, dihedral, offset-cg, strain-rate damped beam with a lumped mass: every kernel
    path is used."""
    return parse_aircraft({
        "name": "crooked", "boundary": {"type": "clamped", "node": [0, 0, 0]},
        "beams": [{"name": "b", "up": [0, 0, 1],
                   "segments": [{"start": [0, 0, 0], "end": [0.3, 2, 0.2],
                                 "elements": ne_per_segment},
                                {"end": [0.5, 4, 0.5], "elements": ne_per_segment}],
                   "EA": 1e5, "GA2": 1e5, "GA3": 1e5, "GJ": 10, "EI2": 20, "EI3": 40,
                   "mass": 0.7, "cg_up": 0.01, "cg_aft": 0.05, "I1": 0.1, "I2": 1e-3,
                   "I3": 1e-3, "damping_force": 2e-3, "damping_moment": 1e-3}],
        "lumped_masses": [{"position": [0.3, 2, 0.2], "mass": 2.0, "offset": [0.1, 0, 0.05],
                           "inertia": [0.1, 0.2, 0.3]}]})


@pytest.fixture(scope="module")
def model():
    return build_beam(crooked_beam())


@pytest.fixture(scope="module")
def kernels(model):
    return beam_functions(model)


def random_state(model, seed=0):
    """Deformed state, rates, unit reference quaternions, environment and loads."""
    rng = np.random.default_rng(seed)
    n, nn = model.n, model.aircraft.n_nodes
    qr = rng.standard_normal((nn, 4))
    qr /= np.linalg.norm(qr, axis=1)[:, None]
    return (model.q0() + 0.1 * rng.standard_normal(n), rng.standard_normal(n),
            rng.standard_normal(n), qr.ravel(), rng.standard_normal(9),
            rng.standard_normal(6 * nn), rng.standard_normal(6 * nn))


def rel_err(a, b) -> float:
    a, b = np.asarray(ca.DM(a)), np.asarray(ca.DM(b))
    return float(np.abs(a - b).max() / np.abs(b).max())


def model_jacobians(model, args):
    """Reference: SX Jacobians of the model's own residual."""
    q, qd, qdd, qr, env, fd, ff = args
    n = model.n
    Q, QD, QDD = ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("qdd", n)
    rs = model.residual(Q, ca.SX.zeros(n), ca.SX.zeros(n), qr, env, fd, ff)
    rd = model.residual(Q, QD, QDD, qr, env, fd, ff)
    fs = ca.Function("s", [Q], [rs, ca.jacobian(rs, Q)])
    fd_ = ca.Function("d", [Q, QD, QDD], [ca.jacobian(rd, ca.vertcat(Q, QD, QDD))])
    return fs(q), fd_(q, qd, qdd)


def test_mapped_kernels_equal_model_residual_and_jacobians(model, kernels):
    args = random_state(model)
    q, qd, qdd, qr, env, fd, ff = args
    (rs_ref, Js_ref), Jd_ref = model_jacobians(model, args)
    assert rel_err(kernels.residual(*args), model.residual(*args)) < RTOL
    r_s, J_s = kernels.static_jacobian(q, qr, env, fd, ff)
    assert rel_err(r_s, rs_ref) < RTOL
    assert rel_err(J_s, Js_ref) < RTOL
    r_d, J_d = kernels.dae_jacobian(*args)
    assert rel_err(r_d, model.residual(*args)) < RTOL
    assert rel_err(J_d, Jd_ref) < RTOL


def test_mapped_jacobian_sparsity_is_the_model_pattern(model, kernels):
    # same structural pattern as CasADi's own Jacobian of the model: banded, 3 node
    # blocks per row of a 2-node-element chain
    args = random_state(model, seed=1)
    (_, Js_ref), Jd_ref = model_jacobians(model, args)
    assert kernels.static_jacobian.sparsity_out("J") == Js_ref.sparsity()
    assert kernels.dae_jacobian.sparsity_out("J") == Jd_ref.sparsity()
    n = model.n
    rows, cols = kernels.static_jacobian.sparsity_out("J").get_triplet()
    assert max(abs(np.array(rows) // 6 - np.array(cols) // 6)) <= 1
    assert kernels.static_jacobian.sparsity_out("J").nnz() <= 3 * 36 * (n // 6)


def test_kernel_code_size_does_not_grow_with_elements():
    # the point of the mapped form: one kernel in the C code, whatever the mesh
    small = beam_functions(build_beam(crooked_beam(1))).static_jacobian
    big = beam_functions(build_beam(crooked_beam(6))).static_jacobian
    assert small.n_instructions() == big.n_instructions()


@needs_cc
def test_compiled_equals_vm_on_random_inputs(model, kernels, tmp_path):
    # default flags for the residual; -O0 for the Jacobian, whose kernel compiles 8x faster
    # (IEEE arithmetic at every level: the benchmark checks -O1 against the VM too)
    with_vm = [kernels.residual, kernels.static_jacobian]
    comp = [compiled(kernels.residual, cache_dir=tmp_path),
            compiled(kernels.static_jacobian, cache_dir=tmp_path, flags=("-O0",))]
    for f, c in zip(with_vm, comp, strict=True):
        assert c is not f and c.name() == f.name()
        assert [c.name_in(i) for i in range(c.n_in())] == f.name_in()
    for seed in range(3):
        q, qd, qdd, qr, env, fd, ff = random_state(model, seed)
        assert rel_err(comp[0](q, qd, qdd, qr, env, fd, ff),
                       with_vm[0](q, qd, qdd, qr, env, fd, ff)) < RTOL
        for out_c, out_v in zip(comp[1](q, qr, env, fd, ff), with_vm[1](q, qr, env, fd, ff),
                                strict=True):
            assert out_c.sparsity() == out_v.sparsity()
            assert rel_err(out_c, out_v) < RTOL


def scaled_sine(k: float) -> ca.Function:
    x = ca.SX.sym("x", 3)
    return ca.Function("scaled_sine", [x], [k * ca.sin(x)], ["x"], ["y"])


@needs_cc
def test_cache_hit_and_distinct_libraries_for_distinct_functions(tmp_path):
    f2, f3 = scaled_sine(2.0), scaled_sine(3.0)
    lib = build_library(f2, cache_dir=tmp_path, flags=("-O0",))
    assert not lib.cached and lib.path.is_file() and lib.seconds > 0
    again = build_library(scaled_sine(2.0), cache_dir=tmp_path, flags=("-O0",))
    assert again.cached and again.path == lib.path and again.seconds == 0
    assert build_library(f2, cache_dir=tmp_path, flags=("-O1",)).key != lib.key
    # same C symbol name in two libraries: each loaded function keeps its own code
    c2 = compiled(f2, cache_dir=tmp_path, flags=("-O0",))
    c3 = compiled(f3, cache_dir=tmp_path, flags=("-O0",))
    x = np.array([0.1, 0.5, 1.0])
    np.testing.assert_allclose(np.asarray(c2(x)).ravel(), 2 * np.sin(x), rtol=1e-15)
    np.testing.assert_allclose(np.asarray(c3(x)).ravel(), 3 * np.sin(x), rtol=1e-15)


def test_missing_compiler_falls_back_to_vm(tmp_path):
    f = scaled_sine(2.0)
    with pytest.warns(CodegenWarning, match="not found.*CasADi VM"):
        out = compiled(f, cache_dir=tmp_path, cc="no-such-compiler-casgla")
    assert out is f
    assert not any(tmp_path.glob("*.so"))


@needs_cc
def test_failed_build_falls_back_to_vm(tmp_path):
    f = scaled_sine(2.0)
    with pytest.warns(CodegenWarning, match="failed with exit code"):
        out = compiled(f, cache_dir=tmp_path, flags=("-fno-such-flag-casgla",))
    assert out is f
    assert not any(tmp_path.glob("*.so"))  # no half-built library left in the cache


def test_flags_must_be_a_sequence_of_strings(tmp_path):
    with pytest.raises(ValueError, match="flags: must be a sequence"):
        compiled(scaled_sine(1.0), cache_dir=tmp_path, flags="-O1")


def test_cache_dir_from_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("CASGLA_CACHE", str(tmp_path / "c"))
    assert default_cache_dir() == tmp_path / "c"
    monkeypatch.delenv("CASGLA_CACHE")
    assert default_cache_dir().parts[-2:] == (".cache", "casgla")


@needs_cc
def test_kernels_compile_concurrently_into_the_cache(monkeypatch, tmp_path):
    """A first build compiles the kernels' libraries in parallel (casgla.kernels.
    compile_kernels); each library must load and equal the VM, as one compiled alone."""
    from casgla.kernels import body_kernel, compile_kernels, thrust_kernel

    monkeypatch.setenv("CASGLA_CACHE", str(tmp_path))
    ks = [thrust_kernel(), body_kernel()]
    compile_kernels(ks, workers=2)
    rng = np.random.default_rng(3)
    for k in ks:
        libs = sorted(p.name for p in k.cache_folder().glob("*.so"))
        assert libs == sorted(f"{k.name}_{t}.so" for t in ("j", "r"))
        fv, fj, _, is_c = k.functions(True)
        assert is_c
        v, p = rng.standard_normal(k.value.size1_in(0)), rng.standard_normal(
            k.value.size1_in(1))
        assert rel_err(fv(v, p), k.value(v, p)) < RTOL
        for a, b in zip(fj(v, p), k.jacobian(v, p), strict=True):
            assert rel_err(a, b) < RTOL
