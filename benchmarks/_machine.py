"""What a benchmark's figures were measured on: the CPU model, its cores, the instruction sets the libraries
dispatch to, and the versions of Python and of every library on the hot path. Every benchmark prints
:func:`header` first; a speed figure quoted in the docs names the CPU it came from (docs/performance.md)."""

from __future__ import annotations

import os
import platform
from importlib import metadata

LIBRARIES = ("numpy", "numba", "llvmlite", "scipy", "pyarrow", "pydantic", "rotorpy")


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo on Linux, the platform's word elsewhere)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.lower().startswith(("model name", "hardware", "cpu model")):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def describe() -> dict:
    """The machine and the versions, as a dict (the JSON of tests/data/paper-golden.json stores it too)."""
    import llvmlite.binding as llvm
    import numpy as np

    try:
        from numpy._core._multiarray_umath import __cpu_features__
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_features__
    simd = [f for f in ("X86_V4", "AVX512F", "AVX512_SKX", "X86_V3", "AVX2", "FMA3", "ASIMD", "SVE") if
            __cpu_features__.get(f)]  # fmt: skip
    versions = {}
    for lib in LIBRARIES:
        try:
            versions[lib] = metadata.version(lib)
        except metadata.PackageNotFoundError:
            versions[lib] = None
    del np
    return {
        "cpu": cpu_model(),
        "arch": platform.machine(),
        "cores": os.cpu_count(),
        "llvm_host_cpu": llvm.get_host_cpu_name(),
        "numpy_simd": simd,
        "python": platform.python_version(),
        "libc": " ".join(platform.libc_ver()),
        "versions": versions,
    }


def header() -> str:
    """Two lines: the machine, then the versions."""
    d = describe()
    cpu = f"machine: {d['cpu']} ({d['arch']}, LLVM host CPU {d['llvm_host_cpu']}), {d['cores']} cores, {d['libc']}"
    cpu += f"; numpy dispatches {'/'.join(d['numpy_simd']) or 'baseline only'}"
    libs = ", ".join(f"{k} {v}" for k, v in d["versions"].items() if v)
    return f"{cpu}\nPython {d['python']}, {libs}"


def print_header() -> None:
    print(header(), flush=True)
