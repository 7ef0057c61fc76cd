"""Gymnasium environments (optional extra: ``pip install quadvmc[gym]``).

Importing this package registers, as Gymnasium's own environments do:

* ``quadvmc/Trot-v0``: the trot, a residual policy on top of a base controller;
* ``quadvmc/TrotPush-v0``: the same with one of the bench's push scenarios
  (``quadvmc reproduce``'s seeded, lateral and 8 gait-phase pushes) drawn at
  every reset.

Example::

    import gymnasium as gym
    import quadvmc.envs  # noqa: F401  (registers the ids)

    env = gym.make("quadvmc/TrotPush-v0", render_mode="rgb_array")
    obs, info = env.reset(seed=0)

See :class:`quadvmc.envs.trot.TrotEnv` and docs/visualisation.md for the
observation, action, reward and termination.
"""

from __future__ import annotations

__all__ = ["ENV_IDS", "register_envs"]

ENV_IDS: tuple[str, ...] = ("quadvmc/Trot-v0", "quadvmc/TrotPush-v0")
"""The registered environment ids."""


def register_envs() -> None:
    """Register :data:`ENV_IDS` with Gymnasium (idempotent)."""
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError("quadvmc.envs needs Gymnasium: pip install 'quadvmc[gym]'") from exc
    entry = "quadvmc.envs.trot:TrotEnv"
    if "quadvmc/Trot-v0" not in registry:
        register(id="quadvmc/Trot-v0", entry_point=entry, kwargs={"pushes": False})
    if "quadvmc/TrotPush-v0" not in registry:
        register(id="quadvmc/TrotPush-v0", entry_point=entry, kwargs={"pushes": True})


register_envs()
