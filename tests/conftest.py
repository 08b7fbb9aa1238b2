"""Test session settings.

* One BLAS thread per process, as the Makefile exports for `make test`: a bare
  ``python -m pytest -n 2`` otherwise ran every LAPACK call (the AMG coarse level's SVD,
  eigh) on two OpenBLAS threads per worker on two cores, 40 times slower under load (a
  392 × 392 SVD: 1.8 s CPU against 0.04 s). Set before anything imports numpy; the
  workers and the subprocesses the tests start inherit it.
* The gel FE's cache in a folder of the session's own, never the repository's build/gel
  (pipeline.config.paths.gel_cache reads it at every call, and the subprocesses the tests
  start inherit it).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import tempfile  # noqa: E402

from pipeline.config import paths  # noqa: E402


def pytest_configure(config):
    if not os.environ.get(paths.GEL_CACHE_ENV):
        os.environ[paths.GEL_CACHE_ENV] = tempfile.mkdtemp(prefix="gel-cache-")
