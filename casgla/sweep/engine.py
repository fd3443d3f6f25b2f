"""Running cases on Dask: submit, write each result as it finishes, retry failures once.

:class:`SweepSession` holds a Dask client (a :class:`distributed.LocalCluster` of worker
processes on this machine's cores, or an existing scheduler's address) and a
:class:`~casgla.sweep.store.SweepStore`; :meth:`SweepSession.run` may be called many
times (a search submits batch after batch; finished ids are never recomputed).
:func:`run_sweep` is the one-shot form.

Cheap cases travel in batches (several ROM cases per task, :data:`CHUNK_LIMIT`): one
scheduler round trip for the lot.

Failures. A case whose runner raises comes back as a failed result with its traceback
(:func:`casgla.sweep.runners.execute`); the cases of a task whose worker dies come back as
Dask's ``KilledWorker``; each is written to ``cases/<id>.json`` at once and the case is
resubmitted ``retries`` times (default once), alone in its task, so a case that crashes
its worker takes no other case down with it twice. The local cluster's scheduler lets a task
take down one worker only (``distributed.scheduler.allowed-failures = 0``), so a case that
crashes its worker is recorded rather than passed round the cluster, and sends a worker
only the case it runs (``worker-saturation = 1.0``), so a death fails no case merely
queued behind it. An external scheduler started with
``DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=0`` and
``DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION=1.0`` does the same (with Dask's
defaults it reschedules a killed task itself up to 3 times first, and a queued case can
be failed with the one that crashed: nothing is lost either way). A case still failed
after its retries stays recorded as failed, and the next run of the same sweep tries it
again.
"""

from __future__ import annotations

import logging
import math
import os
import sys
import time
import uuid
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from casgla.sweep.runners import Attempt, CaseResult, design_key, execute_batch, run_case
from casgla.sweep.spec import MODELS, Case, SweepSpec
from casgla.sweep.store import SweepStore, result_from_record, table_rows

__all__ = ["SweepResult", "SweepSession", "SweepStalledError", "load_sweep", "run_sweep"]

#: Seconds between rewrites of index.json while a sweep runs.
INDEX_INTERVAL = 2.0
#: Largest number of cases of one model sent to a worker as one task (cheap cases share a
#: scheduler round trip; a failed batch's cases are retried one by one).
CHUNK_LIMIT = {"rom": 16, "linear": 4, "nonlinear": 1}


class SweepStalledError(RuntimeError):
    """No case finished within ``idle_timeout`` (e.g. no worker left)."""


@dataclass(frozen=True)
class SweepResult:
    """The outcome of :meth:`SweepSession.run` (or :func:`load_sweep`).

    Attributes
    ----------
    out : Path
        Sweep folder.
    cases : tuple of Case
        The cases asked for, in order.
    results : Mapping[str, CaseResult]
        Latest result of each case by id (without arrays; ``SweepStore.load_response``
        reads them); a case never run is absent.
    run_id : str
        Id of this run (stored in the results it computed).
    computed : tuple of str
        Ids computed in this run (whatever their status).
    skipped : tuple of str
        Ids already finished before this run.
    wall_time : float
        Wall time of the run [s].
    """

    out: Path
    cases: tuple[Case, ...]
    results: Mapping[str, CaseResult]
    run_id: str
    computed: tuple[str, ...]
    skipped: tuple[str, ...]
    wall_time: float

    @property
    def failed(self) -> tuple[str, ...]:
        """Ids whose latest result is a failure."""
        return tuple(c.id for c in self.cases
                     if c.id in self.results and not self.results[c.id].ok)

    @property
    def pending(self) -> tuple[str, ...]:
        """Ids with no result."""
        return tuple(c.id for c in self.cases if c.id not in self.results)

    @property
    def complete(self) -> bool:
        """Every case finished ok."""
        return not self.failed and not self.pending

    def table(self) -> tuple[dict[str, Any], ...]:
        """Rows of :func:`casgla.sweep.store.table_rows`."""
        return table_rows(self.cases, self.results)


def _cases(cases: SweepSpec | Iterable[Case]) -> tuple[Case, ...]:
    if isinstance(cases, SweepSpec):
        return cases.cases()
    out: dict[str, Case] = {}
    for c in cases:
        if not isinstance(c, Case):
            raise ValueError(f"cases: Case objects or a SweepSpec, got {type(c).__name__}")
        out.setdefault(c.id, c)
    return tuple(out.values())


class SweepSession:
    """A Dask client and a sweep folder, for one or more :meth:`run` calls.

    Parameters
    ----------
    out : path
        Sweep folder (created; an existing sweep is resumed).
    scheduler : str or distributed.Client or None
        Address of a running scheduler (``tcp://host:port``) or a client; None starts a
        :class:`distributed.LocalCluster` of ``n_workers`` single-threaded worker
        processes.
    n_workers : int or None
        Local workers (default: this machine's cores, ``os.cpu_count()``).
    runner : callable
        ``runner(case) -> CaseResult`` run on the workers (default
        :func:`casgla.sweep.runners.run_case`); must be picklable.
    retries : int
        Resubmissions of a failed case per run (>= 0; default 1).
    progress : bool
        Show a progress bar on stderr.
    idle_timeout : float or None
        Raise :class:`SweepStalledError` when no task finishes for this long [s] (None:
        wait for ever). Results written so far are kept.
    chunk_size : int or None
        Cases per task (None: up to :data:`CHUNK_LIMIT` by model, at least 4 tasks per
        worker). A failed case is always retried in a task of its own.
    force : bool
        Delete an existing folder at ``out`` first.
    log : callable
        Receives one-line messages (skipped cases, failures, retries).
    """

    def __init__(self, out: str | Path, *, scheduler: Any = None, n_workers: int | None = None,
                 runner: Callable[[Case], CaseResult] = run_case, retries: int = 1,
                 progress: bool = True, idle_timeout: float | None = None,
                 chunk_size: int | None = None, force: bool = False,
                 log: Callable[[str], None] | None = None):
        if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
            raise ValueError(f"retries [-]: an integer >= 0, got {retries!r}")
        if n_workers is not None and (isinstance(n_workers, bool)
                                      or not isinstance(n_workers, int) or n_workers < 1):
            raise ValueError(f"n_workers [-]: an integer >= 1, got {n_workers!r}")
        if idle_timeout is not None and not idle_timeout > 0:
            raise ValueError(f"idle_timeout [s]: > 0 or None, got {idle_timeout!r}")
        if chunk_size is not None and (isinstance(chunk_size, bool)
                                       or not isinstance(chunk_size, int) or chunk_size < 1):
            raise ValueError(f"chunk_size [-]: an integer >= 1 or None, got {chunk_size!r}")
        if not callable(runner):
            raise ValueError(f"runner: a callable case -> CaseResult, got {runner!r}")
        self.store = SweepStore(out, force=force)  # before any cluster: fail fast
        self.runner, self.retries, self.progress = runner, retries, progress
        self.idle_timeout, self.chunk_size = idle_timeout, chunk_size
        self.log = log or (lambda msg: print(msg, file=sys.stderr))
        self._scheduler, self._n_workers = scheduler, n_workers
        self._client = self._cluster = None
        self._own_client = False

    # ---- client --------------------------------------------------------------------
    @property
    def client(self):
        """The Dask client (started on first use)."""
        if self._client is None:
            self._start()
        return self._client

    def _start(self) -> None:
        import dask
        from distributed import Client, LocalCluster

        sch = self._scheduler
        if sch is None:
            n = self._n_workers or os.cpu_count() or 1
            # A task may take down one worker (allowed-failures 0), and a worker holds only
            # the task it runs (saturation 1.0): a worker's death then fails its own case
            # only, never cases merely queued on it. The scheduler's HTTP server (health,
            # metrics) goes on a free loopback port, never the 8787 another cluster holds.
            with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                                  "distributed.scheduler.worker-saturation": 1.0}):
                self._cluster = LocalCluster(n_workers=n, threads_per_worker=1,
                                             processes=True,
                                             dashboard_address="127.0.0.1:0",
                                             host="127.0.0.1", scheduler_port=0,
                                             silence_logs=logging.ERROR)
            self._client = Client(self._cluster)
            self._own_client = True
        elif isinstance(sch, str):
            self._client = Client(sch, timeout="30s")
            self._own_client = True
        else:
            self._client = sch  # a Client the caller owns

    def close(self) -> None:
        """Close the client and a local cluster (not a client passed in)."""
        if self._own_client and self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
        self._client = self._cluster = None

    def __enter__(self) -> SweepSession:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # ---- running -------------------------------------------------------------------
    def prepare(self, cases: SweepSpec | Iterable[Case]) -> float:
        """Build the shared stages (trim, linearisation, ROM, design) of ``cases`` on
        every worker before running them; returns the wall time [s]. Worth it when many
        cases share few conditions."""
        from distributed import wait

        from casgla.sweep.runners import warm

        cs = _cases(cases)
        t0 = time.perf_counter()
        workers = list(self.client.scheduler_info()["workers"])
        futs = [self.client.submit(warm, cs, key=f"warm-{uuid.uuid4().hex[:8]}-{i}",
                                   workers=[w], allow_other_workers=False, pure=False)
                for i, w in enumerate(workers)]
        wait(futs)
        for f in futs:
            f.result()  # raises a build failure here
        return time.perf_counter() - t0

    def _batch_size(self, model: str, n: int) -> int:
        if self.chunk_size is not None:
            return self.chunk_size
        workers = max(1, len(self.client.scheduler_info()["workers"]))
        # at least 4 tasks per worker (load balance), at most CHUNK_LIMIT cases per task
        return max(1, min(CHUNK_LIMIT[model], math.ceil(n / (4 * workers))))

    def run(self, cases: SweepSpec | Iterable[Case]) -> SweepResult:
        """Run the cases not yet finished in the folder; returns every case's latest
        result. Interrupting (Ctrl-C) cancels the pending cases and keeps the written
        ones."""
        t_start = time.perf_counter()
        cs = _cases(cases)
        store = self.store
        store.register(cs)
        records = store.records()
        done = store.finished()
        todo = [c for c in cs if c.id not in done]
        skipped = tuple(c.id for c in cs if c.id in done)
        run_id = uuid.uuid4().hex[:12]
        if skipped:
            self.log(f"{len(skipped)} of {len(cs)} cases already finished in "
                     f"{store.out}; running {len(todo)}")
        computed: list[str] = []
        if todo:
            computed = self._run(todo, records, run_id)
        records = store.records()
        store.write_index(records)
        store.write_table(records)
        ids = {c.id for c in cs}
        results = {k: result_from_record(r) for k, r in records.items() if k in ids}
        return SweepResult(store.out, cs, MappingProxyType(results), run_id, tuple(computed),
                           skipped, time.perf_counter() - t_start)

    def _run(self, todo: list[Case], records: Mapping[str, dict], run_id: str) -> list[str]:
        """Submit ``todo`` in batches, write results as they come, retry failures singly."""
        from distributed import wait

        store, client = self.store, self.client
        bar = _bar(len(todo), self.progress)
        futures: dict[Any, list[tuple[Attempt, int]]] = {}  # future -> [(attempt, retries)]
        computed: list[str] = []

        def attempt(c: Case, number: int, prev: tuple[str, ...]) -> Attempt:
            keep = c.loop == "closed" and not store.has_design(design_key(c))
            return Attempt(c, number, tuple(p for p in prev if p), keep)

        def submit(batch: list[tuple[Attempt, int]]) -> None:
            a0 = batch[0][0]
            key = f"case-{a0.case.id}-{run_id}-{a0.attempt}" + (
                f"-x{len(batch)}" if len(batch) > 1 else "")
            f = client.submit(execute_batch, self.runner, [a for a, _ in batch], run_id,
                              key=key, pure=False)
            futures[f] = batch

        first = []
        for c in todo:
            old = records.get(c.id)
            prev = () if old is None else (*old.get("previous_errors", ()), old["error"])
            first.append((attempt(c, 1 if old is None else int(old["attempt"]) + 1, prev),
                          self.retries))
        for model in MODELS:  # cheap models in batches, each batch one model
            group = [b for b in first if b[0].case.model == model]
            size = self._batch_size(model, len(group)) if group else 1
            for i in range(0, len(group), size):
                submit(group[i:i + size])
        last_index = time.perf_counter()
        n_failed = 0
        try:
            while futures:
                try:
                    finished, _ = wait(list(futures), timeout=self.idle_timeout,
                                       return_when="FIRST_COMPLETED")
                except TimeoutError:
                    raise SweepStalledError(
                        f"no case finished in {self.idle_timeout:g} s; "
                        f"{sum(len(b) for b in futures.values())} pending (workers: "
                        f"{len(client.scheduler_info()['workers'])})") from None
                for f in finished:
                    batch = futures.pop(f)
                    for (a, left), res in zip(batch, _results(f, batch, run_id), strict=True):
                        store.write(res)
                        if res.ok:
                            computed.append(a.case.id)
                            bar.update(1)
                        elif left > 0:  # retried alone: a crash fails no other case again
                            self.log(f"case {a.case.id} ({a.case.label}) failed, retrying: "
                                     f"{res.error}")
                            submit([(attempt(a.case, a.attempt + 1,
                                             (*a.previous_errors, res.error)), left - 1)])
                        else:
                            n_failed += 1
                            computed.append(a.case.id)
                            self.log(f"case {a.case.id} ({a.case.label}) failed after "
                                     f"{a.attempt} attempt(s): {res.error}")
                            bar.update(1)
                            bar.set_postfix(failed=n_failed)
                if time.perf_counter() - last_index > INDEX_INTERVAL:
                    store.write_index()
                    last_index = time.perf_counter()
        except BaseException:
            for f in futures:
                f.cancel()
            raise
        finally:
            bar.close()
            store.write_index()
        return computed


def _results(fut: Any, batch: list[tuple[Attempt, int]], run_id: str) -> list[CaseResult]:
    """The results of a finished batch future, or one failure per case of a batch that did
    not return (killed worker, cancellation, a result the client cannot unpickle)."""
    try:
        if fut.status == "finished":
            out = fut.result()
            if len(out) == len(batch):
                return out
            raise RuntimeError(f"the batch returned {len(out)} results for {len(batch)} "
                               f"cases")
        exc = fut.exception()
    except Exception as e:  # any client-side failure is recorded
        exc = e
    finally:
        fut.release()
    if exc is None:
        exc = RuntimeError(f"the task ended with status {fut.status!r} and no result")
    return [CaseResult.failure(a.case, exc, tb="", attempt=a.attempt, run_id=run_id,
                               previous_errors=a.previous_errors) for a, _ in batch]


def _bar(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, unit="case", disable=not enabled, file=sys.stderr,
                dynamic_ncols=True, desc="sweep")


def run_sweep(cases: SweepSpec | Sequence[Case], out: str | Path, **kw: Any) -> SweepResult:
    """Run a sweep once (a :class:`SweepSession` for the call; keywords as its)."""
    with SweepSession(out, **kw) as s:
        return s.run(cases)


def load_sweep(out: str | Path) -> SweepResult:
    """Every case registered in a sweep folder with its latest result (no computation)."""
    out = Path(out)
    if not (out / "sweep.json").is_file():
        raise FileNotFoundError(f"{out}/sweep.json not found: not a sweep folder")
    store = SweepStore(out)
    records = store.records()
    return SweepResult(out, store.cases(),
                       MappingProxyType({k: result_from_record(r) for k, r in
                                         records.items()}), "", (), (), 0.0)
