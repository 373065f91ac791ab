"""``blfquad sil``: the exported C library flown in blfquad's closed loop (software in the loop).

The export of the flight's scenario and controller (embedded/export.py) is built with the host compiler by its own
Makefile, once per content: the folder is named after the SHA-256 of the sources, the compiler and the precision,
under ``$BLFQUAD_C_CACHE`` (default ``~/.cache/blfquad/c``), and a later flight of the same content loads the
library already built. The library is called once per control sample, with its own compiled-in parameters (checked
against the packed ones at load) and its own state: on the native plant from the engine's loop compiled with a
ctypes function pointer in the place of the numba step (embedded/compiled_loop.py), on RotorPy's from the Python
closed loop (simulation/loop.py ``fly``, through ctypes); the same plant, sensing, quantizer bookkeeping, metrics
and result as ``blfquad run``. The quantizer's transmissions the step notes in its state (``S_SENT``) are handed to the
loop's booking after each step.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from blfquad.control import common as cm
from blfquad.embedded import export as ex
from blfquad.errors import ConfigError

PRECISIONS = {"float64": np.float64, "float32": np.float32}


def cache_root() -> Path:
    return Path(os.environ.get("BLFQUAD_C_CACHE") or Path.home() / ".cache" / "blfquad" / "c")


def compiler() -> tuple[str, str]:
    """(the host C compiler's command, its version line); ConfigError when there is none."""
    import shutil

    cc = os.environ.get("CC") or ("cc" if shutil.which("cc") else "gcc")
    try:
        done = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise ConfigError(f"blfquad sil needs a C compiler: {cc!r} did not run ({exc}); set CC") from None
    return cc, (done.stdout.splitlines() or [cc])[0].strip()


@dataclass
class Library:
    """A built library of one export at one precision."""

    path: Path
    precision: str
    info: dict
    lib: ctypes.CDLL = field(repr=False)

    @property
    def dtype(self) -> type:
        return PRECISIONS[self.precision]


def build(sc: ex.Scenario, precision: str) -> Library:
    """The library of ``sc`` at ``precision``, built by the export's Makefile or reused from the cache."""
    if precision not in PRECISIONS:
        raise ConfigError(f"--precision: one of {', '.join(PRECISIONS)}, got {precision!r}")
    files = ex.export_files(sc)
    src_hash = ex.source_hash(files)
    cc, version = compiler()
    key = hashlib.sha256(f"{src_hash}\0{version}\0{precision}\0{ex.CFLAGS}".encode()).hexdigest()[:20]
    folder = cache_root() / key
    lib_path = folder / "lib" / f"libblfq_{precision}.so"
    built = "cached"
    t0 = time.perf_counter()
    if not lib_path.is_file():
        built = "built"
        tmp = folder.with_name(folder.name + f".tmp{os.getpid()}")
        ex.write_export(tmp, files, force=True)
        done = subprocess.run(
            ["make", "-s", f"PRECISION={precision}", f"CC={cc}"], cwd=tmp, capture_output=True, text=True
        )
        if done.returncode != 0:
            raise ConfigError(f"blfquad sil: building the C library failed ({tmp}): {done.stderr.strip()[-400:]}")
        try:
            tmp.rename(folder)
        except OSError:  # another process built the same content meanwhile
            pass
    defs = " -DBLFQ_FLOAT32" if precision == "float32" else ""
    info = {
        "language": "C99",
        "precision": precision,
        "compiler": version,
        "flags": f"{ex.CFLAGS}{defs} -fPIC -shared",
        "source_hash": src_hash,
        "library": str(lib_path),
        "build": built,
        "build_s": round(time.perf_counter() - t0, 3),
    }
    return Library(lib_path, precision, info, load(lib_path, precision))


def load(path: Path, precision: str) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(path))
    rt = ctypes.c_float if precision == "float32" else ctypes.c_double
    vp = ctypes.c_void_p
    lib.blfq_step_flat.argtypes = [rt, vp, vp, vp, vp]
    lib.blfq_step_flat.restype = None
    lib.blfq_init_flat.argtypes = [vp]
    lib.blfq_init_flat.restype = None
    lib.blfq_params.restype = ctypes.POINTER(rt)
    for name in ("blfq_cp_size", "blfq_cs_size", "blfq_out_size", "blfq_real_size"):
        getattr(lib, name).restype = ctypes.c_int
    return lib


def check_library(library: Library, cp: np.ndarray, cs: np.ndarray) -> None:
    """ConfigError unless the library's sizes are the packed flight's and its compiled-in parameters are ``cp``
    (cast to its precision)."""
    lib, dt = library.lib, library.dtype
    sizes = (lib.blfq_cp_size(), lib.blfq_cs_size(), lib.blfq_out_size(), lib.blfq_real_size())
    if sizes != (len(cp), len(cs), cm.OUT_SIZE, np.dtype(dt).itemsize):
        raise ConfigError(f"blfquad sil: the library's sizes {sizes} do not match the packed flight's")
    compiled_in = np.ctypeslib.as_array(lib.blfq_params(), shape=(len(cp),))
    if not np.array_equal(compiled_in, cp.astype(dt), equal_nan=True):
        raise ConfigError("blfquad sil: the library's compiled-in parameters differ from the packed scenario's")


def fly_compiled(library: Library, p, log: bool) -> tuple[np.ndarray, np.ndarray, float]:
    """The flight on the native plant in the compiled loop (embedded/compiled_loop.py): (summary, log, wall time)."""
    from blfquad.embedded.compiled_loop import run_closed_loop_c
    from blfquad.simulation import engine as en

    check_library(library, p.cp, p.cs)
    lib, dt = library.lib, library.dtype
    rt = ctypes.c_float if dt is np.float32 else ctypes.c_double
    vp = ctypes.c_void_p
    step = ctypes.CFUNCTYPE(None, rt, vp, vp, vp, vp)(("blfq_step_flat", lib))
    mb, rb, ob = np.zeros(12, dt), np.zeros(12, dt), np.zeros(cm.OUT_SIZE, dt)
    ccs = np.zeros(len(p.cs), dt)
    lib.blfq_init_flat(ccs.ctypes.data)
    bufs = (mb, rb, ob, ccs, *(np.uint64(a.ctypes.data) for a in (mb, rb, ccs, ob)))
    logarr = np.zeros((p.n_ctrl if log else 0, en.L_SIZE))
    summary = en.new_summary()
    x, f = p.x0.copy(), p.f0.copy()
    with en.announce_compile(run_closed_loop_c, f"SIL loop ({library.precision})", 8):
        t0 = time.perf_counter()
        run_closed_loop_c(step, bufs, *p.args(x, f), logarr, summary)
        wall = time.perf_counter() - t0
    return summary, logarr, wall


def sil_law(library: Library, cp: np.ndarray, cs: np.ndarray):
    """The control law of the C library for ``fly`` (simulation/loop.py), and the state array it steps.

    ``cp``: the packed parameters the library must have compiled in (checked, after the cast to its precision);
    ``cs``: the loop's controller state, whose ``S_SENT`` slots the loop books: the law copies the step's notes
    there (float64: ``cs`` is the library's state itself)."""
    lib, dt = library.lib, library.dtype
    check_library(library, cp, cs)
    step = lib.blfq_step_flat
    ccs = cs if dt is np.float64 else np.zeros(len(cs), dtype=dt)
    lib.blfq_init_flat(ccs.ctypes.data)
    if dt is np.float64:
        ptrs: dict[int, int] = {}

        def ptr(a: np.ndarray) -> int:
            p = ptrs.get(id(a))
            if p is None:
                p = ptrs[id(a)] = a.ctypes.data
            return p

        pcs = ccs.ctypes.data

        def law(t: float, meas: np.ndarray, ref: np.ndarray, out: np.ndarray) -> None:
            step(t, ptr(meas), ptr(ref), pcs, ptr(out))

        return law, ccs
    m32, r32, o32 = np.zeros(12, dt), np.zeros(12, dt), np.zeros(cm.OUT_SIZE, dt)
    pm, pr, po, pcs = m32.ctypes.data, r32.ctypes.data, o32.ctypes.data, ccs.ctypes.data
    sent = slice(cm.S_SENT, cm.S_SENT + 6)

    def law32(t: float, meas: np.ndarray, ref: np.ndarray, out: np.ndarray) -> None:
        m32[:] = meas
        r32[:] = ref
        step(t, pm, pr, pcs, po)
        out[:] = o32
        cs[sent] = ccs[sent]
        ccs[sent] = 0.0

    return law32, ccs


def simulate_sil(scenario: str, controller: str, precision: str, sets: list[str] | None = None,
                 seed: int | None = None, log: bool = True, loop: str = "auto"):
    """Fly ``scenario`` with the C library of ``controller`` at ``precision``; a Result whose ``extra`` has the
    ``implementation`` block (language, precision, compiler and flags, the source hash, the loop). ``loop``:
    "auto" flies the native plant in the compiled loop (embedded/compiled_loop.py) and RotorPy's in the Python
    closed loop; "python" flies both in the Python loop (the tests compare the two)."""
    from blfquad.simulation import engine as en
    from blfquad.simulation.build import pack
    from blfquad.simulation.loop import fly
    from blfquad.simulation.runner import assemble, backend, check_log_size, resolve, resolved_config

    if precision not in PRECISIONS:
        raise ConfigError(f"--precision: one of {', '.join(PRECISIONS)}, got {precision!r}")
    ex.check_controller(controller)
    cfg, gains = resolve(scenario, controller, sets, seed)
    if log:
        check_log_size(cfg)
    plant_of, cfg = backend(cfg)
    sc = ex.scenario_of(cfg, controller, gains)
    library = build(sc, precision)
    p = pack(cfg, controller, gains)
    if cfg.plant.backend == "native" and loop == "auto":
        summary, logarr, wall = fly_compiled(library, p, log)
        extra: dict = {"implementation": {**library.info, "loop": "compiled (numba, the engine's bookkeeping)"}}
    else:
        law, _ = sil_law(library, p.cp, p.cs)
        plant = plant_of(p)
        summary, logarr, wall, failure = fly(plant, law, p, log)
        extra = dict(plant.info)
        extra["implementation"] = {**library.info, "loop": "python (simulation/loop.py)"}
        if failure is not None:
            extra["controller_error"] = failure
    conf = resolved_config(cfg, controller, gains)
    return assemble(cfg, controller, conf, summary, logarr, en.transmissions(summary), wall, extra)
