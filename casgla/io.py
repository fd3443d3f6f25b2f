"""Writing results: JSON with numpy conversion and finiteness check, output folders that
appear complete or not at all, checks of the outputs before the work, progress reports.

JSON has no NaN or infinity (Python's ``json`` would write the invalid tokens ``NaN`` and
``Infinity``), so a non-finite number is an error naming where it is, never written;
only a value wrapped in :func:`nullable` (where null is its documented meaning, e.g. "no
flutter in the range") is written as ``null``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any, TextIO

import numpy as np

__all__ = ["OutputExistsError", "Progress", "check_new", "check_writable", "load_results",
           "nullable", "output_dir", "prepare_output", "study_main", "to_jsonable",
           "write_bytes", "write_json"]


class OutputExistsError(FileExistsError):
    """An output file exists and overwriting was not asked for (``force=False``)."""


@dataclasses.dataclass(frozen=True)
class _Nullable:
    value: Any


def nullable(value: Any) -> _Nullable:
    """Mark ``value`` (a number or array) as one whose non-finite entries are written to
    JSON as ``null``: use it only where null has a documented meaning (e.g. a flutter
    speed of nan: "no flutter in the range")."""
    return _Nullable(value)


def _null_nonfinite(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind == "c":
            raise ValueError("complex array; write real and imaginary parts")
        return _null_nonfinite(obj.tolist())
    if isinstance(obj, float | np.floating):
        return float(obj) if math.isfinite(float(obj)) else None
    if isinstance(obj, list | tuple):
        return [_null_nonfinite(v) for v in obj]
    return obj


def to_jsonable(obj: Any, where: str = "data") -> Any:
    """``obj`` as plain JSON types: dicts, lists, str, int, float, bool, None.

    numpy arrays become (nested) lists, numpy scalars Python numbers, tuples lists,
    dataclasses dicts, paths strings.

    Parameters
    ----------
    obj : any
    where : str
        Name of ``obj`` in error messages.

    Raises
    ------
    ValueError
        On a non-finite number (naming its key path) or a type JSON cannot hold.
    """
    if obj is None or isinstance(obj, bool | str):
        return obj
    if isinstance(obj, _Nullable):
        return to_jsonable(_null_nonfinite(obj.value), where)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        x = float(obj)
        if not math.isfinite(x):
            raise ValueError(f"{where}: non-finite value {x} cannot be written to JSON")
        return x
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fc" and not np.all(np.isfinite(obj)):
            bad = np.argwhere(~np.isfinite(obj))[0]
            raise ValueError(f"{where}[{', '.join(map(str, bad))}]: non-finite value cannot be "
                             f"written to JSON")
        if obj.dtype.kind == "c":
            raise ValueError(f"{where}: complex array; write real and imaginary parts")
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name), f"{where}.{f.name}")
                for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        out = {}
        for k, v in obj.items():
            if not isinstance(k, str):
                raise ValueError(f"{where}: JSON keys must be strings, got {k!r}")
            out[k] = to_jsonable(v, f"{where}.{k}")
        return out
    if isinstance(obj, list | tuple):
        return [to_jsonable(v, f"{where}[{i}]") for i, v in enumerate(obj)]
    raise ValueError(f"{where}: cannot write a {type(obj).__name__} to JSON")


def check_new(paths: Iterable[str | Path], *, force: bool) -> None:
    """Raise :class:`OutputExistsError` if any of ``paths`` exists and ``force`` is False.

    Call it before a long computation, so that it fails before the work, not after.
    """
    if force:
        return
    existing = [str(p) for p in paths if Path(p).exists()]
    if existing:
        raise OutputExistsError(f"output exists: {', '.join(existing)} (use --force to "
                                f"overwrite)")


def check_writable(paths: Iterable[str | Path], *, force: bool = False,
                   folder: bool = False) -> None:
    """Fail before the work if an output cannot be written.

    Each path must not exist (unless ``force``), must not be a folder when a file is to be
    written there (or a file when ``folder``), and its nearest existing parent must be a
    folder this process can write into (the missing folders in between are created when
    writing).

    Raises
    ------
    OutputExistsError
        A path exists and ``force`` is False.
    OSError
        ``cannot write PATH: reason``.
    """
    paths = [Path(p) for p in paths]
    check_new(paths, force=force)
    for p in paths:
        parent = p.parent
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        if not parent.is_dir():
            raise OSError(f"cannot write {p}: {parent} is not a folder")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise OSError(f"cannot write {p}: no write permission in {parent}")
        if p.exists() and p.is_dir() != folder:
            raise OSError(f"cannot write {p}: it is a {'file' if folder else 'folder'}")


@contextlib.contextmanager
def output_dir(out: str | Path, *, force: bool = False) -> Iterator[Path]:
    """An output folder that appears complete or not at all.

    Yields a new temporary folder next to ``out``; when the block ends normally it is
    renamed to ``out`` (an existing ``out`` is replaced only with ``force``, and only then).
    If the block raises (an error, Ctrl-C), the temporary folder is removed and ``out``
    is left as it was.

    Raises
    ------
    OutputExistsError
        ``out`` exists and ``force`` is False (before the block runs).
    OSError
        ``out`` cannot be created (before the block runs).
    """
    out = Path(out)
    check_writable([out], force=force, folder=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp"))
    except OSError as exc:
        raise OSError(f"cannot write {out}: {exc.strerror or exc}") from exc
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp creates 0700; give the usual mode
        old = None
        if out.exists():
            if not force:  # appeared while the block ran
                raise OutputExistsError(f"output exists: {out} (use --force to overwrite)")
            old = out.parent / f".{out.name}.{os.getpid()}.old"
            os.replace(out, old)
        os.replace(tmp, out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True) if old.is_dir() else old.unlink()
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


class Progress:
    """Progress of a time simulation on a stream (stderr by default): the simulated time
    reached, at most once per ``interval`` seconds of wall time.

    ``update(t)`` after each chunk of the integration; ``close()`` at the end. On a
    terminal the line is rewritten in place, elsewhere one line per report.

    Parameters
    ----------
    total : float
        Simulated time at the end [s] (> 0).
    t0 : float
        Simulated time at the start [s].
    label : str
        Start of each line (e.g. ``"casgla gust"``).
    stream : text file, optional
        Default ``sys.stderr``.
    interval : float
        Least wall time between two reports [s].
    """

    def __init__(self, total: float, *, t0: float = 0.0, label: str = "simulated",
                 stream: TextIO | None = None, interval: float = 1.0):
        if not (np.isfinite(total) and total > t0):
            raise ValueError(f"total: the final time must be > t0 = {t0} s, got {total}")
        self.total, self.t0, self.label = float(total), float(t0), label
        self.stream = sys.stderr if stream is None else stream
        self.interval = float(interval)
        self._start = time.monotonic()
        self._last = -math.inf
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.reports = 0

    def update(self, t: float, *, force: bool = False) -> None:
        """Report the simulated time ``t`` [s] reached (throttled unless ``force``)."""
        now = time.monotonic()
        if not force and now - self._last < self.interval:
            return
        self._last = now
        frac = min(1.0, max(0.0, (t - self.t0) / (self.total - self.t0)))
        line = (f"{self.label}: t = {t:.4g} of {self.total:.4g} s simulated ({100 * frac:.0f} %,"
                f" {now - self._start:.1f} s wall)")
        self.stream.write(("\r" + line) if self._tty else line + "\n")
        self.stream.flush()
        self.reports += 1

    def close(self) -> None:
        if self._tty and self.reports:
            self.stream.write("\n")
            self.stream.flush()


def prepare_output(out: str | Path, force: bool) -> None:
    """Create the results folder ``out``; an existing one is replaced only with ``force``.

    Raises
    ------
    OutputExistsError
        ``out`` exists and ``force`` is false (also a ``FileExistsError``).
    """
    import shutil

    out = Path(out)
    if out.exists():
        if not force:
            raise OutputExistsError(f"{out} exists; pass --force to replace it")
        shutil.rmtree(out)
    out.mkdir(parents=True)


def load_results(results: str | Path) -> dict:
    """A study's results folder: ``summary.json`` under ``"summary"`` and every NPZ file's
    arrays under its file stem."""
    results = Path(results)
    if not (results / "summary.json").exists():
        raise FileNotFoundError(f"{results}/summary.json not found: run run.py first")
    out = {"summary": json.loads((results / "summary.json").read_text())}
    for f in sorted(results.glob("*.npz")):
        with np.load(f) as d:
            out[f.stem] = {k: d[k] for k in d.files}
    return out


def study_main(argv: list[str] | None, *, description: str, quick_help: str,
               default_out: Path, run) -> int:
    """Command line of a study's ``run.py``: ``[--quick] [--force] [--out DIR]``.

    Prepares the results folder (never replacing one without ``--force``: exit code 1)
    and calls ``run(quick, out)``."""
    import argparse
    import sys

    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--quick", action="store_true", help=quick_help)
    ap.add_argument("--force", action="store_true", help="replace an existing results/")
    ap.add_argument("--out", type=Path, default=default_out)
    args = ap.parse_args(argv)
    try:
        prepare_output(args.out, args.force)
    except FileExistsError as err:
        print(err, file=sys.stderr)
        return 1
    run(args.quick, args.out)
    return 0


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_json(path: str | Path, data: Any, *, force: bool = False) -> Path:
    """Write ``data`` (see :func:`to_jsonable`) to ``path`` as indented JSON.

    The file is written to a temporary name and renamed, so a failure never leaves a
    truncated file. Parent folders are created.

    Parameters
    ----------
    path : str or Path
    data : any
    force : bool
        Overwrite an existing file.

    Returns
    -------
    Path

    Raises
    ------
    OutputExistsError
        If ``path`` exists and ``force`` is False.
    ValueError
        If ``data`` holds a non-finite number or a type JSON cannot hold (nothing is
        written).
    OSError
        If the folder cannot be created or written to (naming ``path``).
    """
    path = Path(path)
    check_new([path], force=force)
    text = json.dumps(to_jsonable(data), indent=1, allow_nan=False) + "\n"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise OSError(f"cannot write {path}: {exc.strerror or exc}") from exc
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_bytes(path: str | Path, data: bytes, *, force: bool = False) -> Path:
    """Write ``data`` to ``path`` atomically (temporary name, then rename), like
    :func:`write_json`; parent folders are created.

    Raises
    ------
    OutputExistsError
        If ``path`` exists and ``force`` is False.
    OSError
        If the folder cannot be created or written to (naming ``path``).
    """
    path = Path(path)
    check_new([path], force=force)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise OSError(f"cannot write {path}: {exc.strerror or exc}") from exc
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
