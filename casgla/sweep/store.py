"""The sweep folder: one file per case, written atomically as it finishes, and an index.

Layout of ``<out>/``::

    sweep.json              format, casgla version, every case asked for (id -> case)
    cases/<id>.json         result of a case: status, metrics or error + traceback,
                            attempt, timings, worker, run id (the commit marker)
    cases/<id>.npz          its time histories (t, tip_z, root_moment, delta, delta_dot,
                            delta_ddot, gust), written before the JSON
    designs/<key>/design.*  the controller of closed-loop cases (GLADesign.save; one
                            folder per design, renamed into place when complete)
    index.json, table.csv   derived summaries, rewritten during and after a run

A case is finished when ``cases/<id>.json`` says ``"ok"`` and its arrays exist: a sweep
killed at any point leaves only whole files (temporary names are cleaned up on the next
open), and the next run skips exactly the finished ids.
"""

from __future__ import annotations

import csv
import dataclasses
import datetime
import io
import json
import os
import shutil
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from casgla import __version__
from casgla.gla.response import GLAResponse
from casgla.io import OutputExistsError, to_jsonable, write_bytes, write_json
from casgla.sweep.runners import CaseMetrics, CaseResult
from casgla.sweep.spec import Case

__all__ = ["INDEX_FORMAT", "RESULT_FORMAT", "SWEEP_FORMAT", "TABLE_COLUMNS", "SweepStore",
           "table_rows", "write_csv"]

SWEEP_FORMAT = "casgla.sweep/1"
RESULT_FORMAT = "casgla.sweep.result/1"
INDEX_FORMAT = "casgla.sweep.index/1"
_ARRAYS = ("t", "tip_z", "root_moment", "delta", "delta_dot", "delta_ddot", "gust")

#: Case fields shown in the table (``aircraft`` by its file stem, ``mass`` by its name).
_CASE_COLUMNS = ("model", "loop", "aircraft", "mass", "elements_scale", "speed", "rho", "aoa",
                 "gravity", "surface", "gust_gradient", "gust_amplitude", "Kc", "method",
                 "n_structural", "n_gust", "measurement")
_DESIGN_COLUMNS = ("design_speed", "design_mass")
_METRIC_COLUMNS = tuple(f.name for f in dataclasses.fields(CaseMetrics))
_REDUCTIONS = ("tip_peak", "tip_rms", "root_moment_peak")
#: Columns of :func:`table_rows` (units in docs/sweep.md).
TABLE_COLUMNS = (("id",) + _CASE_COLUMNS + _DESIGN_COLUMNS + ("status",) + _METRIC_COLUMNS
                 + tuple(f"{m}_reduction" for m in _REDUCTIONS))


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def result_record(res: CaseResult, *, arrays: str | None, design: str | None) -> dict:
    """JSON-ready record of a result (without its arrays)."""
    return {"format": RESULT_FORMAT, "id": res.id, "status": res.status,
            "label": res.case.label, "case": res.case.record(),
            "metrics": None if res.metrics is None else to_jsonable(res.metrics),
            "error": res.error, "traceback": res.traceback, "attempt": res.attempt,
            "previous_errors": list(res.previous_errors), "timings": dict(res.timings),
            "cached": list(res.cached), "worker": res.worker, "run_id": res.run_id,
            "finished": _now(), "casgla_version": __version__, "arrays": arrays,
            "design": design}


def result_from_record(rec: Mapping[str, Any]) -> CaseResult:
    """A :class:`CaseResult` (without response or design) from its record."""
    met = rec.get("metrics")
    return CaseResult(Case.from_record(rec["case"]), rec["status"],
                      metrics=None if met is None else CaseMetrics(**met),
                      error=rec.get("error"), traceback=rec.get("traceback"),
                      attempt=int(rec.get("attempt", 1)),
                      previous_errors=tuple(rec.get("previous_errors", ())),
                      timings=rec.get("timings", {}), cached=tuple(rec.get("cached", ())),
                      worker=rec.get("worker", ""), run_id=rec.get("run_id", ""),
                      design_key=(Path(rec["design"]).name if rec.get("design") else None))


class SweepStore:
    """Reads and writes a sweep folder (see the module docstring).

    Parameters
    ----------
    out : path
        The folder.
    force : bool
        Start afresh: delete an existing sweep folder (or any folder) at ``out``.

    Raises
    ------
    OutputExistsError
        ``out`` exists, is not empty and holds no sweep (and ``force`` is false).
    OSError
        The folder cannot be created or written (checked before anything is computed).
    """

    def __init__(self, out: str | Path, *, force: bool = False):
        out = Path(out)
        self.out = out
        meta = out / "sweep.json"
        if out.exists() and not out.is_dir():
            raise OutputExistsError(f"{out} exists and is not a folder")
        if out.is_dir() and any(out.iterdir()):
            if force:
                shutil.rmtree(out)
            elif not meta.is_file():
                raise OutputExistsError(f"{out} exists and holds no sweep (no sweep.json); "
                                        f"choose a new folder or pass --force to replace it")
        for sub in ("cases", "designs"):
            try:
                (out / sub).mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OSError(f"cannot create {out / sub}: {exc.strerror or exc}") from exc
        if meta.is_file():
            self._meta = json.loads(meta.read_text())
            if self._meta.get("format") != SWEEP_FORMAT:
                raise ValueError(f"{meta}: not a {SWEEP_FORMAT} file (format "
                                 f"{self._meta.get('format')!r})")
        else:
            self._meta = {"format": SWEEP_FORMAT, "created": _now(),
                          "casgla_version": __version__, "cases": {}}
            write_json(meta, self._meta, force=True)  # also the writability check
        self._clean_temporaries()

    def _clean_temporaries(self) -> None:
        for p in (self.out / "cases").glob(".*.tmp"):
            p.unlink(missing_ok=True)
        for p in (self.out / "designs").glob(".tmp-*"):
            shutil.rmtree(p, ignore_errors=True)

    # ---- cases -------------------------------------------------------------------
    @property
    def case_ids(self) -> tuple[str, ...]:
        """Ids of every case registered in the folder, in registration order."""
        return tuple(self._meta["cases"])

    def cases(self) -> tuple[Case, ...]:
        return tuple(Case.from_record(r) for r in self._meta["cases"].values())

    def register(self, cases: Iterable[Case]) -> None:
        """Add cases to ``sweep.json`` (idempotent)."""
        new = {c.id: c.record() for c in cases if c.id not in self._meta["cases"]}
        if new:
            self._meta["cases"].update(new)
            self._meta["updated"] = _now()
            write_json(self.out / "sweep.json", self._meta, force=True)

    def records(self) -> dict[str, dict]:
        """Every readable result record by id (a damaged file is reported, not used)."""
        out = {}
        for p in sorted((self.out / "cases").glob("*.json")):
            try:
                rec = json.loads(p.read_text())
            except (OSError, json.JSONDecodeError) as exc:
                raise ValueError(f"{p}: unreadable result ({exc}); delete it to recompute "
                                 f"the case") from exc
            if rec.get("format") != RESULT_FORMAT or rec.get("id") != p.stem:
                raise ValueError(f"{p}: not a {RESULT_FORMAT} record of case {p.stem}")
            out[p.stem] = rec
        return out

    def finished(self) -> dict[str, dict]:
        """Records of the cases that need no recomputation (ok, with their arrays)."""
        return {k: r for k, r in self.records().items()
                if r["status"] == "ok" and (self.out / "cases" / f"{k}.npz").is_file()}

    # ---- writing -----------------------------------------------------------------
    def write(self, res: CaseResult) -> dict:
        """Write a result atomically (arrays, design, then the JSON record)."""
        arrays = design = None
        cdir = self.out / "cases"
        if res.response is not None:
            buf = io.BytesIO()
            np.savez(buf, **res.response.as_dict())
            write_bytes(cdir / f"{res.id}.npz", buf.getvalue(), force=True)
            arrays = f"{res.id}.npz"
        if res.design_key is not None:
            design = f"designs/{res.design_key}"
            if res.design is not None:
                self._write_design(res.design_key, res.design)
        rec = result_record(res, arrays=arrays, design=design)
        write_json(cdir / f"{res.id}.json", rec, force=True)
        return rec

    def has_design(self, key: str) -> bool:
        """True if ``designs/<key>`` is written."""
        return (self.out / "designs" / key).is_dir()

    def _write_design(self, key: str, design: Any) -> None:
        final = self.out / "designs" / key
        if final.is_dir():
            return
        tmp = Path(tempfile.mkdtemp(dir=self.out / "designs", prefix=f".tmp-{key}-"))
        try:
            design.save(tmp / "design")
            os.rename(tmp, final)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise

    def load_response(self, case_id: str) -> GLAResponse:
        """Time histories of a finished case."""
        rec = json.loads((self.out / "cases" / f"{case_id}.json").read_text())
        if rec["status"] != "ok":
            raise ValueError(f"case {case_id}: {rec['status']} ({rec.get('error')}); no "
                             f"time histories")
        with np.load(self.out / "cases" / f"{case_id}.npz") as d:
            arr = {k: d[k] for k in _ARRAYS}
        case = rec["case"]
        return GLAResponse(**arr, model=case["model"], closed_loop=case["loop"] == "closed",
                           wall_time=float(rec["timings"].get("simulate", 0.0)))

    def write_index(self, records: Mapping[str, dict] | None = None) -> Path:
        """Rewrite ``index.json``: status of every registered case."""
        records = self.records() if records is None else records
        rows, counts = [], {"ok": 0, "failed": 0, "pending": 0}
        for cid in self.case_ids:
            r = records.get(cid)
            status = "pending" if r is None else r["status"]
            counts[status] += 1
            row = {"id": cid, "status": status}
            if r is not None:
                row |= {"attempt": r["attempt"], "run_id": r["run_id"], "label": r["label"],
                        "error": r["error"]}
            rows.append(row)
        return write_json(self.out / "index.json",
                          {"format": INDEX_FORMAT, "updated": _now(), "counts": counts,
                           "cases": rows}, force=True)

    def write_table(self, records: Mapping[str, dict] | None = None) -> Path:
        """Rewrite ``table.csv`` for every registered case."""
        records = self.records() if records is None else records
        rows = table_rows(self.cases(), {k: result_from_record(r) for k, r in records.items()})
        path = self.out / "table.csv"
        write_bytes(path, write_csv(rows).encode(), force=True)
        return path


def table_rows(cases: Sequence[Case], results: Mapping[str, CaseResult]
               ) -> tuple[dict[str, Any], ...]:
    """One row per case (columns :data:`TABLE_COLUMNS`): the case (``design_speed``,
    ``design_mass``: where a controller designed elsewhere was designed), its status and
    metrics, and the reductions ``1 - closed/open`` against its open-loop twin when that is among
    ``results`` (closed-loop rows only). Physics only: no timings, attempts or workers,
    so an interrupted and resumed sweep gives the same table as an uninterrupted one."""
    rows = []
    for c in cases:
        rec = c.record()
        row: dict[str, Any] = {"id": c.id}
        for k in _CASE_COLUMNS:
            row[k] = rec[k]
        row["aircraft"] = Path(c.aircraft).stem
        row["mass"] = c.mass.name
        dp = c.design_point
        row["design_speed"] = None if dp is None else dp.speed
        row["design_mass"] = None if dp is None else dp.mass.name
        res = results.get(c.id)
        row["status"] = "pending" if res is None else res.status
        met = res.metrics if res is not None and res.ok else None
        for k in _METRIC_COLUMNS:
            row[k] = None if met is None else getattr(met, k)
        twin = results.get(c.open_loop.id) if c.loop == "closed" else None
        for k in _REDUCTIONS:
            val = None
            if met is not None and twin is not None and twin.ok:
                o = getattr(twin.metrics, k)
                val = 1.0 - getattr(met, k) / o if o > 0 else None
            row[f"{k}_reduction"] = val
        rows.append(row)
    return tuple(rows)


def write_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    """CSV text of table rows (floats by their round-trip repr; None as empty)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(TABLE_COLUMNS), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: "" if r[k] is None else repr(r[k]) if isinstance(r[k], float)
                    else r[k] for k in TABLE_COLUMNS})
    return buf.getvalue()
