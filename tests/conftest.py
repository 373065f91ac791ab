"""The test session's one piece of setup: on a machine with two cores or more, a second process loads the
controllers' engines and batch kernels into numba's cache while the tests run (compiling them when the cache is
empty, as on a fresh clone in CI), so that the two cores compile at once, as ``blfquad reproduce`` does
(analysis/reproduce.py ``EngineWarmer``). The tests compile what they need themselves either way: numba writes its
cache files whole, and the machine code is the same whoever compiles it. ``BLFQUAD_NO_WARMER=1`` turns it off."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator

import pytest

# the engines the first test files do not need first (they compile ftaqc-lag's), then the batch kernels
WARM = """
import sys, tempfile
import blfquad
from blfquad.simulation.batch import make_spec, run_batch
names = ("se3", "pid", "ftaqc", "fls-pid", "ftaqc-lag")
for name in names:
    blfquad.simulate("paper", name, sets=["duration_s=0.01"], log=False)
for name in names:
    with tempfile.TemporaryDirectory() as out:
        run_batch(make_spec("paper", name, 2, [], ["duration_s=0.01"]), out, figure=False)
"""


@pytest.fixture(scope="session", autouse=True)
def _warm_the_engines() -> Iterator[None]:
    proc = None
    if (os.cpu_count() or 1) > 1 and not os.environ.get("BLFQUAD_NO_WARMER"):
        try:  # silent: its compile lines would land in whichever test's captured output
            proc = subprocess.Popen(
                [sys.executable, "-c", WARM], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
            )
        except OSError:
            proc = None
    yield
    if proc is not None:
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
