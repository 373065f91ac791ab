"""``blfquad batch``: specs, determinism whatever the worker count, resume after an interruption, the Dask path,
and the summary statistics against numpy on runs.csv."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

import blfquad
from blfquad.cli import app
from blfquad.scenarios.loader import ConfigError
from blfquad.simulation import batch as bt

SCEN = "paper"
SETS = ["duration_s=0.4", "initial.position=[0.0, 1.5, 2.0]"]
VARY = ["plant.mass=uniform:1.0:1.4", "disturbance.scale=normal:1.0:0.1", "initial.position[2]=uniform:1.8:2.2"]
TIMING = ("wall_time_s", "compile_s", "drone_steps_per_s", "wall_drone_steps_per_s", "execution")


def spec(runs: int = 24, vary: list[str] | None = None, controller: str = "pid", **kw) -> bt.BatchSpec:
    return bt.make_spec(SCEN, controller, runs, VARY if vary is None else vary, kw.pop("sets", SETS), **kw)


def rows(out: Path) -> list[dict]:
    with (out / "runs.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


def untimed(doc: dict) -> dict:
    return {k: v for k, v in doc.items() if k not in TIMING}


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> tuple[Path, dict]:
    """One uninterrupted batch on every core: the files the other tests must reproduce."""
    out = tmp_path_factory.mktemp("ref")
    summary = bt.run_batch(spec(seed=5), out, chunk_size=7)
    return out, summary


# ---- specs ---------------------------------------------------------------------------------------------------
def test_specs_parse_each_kind() -> None:
    assert bt.parse_vary("plant.mass=uniform:1.0:1.4") == bt.VarySpec(
        "plant.mass", "uniform", (1.0, 1.4), "plant.mass=uniform:1.0:1.4"
    )
    assert bt.parse_vary("disturbance.scale=normal:1:0.1").params == (1.0, 0.1)
    assert bt.parse_vary("reference.kind=choice:circle,hover").params == ("circle", "hover")
    assert bt.parse_vary('reference.kind=choice:"circle","hover"').params == ("circle", "hover")
    assert bt.parse_vary("controller.kp=choice:[1,2,3,4,5,6],[2,2,2,2,2,2]").params[1] == [2] * 6
    g = bt.parse_vary("quantizer.rho=[0.8, 0.85, 0.9]")
    assert (g.kind, g.params, g.random) == ("grid", (0.8, 0.85, 0.9), False)


@pytest.mark.parametrize(
    ("item", "needle"),
    [
        ("plant.mas=uniform:1:2", "plant.mas: unknown key; did you mean plant.mass?"),
        ("plant.mass=uniform:1", "plant.mass: expected uniform:LOW:HIGH"),
        ("plant.mass=uniform:2:1", "plant.mass: uniform needs LOW < HIGH"),
        ("plant.mass=normal:1.2:-1", "plant.mass: normal needs STD > 0"),
        ("plant.mass=gauss:1:2", "plant.mass: unknown spec"),
        ("plant.mass=uniform:a:2", "plant.mass: LOW must be a finite number"),
        ("plant.mass", "expected KEY=SPEC"),
        ("quantizer.rho=uniform:0.5:1.5", "outside the allowed range of quantizer.rho (0 < quantizer.rho < 1)"),
        ("plant.mass=normal:0.2:0.1", "outside the allowed range of plant.mass (0 < plant.mass)"),
        ("reference.kind=choice:circle,square", "reference.kind"),
        ("initial.position[3]=uniform:0:1", "index 3 out of range"),
        ("plant.mass[0]=uniform:1:2", "plant.mass is not a list"),
        ("controller.ftaqc.k1=[1,2]", "has no effect: pid flies, not ftaqc"),
        ("seed=[1,2]", "seed: cannot be varied"),
        ("plant.rotor_fault_index=uniform:0:3", "plant.rotor_fault_index"),
    ],
)
def test_bad_specs_name_the_key(item: str, needle: str) -> None:
    with pytest.raises(ConfigError) as exc:
        spec(vary=[item])
    assert needle in str(exc.value)


def test_ftaqc_starts_inside_its_initial_barriers() -> None:
    """A draw outside ftaqc's initial barriers is an invalid row naming the varied key (it used to refuse the
    batch up front: ftaqc and the baselines could not fly the same draws)."""
    builder = bt.RunBuilder.from_spec(spec(4, ["initial.velocity[0]=[0.0, 3.0]"], controller="ftaqc"))
    ok, bad = (builder.config_for(builder.draw(i)[1], builder.draw(i)[0]) for i in (0, 1))
    assert not isinstance(ok, str) and isinstance(bad, str)
    assert bad.startswith("at initial.velocity[0]=3.0: ftaqc cannot start there: initial.velocity: the initial x")
    builder = bt.RunBuilder.from_spec(spec(4, ["initial.velocity[0]=uniform:-0.5:0.5", "initial.velocity[1]=[0, 3]"]))
    assert builder._check_barrier is False  # pid has no barrier to start inside
    s = spec(4, ["boundary.scale[0]=uniform:1:2", "initial.velocity[0]=uniform:-0.3:0.3"], controller="ftaqc")
    assert bt.RunBuilder.from_spec(s)._check_barrier is True


def test_bad_specs_exit_2_with_one_line(tmp_path: Path) -> None:
    runner = CliRunner()
    for item, key in (
        ("quantizer.rho=uniform:0.5:1.5", "quantizer.rho"),
        ("plant.nope=uniform:1:2", "plant.nope"),
        ("plant.mass=uniform:1", "plant.mass"),
    ):
        res = runner.invoke(app, ["batch", SCEN, "-c", "pid", "--runs", "3", "--vary", item, "--out", str(tmp_path)])
        assert res.exit_code == 2, res.output
        assert key in res.output and "Traceback" not in res.output
        assert len(res.output.strip().splitlines()) == 1
    res = runner.invoke(app, ["batch", SCEN, "--workers", "99", "--runs", "1", "--set", "duration_s=0.01"])
    assert res.exit_code == 2 and "--workers" in res.output


def test_runs_that_break_a_coupled_rule_are_invalid_not_flown(tmp_path: Path) -> None:
    """boundary.mu0 > boundary.mue couples two keys: each spec alone is fine, some pairs are not."""
    s = bt.run_batch(spec(20, ["boundary.mu0=uniform:0.72:0.9", "boundary.mue=uniform:0.6:0.8"]), tmp_path)
    got = rows(tmp_path)
    bad = [r for r in got if float(r["boundary.mu0"]) <= float(r["boundary.mue"])]
    assert bad and all(r["status"] == "invalid" and "mu0 > mue" in r["status_detail"] for r in bad)
    assert all(r["samples"] == "0" and r["x_mvte"] == "" for r in bad)
    assert s["status_counts"]["invalid"] == len(bad) and s["metrics"]["x_mvte"]["n"] == 20 - len(bad)


# ---- determinism ----------------------------------------------------------------------------------------------
def test_deterministic_whatever_the_workers_and_chunks(reference, tmp_path: Path) -> None:
    ref_out, ref_summary = reference
    for workers, chunk in ((1, 24), (2, 5)):
        out = tmp_path / f"w{workers}"
        s = bt.run_batch(spec(seed=5), out, workers=workers, chunk_size=chunk, figure=False)
        assert (out / "runs.csv").read_bytes() == (ref_out / "runs.csv").read_bytes()
        assert untimed(s)["metrics"] == ref_summary["metrics"]
    other = bt.run_batch(spec(seed=6), tmp_path / "s6", figure=False)
    assert other["metrics"] != ref_summary["metrics"]


def test_run_i_does_not_depend_on_the_number_of_runs(reference, tmp_path: Path) -> None:
    bt.run_batch(spec(9, seed=5), tmp_path, figure=False)
    assert rows(tmp_path) == rows(reference[0])[:9]
    got = rows(reference[0])
    assert len({r["seed"] for r in got}) == len(got)
    assert all(1.0 <= float(r["plant.mass"]) < 1.4 for r in got)


def test_a_row_is_the_flight_of_blfquad_run(reference) -> None:
    r = rows(reference[0])[3]
    sets = [*SETS, f"plant.mass={r['plant.mass']}", f"disturbance.scale={r['disturbance.scale']}"]
    sets.append(f"initial.position=[0.0, 1.5, {r['initial.position[2]']}]")
    res = blfquad.simulate(SCEN, "pid", sets=sets, seed=int(r["seed"]), log=False)
    assert r["status"] == res.status and int(r["samples"]) == res.samples
    for axis in ("x", "psi"):
        assert float(r[f"{axis}_mvte"]) == res.metrics[axis]["mvte"]
        assert float(r[f"{axis}_rmsvte"]) == res.metrics[axis]["rmsvte"]
    assert int(r["transmissions"]) == res.transmissions
    assert float(r["min_margin"]) == res.constraints["min_margin"]


def test_grid_is_a_cartesian_product_repeated(tmp_path: Path) -> None:
    vary = ["quantizer.rho=[0.8, 0.9]", 'reference.kind=["paper-helix", "hover"]', "plant.mass=uniform:1.1:1.3"]
    s = bt.run_batch(spec(2, vary), tmp_path, figure=False)
    got = rows(tmp_path)
    assert s["runs"] == len(got) == 8 and s["grid_size"] == 4
    pairs = [(r["quantizer.rho"], r["reference.kind"]) for r in got]
    assert pairs[:4] == [("0.8", "paper-helix"), ("0.8", "hover"), ("0.9", "paper-helix"), ("0.9", "hover")]
    assert pairs[4:] == pairs[:4]
    assert len({r["plant.mass"] for r in got}) == 8


def test_durations_may_differ_within_a_chunk(tmp_path: Path) -> None:
    bt.run_batch(spec(6, ["duration_s=[0.2, 0.3]"]), tmp_path, figure=False)
    assert [r["samples"] for r in rows(tmp_path)] == ["200", "300"] * 6


# ---- summary --------------------------------------------------------------------------------------------------
def test_summary_statistics_are_numpys_on_runs_csv(reference) -> None:
    out, summary = reference
    got = rows(out)
    doc = json.loads((out / "summary.json").read_text())
    assert doc == json.loads(json.dumps(summary))
    assert doc["status"] == "complete" and doc["runs"] == doc["runs_done"] == 24
    ok = sum(r["status"] == "ok" for r in got)
    assert doc["success_rate"] == ok / 24
    steps = sum(int(r["samples"]) for r in got)
    assert doc["drone_steps"] == steps
    assert doc["drone_steps_per_s"] == pytest.approx(steps / (doc["wall_time_s"] - doc["compile_s"]))
    assert doc["wall_drone_steps_per_s"] == pytest.approx(steps / doc["wall_time_s"])
    assert doc["compile_s"] == doc["execution"]["compile_s"] and 0.0 <= doc["compile_s"] < doc["wall_time_s"]
    for name in bt.METRICS:
        v = np.array([float(r[name]) for r in got if r[name] != ""])
        st = doc["metrics"][name]
        assert st["n"] == v.size
        if v.size == 0:  # the actuation figures of flights shorter than their 2-s start (actuation.START_S)
            assert name.startswith("act_") and st["mean"] is None
            continue
        assert st["mean"] == float(np.mean(v)) and st["std"] == float(np.std(v))
        assert st["median"] == float(np.median(v)) and st["p95"] == float(np.percentile(v, 95))
        assert st["worst"] == float(np.min(v) if name in bt.LOWER_IS_WORSE else np.max(v))
    assert (out / "distributions.png").stat().st_size > 10_000


# ---- interruption and resume ---------------------------------------------------------------------------------------
def interrupt_after_first_chunk(done: int) -> None:
    raise KeyboardInterrupt


def test_resume_after_an_interruption_gives_the_same_files(reference, tmp_path: Path) -> None:
    ref_out, ref_summary = reference
    with pytest.raises(bt.BatchInterrupted) as exc:
        bt.run_batch(spec(seed=5), tmp_path, chunk_size=7, on_chunk=interrupt_after_first_chunk, figure=False)
    partial = json.loads((tmp_path / "summary.json").read_text())
    assert partial["status"] == "interrupted" and partial["runs_done"] == 7 == len(rows(tmp_path))
    assert exc.value.summary["runs_done"] == 7
    assert rows(tmp_path) == rows(ref_out)[:7]
    with pytest.raises(ConfigError, match="unfinished batch"):  # no silent restart over unfinished work
        bt.run_batch(spec(seed=5), tmp_path)
    with pytest.raises(ConfigError, match="seed: stored 5, now 6"):
        bt.run_batch(spec(seed=6), tmp_path, resume=True)
    with pytest.raises(ConfigError, match="vary"):
        bt.run_batch(spec(seed=5, vary=VARY[:2]), tmp_path, resume=True)
    with (tmp_path / "runs.csv").open("a") as fh:  # a row cut short by a kill in mid-write
        fh.write("7,123,1.2")
    final = bt.run_batch(spec(seed=5), tmp_path, resume=True, chunk_size=4)
    assert (tmp_path / "runs.csv").read_bytes() == (ref_out / "runs.csv").read_bytes()
    assert untimed(final) == untimed(ref_summary) | {"files": ["runs.csv", "summary.json", "distributions.png"]}
    assert final["wall_time_s"] >= partial["wall_time_s"]


def test_cli_batch_and_resume(tmp_path: Path) -> None:
    runner = CliRunner()
    args = ["batch", SCEN, "-c", "pid", "--runs", "6", "--set", "duration_s=0.2", "--seed", "1"]
    args += ["--vary", "plant.mass=uniform:1.1:1.3", "--out", str(tmp_path), "--workers", "1"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "success rate" in res.output and (tmp_path / "distributions.png").exists()
    first = (tmp_path / "runs.csv").read_bytes()
    res = runner.invoke(app, [*args, "--resume"])  # complete already: nothing to fly, same files
    assert res.exit_code == 0 and (tmp_path / "runs.csv").read_bytes() == first
    res = runner.invoke(app, [*args[:-4], "--seed", "2", "--out", str(tmp_path), "--resume"])
    assert res.exit_code == 2 and "--resume" in res.output and "seed" in res.output


def test_keep_trajectories(tmp_path: Path) -> None:
    bt.run_batch(spec(3), tmp_path, keep_trajectories=True, figure=False)
    got = rows(tmp_path)
    for r in got:
        run_dir = tmp_path / "runs" / r["run"].zfill(6)
        doc = json.loads((run_dir / "result.json").read_text())
        assert doc["metrics"]["z"]["mvte"] == float(r["z_mvte"]) and doc["seed"] == int(r["seed"])
        assert pq.read_metadata(run_dir / "trajectory.parquet").num_rows == int(r["samples"])
        assert doc["trajectory"]["format"] == "parquet"


# ---- Dask ---------------------------------------------------------------------------------------------------------
def test_dask_path_gives_the_same_runs_csv(reference, tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cl,
        distributed.Client(cl) as client,
    ):
        s = bt.run_batch(spec(seed=5), tmp_path, scheduler=client, chunk_size=5, figure=False)
    assert (tmp_path / "runs.csv").read_bytes() == (reference[0] / "runs.csv").read_bytes()
    assert s["metrics"] == reference[1]["metrics"]


def test_a_lost_dask_task_loses_only_its_runs(reference, tmp_path: Path, monkeypatch) -> None:
    """A task that dies (as with a killed worker, once Dask's retries are spent): the other chunks are kept,
    the batch ends ``interrupted``, and --resume (here on the local path) flies only the lost runs."""
    distributed = pytest.importorskip("distributed")
    real = bt.run_chunk

    def flaky(spec, indices, workers=None, trajectories_dir=None):
        if 5 in indices:
            raise RuntimeError("worker killed")
        return real(spec, indices, workers, trajectories_dir)

    monkeypatch.setattr(bt, "run_chunk", flaky)
    with (
        distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cl,
        distributed.Client(cl) as client,
        pytest.raises(bt.BatchInterrupted, match="1 chunk"),
    ):
        bt.run_batch(spec(seed=5), tmp_path, scheduler=client, chunk_size=5, figure=False)
    assert sorted(int(r["run"]) for r in rows(tmp_path)) == [*range(5), *range(10, 24)]
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "interrupted"
    monkeypatch.setattr(bt, "run_chunk", real)
    bt.run_batch(spec(seed=5), tmp_path, resume=True)
    assert (tmp_path / "runs.csv").read_bytes() == (reference[0] / "runs.csv").read_bytes()


def test_nominal_keys_vary_the_controllers_model(tmp_path: Path) -> None:
    s = spec(2, ["nominal.mass=[1.0, 1.4]"])
    builder = bt.RunBuilder.from_spec(s)
    for i, mass in ((0, 1.0), (1, 1.4)):
        seed, values = builder.draw(i)
        cfg, _ = builder.config_for(values, seed)
        want = blfquad.build_config(SCEN, [*SETS, f"nominal.mass={mass}"], seed)
        assert cfg == want and cfg.nominal.mass == mass and cfg.plant.mass == 1.2


@pytest.mark.parametrize(
    ("sets", "vary"),
    [
        (["nominal.jxx=0.012"], ["plant.mass=[1.1, 1.3]"]),  # a partial [nominal] follows the true vehicle
        # no initial position in the scenario: each run starts on its own reference
        ([], ["controller.kp[2]=[5.0, 7.0]", "duration_s=[0.2, 0.3]", "reference.kind=choice:circle,hover"]),
        ([], ["boundary.scale[0]=uniform:1.0:2.0", "limits.box_m=normal:40:2", "quantizer.enabled=[true, false]"]),
    ],
)
def test_each_run_is_validated_as_blfquad_run_would(sets: list[str], vary: list[str]) -> None:
    s = spec(3, vary, sets=[SETS[0], *sets])
    builder = bt.RunBuilder.from_spec(s)
    for i in range(builder.total):
        seed, values = builder.draw(i)
        cfg, gains = builder.config_for(values, seed)
        over = []
        for v, value in zip(builder.targets, values, strict=True):
            whole = getattr(cfg, v.section) if v.section else (gains if v.where == "gains" else cfg)
            name = v.key.split("[")[0]
            full = getattr(whole, v.field)
            over.append(f"{name}={bt._fmt_value(full) if v.index is not None else bt._fmt_value(value)}")
        want = blfquad.build_config(SCEN, [SETS[0], *sets, *over], seed)
        assert cfg.model_copy(update={"controller": want.controller}) == want  # gains travel apart from the dict
        assert gains == blfquad.scenarios.loader.controller_gains(want.controller, "pid")
