"""BLAS thread limits around the dense kernels of small problems.

OpenBLAS starts its worker threads for every call, which on matrices of order ~10 costs
more than the arithmetic: a 10-state Riccati γ-iteration measured 63–105 ms with one thread
and 0.34–1.4 s with the default threads on 2 cores. Below ``SMALL`` states the library runs
its dense linear algebra on one thread (scoped: the caller's setting is restored on exit).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from threadpoolctl import ThreadpoolController

#: order below which one BLAS thread is faster than several (measured crossover is higher;
#: the matrices of an n-state synthesis are at most ~4n)
SMALL = 120

_controller: list[ThreadpoolController | None] = [None]


def _get() -> ThreadpoolController:
    # built lazily, after numpy, scipy.linalg and the solvers have loaded their BLAS
    if _controller[0] is None:
        import scipy.linalg  # noqa: F401  (load scipy's own BLAS before inspecting)

        _controller[0] = ThreadpoolController()
    return _controller[0]


@contextlib.contextmanager
def dense_threads(n: int) -> Iterator[None]:
    """One BLAS thread for a problem with ``n`` states if ``n < SMALL``; else unchanged."""
    if n >= SMALL:
        yield
        return
    with _get().limit(limits=1, user_api="blas"):
        yield
