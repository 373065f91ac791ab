"""``blfquad crosscheck``: one scenario and controller flown on the native plant (eq. 1) and on RotorPy's
``Multirotor`` (plant/rotorpy_backend.py), with the metrics side by side and an overlay figure.

The native run is the scenario as it stands, except that for RotorPy's hummingbird and crazyflie the native
plant takes that vehicle's eq.-1 equivalent (``rotorpy_backend.native_equivalent_sets``; the QDrone set is
built from the native plant's own Table 1 values), and so does the controllers' nominal model where the scenario's
``[nominal]`` leaves a key out (on RotorPy it defaults to that vehicle's equivalent). ``--set`` overrides apply to
both runs and win over those; the keys that act on RotorPy only (``plant.rotorpy_vehicle``, ``[wind]``) stay at
their defaults on the native run.
Writes DIR/native/ and DIR/rotorpy/ (result.json, trajectory.parquet), DIR/crosscheck.json and DIR/crosscheck.png.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from blfquad.channels import AXES
from blfquad.scenarios.loader import ConfigError, build_config, check_flown_tables, set_keys
from blfquad.simulation.result import Result, atomic_write
from blfquad.simulation.runner import rotorpy_backend

BACKENDS = ("native", "rotorpy")
COLORS = {"native": "tab:blue", "rotorpy": "tab:orange"}


def _backend():
    """The RotorPy backend module, or ConfigError naming crosscheck and the install hint."""
    return rotorpy_backend("crosscheck")


def backend_sets(scenario: str, sets: list[str] | None = None, seed: int | None = None) -> dict[str, list[str]]:
    """The ``--set`` lists of the two runs (see the module docstring); raises ConfigError on bad input."""
    sets = list(sets or [])
    cfg = build_config(scenario, [*sets, 'plant.backend="rotorpy"'], seed)  # the RotorPy run's keys
    native = _backend().native_equivalent_sets(cfg.plant.rotorpy_vehicle)
    # on RotorPy the controllers' model defaults to the vehicle's equivalent: on the native plant too, where the
    # scenario's [nominal] leaves a key out
    given = cfg.nominal.model_fields_set
    native += [f"nominal.{s[len('plant.') :]}" for s in native if s.split("=", 1)[0][len("plant.") :] not in given]
    # what acts on RotorPy only (its vehicle's name, the wind) is left at its default on the native plant
    tables = {"plant": cfg.plant, "wind": cfg.wind}
    reset = [
        f"{name}.{key}={json.dumps(type(table).model_fields[key].default)}"
        for name, table in tables.items()
        for key in sorted(table.model_fields_set)
        if name == "wind" or key == "rotorpy_vehicle"
    ]
    return {
        "native": native + sets + ['plant.backend="native"', *reset],
        "rotorpy": sets + ['plant.backend="rotorpy"'],
    }


def check_inputs(scenario: str, controller: str, sets: list[str] | None = None, seed: int | None = None) -> None:
    """Validate both runs before anything is written (ConfigError names the key)."""
    from blfquad.simulation.runner import resolve
    from blfquad.simulation.user_controllers import load_controller

    if not isinstance(controller, str):
        raise ConfigError("--controller: a registered name, or FILE.py:Name / module:Name")
    flown = load_controller(controller)
    runs = backend_sets(scenario, sets, seed)
    for backend in BACKENDS:
        cfg, _ = resolve(scenario, flown if isinstance(flown, str) else None, runs[backend], seed)
    check_flown_tables(set_keys(sets), flown if isinstance(flown, str) else None)
    _backend().rotorpy_setup(cfg)  # the RotorPy vehicle and wind (ConfigError for what it cannot fly)


def run_summary(res: Result) -> dict[str, Any]:
    """What crosscheck.json keeps of one run."""
    return {
        "status": res.status,
        "status_time_s": res.status_time_s,
        "status_detail": res.status_detail,
        "metrics": res.metrics,
        "constraints": res.constraints,
        "quantizer_transmissions": res.transmissions,
        "rotor_saturated_samples": int(res.to_dict()["rotor_saturated_samples"]),
        "wall_time_s": res.wall_time_s,
    }


def notes(scenario: str, sets: list[str] | None, seed: int | None) -> list[str]:
    """Plain-language caveats for this comparison."""
    cfg = build_config(scenario, list(sets or []) + ['plant.backend="rotorpy"'], seed)
    out = []
    if cfg.plant.rotorpy_vehicle != "qdrone":
        out.append(f"native plant: the eq.-1 equivalent of RotorPy's {cfg.plant.rotorpy_vehicle} (docs/rotorpy.md)")
    if cfg.wind.kind != "none":
        out.append(f"wind ({cfg.wind.kind}) acts on the RotorPy plant only: the native plant has no wind model")
    kinds = [t.kind for t in cfg.disturbance.term_list()]
    if kinds:
        out.append(f"disturbance ({' + '.join(kinds)}) is added to both plants as eq. 1 adds it")
    return out


def crosscheck(
    scenario: str,
    controller: str = "ftaqc",
    sets: list[str] | None = None,
    seed: int | None = None,
    out_dir: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[dict[str, Any], dict[str, Result]]:
    """Fly both backends; with ``out_dir``, write both runs, crosscheck.json and crosscheck.png there.
    Returns (the crosscheck.json document, the two Results)."""
    from blfquad.simulation.runner import simulate
    from blfquad.simulation.user_controllers import load_controller

    check_inputs(scenario, controller, sets, seed)
    flown = load_controller(controller)  # a registered name, or the Python controller it points to
    runs = backend_sets(scenario, sets, seed)
    results: dict[str, Result] = {}
    for backend in BACKENDS:
        if progress:
            progress(f"flying {scenario} with {controller} on the {backend} plant ...")
        results[backend] = simulate(scenario, flown, sets=runs[backend], seed=seed)
    rp = results["rotorpy"].extra.get("rotorpy", {})
    doc: dict[str, Any] = {
        "scenario": results["native"].scenario,
        "controller": controller,
        "rotorpy_vehicle": rp.get("vehicle"),
        "rotorpy_version": rp.get("version"),
        "sets": {b: runs[b] for b in BACKENDS},
        "runs": {b: run_summary(results[b]) for b in BACKENDS},
        "rmsvte_ratio_rotorpy_over_native": {
            a: _ratio(results["rotorpy"].metrics[a]["rmsvte"], results["native"].metrics[a]["rmsvte"]) for a in AXES
        },
        "notes": notes(scenario, sets, seed),
        "files": [],
    }
    if out_dir is not None:
        out = Path(out_dir)
        files: list[Path] = []
        for backend in BACKENDS:
            files += results[backend].write(out / backend)
        files.append(out / "crosscheck.png")
        overlay_figure(results, files[-1], title=f"{doc['scenario']} / {controller}: native vs RotorPy")
        files.append(out / "crosscheck.json")
        doc["files"] = [str(p) for p in files]
        atomic_write(files[-1], (json.dumps(doc, indent=2) + "\n").encode())
    return doc, results


def _ratio(a: float, b: float) -> float | None:
    return a / b if b > 0.0 else None


def overlay_figure(results: dict[str, Result], path: str | Path | None = None, title: str = ""):
    """The two runs overlaid: the horizontal path and z against the reference, and the tracking errors
    e_x, e_y, e_z, e_psi (Table 3's quantities) over time. Returns the Figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 2, figsize=(11, 10))
    first = next(iter(results.values()))
    ax[0, 0].plot(first.column("x_ref"), first.column("y_ref"), "k--", lw=1, label="reference")
    ax[0, 1].plot(first.column("t"), first.column("z_ref"), "k--", lw=1, label="reference")
    for name, res in results.items():
        c = COLORS.get(name, "tab:purple")
        t = res.column("t")
        label = f"{name} ({res.status})"
        ax[0, 0].plot(res.column("x"), res.column("y"), color=c, lw=1.2, label=label)
        ax[0, 1].plot(t, res.column("z"), color=c, lw=1.2, label=label)
        for (i, j), axis in zip(((1, 0), (1, 1), (2, 0), (2, 1)), ("x", "y", "z", "psi"), strict=True):
            ax[i, j].plot(t, res.column(axis) - res.column(f"{axis}_ref"), color=c, lw=1.0, label=label)
    ax[0, 0].set_xlabel("x [m]")
    ax[0, 0].set_ylabel("y [m]")
    ax[0, 0].set_aspect("equal", adjustable="datalim")
    ax[0, 0].set_title("path (x, y)")
    ax[0, 1].set_ylabel("z [m]")
    ax[0, 1].set_title("altitude")
    panels = ((1, 0), (1, 1), (2, 0), (2, 1))
    for (i, j), axis, unit in zip(panels, ("x", "y", "z", "psi"), ("m", "m", "m", "rad"), strict=True):
        ax[i, j].set_ylabel(f"e_{axis} [{unit}]")
        ax[i, j].set_title(f"tracking error e_{axis}")
    for a in ax.flat:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    for a in ax[1:, :].flat:
        a.set_xlabel("time [s]")
    ax[0, 1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
