"""The commands ``blfquad export c`` and ``blfquad sil`` (registered by cli.py; docs/flying-it.md). Bad input:
one line naming the option or key, exit 2, as every other command."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from blfquad.errors import ConfigError, one_line

console = Console()
err_console = Console(stderr=True)

export_app = typer.Typer(
    add_completion=False, no_args_is_help=True, help="Export a controller for a flight controller: blfquad export c."
)


def fail(message: str) -> None:
    err_console.print(f"blfquad: error: {one_line(message)}", markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(2)


@export_app.command(name="c")
def export_c(
    scenario: Annotated[str, typer.Argument(help="preset name (blfquad list) or a TOML file")],
    controller: Annotated[str, typer.Option("--controller", "-c", help="controller with a C twin: ftaqc, ftaqc-lag")]
    = "ftaqc",
    out: Annotated[Path | None, typer.Option(help="output folder (refused when not empty, unless --force)")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE override, TOML value")] = None,
    force: Annotated[bool, typer.Option("--force", help="write into a non-empty --out")] = False,
) -> None:
    """Write the C99 sources of CONTROLLER with SCENARIO's constants, a Makefile and a README into --out."""
    from blfquad.embedded import export as ex
    from blfquad.simulation.runner import backend, resolve

    out_dir = out or Path("blfquad-out") / f"c-{controller}"
    try:
        ex.check_controller(controller)
        cfg, gains = resolve(scenario, controller, set_ or [])
        _, cfg = backend(cfg)
        files = ex.export_files(ex.scenario_of(cfg, controller, gains))
        written = ex.write_export(out_dir, files, force)
    except ConfigError as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"--out {out_dir}: not writable ({exc.strerror or exc.__class__.__name__})")
    console.print(
        f"wrote {len(written)} files to {out_dir} ({controller} on {scenario}, source hash "
        f"{ex.source_hash(files)[:16]}); build: make -C {out_dir} (host), make -C {out_dir} arm (Cortex-M4F)",
        markup=False, highlight=False,
    )


def sil(
    scenario: Annotated[str, typer.Argument(help="preset name (blfquad list) or a TOML file")],
    controller: Annotated[str, typer.Option("--controller", "-c", help="controller with a C twin: ftaqc, ftaqc-lag")]
    = "ftaqc",
    precision: Annotated[str, typer.Option(help="the C library's real type: float64 or float32")] = "float64",
    out: Annotated[Path | None, typer.Option(help="output folder")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE override, TOML value")] = None,
    seed: Annotated[int | None, typer.Option(help="random seed (sensor noise etc.)")] = None,
    format_: Annotated[
        str, typer.Option("--format", help="trajectory file: parquet (zstd, units in the schema), csv or npz")
    ] = "parquet",
) -> None:
    """Software in the loop: build (or reuse) CONTROLLER's C library for SCENARIO and fly it in blfquad's closed
    loop; write DIR/result.json (with its implementation block) and the trajectory, as run does."""
    from blfquad.embedded.sil import PRECISIONS, simulate_sil
    from blfquad.simulation.result import FORMATS

    t_start = time.perf_counter()
    if precision not in PRECISIONS:
        fail(f"--precision: one of {', '.join(PRECISIONS)}, got {precision!r}")
    if format_ not in FORMATS:
        fail(f"--format: one of {', '.join(FORMATS)}, got {format_!r}")
    if seed is not None and seed < 0:
        fail(f"--seed: must be >= 0, got {seed}")
    out_dir = out or Path("blfquad-out") / "sil"
    if out_dir.exists() and not out_dir.is_dir():
        fail(f"--out {out_dir}: exists and is not a folder")
    try:
        with console.status(f"flying {scenario} with the C {controller} ({precision}) ..."):
            res = simulate_sil(scenario, controller, precision, set_ or [], seed)
    except ConfigError as exc:
        fail(str(exc))
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        paths = res.write(out_dir, format=format_)
    except OSError as exc:
        fail(f"--out {out_dir}: not writable ({exc.strerror or exc.__class__.__name__})")
    c, imp = res.constraints, res.extra["implementation"]
    console.print(
        f"status: {res.status}; barrier violations: {c['violations']} (raw: {c['violations_raw']}); transmissions: "
        f"{res.transmissions}; C {imp['precision']} library {imp['build']} ({imp['source_hash'][:16]}); flight "
        f"{res.wall_time_s:.2f} s, total {time.perf_counter() - t_start:.2f} s",
        markup=False, highlight=False,
    )
    for p in paths:
        console.print(f"wrote {p}", markup=False, highlight=False)
