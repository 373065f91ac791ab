"""The command line: ``blfquad run``, ``list``, ``show``, ``reproduce``, ``batch``, ``crosscheck``, ``ablate``,
``theorem`` (docs/cli.md), ``export c`` and ``sil`` (embedded/commands.py, docs/flying-it.md).

Exit status: 0 when a run finished (whatever its status says; with ``run --strict``: 1 when it is not ``ok``), 2 for
bad input, with one line naming the key, option or path and what is allowed, never a traceback nor a framed box.
"""

from __future__ import annotations

import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any

import typer
from rich import box
from rich.console import Console
from rich.markup import escape
from rich.table import Table
from typer.core import TyperGroup

from blfquad._version import __version__
from blfquad.control.registry import SPECS
from blfquad.embedded.commands import export_app, sil
from blfquad.errors import one_line
from blfquad.scenarios.loader import ConfigError, check_flown_tables, set_keys

# click's exception classes, from whichever click this typer uses (recent typer versions vendor their own copy)
UsageError = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")
ClickException = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")

CONTROLLER_CHOICES = ", ".join(SPECS) + ", or FILE.py:Name / module:Name (your own)"
BOOL_WORDS = {"true", "false", "yes", "no", "on", "off", "1", "0", "t", "f", "y", "n"}


def usage_message(exc: UsageError, argv: Sequence[str]) -> str:
    """One line for a usage error of the parser (bad option value, unknown option, missing argument...)."""
    message = " ".join(exc.format_message().split())
    if "unexpected extra argument" in message and exc.ctx is not None:
        flags = [o for p in exc.ctx.command.params if getattr(p, "is_flag", False) for o in p.opts]
        extra = re.search(r"\(([^()]*)\)\s*\.?$", message)
        extras = set(extra.group(1).split()) if extra else set()
        for tok, nxt in zip(argv, argv[1:], strict=False):
            if tok in flags and not nxt.startswith("-") and (nxt.lower() in BOOL_WORDS or nxt in extras):
                return (
                    f"{tok}: a flag, it takes no value (got {nxt!r}); give {tok} alone to turn it on, "
                    "leave it out to keep it off"
                )
    param = getattr(exc, "param", None)
    if isinstance(exc, typer.BadParameter) and exc.__class__.__name__ == "BadParameter" and param is not None:
        opts = list(getattr(param, "opts", []))
        if opts and opts[0].startswith("-"):  # an option's value: name the option and what was given
            given = [nxt for tok, nxt in zip(argv, argv[1:], strict=False) if tok in opts]
            given += [a.split("=", 1)[1] for a in argv if "=" in a and a.split("=", 1)[0] in opts]
            detail = " ".join(exc.message.split())
            message = f"{opts[0]}: {detail}" + (
                f" (got {given[-1]!r})" if given and repr(given[-1]) not in detail else ""
            )
    message = message.rstrip(".")
    if exc.ctx is not None:
        message += f" (see '{exc.ctx.command_path} --help')"
    return message


class Group(TyperGroup):
    """Usage errors of the parser as one line on stderr (``blfquad: error: ...``, exit 2), not a framed box."""

    def main(
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        argv = list(sys.argv[1:] if args is None else args)
        if not standalone_mode:
            return super().main(argv, prog_name, complete_var, standalone_mode, **extra)
        try:
            rv = super().main(argv, prog_name, complete_var, False, **extra)
        except UsageError as exc:
            if type(exc).__name__ == "NoArgsIsHelpError":
                exc.show()  # bare `blfquad`: the help (no_args_is_help)
                sys.exit(exc.exit_code)
            err_console.print(
                f"blfquad: error: {one_line(usage_message(exc, argv))}", markup=False, highlight=False, soft_wrap=True
            )
            sys.exit(exc.exit_code)
        except ClickException as exc:
            err_console.print(f"blfquad: error: {one_line(exc.format_message())}", markup=False, highlight=False)
            sys.exit(exc.exit_code)
        except typer.Abort:
            err_console.print("blfquad: aborted", markup=False, highlight=False)
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)  # in this mode an Exit comes back as its code


app = typer.Typer(
    cls=Group,
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Finite-time adaptive quantized BLF control of a quadrotor: reproduce, run, compare.",
)
console = Console()
err_console = Console(stderr=True)
app.add_typer(export_app, name="export")
app.command()(sil)


def print_version(value: bool) -> None:
    if value:
        console.print(f"blfquad {__version__}", markup=False, highlight=False)
        raise typer.Exit(0)


@app.callback()
def root(
    version: Annotated[
        bool,
        typer.Option("--version", help="print the version and exit", is_eager=True, callback=print_version),
    ] = False,
) -> None:
    pass


def fail(message: str) -> None:
    """Print one line and exit 2 (bad input)."""
    err_console.print(f"blfquad: error: {one_line(message)}", markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(2)


def check_out_path(out: Path) -> None:
    """What can be checked of --out before anything is created: it is not a file."""
    if out.exists() and not out.is_dir():
        fail(f"--out {out}: exists and is not a folder")


def check_out_dir(out: Path) -> Path:
    """The output folder must be creatable and writable."""
    check_out_path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".blfquad-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        fail(f"--out {out}: not writable ({exc.strerror or exc.__class__.__name__})")
    return out


def remove_if_empty(folder: Path) -> None:
    """Remove a folder this command created, if nothing was written to it."""
    try:
        folder.rmdir()
    except OSError:
        pass


def metrics_table(title: str, results: dict) -> Table:
    tab = Table(title=title)
    tab.add_column("axis")
    for name in results:
        tab.add_column(f"{name} MVTE", justify="right")
        tab.add_column(f"{name} RMSVTE", justify="right")
    for axis in ("x", "y", "z", "phi", "theta", "psi"):
        row = [axis]
        for m in results.values():
            row += [f"{m[axis]['mvte']:.4f}", f"{m[axis]['rmsvte']:.4f}"]
        tab.add_row(*row)
    return tab


@app.command()
def run(
    scenario: Annotated[str, typer.Argument(help="preset name (blfquad list) or a TOML file")],
    controller: Annotated[str, typer.Option("--controller", "-c", help=f"controller: {CONTROLLER_CHOICES}")] = "ftaqc",
    out: Annotated[Path | None, typer.Option(help="output folder")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE override, TOML value")] = None,
    seed: Annotated[int | None, typer.Option(help="random seed (sensor noise etc.)")] = None,
    mat: Annotated[bool, typer.Option("--mat", help="also write trajectory.mat (MATLAB)")] = False,
    strict: Annotated[
        bool, typer.Option("--strict", help="exit 1 when the run's status is not ok (the files are still written)")
    ] = False,
    format_: Annotated[
        str, typer.Option("--format", help="trajectory file: parquet (zstd, units in the schema), csv or npz")
    ] = "parquet",
    log_every: Annotated[
        int, typer.Option("--log-every", help="write every N-th control sample of the trajectory (metrics: all)")
    ] = 1,
) -> None:
    """Fly one scenario; write DIR/result.json and DIR/trajectory.parquet (or --format); print a summary."""
    from blfquad.simulation.result import FORMATS
    from blfquad.simulation.runner import check_log_size, fly_resolved, resolve
    from blfquad.simulation.streaming import fly_streamed, streamable
    from blfquad.simulation.user_controllers import load_controller

    t_start = time.perf_counter()
    if seed is not None and seed < 0:
        fail(f"--seed: must be >= 0, got {seed}")
    if format_ not in FORMATS:
        fail(f"--format: one of {', '.join(FORMATS)}, got {format_!r}")
    if log_every < 1:
        fail(f"--log-every: must be >= 1 (every N-th control sample), got {log_every}")
    out_path = out or Path("blfquad-out") / "run"
    check_out_path(out_path)
    try:
        ctrl = load_controller(controller)  # a registered name, or FILE.py:Name / module:Name
        cfg, gains = resolve(scenario, ctrl if isinstance(ctrl, str) else None, set_ or [], seed)  # before any file
        check_flown_tables(set_keys(set_), ctrl if isinstance(ctrl, str) else None)
        check_log_size(cfg)
        streamed = streamable(cfg, ctrl, format_, mat)  # the log streams to the file: bounded memory
    except ConfigError as exc:
        fail(str(exc))
    created = not out_path.exists()
    out_dir = check_out_dir(out_path)
    try:
        with console.status(f"flying {scenario} with {controller} ..."):
            if streamed:
                res, stream = fly_streamed(cfg, ctrl, gains, out_dir, log_every)
            else:
                res, stream = fly_resolved(cfg, ctrl, gains), None
    except ConfigError as exc:  # refused in flight (a gain its packing refuses, a Python controller's wrong
        if created:  # return): nothing is written
            remove_if_empty(out_dir)
        fail(str(exc))
    try:  # a streamed trajectory is already every log_every-th sample
        paths = res.write(out_dir, mat=mat, format=format_, log_every=1 if stream else log_every, streamed=stream)
    finally:
        if stream is not None:
            stream.discard()
    console.print(
        metrics_table(f"{res.scenario} / {res.controller} (MVTE, RMSVTE as in Table 3)", {res.controller: res.metrics})
    )
    c = res.constraints
    status = res.status + (
        f" at t = {res.status_time_s:.3f} s ({res.status_detail})" if res.status_time_s is not None else ""
    )
    console.print(
        f"status: {status}; barrier violations: {c['violations']} (of them with the raw errors: "
        f"{c['violations_raw']}); transmissions: {res.transmissions}; flight {res.wall_time_s:.2f} s, "
        f"total {time.perf_counter() - t_start:.2f} s (writing files included)"
    )
    for p in paths:
        console.print(f"wrote {p}")
    if strict and res.status != "ok":
        err_console.print(f"blfquad: status {res.status}, not ok (--strict): exit 1", markup=False, highlight=False)
        raise typer.Exit(1)


@app.command(name="list")
def list_() -> None:
    """Presets, controllers, and the config keys with their defaults and units."""
    from blfquad.control.registry import SPECS as REGISTRY
    from blfquad.control.registry import gains_models
    from blfquad.scenarios.effect import when
    from blfquad.scenarios.loader import preset_names
    from blfquad.scenarios.schema import Config

    console.print("[bold]presets[/bold]: " + ", ".join(preset_names()))
    console.print("[bold]controllers[/bold]:")
    width = max(len(name) for name in REGISTRY)
    for name, spec in REGISTRY.items():
        console.print(f"  {name:{width}s} {spec.summary}", highlight=False)
    rows: list[tuple[str, str, str]] = []

    def walk(model, prefix: str) -> None:
        for key, fld in model.model_fields.items():
            sub = getattr(fld.annotation, "model_fields", None)
            default = fld.get_default(call_default_factory=True)
            if sub is not None and default is not None and hasattr(default, "model_dump"):
                walk(type(default), f"{prefix}{key}.")
                continue
            items = [a for a in getattr(fld.annotation, "__args__", ()) if hasattr(a, "model_fields")]
            cond = when(model, key, prefix.rstrip("."))
            text = "; ".join(t for t in (fld.description or "", f"({cond})" if cond else "") if t)
            rows.append((f"{prefix}{key}", "required" if fld.is_required() else str(default), text))
            if items:  # a list of tables (disturbance.terms): the keys of each
                walk(items[0], f"{prefix}{key}[].")

    walk(Config, "")
    for cname, model in gains_models().items():
        walk(model, f"controller.{cname}.")
    console.print(
        "[bold]config keys[/bold] with the schema defaults (Table 1's vehicle, Table 2's gains, Section 4's "
        "reference), which are no preset's values, not even paper's: a TOML file without inherit starts from them, "
        "and every preset overrides some. What the paper preset flies: blfquad show paper (any preset or file: "
        "blfquad show NAME)",
        highlight=False,
    )
    tab = Table(box=box.SIMPLE_HEAD, pad_edge=False)
    tab.add_column("key", no_wrap=True, min_width=max(len(r[0]) for r in rows))  # keys whole, never cut
    tab.add_column("default", overflow="fold")
    tab.add_column("unit / meaning", overflow="fold")
    for row in rows:
        tab.add_row(*(escape(cell) for cell in row))  # "[nominal]", "[m/s^2]" are text, not markup
    console.print(tab)


@app.command()
def show(
    scenario: Annotated[str, typer.Argument(help="preset name (blfquad list) or a TOML file")],
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE override, TOML value")] = None,
) -> None:
    """Print the fully resolved scenario as TOML (every key, every controller's gains): a loadable scenario file."""
    from blfquad.scenarios.show import scenario_toml

    try:
        text = scenario_toml(scenario, set_ or [])
    except ConfigError as exc:
        fail(str(exc))
    sys.stdout.write(text)
    sys.stdout.flush()


@app.command()
def reproduce(
    out: Annotated[Path, typer.Option(help="output folder")] = Path("blfquad-out") / "reproduce",
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE applied to every run (tests)")] = None,
) -> None:
    """The paper's experiment: Table 3 (table3.json, table3.md) and Figures 2, 5-12 (PNG)."""
    from blfquad.analysis.reproduce import console_tables
    from blfquad.analysis.reproduce import reproduce as run_reproduce

    out_dir = check_out_dir(out)
    try:
        with console.status("reproducing the paper's experiment ...") as status:
            doc = run_reproduce(out_dir, set_ or [], progress=lambda s: status.update(s))
    except ConfigError as exc:
        fail(str(exc))
    console.print("Table 3: the paper (hardware) beside this simulation", highlight=False)
    for tab in console_tables(doc):
        console.print(tab)
    console.print(
        "status: "
        + ", ".join(f"{n} {s}" for n, s in doc["status"].items())
        + "; barrier violations: "
        + ", ".join(f"{n} {v}" for n, v in doc["violations"].items())
    )
    link = doc.get("link", {})
    if link:
        console.print(
            "link (paper, fixed-length code on change, against 32-bit floats every sample): "
            + ", ".join(f"{n} {v['bits_per_s']:,.0f} bit/s" for n, v in link.items() if v.get("bits_per_s") is not None)
            + f" (floats: {next(iter(link.values()))['float_bits_per_s']:,.0f} bit/s)",
            markup=False,
            highlight=False,
        )
    thm = doc.get("theorem1")
    if thm:
        rs = thm["residual_set"]
        console.print(
            "Theorem 1 (paper / ftaqc, beta = Gamma = 0.5): the residual set allows |z1|/Phi1 up to "
            + ", ".join(f"{a} {rs[a]['z_over_phi_bound']:.3f}" for a in thm["c"])
            + "; flown: "
            + ", ".join(f"{a} {rs[a]['measured_max_z1_over_phi1']:.3f}" for a in thm["c"])
            + " (theorem1.json, docs/theorem1.md)",
            markup=False,
            highlight=False,
        )
    for scen, comp in doc["comparisons"].items():
        wins = ", ".join(f"{n} {w}/8" for n, w in comp["wins_vs_fls_pid"].items())
        bad = [f"{n} {s}" for n, s in comp["status"].items() if s != "ok"]
        console.print(f"{scen}: wins over fls-pid {wins}" + (f"; not ok: {', '.join(bad)}" if bad else ""))
    console.print(f"wrote {len(doc['files'])} files to {out_dir} in {doc['wall_time_s']:.1f} s")


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:
        err_console.print("blfquad: interrupted")
        sys.exit(130)


@app.command()
def batch(
    scenario: Annotated[str, typer.Argument(help="preset name (blfquad list) or a TOML file")],
    controller: Annotated[
        str, typer.Option("--controller", "-c", help=f"controller: {CONTROLLER_CHOICES}")
    ] = "ftaqc",
    runs: Annotated[int, typer.Option("--runs", "-n", help="runs (with grid keys: repetitions of the grid)")] = 100,
    vary: Annotated[
        list[str] | None,
        typer.Option(
            "--vary", help="KEY=SPEC: uniform:LOW:HIGH, normal:MEAN:STD, choice:A,B,C or a grid [A,B,C] (TOML values)"
        ),
    ] = None,
    seed: Annotated[int, typer.Option(help="batch seed: run i's seed and draws derive from (seed, i)")] = 0,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("blfquad-out") / "batch",
    workers: Annotated[int | None, typer.Option(help="compiled threads (default: all cores)")] = None,
    scheduler: Annotated[str | None, typer.Option(help="Dask scheduler address (tcp://host:8786)")] = None,
    resume: Annotated[bool, typer.Option("--resume", help="complete an interrupted batch in --out")] = False,
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE override of the scenario")] = None,
    keep_trajectories: Annotated[
        bool, typer.Option("--keep-trajectories", help="also write DIR/runs/<run>/ result.json + trajectory.parquet")
    ] = False,
    chunk_size: Annotated[int, typer.Option(help="runs per compiled call / Dask task")] = 256,
) -> None:
    """Monte Carlo / grid study: many flights with drawn keys; DIR/runs.csv, summary.json, distributions.png."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from blfquad.simulation.batch import BatchInterrupted, check_run_options, check_scheduler, make_spec, run_batch

    try:  # every option before the output folder is created
        spec = make_spec(scenario, controller, runs, vary or [], set_ or [], seed)
        check_run_options(workers, chunk_size)
        if scheduler is not None:
            check_scheduler(scheduler)
    except ConfigError as exc:
        fail(str(exc))
    check_out_path(out)
    created = not out.exists()
    out_dir = check_out_dir(out)
    columns = (TextColumn("flying"), BarColumn(), MofNCompleteColumn(), TextColumn("runs"), TimeRemainingColumn())
    try:
        with Progress(*columns, console=err_console, transient=True) as bar:
            task = bar.add_task("batch", total=None)
            summary = run_batch(
                spec,
                out_dir,
                workers=workers,
                scheduler=scheduler,
                resume=resume,
                keep_trajectories=keep_trajectories,
                chunk_size=chunk_size,
                progress=lambda done, total: bar.update(task, completed=done, total=total),
            )
    except ConfigError as exc:
        if created:
            remove_if_empty(out_dir)  # a refusal (say, an unreachable --scheduler) leaves no empty folder
        fail(str(exc))
    except BatchInterrupted as exc:
        s = exc.summary
        err_console.print(
            f"blfquad: {exc.reason}: {s['runs_done']} of {s['runs']} runs are in {out_dir / 'runs.csv'}; "
            "run the same command with --resume to complete them",
            markup=False,
            highlight=False,
        )
        raise typer.Exit(130 if "Ctrl-C" in exc.reason else 1) from None
    print_batch_summary(f"{spec.scenario} / {spec.controller}", summary, out_dir)


def print_batch_summary(title: str, summary: dict, out_dir: Path) -> None:
    """A finished batch on the console: the metrics' mean, p95 and worst, the success rate and speed, the files."""
    tab = Table(title=f"{title}: {summary['runs']} runs (mean, p95, worst)")
    tab.add_column("metric")
    for col in ("mean", "p95", "worst"):
        tab.add_column(col, justify="right")
    for name, st in summary["metrics"].items():
        if st["n"]:
            tab.add_row(name, *(f"{st[c]:.4g}" for c in ("mean", "p95", "worst")))
    console.print(tab)
    counts = ", ".join(f"{k} {v}" for k, v in summary["status_counts"].items() if v)
    rate = summary["drone_steps_per_s"]
    compiling = summary.get("compile_s") or 0.0
    console.print(
        f"success rate {summary['success_rate']:.3f} ({counts}); {summary['drone_steps']:,} drone-steps in "
        f"{summary['wall_time_s'] - compiling:.2f} s of flights"
        + (f" (+ {compiling:.2f} s compiling or loading the kernel)" if compiling else "")
        + (f" = {rate:,.0f} steps/s" if rate else "")
    )
    for f in summary["files"]:
        console.print(f"wrote {out_dir / f}")


@app.command()
def crosscheck(
    scenario: Annotated[str, typer.Argument(help="preset name (blfquad list) or a TOML file")],
    controller: Annotated[
        str, typer.Option("--controller", "-c", help=f"controller: {CONTROLLER_CHOICES}")
    ] = "ftaqc",
    out: Annotated[Path | None, typer.Option(help="output folder")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE override of both runs, TOML value")] = None,
    seed: Annotated[int | None, typer.Option(help="random seed")] = None,
) -> None:
    """Fly SCENARIO on the native plant and on RotorPy (needs the rotorpy extra); print the metrics side by side;
    write DIR/native/ and DIR/rotorpy/ (result.json, trajectory.parquet), DIR/crosscheck.json and DIR/crosscheck.png."""
    from blfquad.analysis.crosscheck import BACKENDS, check_inputs
    from blfquad.analysis.crosscheck import crosscheck as run_crosscheck

    if seed is not None and seed < 0:
        fail(f"--seed: must be >= 0, got {seed}")
    out_path = out or Path("blfquad-out") / "crosscheck"
    check_out_path(out_path)
    try:
        check_inputs(scenario, controller, set_ or [], seed)  # validate both runs before anything is created
    except ConfigError as exc:
        fail(str(exc))
    out_dir = check_out_dir(out_path)
    try:
        with console.status(f"flying {scenario} with {controller} ...") as status:
            doc, results = run_crosscheck(scenario, controller, set_ or [], seed, out_dir, progress=status.update)
    except ConfigError as exc:
        fail(str(exc))
    title = f"{doc['scenario']} / {controller}: native plant vs RotorPy {doc['rotorpy_vehicle']} (MVTE, RMSVTE)"
    console.print(metrics_table(title, {b: results[b].metrics for b in BACKENDS}))
    for b in BACKENDS:
        r = results[b]
        when = f" at t = {r.status_time_s:.3f} s ({r.status_detail})" if r.status_time_s is not None else ""
        console.print(
            f"{b}: {r.status}{when}; barrier violations: {r.constraints['violations']}; wall time {r.wall_time_s:.2f} s"
        )
    for note in doc["notes"]:
        console.print(f"note: {note}")
    for f in doc["files"]:
        console.print(f"wrote {f}")


@app.command()
def ablate(
    scenario: Annotated[
        str,
        typer.Argument(
            help="scenarios, comma-separated: paper, hardware-like, mismatch, gust, period-12s, 'standard' for all "
            "five, or any preset or TOML file"
        ),
    ],
    controller: Annotated[
        str, typer.Option("--controller", "-c", help="controllers, comma-separated (registered names), or all")
    ] = "ftaqc",
    out: Annotated[Path, typer.Option(help="output folder")] = Path("blfquad-out") / "ablate",
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE applied to every flight")] = None,
) -> None:
    """Switch each ingredient off (or swap it), one at a time, per controller and scenario: the quantizer under both
    placements for every controller, the barrier scheme's parts for ftaqc and ftaqc-lag (docs/ablation.md); write
    DIR/ablation.json, DIR/ablation.md and DIR/ablation.png."""
    from blfquad.analysis.ablate import ablate as run_ablate
    from blfquad.analysis.ablate import controller_list, scenario_cases
    from blfquad.scenarios.loader import build_config

    try:
        names = controller_list(controller)
        for preset, sets in scenario_cases([scenario]).values():
            build_config(preset, [*sets, *(set_ or [])])  # every scenario and override, before any file
    except ConfigError as exc:
        fail(str(exc))
    out_dir = check_out_dir(out)
    try:
        with console.status("ablating ...") as status:
            doc = run_ablate([scenario], names, out_dir, set_ or [], progress=status.update)
    except ConfigError as exc:
        fail(str(exc))
    not_ok = sum(f["status"] != "ok" for f in doc["flights"])
    console.print(
        f"{len(doc['flights'])} flights ({not_ok} not ok) in {doc['wall_time_s']:.1f} s", markup=False, highlight=False
    )
    for f in doc["files"]:
        console.print(f"wrote {f}", markup=False, highlight=False)


@app.command()
def theorem(
    scenario: Annotated[str, typer.Argument(help="preset name (blfquad list) or a TOML file")],
    controller: Annotated[
        str, typer.Option("--controller", "-c", help="controller: ftaqc (the one Theorem 1 is about)")
    ] = "ftaqc",
    out: Annotated[Path | None, typer.Option(help="output folder")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE override, TOML value")] = None,
    seed: Annotated[int | None, typer.Option(help="random seed")] = None,
    beta: Annotated[float, typer.Option(help="beta of eqs. 52-58, in (0, 1)")] = 0.5,
    gamma: Annotated[float, typer.Option("--gamma", help="Gamma of eq. 58, in (0, 1)")] = 0.5,
    w_star: Annotated[
        str, typer.Option("--w-star", help="proxy for the unknown W* of eq. 17: late-mean, zero or largest")
    ] = "late-mean",
) -> None:
    """Theorem 1 in numbers (eqs. 52-58): fly SCENARIO with ftaqc, compute V(t), c, Y, T_r and the residual set;
    write DIR/theorem1.json and DIR/theorem1.png (docs/theorem1.md)."""
    from blfquad.analysis import theorem as th
    from blfquad.simulation.runner import check_log_size, resolve

    if seed is not None and seed < 0:
        fail(f"--seed: must be >= 0, got {seed}")
    for name, v in (("--beta", beta), ("--gamma", gamma)):
        if not 0.0 < v < 1.0:
            fail(f"{name}: must be in (0, 1), got {v}")
    if w_star not in th.WSTAR_PROXIES:
        fail(f"--w-star: one of {', '.join(th.WSTAR_PROXIES)}, got {w_star!r}")
    out_path = out or Path("blfquad-out") / "theorem"
    check_out_path(out_path)
    try:
        th.check_controller(controller)
        cfg, gains = resolve(scenario, controller, set_ or [], seed)  # before any file
        check_flown_tables(set_keys(set_), controller)
        check_log_size(cfg)
    except ConfigError as exc:
        fail(str(exc))
    out_dir = check_out_dir(out_path)
    try:
        with console.status(f"flying {scenario} with {controller} (the Python loop, reading the weights) ..."):
            doc = th.theorem1(cfg, gains, out_dir, beta, gamma, w_star)
    except ConfigError as exc:
        fail(str(exc))
    console.print("\n".join(th.markdown_table(doc)), markup=False, highlight=False, soft_wrap=True)
    console.print(f"status of the flight: {doc['status']}", markup=False, highlight=False)
    if doc["barrier_left_at_s"] is not None:
        console.print(
            f"the flight left a barrier at t = {doc['barrier_left_at_s']:.3f} s: V (eq. 29) is analysed up to "
            f"{doc['analysed_until_s']:.3f} s",
            markup=False,
            highlight=False,
        )
    for f in doc["files"]:
        console.print(f"wrote {f}", markup=False, highlight=False)
