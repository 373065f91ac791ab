"""The cost of one float32 control step on a Cortex-M4F (the Crazyflie's STM32F405 at 168 MHz): docs/flying-it.md.

1. ``make arm`` of the export (``-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2``): the objects'
   .text/.data/.bss; then a minimal program (one ``blfq_state`` and a loop calling ``blfq_step``) linked with
   newlib's libm and ``--gc-sections``: the flash the step needs with the math functions it calls, and its RAM
   (the state, the constants' .data) and the step's stack (``-fstack-usage``, the deepest frame chain by hand
   would need a call graph: the largest frame is given).
2. The step executed in unicorn (the ELF's code, Thumb-2 with single-precision VFP, on unicorn's ARM core with the
   FPU enabled) on the first N samples of a `paper` flight (the inputs the float32 SIL's loop gave the library,
   state carried from sample to sample): the instructions each step executes, counted per basic block from the
   ELF's disassembly, and a cycle estimate from the Cortex-M4 Technical Reference Manual's timings per class
   (most integer and VFP single-precision instructions 1 cycle, loads 2, VDIV/VSQRT 14, a taken branch 1 + 2 for
   the pipeline refill, a load/store multiple 1 + n, a 32-bit division 12 at most), with no flash wait states
   (the STM32F4's ART accelerator hides them on a hit; a miss costs 5 cycles at 168 MHz, not modelled).

Usage: python scripts/target_cost.py [--controller ftaqc ftaqc-lag] [--steps 2000] [--write]
(needs arm-none-eabi-gcc, libnewlib-arm-none-eabi and unicorn; --write: the block in docs/flying-it.md)
"""

from __future__ import annotations

import argparse
import bisect
import json
import re
import shutil
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from blfquad.embedded import export as ex
from blfquad.simulation import engine as en
from blfquad.simulation.runner import resolve

MAIN = r"""
#include "blfq.h"
#include "blfq_scenario.h"
static blfq_state state;
static real meas[12], ref[12], out[BLFQ_OUT_SIZE];
volatile real sink;
int main(void)
{
    blfq_init(&state);
    for (int k = 0; k < 1000; k++) {
        blfq_step(&state, (real)k * BLFQ_DT, meas, ref, out);
        sink = out[0];
    }
    return 0;
}
"""

CLOCK_HZ = 168e6
BUDGET_S = 200e-6  # the target: at most 200 us a step (20 % of a 1-kHz loop)


def run(cmd: list[str], cwd: Path) -> str:
    done = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {done.stderr}")
    return done.stdout


def sizes(text: str) -> dict[str, dict[str, int]]:
    out = {}
    for line in text.splitlines()[1:]:
        f = line.split()
        if len(f) >= 6 and f[0].isdigit():
            out[Path(f[5]).name if len(f) > 5 else f[-1]] = {"text": int(f[0]), "data": int(f[1]), "bss": int(f[2])}
    return out


def cycles_of(mnemonic: str, operands: str) -> int:
    """Cycles of one instruction on a Cortex-M4 (TRM, chapter 3 and the FPU chapter), the estimate's table."""
    m = mnemonic.split(".")[0]
    if m in ("vdiv", "vsqrt"):
        return 14
    if m in ("vpush", "vpop", "vldmia", "vstmia", "vldmdb", "vstmdb", "push", "pop", "ldmia", "stmia", "ldm", "stm",
             "stmdb", "ldmdb"):
        return 1 + max(1, operands.count(",") + 1 if "-" not in operands else 4)
    if m.startswith(("ldr", "vldr", "ldrd")):
        return 2
    if m in ("sdiv", "udiv"):
        return 12
    if m in ("bl", "blx"):
        return 4
    if m.startswith("b") and m not in ("bic", "bics", "bfi", "bfc"):
        return 3 if m in ("b", "bx") else 2  # conditional: taken 3, not taken 1 (the mean of the two)
    if m in ("cbz", "cbnz"):
        return 2
    if m in ("vmla", "vmls", "vfma", "vfms", "vnmla", "vnmls"):
        return 3
    return 1


def disassemble(elf: Path, cwd: Path) -> tuple[list[int], dict[int, int]]:
    """The ELF's instruction addresses in order, and each one's cycle estimate."""
    addrs, cyc = [], {}
    for line in run(["arm-none-eabi-objdump", "-d", "--no-show-raw-insn", str(elf)], cwd).splitlines():
        mt = re.match(r"\s+([0-9a-f]+):\s+(\S+)\s*(.*)$", line)
        if not mt or mt.group(2).startswith("."):
            continue
        a = int(mt.group(1), 16)
        addrs.append(a)
        cyc[a] = cycles_of(mt.group(2), mt.group(3))
    return addrs, cyc


def symbols(elf: Path, cwd: Path) -> dict[str, int]:
    out = {}
    for line in run(["arm-none-eabi-nm", str(elf)], cwd).splitlines():
        f = line.split()
        if len(f) == 3:
            out[f[2]] = int(f[0], 16)
    return out


def load_elf(uc, data: bytes) -> None:
    """Map and copy the ELF's PT_LOAD segments (32-bit little-endian)."""
    from unicorn import UC_PROT_ALL

    e_phoff, = struct.unpack_from("<I", data, 28)
    e_phentsize, e_phnum = struct.unpack_from("<HH", data, 42)
    for i in range(e_phnum):
        head = struct.unpack_from("<8I", data, e_phoff + i * e_phentsize)
        p_type, p_offset, p_vaddr, p_filesz, p_memsz = head[0], head[1], head[2], head[4], head[5]
        if p_type != 1 or p_memsz == 0:
            continue
        start = p_vaddr & ~0xFFF
        end = (p_vaddr + p_memsz + 0xFFF) & ~0xFFF
        try:
            uc.mem_map(start, end - start, UC_PROT_ALL)
        except Exception:  # already mapped by a neighbouring segment
            pass
        uc.mem_write(p_vaddr, data[p_offset : p_offset + p_filesz])


def emulate(elf: Path, cwd: Path, inputs: np.ndarray, controller: str) -> dict:
    from unicorn import UC_ARCH_ARM, UC_HOOK_BLOCK, UC_MODE_THUMB, UC_PROT_ALL, Uc
    from unicorn.arm_const import (
        UC_ARM_REG_C1_C0_2,
        UC_ARM_REG_FPEXC,
        UC_ARM_REG_LR,
        UC_ARM_REG_R0,
        UC_ARM_REG_R1,
        UC_ARM_REG_R2,
        UC_ARM_REG_R3,
        UC_ARM_REG_S0,
        UC_ARM_REG_SP,
    )

    addrs, cyc = disassemble(elf, cwd)
    prefix = np.concatenate([[0], np.cumsum([cyc[a] for a in addrs])])
    sym = symbols(elf, cwd)
    uc = Uc(UC_ARCH_ARM, UC_MODE_THUMB)
    load_elf(uc, elf.read_bytes())
    ram, stack_top, stop = 0x20000000, 0x20100000, 0x30000000
    uc.mem_map(ram, stack_top - ram, UC_PROT_ALL)
    uc.mem_map(stop, 0x1000, UC_PROT_ALL)
    uc.reg_write(UC_ARM_REG_C1_C0_2, uc.reg_read(UC_ARM_REG_C1_C0_2) | (0xF << 20))
    uc.reg_write(UC_ARM_REG_FPEXC, 0x40000000)
    counts = {"insn": 0, "cycles": 0}
    funcs = sorted((a & ~1, n) for n, a in sym.items())
    starts = [a for a, _ in funcs]
    by_fn: dict[str, int] = {}
    profile = {"on": False}

    def on_block(_uc, address, size, _data):
        i = bisect.bisect_left(addrs, address)
        j = bisect.bisect_left(addrs, address + size)
        counts["insn"] += j - i
        c = int(prefix[j] - prefix[i])
        counts["cycles"] += c
        if profile["on"]:
            name = funcs[bisect.bisect_right(starts, address) - 1][1]
            by_fn[name] = by_fn.get(name, 0) + c

    uc.hook_add(UC_HOOK_BLOCK, on_block)
    n_cs = ex.scenario_of(*_cfg(controller)).cs.size
    cs, meas, ref, out = ram + 0x1000, ram + 0x10000, ram + 0x10100, ram + 0x10200
    assert cs + 4 * n_cs < meas

    def call(fn: str, s0: float | None, regs: list[int]) -> None:
        for r, v in zip((UC_ARM_REG_R0, UC_ARM_REG_R1, UC_ARM_REG_R2, UC_ARM_REG_R3), regs, strict=False):
            uc.reg_write(r, v)
        if s0 is not None:
            uc.reg_write(UC_ARM_REG_S0, struct.unpack("<I", struct.pack("<f", s0))[0])
        uc.reg_write(UC_ARM_REG_SP, stack_top - 16)
        uc.reg_write(UC_ARM_REG_LR, stop | 1)
        uc.emu_start(sym[fn] | 1, stop)

    call("blfq_init", None, [cs])  # blfq_init(&state): the state struct is the flat cs
    per_step, per_cycles = [], []
    for k, row in enumerate(inputs):
        profile["on"] = k == 1
        uc.mem_write(meas, np.asarray(row[1:13], np.float32).tobytes())
        uc.mem_write(ref, np.asarray(row[13:25], np.float32).tobytes())
        counts["insn"] = counts["cycles"] = 0
        call("blfq_step", float(row[0]), [cs, meas, ref, out])  # blfq_step(&state, t, meas, ref, out), t in s0
        per_step.append(counts["insn"])
        per_cycles.append(counts["cycles"])
    f_out = np.frombuffer(bytes(uc.mem_read(out, 16)), np.float32)
    ins, cycles = np.array(per_step), np.array(per_cycles)
    return {
        "steps": len(ins),
        "instructions_mean": float(ins.mean()),
        "instructions_max": int(ins.max()),
        "instructions_max_step": int(ins.argmax()),
        "cycles_mean": float(cycles.mean()),
        "cycles_max": int(cycles.max()),
        "us_mean_at_168MHz": float(cycles.mean() / CLOCK_HZ * 1e6),
        "us_max_at_168MHz": float(cycles.max() / CLOCK_HZ * 1e6),
        "us_p99_at_168MHz": float(np.percentile(cycles, 99) / CLOCK_HZ * 1e6),
        "steps_over_budget": int(np.sum(cycles / CLOCK_HZ > BUDGET_S)),
        "last_rotor_forces": [float(v) for v in f_out],
        "cycles_by_function_at_sample_1": dict(sorted(by_fn.items(), key=lambda kv: -kv[1])[:10]),
    }


def _cfg(controller: str):
    cfg, gains = resolve("paper", controller)
    return cfg, controller, gains


def flight_inputs(controller: str, n: int) -> np.ndarray:
    """(t, meas, ref) of the first n samples the float32 SIL gave its library (`paper`: an ideal sensor, so the
    measured state is the logged true state)."""
    from blfquad.embedded.sil import simulate_sil

    res = simulate_sil("paper", controller, "float32", ["duration_s=" + repr(n / 1000.0)])
    log = res.log[:n]
    return np.column_stack([log[:, en.L_T], log[:, en.L_X : en.L_X + 12], log[:, en.L_REF : en.L_REF + 12],
                            log[:, en.L_OUT : en.L_OUT + 4]])


def measure(controller: str, steps: int, version: str) -> dict:
    """The sizes and the emulated cost of one controller's float32 step."""
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        ex.write_export(d, ex.export_files(ex.scenario_of(*_cfg(controller))), force=False)
        objs = sizes(run(["make", "-s", "arm"], d))
        (d / "main.c").write_text(MAIN)
        flags = [*ex.CFLAGS.split(), *ex.ARM_FLAGS.split(), "-DBLFQ_FLOAT32", "-Iinclude", "-fstack-usage",
                 "-ffunction-sections", "-fdata-sections"]
        src = [str(Path("src", name)) for name in (ex.C_SOURCES[controller], "blfq_scenario.c")] + ["main.c"]
        run(["arm-none-eabi-gcc", *flags, "-specs=nosys.specs", "-Wl,--gc-sections", "-o", "step.elf", *src, "-lm"], d)
        elf = sizes(run(["arm-none-eabi-size", "step.elf"], d))["step.elf"]
        empty = d / "empty.c"
        empty.write_text("int main(void) { return 0; }\n")
        run(["arm-none-eabi-gcc", *ex.ARM_FLAGS.split(), "-O2", "-specs=nosys.specs", "-Wl,--gc-sections", "-o",
             "empty.elf", "empty.c"], d)
        base = sizes(run(["arm-none-eabi-size", "empty.elf"], d))["empty.elf"]
        frames = {}
        for su in d.glob("*.su"):
            for line in su.read_text().splitlines():
                name, size = line.split("\t")[0].rsplit(":", 1)[-1], int(line.split("\t")[1])
                frames[name] = size
        inputs = flight_inputs(controller, steps)
        emu = emulate(d / "step.elf", d, inputs, controller)
        # the last step's rotor forces, emulated (newlib's libm) against the host's float32 library (glibc's)
        emu["rotor_forces_host_float32"] = [float(v) for v in inputs[-1, 25:29]]
    sc = ex.scenario_of(*_cfg(controller))
    return {
        "controller": controller,
        "compiler": version,
        "flags": f"{ex.CFLAGS} {ex.ARM_FLAGS} -DBLFQ_FLOAT32",
        "objects": objs,
        "program": elf,
        "newlib_startup_only": base,
        "step_flash_bytes": elf["text"] + elf["data"] - base["text"] - base["data"],
        "state_bytes": 4 * sc.cs.size,
        "params_bytes": 4 * sc.cp.size,
        "largest_stack_frames": dict(sorted(frames.items(), key=lambda kv: -kv[1])[:4]),
        "emulation": emu,
        "budget_us": BUDGET_S * 1e6,
    }


def markdown(reports: list[dict]) -> str:
    rows = [
        f"Measured with {reports[0]['compiler']}, `{reports[0]['flags']}`; the emulation over the first "
        f"{reports[0]['emulation']['steps']:,} samples of `paper` (state carried), at 168 MHz.",
        "",
        "| | " + " | ".join(r["controller"] for r in reports) + " |",
        "|---|" + "---:|" * len(reports),
    ]

    def row(name: str, f) -> str:
        return f"| {name} | " + " | ".join(f(r) for r in reports) + " |"

    rows += [
        row("objects' .text (the step / the scenario's constants)", lambda r: " / ".join(
            f"{v['text']:,} B" for k, v in r["objects"].items() if k != "(TOTALS)")),
        row("objects' .data + .bss", lambda r: f"{sum(r['objects']['(TOTALS)'][k] for k in ('data', 'bss'))} B"),
        row("flash of the step with libm, linked (target 32 KiB)", lambda r: f"{r['step_flash_bytes']:,} B"),
        row("the state a caller owns, RAM (target 4 KiB)", lambda r: f"{r['state_bytes']:,} B"),
        row("largest stack frame (the step's)", lambda r: f"{max(r['largest_stack_frames'].values())} B"),
        row("instructions a step: mean / max", lambda r: f"{r['emulation']['instructions_mean']:,.0f} / "
            f"{r['emulation']['instructions_max']:,}"),
        row("cycles a step (estimate): mean / max", lambda r: f"{r['emulation']['cycles_mean']:,.0f} / "
            f"{r['emulation']['cycles_max']:,}"),
        row("time a step: mean / p99 / max (target 200 us)", lambda r: f"{r['emulation']['us_mean_at_168MHz']:.0f} / "
            f"{r['emulation']['us_p99_at_168MHz']:.0f} / {r['emulation']['us_max_at_168MHz']:.0f} us"),
        row("steps over 200 us (the slowest sample)", lambda r: f"{r['emulation']['steps_over_budget']} "
            f"(sample {r['emulation']['instructions_max_step']})"),
        row("emulated forces = host float32's (last sample)", lambda r: "yes" if np.allclose(
            r["emulation"]["last_rotor_forces"], r["emulation"]["rotor_forces_host_float32"], rtol=1e-5, atol=0)
            else "no"),
    ]
    return "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", nargs="*", default=list(ex.C_SOURCES), choices=list(ex.C_SOURCES))
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--write", action="store_true", help="replace the generated block in docs/flying-it.md")
    args = ap.parse_args()
    if shutil.which("arm-none-eabi-gcc") is None:
        raise SystemExit("arm-none-eabi-gcc not found (Debian: apt-get install gcc-arm-none-eabi "
                         "libnewlib-arm-none-eabi)")
    version = subprocess.run(["arm-none-eabi-gcc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    reports = [measure(c, args.steps, version) for c in args.controller]
    print(json.dumps(reports, indent=1))
    md = markdown(reports)
    print(md, file=sys.stderr)
    if args.write:
        doc = Path(__file__).resolve().parents[1] / "docs" / "flying-it.md"
        text = doc.read_text()
        head, rest = text.split(BEGIN, 1)
        _, tail = rest.split(END, 1)
        doc.write_text(f"{head}{BEGIN}\n{md}\n{END}{tail}")


BEGIN, END = "<!-- target-cost:begin -->", "<!-- target-cost:end -->"


if __name__ == "__main__":
    main()
