"""The gel FE's disk cache: a JSON file per input set, named by a hash of every input that
changes the answer, so studies never rerun the FE per sample. A damaged entry (not JSON,
not a record, or the record of another key) is named in one line on stderr, removed and
solved again: never read as a number, never an error that every rerun repeats."""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import tempfile
from dataclasses import asdict
from pathlib import Path

__all__ = ["SCHEMA", "cache_key", "cache_path", "read_cache", "write_cache"]

#: Bump when a change of the gel FE changes its numbers (part of the cache key); 2: the AMG
#: hierarchy built with a seeded generator (solver.py), so a cache of earlier runs is not mixed in;
#: 3: the sparse LU below ν = 1/2 (the discrete solution to rounding; MINRES's was within 2e-6).
SCHEMA = 3


def cache_path(cache_dir, key: dict) -> Path:
    """The cache file of ``key`` in ``cache_dir``."""
    text = json.dumps(key, sort_keys=True)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    return Path(cache_dir) / f"gel_fe_{digest}.json"


def cache_key(nu, d, L, mode, decay_length, block, mesh, solver: str = "auto") -> dict:
    """Every input that changes a solve's answer per unit E (SI); the linear ``solver``
    (:data:`tissue.gel_fe.solver.METHODS`) only when it is not the default."""
    key = {"schema": SCHEMA, "nu": float(nu), "d": float(d), "L": float(L), "mode": mode,
           "block": asdict(block), "mesh": asdict(mesh)}
    if solver != "auto":
        key["solver"] = solver
    if mode == "tip":
        key["decay_length"] = float(decay_length)
    return key


#: What a record holds besides its key: the numbers per unit E and the run's counts.
RECORD_NUMBERS = ("K_T_per_E", "k_a_per_E", "n_elements", "n_unknowns", "solve_cpu_s",
                  "solve_wall_s")


def _damage(rec, key: dict) -> str | None:
    """Why ``rec`` is not a usable record of ``key`` (None if it is)."""
    if not isinstance(rec, dict):
        return "not a record"
    if rec.get("key") != key:
        return "the record of another key"
    for name in RECORD_NUMBERS:
        v = rec.get(name)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            return f"no number {name}"
    return None


def read_cache(path: Path | None, key: dict) -> dict | None:
    """The record of ``key`` cached at ``path``, or None if there is none. A damaged
    entry is reported on stderr (one line naming the file), removed, and None returned."""
    if path is None or not path.is_file():
        return None
    try:
        rec = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError):
        why = "not valid JSON"
    else:
        why = _damage(rec, key)
    if why is None:
        return rec
    print(f"warning: {path}: damaged gel FE cache entry ({why}): removed, solving again",
          file=sys.stderr)
    path.unlink(missing_ok=True)
    return None


def write_cache(path: Path, rec: dict) -> None:
    """Write ``rec`` to ``path`` atomically (a temporary file renamed onto it)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        json.dump(rec, fh, indent=1)
    os.replace(tmp, path)
