"""Sweeps: case ids, grids and mass cases; the engine on a local Dask cluster and on a
separately started ``dask scheduler`` with two ``dask worker`` processes; a worker killed
mid-sweep, an interrupted client, and resuming (tiny Patil wing, elements_scale 0.25)."""

from __future__ import annotations

import csv
import dataclasses
import functools
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from casgla.aircraft import load_aircraft, model_path
from casgla.cli import main
from casgla.sweep import (
    AddedMass,
    Case,
    MassCase,
    SweepSession,
    SweepStore,
    load_spec,
    load_sweep,
    run_case,
    run_sweep,
)

SPEC_TOML = """\
[sweep]
aircraft = "patil_wing"
elements_scale = 0.25
model = ["rom", "linear"]
loop = ["open", "closed"]
gust_gradient = [5.0, 10.0]   # m
gust_amplitude = 0.2          # m/s
Kc = 1.0
method = "riccati"
n_structural = 2
t_after = 2.0                 # s
"""
#: Each sweep test waits at most this long for a case [s] (a stalled cluster fails).
IDLE = 300.0


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("spec") / "sweep.toml"
    p.write_text(SPEC_TOML)
    return p


@pytest.fixture(scope="module")
def cases(spec_file) -> tuple[Case, ...]:
    return load_spec(spec_file).cases()


def _case(**kw) -> Case:
    base = dict(aircraft="patil_wing", elements_scale=0.25, model="rom", loop="closed",
                gust_gradient=10.0, gust_amplitude=0.2, speed=20.0, rho=0.0889,
                aoa=math.radians(1.0), gravity=9.80665, surface="flap", n_structural=2,
                t_after=2.0)
    return Case(**(base | kw))


def _physics(rows):
    """Table rows as comparable tuples."""
    return [tuple(r.items()) for r in rows]


# --------------------------------------------------------------------------------------
# ids, grids, mass cases (no cluster)
# --------------------------------------------------------------------------------------
def test_case_id_is_a_content_hash(tmp_path):
    c = _case()
    assert c.id == _case(speed=20).id == _case(gust_gradient=10).id  # int == float
    assert c.id != _case(gust_gradient=10.5).id
    assert len(c.id) == 16 and int(c.id, 16) >= 0
    # fields that do not matter are normalised away: no duplicate cases
    assert _case(loop="open", Kc=5.0).id == _case(loop="open", Kc=1.0, method="lmi").id
    assert _case(model="linear", loop="open", n_structural=3).id == _case(
        model="linear", loop="open", n_structural=5).id
    assert _case(rtol=1e-3).id == c.id  # rtol is for the nonlinear model only
    # the model file counts by its content, not its path
    src = tmp_path / "wing.toml"
    shutil.copy(model_path("patil_wing"), src)
    assert _case(aircraft=str(src)).id == c.id
    src.write_text(src.read_text() + "\n# edited\n")
    assert _case(aircraft=str(src)).id != c.id
    # a record round-trips to the same case
    m = MassCase("store", 1.1, 0.9, (AddedMass("tip", 0.3, (0.0, 0.01, 0.0), (1e-4, 1e-4, 0)),))
    c2 = _case(mass=m)
    assert Case.from_record(json.loads(json.dumps(c2.record()))) == c2
    assert Case.from_record(c2.record()).id == c2.id


@pytest.mark.parametrize("kw, match", [
    ({"gust_gradient": 0.0}, r"gust_gradient H \[m\]: must be finite, > 0"),
    ({"gust_amplitude": 0.0}, r"gust_amplitude \[m/s\]: must be finite, != 0"),
    ({"speed": -1.0}, r"speed \[m/s\]: must be finite, > 0"),
    ({"model": "cfd"}, r"model: must be one of \('rom', 'linear', 'nonlinear'\)"),
    ({"Kc": 0.0}, r"Kc \[-\]: must be finite, > 0"),
    ({"method": "x"}, r"method: must be one of"),
    ({"n_structural": 0}, r"n_structural \[-\]: must be an integer >= 1"),
    ({"dt": 100.0}, r"dt \[s\]: the time grid"),
    ({"aoa": 2.0}, r"aoa \[rad\]: must be finite, >= -1.5708, <= 1.5708"),
])
def test_case_validation(kw, match):
    with pytest.raises(ValueError, match=match):
        _case(**kw)


def test_spec_grid_defaults_and_errors(spec_file, cases, tmp_path):
    # 2 models x 2 loops x 2 gusts
    assert len(cases) == 8 == len({c.id for c in cases})
    ac = load_aircraft("patil_wing")
    assert all(c.speed == ac.flight.speed and c.surface == ac.flight.gla_surface
               for c in cases)
    assert [c.loop for c in cases[:4]] == ["open", "closed", "open", "closed"]
    # open-loop cases of several Kc collapse to one
    spec = dataclasses.replace(load_spec(spec_file), Kc=(1.0, 3.0, 10.0), model="rom")
    assert len(spec.cases()) == 2 * (1 + 3)
    assert spec.axes["Kc"] == (1.0, 3.0, 10.0)
    bad = {
        "[sweep]\naircraft='patil_wing'\ngust_gradient=1.0\ngust_amplitude=0.1\nspeeed=3\n":
            r"unknown key\(s\) \['speeed'\]",
        "[sweep]\naircraft='patil_wing'\ngust_gradient=1.0\n": r"missing required key",
        "[sweep]\naircraft='patil_wing'\ngust_gradient=1.0\ngust_amplitude=0.1\n"
        "mass='heavy'\n": r"unknown mass case 'heavy'",
        "[sweep]\naircraft='uav'\ngust_gradient=1.0\ngust_amplitude=0.1\n":
            r"free-flying aircraft",
        "[sweep]\naircraft='patil_wing'\ngust_gradient=1.0\ngust_amplitude=0.1\n"
        "surface='aileron'\n": r"surface: 'aileron' is not a control surface",
        "[sweep]\naircraft='patil_wing'\ngust_gradient=[]\ngust_amplitude=0.1\n":
            r"gust_gradient: an empty list",
        "[sweep]\naircraft='patil_wing'\ngust_gradient=1.0\ngust_amplitude=0.1\n"
        "mass='m'\n[masses.m]\nadded=[{node=0, mass=1.0}]\n": r"clamped root",
        "[sweep]\naircraft='patil_wing'\ngust_gradient=1.0\ngust_amplitude=0.1\n"
        "mass='m'\n[masses.m]\nstructural_scale=-1\n":
            r"masses.m: MassCase.structural_scale \[-\]: must be finite and > 0",
    }
    for text, match in bad.items():
        p = tmp_path / "bad.toml"
        p.write_text(text)
        with pytest.raises(ValueError, match=match):
            load_spec(p).cases()


def test_documented_example_spec():
    spec = load_spec(Path(__file__).parents[1] / "docs" / "sweep.toml")
    cs = spec.cases()
    # (open + 2 Kc) x 4 gradients x 2 masses x 2 models
    assert len(cs) == 48
    assert {c.mass.name for c in cs} == {"nominal", "store"}


def test_mass_case_transformation():
    ac = load_aircraft("patil_wing", elements_scale=0.25)
    assert MassCase().apply(ac) is ac
    m = MassCase("fuel", structural_scale=1.5, added=(AddedMass("tip", 2.0, (0.0, 0.0, 0.1)),))
    heavy = m.apply(ac)
    beam = float(ac.mass @ ac.lengths)
    assert heavy.total_mass() == pytest.approx(ac.total_mass() + 0.5 * beam + 2.0, rel=1e-12)
    assert np.array_equal(heavy.stiffness, ac.stiffness)
    assert np.array_equal(heavy.inertia, 1.5 * ac.inertia)
    assert heavy.lumped[-1].node == ac.tip_node() and heavy.lumped[-1].offset[2] == 0.1
    with pytest.raises(ValueError, match=r"AddedMass.node: must be in 0\.\."):
        MassCase("x", added=(AddedMass(999, 1.0),)).apply(ac)
    with pytest.raises(ValueError, match=r"AddedMass.inertia \[kg m\^2\]: .*triangle"):
        AddedMass("tip", 1.0, inertia=(1.0, 0.1, 0.1))
    with pytest.raises(ValueError, match=r"MassCase.name"):
        MassCase("no spaces")


def test_runners_rom_linear_nonlinear_agree_at_small_amplitude():
    """The three runners on one gust: at 1 % of U the responses are linear, so the full
    linear and the nonlinear peaks agree to a few 1e-3, and the 2-mode ROM with the full
    linear model within its truncation error."""
    peaks = {}
    for model in ("rom", "linear", "nonlinear"):
        for loop in ("open", "closed"):
            r = run_case(_case(model=model, loop=loop, t_after=1.0))
            assert r.ok and r.response.model == model
            peaks[model, loop] = r.metrics.tip_peak
            if loop == "closed":
                assert r.metrics.gamma > 0 and r.metrics.controller_order > 0
                assert r.metrics.delta_max > 0
            else:
                assert r.metrics.delta_max == 0.0 and r.design is None
    for loop in ("open", "closed"):
        assert peaks["nonlinear", loop] == pytest.approx(peaks["linear", loop], rel=5e-3)
        assert peaks["rom", loop] == pytest.approx(peaks["linear", loop], rel=0.05)
    assert peaks["linear", "closed"] < peaks["linear", "open"]  # the controller alleviates


def test_controller_designed_elsewhere_in_the_envelope(tmp_path):
    """A robustness case: the controller designed at 20 m/s flown at 18 m/s."""
    from casgla.sweep import DesignPoint
    from casgla.sweep.runners import design_key

    nominal = DesignPoint(speed=20.0, rho=0.0889, aoa=math.radians(1.0), gravity=9.80665)
    own = _case()
    assert _case(design_point=nominal).design_point is None  # its own condition
    assert _case(loop="open", speed=18.0, design_point=nominal).design_point is None
    off = _case(speed=18.0, design_point=nominal)
    assert off.id != _case(speed=18.0).id
    assert design_key(off) == design_key(own) != design_key(_case(speed=18.0))
    assert Case.from_record(off.record()) == off
    r_off, r_own, r_18 = run_case(off), run_case(own), run_case(_case(speed=18.0))
    assert r_off.metrics.gamma == r_own.metrics.gamma  # the same controller
    assert np.array_equal(r_off.design.matrices()[0], r_own.design.matrices()[0])
    assert r_off.metrics.gamma != r_18.metrics.gamma
    # flown at 18 m/s, the 20 m/s controller differs from the one designed there
    assert r_off.metrics.tip_peak != r_18.metrics.tip_peak
    assert r_off.metrics.tip_peak == pytest.approx(r_18.metrics.tip_peak, rel=0.05)
    # in a spec file: design = {speed = 20.0}, the rest from the model's [flight] table
    p = tmp_path / "robust.toml"
    p.write_text("[sweep]\naircraft='patil_wing'\nelements_scale=0.25\nloop='closed'\n"
                 "gust_gradient=10.0\ngust_amplitude=0.2\nspeed=[18.0, 20.0]\n"
                 "n_structural=2\ndesign={speed=20.0}\n")
    cs = load_spec(p).cases()
    assert [c.design_point for c in cs] == [dataclasses.replace(
        nominal, aoa=load_aircraft("patil_wing").flight.aoa), None]
    assert len({design_key(c) for c in cs}) == 1


def test_store_refuses_a_foreign_folder(tmp_path):
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "mine.txt").write_text("keep")
    with pytest.raises(FileExistsError, match="holds no sweep"):
        SweepStore(tmp_path / "x")
    assert (tmp_path / "x" / "mine.txt").read_text() == "keep"


# --------------------------------------------------------------------------------------
# the engine
# --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def local_run(cases, tmp_path_factory):
    """The uninterrupted reference: a LocalCluster of 2 worker processes."""
    out = tmp_path_factory.mktemp("local") / "sweep"
    res = run_sweep(cases, out, n_workers=2, progress=False, idle_timeout=IDLE,
                    chunk_size=3)  # batches of 3 and 1 per model
    return res, out


def test_local_cluster_sweep(local_run, cases):
    res, out = local_run
    assert res.complete and set(res.computed) == {c.id for c in cases}
    for c in cases:
        rec = json.loads((out / "cases" / f"{c.id}.json").read_text())
        assert rec["status"] == "ok" and rec["attempt"] == 1
        assert rec["run_id"] == res.run_id
        with np.load(out / "cases" / f"{c.id}.npz") as d:
            assert d["t"].shape == d["tip_z"].shape == c.time_grid.shape
        if c.loop == "closed":
            assert (out / rec["design"] / "design.json").is_file()
    # the table: every case, reductions against the open-loop twin
    rows = {r["id"]: r for r in res.table()}
    for c in cases:
        if c.loop == "closed":
            o = rows[c.open_loop.id]
            assert rows[c.id]["tip_peak_reduction"] == pytest.approx(
                1 - rows[c.id]["tip_peak"] / o["tip_peak"], rel=1e-12)
    with open(out / "table.csv") as fh:
        assert [r["id"] for r in csv.DictReader(fh)] == [c.id for c in cases]
    idx = json.loads((out / "index.json").read_text())
    assert idx["counts"] == {"ok": 8, "failed": 0, "pending": 0}
    # the results are those of the runner in this process: same code, same numbers
    # (up to the BLAS threading of this process, hence not bitwise)
    for c in cases[:2]:
        assert run_case(c).metrics.tip_peak == pytest.approx(
            res.results[c.id].metrics.tip_peak, rel=1e-9)
    # a rerun computes nothing and starts no cluster
    again = run_sweep(cases, out, progress=False, scheduler="tcp://127.0.0.1:1")
    assert again.computed == () and set(again.skipped) == {c.id for c in cases}
    assert _physics(again.table()) == _physics(res.table())
    assert _physics(load_sweep(out).table()) == _physics(res.table())


def _start(cmd: list[str], env: dict) -> subprocess.Popen:
    return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=30)
        try:  # a worker child left behind by its nanny
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


@pytest.fixture(scope="module")
def external_cluster(tmp_path_factory):
    """``dask scheduler`` and two ``dask worker`` processes started separately (as in the
    README: a task may take down one worker only, a worker holds only the task it runs);
    yields the scheduler address."""
    from distributed import Client

    d = tmp_path_factory.mktemp("cluster")
    sfile = d / "scheduler.json"
    # the fault-injecting runners below live in this module: make it importable there
    path = os.pathsep.join(p for p in (str(Path(__file__).parent),
                                       os.environ.get("PYTHONPATH")) if p)
    env = os.environ | {"DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0",
                        "DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION": "1.0",
                        "PYTHONPATH": path}
    dask = [sys.executable, "-m", "dask"]
    local = ["--host", "127.0.0.1", "--dashboard-address", "127.0.0.1:0"]  # free ports only
    procs = [_start(dask + ["scheduler", "--port", "0", *local, "--scheduler-file",
                            str(sfile)], env)]
    try:
        t0 = time.monotonic()
        while not sfile.is_file() or not sfile.read_text().strip():
            if time.monotonic() - t0 > 60 or procs[0].poll() is not None:
                raise RuntimeError("dask scheduler did not start")
            time.sleep(0.2)
        addr = json.loads(sfile.read_text())["address"]
        for _ in range(2):
            procs.append(_start(dask + ["worker", addr, "--nthreads", "1", "--nworkers", "1",
                                        *local], env))
        with Client(addr, timeout="60s") as c:
            c.wait_for_workers(2, timeout=120)
        yield addr
    finally:
        _stop(procs[1:])
        _stop(procs[:1])
        assert all(p.poll() is not None for p in procs)


def test_cli_sweep_on_external_scheduler(external_cluster, spec_file, local_run, tmp_path,
                                         capsys):
    out = tmp_path / "ext"
    assert main(["sweep", str(spec_file), "--out", str(out), "--dry-run"]) == 0
    assert not out.exists() and "8 cases" in capsys.readouterr().out
    assert main(["sweep", str(spec_file), "--out", str(out), "--scheduler", external_cluster,
                 "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "8 computed, 0 already finished, 0 failed" in text
    # the same sweep as on the local cluster: same single-threaded workers, same numbers
    assert (out / "table.csv").read_text() == (local_run[1] / "table.csv").read_text()
    # rerun: resumes (nothing to do); another spec into the same folder is refused
    assert main(["sweep", str(spec_file), "--out", str(out), "--no-progress"]) == 0
    assert "0 computed, 8 already finished" in capsys.readouterr().out
    other = tmp_path / "other.toml"
    other.write_text(SPEC_TOML.replace("[5.0, 10.0]", "[7.0]"))
    assert main(["sweep", str(other), "--out", str(out)]) == 2
    assert "holds another sweep" in capsys.readouterr().err


def _killing_runner(case, *, target: str, counter: Path, kills: int):
    """run_case, but the worker running ``target`` dies (SIGKILL) on its first ``kills``
    attempts."""
    if case.id == target:
        n = int(counter.read_text()) if counter.is_file() else 0
        if n < kills:
            counter.write_text(str(n + 1))
            os.kill(os.getpid(), signal.SIGKILL)
    return run_case(case)


def _interrupting_runner(case, *, target: str, counter: Path, client_pid: int):
    """run_case, but starting ``target`` interrupts the client (SIGINT, once) and takes a
    while."""
    if case.id == target and not counter.is_file():
        counter.write_text("1")
        os.kill(client_pid, signal.SIGINT)
        time.sleep(2.0)
    return run_case(case)


def test_killed_worker_is_recorded_retried_and_resumed(external_cluster, cases, local_run,
                                                       tmp_path):
    out = tmp_path / "kill"
    target = cases[-1].id  # a closed-loop full-linear case
    runner = functools.partial(_killing_runner, target=target, counter=tmp_path / "kills",
                               kills=2)
    # the 4 linear cases in one task: the kill fails all four, the retries run singly
    first = run_sweep(cases, out, scheduler=external_cluster, runner=runner,
                      progress=False, idle_timeout=IDLE, chunk_size=4)
    # killed on its attempt and on its one retry: recorded as failed with the error;
    # the cases killed with it succeeded on their retry
    assert first.failed == (target,)
    batch = [c.id for c in cases if c.model == "linear" and c.id != target]
    assert all(first.results[k].attempt == 2 for k in batch)
    assert all(first.results[k].previous_errors[0].startswith("KilledWorker") for k in batch)
    rec = json.loads((out / "cases" / f"{target}.json").read_text())
    assert rec["status"] == "failed" and rec["attempt"] == 2
    assert rec["error"].startswith("KilledWorker") and len(rec["previous_errors"]) == 1
    assert first.results[target].error == rec["error"]
    done = {c.id: (out / "cases" / f"{c.id}.json").stat().st_mtime_ns
            for c in cases if c.id != target}
    assert all(first.results[k].ok for k in done)
    # rerun: the finished cases are not recomputed, the failed one is retried
    second = run_sweep(cases, out, scheduler=external_cluster, runner=runner,
                       progress=False, idle_timeout=IDLE)
    assert second.complete and second.computed == (target,)
    assert set(second.skipped) == set(done)
    assert {k: (out / "cases" / f"{k}.json").stat().st_mtime_ns for k in done} == done
    assert all(second.results[k].run_id == first.run_id for k in done)
    rec = json.loads((out / "cases" / f"{target}.json").read_text())
    assert rec["status"] == "ok" and rec["attempt"] == 3 and rec["run_id"] == second.run_id
    assert [e.split(":")[0] for e in rec["previous_errors"]] == ["KilledWorker"] * 2
    # the final table equals the uninterrupted run's
    assert _physics(second.table()) == _physics(local_run[0].table())
    assert (out / "table.csv").read_text() == (local_run[1] / "table.csv").read_text()


def test_interrupted_client_resumes(external_cluster, cases, local_run, tmp_path):
    out = tmp_path / "int"
    target = cases[-2].id
    runner = functools.partial(_interrupting_runner, target=target,
                               counter=tmp_path / "interrupted", client_pid=os.getpid())
    # The interrupt must reach Python, as it does in a fresh `casgla sweep` process (the
    # command installs its own handler). After half of the suite ran in this process a
    # SIGINT from the worker no longer did (measured with either half; Python's handler,
    # probed by a SIGINT to itself after every test, still worked), and re-installing the
    # handler restores it: native code loaded by earlier tests can take the signal first.
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with SweepSession(out, scheduler=external_cluster, runner=runner, progress=False,
                          idle_timeout=IDLE) as s:
            with pytest.raises(KeyboardInterrupt):
                s.run(cases)
    finally:
        signal.signal(signal.SIGINT, old)
    before = SweepStore(out).finished()
    assert target not in before  # it was running when the client stopped
    again = run_sweep(cases, out, scheduler=external_cluster, progress=False,
                      idle_timeout=IDLE)
    assert again.complete and set(again.skipped) == set(before)
    assert target in again.computed
    assert _physics(again.table()) == _physics(local_run[0].table())
