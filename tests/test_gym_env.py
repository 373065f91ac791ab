"""The gymnasium environment ``blfquad/Quadrotor-v0`` (blfquad/envs/quadrotor.py, docs/gym.md).

Claims: it passes gymnasium's env checker in both action modes; the built-in ``pid`` flown through it by a
policy that calls ``engine.controller_step`` on the observation gives ``blfquad.simulate``'s trajectory bit for
bit (``action="u"`` and ``"rotor"``); a constant action scores the same blfquad summary as the same Python
controller flown by ``blfquad.simulate`` (the divergence test and its sample, the metrics); ``info`` carries the
baselines' barrier monitor as safe-control-gym's constraint keys; truncation at the duration; the sensor seed;
``import blfquad`` does not need gymnasium.
"""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import blfquad  # noqa: E402
import blfquad.envs  # noqa: E402, F401  (registers the id)
from blfquad.control import common as cm  # noqa: E402
from blfquad.envs.quadrotor import QuadrotorEnv, u_box  # noqa: E402
from blfquad.simulation import engine as en  # noqa: E402
from blfquad.simulation.build import pack  # noqa: E402
from blfquad.simulation.runner import resolve  # noqa: E402

ENV_ID = "blfquad/Quadrotor-v0"


def fly_pid(env, sets: list[str], action: str) -> tuple[np.ndarray, dict]:
    """The built-in pid as a policy: its compiled step on the observation, at the observation's time."""
    cfg, gains = resolve("paper", "pid", sets)
    p = pack(cfg, "pid", gains)
    out = np.zeros(cm.OUT_SIZE)
    obs, info = env.reset()
    states = [info["state"]]
    done = False
    while not done:
        en.controller_step(p.cid, info["t"], obs[:12], obs[12:], p.cp, p.cs, out)
        a = out[cm.OUT_U : cm.OUT_U + 4] if action == "u" else out[cm.OUT_F : cm.OUT_F + 4]
        obs, _, terminated, truncated, info = env.step(a.copy())
        states.append(info["state"])
        done = terminated or truncated
    return np.array(states), info


@pytest.mark.parametrize("action", ["u", "rotor"])
def test_pid_through_the_env_is_blfquad_simulate_bit_for_bit(action):
    # a U action is quantized by the env as a Python controller's U_1..U_4 are; pid quantizes its own channel
    # inputs, so through U actions it flies with the scenario's quantizer off (rotor actions are not quantized)
    sets = ["duration_s=1.5"] + (["quantizer.enabled=false"] if action == "u" else [])
    env = gymnasium.make(ENV_ID, scenario="paper", sets=sets, action=action, initial_spread=0.0)  # the fixed start
    states, info = fly_pid(env, sets, action)
    res = blfquad.simulate("paper", "pid", sets=sets)
    logged = res.log[:, en.L_X : en.L_X + 12]  # the state at t_0 .. t_{n-1}; the env also returns t_n
    assert states.shape == (res.samples + 1, 12) and info["status"] == res.status == "ok"
    assert np.array_equal(states[:-1], logged)


def test_mocap_sensing_too_is_bit_for_bit_and_the_seed_is_the_scenarios():
    sets = ["duration_s=0.5"]
    env = gymnasium.make(ENV_ID, scenario="mocap", sets=sets, action="rotor", initial_spread=0.0)
    cfg, gains = resolve("mocap", "pid", sets)

    def run(seed=None):
        p = pack(cfg, "pid", gains)
        out = np.zeros(cm.OUT_SIZE)
        obs, info = env.reset(seed=seed)
        rows, states = [obs], [info["state"]]
        done = False
        while not done:
            en.controller_step(p.cid, info["t"], obs[:12], obs[12:], p.cp, p.cs, out)
            obs, _, te, tr, info = env.step(out[cm.OUT_F : cm.OUT_F + 4].copy())
            rows.append(obs)
            states.append(info["state"])
            done = te or tr
        return np.array(rows), np.array(states)

    first, states = run()
    res = blfquad.simulate("mocap", "pid", sets=sets)
    assert np.array_equal(states[:-1], res.log[:, en.L_X : en.L_X + 12])
    assert not np.array_equal(first[1:, :3], states[1:, :3])  # the observation is the noisy measurement
    seed = env.unwrapped.cfg.seed
    assert np.array_equal(run(seed=seed)[0], first)  # the scenario's seed: the same noise
    assert not np.array_equal(run(seed=seed + 1)[0][1:, :3], first[1:, :3])  # another seed: other noise


class Constant:
    """A Python controller that returns one (U_1..U_4)."""

    def __init__(self, u):
        self.u = np.asarray(u, dtype=float)

    def reset(self):
        pass

    def update(self, t, state, reference):
        return self.u


@pytest.mark.parametrize("u", [[9.81, 0.0, 0.0, 0.0], [9.81, 400.0, 0.0, 0.0]])
def test_a_constant_action_scores_the_summary_of_simulate_with_that_python_controller(u):
    """The monitor, the clip, the metrics and the divergence test are blfquad's: the summary vector (status,
    the sample it diverged at, violations, margins, max and sum-square errors) is the same to the bit. A roll
    acceleration of 400 rad/s^2 tilts past 90 degrees in about 0.09 s: terminated, not truncated."""
    sets = ["duration_s=0.5"]
    env = QuadrotorEnv("paper", sets=sets, action="u", initial_spread=0.0)
    env.reset()
    n, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        _, reward, terminated, truncated, info = env.step(np.array(u))
        n += 1
    res = blfquad.simulate("paper", Constant(u), sets=sets)
    assert [v.hex() for v in env.summary] == [v.hex() for v in res.summary]
    assert info["status"] == res.status
    if u[1] == 0.0:
        assert truncated and not terminated and n == res.samples == 500
    else:
        assert terminated and not truncated and info["status"] == "diverged" and info["status_why"] == "tilt"
        assert n == int(res.summary[en.R_STATUS_K]) < 120
        with pytest.raises(RuntimeError, match="reset"):
            env.step(np.array(u))


def test_info_carries_the_barrier_monitor_as_safe_control_gym_constraint_keys():
    env = QuadrotorEnv("paper", sets=["duration_s=0.1", "quantizer.enabled=false"])  # hover forces exactly
    x0 = np.zeros(12)
    x0[:3] = (0.0, 1.5 + 2.0, 2.0)  # 2 m off the helix start in y: outside Phi_{2,1}(0) = 1.5 m
    _, info = env.reset(options={"initial_state": x0})
    assert info["constraint_values"].shape == (6,) and info["constraint_values"][1] == pytest.approx(0.5)
    _, _, _, _, info = env.step(np.array([9.81, 0.0, 0.0, 0.0]))
    assert info["constraint_violation"] == 1 and info["constraint_values"][1] == pytest.approx(0.5)
    np.testing.assert_allclose(info["phi"], 1.5)
    np.testing.assert_allclose(info["margin"], (info["phi"] - np.abs(info["z"])) / info["phi"])
    np.testing.assert_allclose(info["z"][:3], [0.0, 2.0, 0.0])
    _, info = env.reset()
    _, _, _, _, info = env.step(np.array([9.81, 0.0, 0.0, 0.0]))
    assert info["constraint_violation"] == 0 and np.all(info["constraint_values"] < 0.0)
    assert not info["saturated"] and info["rotor_forces"] == pytest.approx([1.2 * 9.81 / 4] * 4)


def test_the_action_box_is_what_the_rotor_limits_reach_and_a_custom_reward_is_used():
    env = QuadrotorEnv("paper", sets=["duration_s=0.01"], action="u", reward=lambda obs, a, info: 7.0)
    low, high = env.action_space.low, env.action_space.high
    np.testing.assert_allclose(high, [4 * 6.0 / 1.2, 2 * 0.2 * 6.0 / 0.01, 2 * 0.2 * 6.0 / 0.01,
                                      2 * (1.14e-7 / 2.98e-6) * 6.0 / 0.015])  # fmt: skip
    np.testing.assert_allclose(low, [0.0, *(-high[1:])])
    np.testing.assert_allclose(u_box(env._nominal)[1], high)
    env.reset()
    assert env.step(high)[1] == 7.0
    rotor = QuadrotorEnv("paper", sets=["duration_s=0.01"], action="rotor")
    assert rotor.action_space.low.tolist() == [0.0] * 4 and rotor.action_space.high.tolist() == [6.0] * 4


@pytest.mark.parametrize("action", ["u", "rotor"])
def test_gymnasium_env_checker_passes(action):
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(ENV_ID, scenario="paper", sets=["duration_s=0.05"], action=action)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # its advice: a normalized action box, a bounded observation
        check_env(env.unwrapped)


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="action"):
        QuadrotorEnv(action="speeds")
    env = QuadrotorEnv(sets=["duration_s=0.01"])
    with pytest.raises(ValueError, match="initial_state"):
        env.reset(options={"initial_state": [0.0, 1.0]})
    env.reset()
    with pytest.raises(ValueError, match="4 values"):
        env.step(np.zeros(3))


def test_importing_blfquad_does_not_need_gymnasium():
    code = (
        "import sys; sys.modules['gymnasium'] = None; import blfquad; "
        "from blfquad.simulation import runner, batch; "
        "r = blfquad.simulate('paper', 'pid', sets=['duration_s=0.01']); print(r.status)\n"
        "try:\n    import blfquad.envs\nexcept ImportError as e:\n    print('hint', 'blfquad[gym]' in str(e))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["ok", "hint", "True"], proc.stdout


# ---- issue 24: the options (terminate_on_violation, initial_spread, rgb_array), the spec, the vector env -------
OPTIONS = [
    {},
    {"terminate_on_violation": True},
    {"initial_spread": 0.0},
    {"initial_spread": 1.0},
    {"render_mode": "rgb_array"},
]


@pytest.mark.parametrize("options", OPTIONS, ids=lambda o: ",".join(f"{k}={v}" for k, v in o.items()) or "defaults")
def test_gymnasium_env_checker_passes_under_each_option(options):
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(ENV_ID, scenario="paper", sets=["duration_s=0.05"], **options)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        check_env(env.unwrapped)


def test_the_registered_spec_has_a_step_limit():
    spec = gymnasium.spec(ENV_ID)
    assert spec.max_episode_steps == 60_000  # the paper preset's episode: 60 s at 1 kHz
    env = gymnasium.make(ENV_ID, sets=["duration_s=0.01"], max_episode_steps=3)
    env.reset(seed=0)
    done = [env.step(np.array([9.81, 0.0, 0.0, 0.0]))[3] for _ in range(3)]
    assert done == [False, False, True]  # the TimeLimit wrapper's truncation


def test_terminate_on_violation_ends_the_episode_at_the_first_violating_sample():
    sets = ["duration_s=0.5"]
    tilt = np.array([9.81, 200.0, 0.0, 0.0])  # rolls out of the roll barrier long before 90 degrees
    counted = QuadrotorEnv("paper", sets=sets, initial_spread=0.0)
    counted.reset()
    first = None
    for k in range(500):
        _, _, te, tr, info = counted.step(tilt)
        if first is None and info["constraint_violation"]:
            first = k
        if te or tr:
            break
    assert first is not None and info["status"] == "diverged" and k > first  # off: it flies on until it tilts over
    env = QuadrotorEnv("paper", sets=sets, initial_spread=0.0, terminate_on_violation=True)
    env.reset()
    for _ in range(500):
        _, _, te, tr, info = env.step(tilt)
        if te or tr:
            break
    assert te and not tr and info["current_step"] == first + 1 and info["constraint_violation"] == 1
    assert info["status"] == "constraint_violated"
    with pytest.raises(RuntimeError, match="reset"):
        env.step(tilt)


def test_reset_draws_the_start_from_the_seed_inside_the_initial_barriers():
    env = QuadrotorEnv("paper", sets=["duration_s=0.01"])
    fixed = QuadrotorEnv("paper", sets=["duration_s=0.01"], initial_spread=0.0)
    x_fixed = fixed.reset(seed=3)[1]["state"]
    assert np.array_equal(fixed.reset(seed=4)[1]["state"], x_fixed)  # the fixed start: every episode the same
    a, b, c = (env.reset(seed=s)[1]["state"] for s in (3, 3, 4))
    assert np.array_equal(a, b) and not np.array_equal(a, c)  # the seed decides, and it changes the start
    phi0 = env._initial_barriers()
    for x in (a, c):
        off = np.abs(x[0:6] - x_fixed[0:6])
        assert np.all(off > 0.0) and np.all(off <= env.initial_spread * phi0)  # each channel, within 10 % of Phi
        assert np.array_equal(x[6:], x_fixed[6:])  # at rest, as the fixed start
    first = QuadrotorEnv("paper", sets=["duration_s=0.01"]).reset()[1]["state"]  # no seed: the scenario's seed
    assert np.array_equal(first, env.reset(seed=env.cfg.seed)[1]["state"])
    with pytest.raises(ValueError, match="initial_spread"):
        QuadrotorEnv(initial_spread=2.0)


def test_env_0_of_a_sync_vector_env_is_the_single_env_with_that_seed():
    """Each environment owns its sensor generator: two mocap envs stepped in turn in one process draw each from
    its own stream (they shared numba's one generator before: env 0 differed by 2.4e-3)."""
    from gymnasium.vector import SyncVectorEnv

    kw = {"scenario": "mocap", "sets": ["duration_s=0.2"], "action": "rotor"}
    vec = SyncVectorEnv([lambda: QuadrotorEnv(**kw) for _ in range(2)])
    single = QuadrotorEnv(**kw)
    obs_v, _ = vec.reset(seed=11)
    obs_s, _ = single.reset(seed=11)
    assert np.array_equal(obs_v[0], obs_s)
    hover = np.full(4, 1.2 * 9.81 / 4)
    for _ in range(150):
        obs_v, *_ = vec.step(np.stack([hover, hover]))
        obs_s, *_ = single.step(hover)
        assert np.array_equal(obs_v[0], obs_s)
    assert not np.array_equal(obs_v[0], obs_v[1])  # env 1 has its own seed (12)


def test_rgb_array_renders_a_frame_and_record_video_takes_it(tmp_path):
    env = gymnasium.make(ENV_ID, sets=["duration_s=0.02"], render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3 and frame.shape[0] >= 200
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 10  # not a blank canvas
    env.step(np.array([9.81, 0.0, 0.0, 0.0]))
    assert not np.array_equal(env.render(), frame)  # the frame follows the episode (its time at least)
    assert QuadrotorEnv(sets=["duration_s=0.01"]).render() is None  # no render mode: nothing
    with pytest.raises(ValueError, match="render_mode"):
        QuadrotorEnv(render_mode="human")


def test_record_video_films_an_episode(tmp_path):
    pytest.importorskip("moviepy")  # RecordVideo's own dependency, not blfquad's
    from gymnasium.wrappers import RecordVideo

    rec = RecordVideo(gymnasium.make(ENV_ID, sets=["duration_s=0.01"], render_mode="rgb_array"), str(tmp_path))
    rec.reset(seed=0)
    for _ in range(10):
        rec.step(np.array([9.81, 0.0, 0.0, 0.0]))
    rec.close()
    assert list(tmp_path.glob("*.mp4"))
