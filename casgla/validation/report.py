"""Validation records, the case runner and the JSON/Markdown report."""

from __future__ import annotations

import json
import math
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path

#: What a record's reference is. ``literature``: published data (a paper, a regulation, a
#: benchmark library); ``closed-form``: an exact or analytic result derived independently
#: of the code; ``consistency``: the code against itself, a second implementation of the
#: same model, or its own measured values (such checks catch regressions and
#: implementation errors, not modelling errors, and are reported apart).
KINDS = ("literature", "closed-form", "consistency")


@dataclass(frozen=True)
class Record:
    """One compared quantity.

    ``rel_error = |value - reference| / |reference|`` (or the absolute error when the
    reference is 0); ``passed = rel_error <= tolerance``; ``kind`` one of :data:`KINDS`
    (None: the case's kind, filled in by :func:`run_cases`).
    """

    case: str
    quantity: str
    value: float
    reference: float
    unit: str
    rel_error: float
    tolerance: float
    passed: bool
    source: str
    kind: str | None = None


def record(case: str, quantity: str, value: float, reference: float, *, unit: str,
           tolerance: float, source: str, absolute: bool = False,
           kind: str | None = None) -> Record:
    """Build a :class:`Record`; ``absolute=True`` compares ``|value - reference|``;
    ``kind`` (one of :data:`KINDS`) overrides the case's."""
    if kind is not None and kind not in KINDS:
        raise ValueError(f"kind: one of {KINDS}, got {kind!r}")
    value = float(value)
    reference = float(reference)
    if not math.isfinite(value):
        err = math.inf
    elif absolute or reference == 0.0:
        err = abs(value - reference)
    else:
        err = abs(value - reference) / abs(reference)
    return Record(case, quantity, value, reference, unit, err, float(tolerance),
                  bool(err <= tolerance), source, kind)


@dataclass(frozen=True)
class Case:
    """A named validation case: ``run(quick)`` returns its records, of ``kind`` (one of
    :data:`KINDS`) unless a record says otherwise."""

    name: str
    run: Callable[[bool], list[Record]]
    kind: str = "literature"

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind: one of {KINDS}, got {self.kind!r}")


def run_cases(cases: Sequence[Case], *, quick: bool, log: Callable[[str], None] = print
              ) -> list[Record]:
    """Run every case; a case that raises yields one failed record carrying the error."""
    out: list[Record] = []
    for case in cases:
        t0 = time.perf_counter()
        try:
            recs = case.run(quick)
        except Exception as exc:  # a crashing case is a failed case, reported, not hidden
            log(traceback.format_exc())
            recs = [Record(case.name, f"error: {type(exc).__name__}: {exc}", math.nan,
                           math.nan, "-", math.inf, 0.0, False, "-")]
        recs = [r if r.kind is not None else replace(r, kind=case.kind) for r in recs]
        dt = time.perf_counter() - t0
        ok = all(r.passed for r in recs)
        log(f"{'PASS' if ok else 'FAIL'} {case.name} ({len(recs)} quantities, {dt:.1f} s)")
        out.extend(recs)
    return out


def write_report(records: Sequence[Record], out_dir: Path) -> tuple[Path, Path]:
    """Write ``validation.json`` and ``validation.md`` into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    js = out_dir / "validation.json"

    def clean(d: dict) -> dict:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in d.items()}

    js.write_text(json.dumps([clean(asdict(r)) for r in records], indent=1))
    md = out_dir / "validation.md"
    head = ["| case | quantity | value | reference | unit | rel. error | tol. | ok | source |",
            "|---|---|---|---|---|---|---|---|---|"]
    sections = (
        ("Against the literature and closed-form references", ("literature", "closed-form"),
         "Published data (papers, regulations, benchmark libraries) and exact or analytic "
         "results derived independently of the code."),
        ("Consistency checks", ("consistency",),
         "The code against itself, a second implementation of the same model, or its own "
         "measured values: they catch regressions and implementation errors, not modelling "
         "errors, and validate nothing against the physical world."))
    lines = ["# Validation report", ""]
    for title, kinds, text in sections:
        rs = [r for r in records if r.kind in kinds]
        n_ok = sum(r.passed for r in rs)
        lines += [f"## {title}", "", text, "", *head]
        for r in rs:
            src = f"{r.source} ({r.kind})" if len(kinds) > 1 else r.source
            lines.append(f"| {r.case} | {r.quantity} | {r.value:.6g} | {r.reference:.6g} | "
                         f"{r.unit} | {r.rel_error:.2e} | {r.tolerance:.1e} | "
                         f"{'yes' if r.passed else 'NO'} | {src} |")
        lines += ["", f"{n_ok} of {len(rs)} quantities within tolerance.", ""]
    n_ok = sum(r.passed for r in records)
    lines.append(f"In all: {n_ok} of {len(records)} quantities within tolerance.")
    md.write_text("\n".join(lines) + "\n")
    return js, md
