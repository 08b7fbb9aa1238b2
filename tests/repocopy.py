"""A copy of the repository for the tests that run make on it, and reading make's rules.

Imported by the test modules (tests/ is on sys.path under pytest's default import mode).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from pipeline.config import paths


def copy_tracked(dest: Path) -> Path:
    """Copy every file git tracks in the checkout into ``dest`` (times kept); returns it."""
    out = subprocess.run(["git", "ls-files", "-z"], cwd=paths.ROOT, capture_output=True,
                         check=True).stdout
    for rel in (Path(p) for p in out.decode().split("\0") if p):
        if (paths.ROOT / rel).is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(paths.ROOT / rel, dest / rel)
    return dest


def make(repo: Path, *args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    """make in ``repo`` with this interpreter's venv, as a user runs it: from the folder,
    no -C (which would add a short flag, "w")."""
    env = dict(os.environ, PYTHONPATH=str(repo), **(env or {}))
    return subprocess.run(["make", f"VENV={Path(sys.prefix)}", "INSTALLED=", *args],
                          cwd=repo, capture_output=True, text=True, env=env)


def prerequisites(db: str, target_pattern: str) -> set[str]:
    """The prerequisites of the rule for ``target_pattern`` (a regex) in make's database
    (``make -p``)."""
    for line in db.splitlines():
        m = re.match(rf"^({target_pattern})(?: [^:]*)?\s*&?:(?!=)(.*)$", line)
        if m:
            return set(m.group(2).split())
    raise AssertionError(f"no rule for {target_pattern}")
