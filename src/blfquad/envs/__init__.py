"""Gymnasium environments on blfquad's plant (needs the ``gym`` extra: ``pip install 'blfquad[gym]'``).

Importing this package registers ``blfquad/Quadrotor-v0`` (:class:`~blfquad.envs.quadrotor.QuadrotorEnv`)::

    import gymnasium
    import blfquad.envs  # noqa: F401  (registers the id)

    env = gymnasium.make("blfquad/Quadrotor-v0", scenario="paper", action="u")

``gymnasium.make("blfquad.envs:blfquad/Quadrotor-v0")`` imports it on the way. ``import blfquad`` alone does
not need gymnasium (docs/gym.md).
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as exc:  # pragma: no cover - exercised without the extra
    raise ImportError(f"blfquad.envs needs gymnasium: pip install 'blfquad[gym]' ({exc})") from exc

ENV_ID = "blfquad/Quadrotor-v0"
MAX_EPISODE_STEPS = 60_000  # envs/quadrotor.py's: the spec's TimeLimit; the environment also ends at duration_s


def register_envs() -> None:
    """Register ``blfquad/Quadrotor-v0`` with gymnasium (once; importing this package does it)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point="blfquad.envs.quadrotor:QuadrotorEnv",
            disable_env_checker=False,
            max_episode_steps=MAX_EPISODE_STEPS,  # the default scenario's episode (paper: 60 s at 1 kHz)
        )


register_envs()

__all__ = ["ENV_ID", "register_envs"]
