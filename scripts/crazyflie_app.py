"""Write (and optionally build) an out-of-tree Crazyflie app that flies a blfquad controller: docs/flying-it.md.

The app folder holds the export of SCENARIO and CONTROLLER (float32: the firmware's FPU is single precision), the
adapter (src/blfquad/embedded/c/crazyflie: controllerOutOfTreeInit, controllerOutOfTreeTest, controllerOutOfTree on
top of blfq_step, in the firmware's force-torque mode), and the firmware's out-of-tree build files: a Makefile that
includes the checkout's tools/make/oot.mk, an app-config that turns on the app layer and CONFIG_CONTROLLER_OOT, and
the Kbuild lists. Nothing of the firmware (GPL-3.0) is copied: the build reads the user's checkout.

    python scripts/crazyflie_app.py --firmware ~/crazyflie-firmware --out cf-app [--scenario paper]
        [--controller ftaqc-lag] [--make]

``--make`` runs ``make`` in the app folder (the checkout needs its submodules: FreeRTOS, CMSIS, libdw1000, and
``arm-none-eabi-gcc``); without it, the adapter is only compiled against the checkout's headers (``--check``, the
default), which needs no submodule.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

from blfquad.embedded import export as ex
from blfquad.simulation.runner import backend, resolve

# the checkout's header folders the adapter needs, under its "src" folder (paths of the firmware, not of blfquad)
HEADER_DIRS = tuple(
    Path("src", *d.split()) for d in (
        "modules interface", "modules interface controller", "hal interface", "utils interface",
        "utils interface lighthouse",
    )
)
CONTROLLER_H = Path("src", "modules", "interface", "controller", "controller.h")


def write_app(firmware: Path, out: Path, scenario: str, controller: str, sets: list[str]) -> list[str]:
    """The app folder; returns its C sources (relative to out/src)."""
    cfg, gains = resolve(scenario, controller, sets)
    _, cfg = backend(cfg)
    files = ex.export_files(ex.scenario_of(cfg, controller, gains))
    ex.write_export(out / "blfq", files, force=True)
    adapter = ex.c_dir() / "crazyflie"
    (out / "src").mkdir(parents=True, exist_ok=True)
    for f in adapter.iterdir():
        shutil.copy(f, out / "src" / f.name)
    core = ex.C_SOURCES[controller]
    for name in (core, "blfq_scenario.c"):  # the firmware's Kbuild compiles files of the app's own folder
        shutil.copy(out / "blfq" / "src" / name, out / "src" / name)
    (out / "Makefile").write_text(
        f"# a blfquad app for the Crazyflie firmware at {firmware} (scripts/crazyflie_app.py)\n"
        f"CRAZYFLIE_BASE := {firmware.resolve()}\n"
        "OOT_CONFIG := $(PWD)/app-config\n"
        "include $(CRAZYFLIE_BASE)/tools/make/oot.mk\n"
    )
    (out / "app-config").write_text("CONFIG_APP_ENABLE=y\nCONFIG_APP_PRIORITY=1\nCONFIG_APP_STACKSIZE=350\n"
                                    "CONFIG_CONTROLLER_OOT=y\n")
    (out / "Kbuild").write_text("obj-y += src/\n")
    objs = [core, "blfq_scenario.c", "blfq_crazyflie.c"]
    (out / "src" / "Kbuild").write_text(
        "".join(f"obj-y += {Path(n).stem}.o\n" for n in objs)
        + "ccflags-y += -DBLFQ_FLOAT32 -I$(src)/../blfq/include -I$(src)/../blfq/src\n"
    )
    return objs


def check(firmware: Path, out: Path) -> None:
    """Compile the adapter against the checkout's headers (no submodule needed)."""
    inc = [f"-I{firmware / d}" for d in HEADER_DIRS] + [f"-I{out / 'blfq' / 'include'}", f"-I{out / 'src'}"]
    cmd = ["arm-none-eabi-gcc", "-std=gnu11", *ex.ARM_FLAGS.split(), "-O2", "-Wall", "-Wextra", "-DBLFQ_FLOAT32",
           *inc, "-c", str(out / "src" / "blfq_crazyflie.c"), "-o", str(out / "blfq_crazyflie.o")]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"the adapter does not compile against {firmware}: {done.stderr}")
    syms = subprocess.run(["arm-none-eabi-nm", str(out / "blfq_crazyflie.o")], capture_output=True, text=True).stdout
    print("compiled against the firmware's headers:", ", ".join(
        s for s in ("controllerOutOfTreeInit", "controllerOutOfTreeTest", "controllerOutOfTree") if s in syms))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--firmware", type=Path, required=True, help="a checkout of bitcraze/crazyflie-firmware")
    ap.add_argument("--out", type=Path, default=Path("blfquad-out/crazyflie-app"))
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--controller", default="ftaqc-lag", choices=list(ex.C_SOURCES))
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--make", action="store_true", help="build cf2.bin with the checkout's make (needs submodules)")
    args = ap.parse_args()
    if not (args.firmware / CONTROLLER_H).is_file():
        raise SystemExit(f"--firmware {args.firmware}: no {CONTROLLER_H} there")
    write_app(args.firmware, args.out, args.scenario, args.controller, args.sets)
    print(f"wrote the app to {args.out}")
    check(args.firmware, args.out)
    if args.make:
        sys.exit(subprocess.run(["make", "-C", str(args.out)]).returncode)


if __name__ == "__main__":
    main()
