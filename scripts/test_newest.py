"""The test suite on the newest releases pyproject.toml's ranges allow: what would break at the next `make lock`.

Makes a fresh virtual environment (``--venv``, default ``.venv-newest``), installs ``blfquad[test]`` there without
the lock (so pip takes the newest release each range admits), lists every package whose version differs from the
lock (requirements/test.txt), runs pytest on the given tests (default: the whole suite) and prints each failure
with the first line of its reason. It **warns and never fails**: the exit status is 0 whatever breaks (a broken
install included), because the lock, not the newest release, is what the project promises to pass on
(docs/reproducibility.md). ``.ci/run`` runs it on tests/test_engines.py and tests/test_evidence.py.

Usage: python scripts/test_newest.py [--venv DIR] [--keep] [PYTEST_ARGS ...]
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LOCK = ROOT / "requirements" / "test.txt"

_COMPARE = r"""
import json, sys
from importlib.metadata import distributions
from packaging.markers import Marker
from packaging.utils import canonicalize_name
locked = {}
for line in open(sys.argv[1], encoding="utf-8"):
    if line[:1].isspace() or line.startswith("#") or "==" not in line:
        continue
    spec, _, marker = line.rstrip(" \\\n").partition(";")
    name, _, version = spec.strip().partition("==")
    if not marker.strip() or Marker(marker.strip()).evaluate():
        locked[canonicalize_name(name)] = version.strip()
have = {canonicalize_name(d.metadata["Name"]): d.version for d in distributions()}
print(json.dumps({n: [locked.get(n), have.get(n)] for n in sorted(set(locked) | set(have))
                  if locked.get(n) != have.get(n) and n in locked}))
"""


def warn(msg: str) -> None:
    print(f"test-newest: WARNING: {msg}", flush=True)


def run(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, text=True, capture_output=True, **kw)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--venv", type=Path, default=ROOT / ".venv-newest")
    ap.add_argument("--keep", action="store_true", help="reuse an existing --venv (upgrade it) instead of a new one")
    a, pytest_args = ap.parse_known_args(argv)
    if a.venv.exists() and not a.keep:
        shutil.rmtree(a.venv)
    if not a.venv.exists():
        venv.create(a.venv, with_pip=True)
    py = str(a.venv / "bin" / "python")
    print(f"test-newest: installing blfquad[test] at the newest releases allowed, into {a.venv}", flush=True)
    pip = run([py, "-m", "pip", "install", "-q", "--upgrade", "--upgrade-strategy", "eager", "-e", f"{ROOT}[test]"])
    if pip.returncode != 0:
        warn("the newest releases do not install:\n" + pip.stderr[-3000:])
        return 0
    diff = run([py, "-c", _COMPARE, str(LOCK)])
    if diff.returncode != 0:
        warn("could not compare with the lock: " + diff.stderr[-500:])
    else:
        import json

        moved = json.loads(diff.stdout)
        if moved:
            print("test-newest: newer than the lock (requirements/test.txt):", flush=True)
            for name, (old, new) in moved.items():
                print(f"    {name}: {old} -> {new}", flush=True)
        else:
            print("test-newest: every locked package is already at its newest allowed release", flush=True)
    args = pytest_args or []
    res = run([py, "-m", "pytest", "-q", "-rfE", "-p", "no:cacheprovider", *args], cwd=ROOT)
    failures = [ln for ln in res.stdout.splitlines() if re.match(r"^(FAILED|ERROR) ", ln)]
    tail = [ln for ln in res.stdout.splitlines() if re.search(r"\d+ (passed|failed|error)", ln)]
    outcome = tail[-1].strip("= ") if tail else f"pytest exited {res.returncode}"
    print(f"test-newest: on the newest releases: {outcome}", flush=True)
    for ln in failures:
        warn(ln[:300])
    if res.returncode not in (0, 5) and not failures:
        warn(f"pytest exited {res.returncode}:\n" + (res.stdout + res.stderr)[-3000:])
    return 0


if __name__ == "__main__":
    sys.exit(main())
