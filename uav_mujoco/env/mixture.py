"""Episodes drawn from several permutations at once: ``perm2+perm4+perm6``.

A curriculum that trains on one permutation at a time forgets the earlier ones (docs/training.md,
"Mixture stages and rehearsal"). A *mixture stage*
keeps rehearsing them: every reset draws one of its permutations (uniformly; repeat a name to weight it,
``perm2+perm6+perm6``) and flies that permutation's own env, time limit included.

The draw is part of the episode: ``reset(seed=s)`` picks the permutation from ``s`` and then resets that
permutation's env with ``s``, so the same seed gives the same episode, and an unseeded reset continues
the mixture's own stream. The sub-envs share observation and action spaces (the map and goal do not
depend on the permutation); attributes a policy reads from ``env.unwrapped`` (``episode``, ``scene``,
``data``, ``config``) are the current permutation's.
"""

from __future__ import annotations

from typing import Any, Sequence

import gymnasium as gym
import numpy as np

from uav_mujoco.errors import ConfigError

MIXTURE_SEPARATOR = "+"


def split_stage(name: str) -> tuple[str, ...]:
    """The parts of a stage name: ``perm3`` -> ('perm3',), ``perm2+perm6`` -> ('perm2', 'perm6')."""
    return tuple(p.strip() for p in str(name).split(MIXTURE_SEPARATOR))


def unknown_part(name: str, valid: Sequence[str]) -> str | None:
    """The first part of a stage name that is not in ``valid``, or None when every part is."""
    return next((part for part in split_stage(name) if part not in valid), None)


def mixture_parts(name: str, valid: Sequence[str], field: str = "permutation") -> tuple[str, ...]:
    """The permutations of a stage name (``perm3`` or ``perm2+perm6``); ConfigError names a bad part."""
    part = unknown_part(name, valid)
    if part is not None:
        where = "" if part == name else f"{part!r} in it "
        raise ConfigError(
            f"{field}={name!r} is invalid: {where}must be one of {', '.join(valid)}, or several of them "
            f"joined with '{MIXTURE_SEPARATOR}' (a mixture, e.g. 'perm2+perm6')"
        )
    return split_stage(name)


def is_mixture(name: str) -> bool:
    return MIXTURE_SEPARATOR in str(name)


class MixedPermutationEnv(gym.Env):
    """One env whose every episode comes from one of ``envs`` (TimeLimit-wrapped ``UavNavEnv``s)."""

    def __init__(self, envs: Sequence[gym.Env], names: Sequence[str]):
        if len(envs) != len(names) or not envs:
            raise ConfigError(f"names={list(names)!r} is invalid: give one name per env (at least one)")
        self.envs, self.names = list(envs), tuple(names)
        first = self.envs[0]
        for env, name in zip(self.envs[1:], self.names[1:]):
            if env.observation_space != first.observation_space or env.action_space != first.action_space:
                raise ConfigError(
                    f"permutation={name!r} cannot join a mixture with {self.names[0]!r}: their observation "
                    f"or action spaces differ (give every part the same map, action mode and env settings)"
                )
        self.observation_space, self.action_space = first.observation_space, first.action_space
        self.metadata, self.render_mode = first.metadata, first.render_mode
        self.index = 0
        self._seeds: list[int | None] = [None] * len(self.envs)

    @property
    def current(self) -> gym.Env:
        return self.envs[self.index]

    @property
    def permutation(self) -> str:
        return self.names[self.index]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:  # every part gets a seed from this one: the whole mixture is reproducible
            children = np.random.SeedSequence(seed).spawn(len(self.envs))
            self._seeds = [int(c.generate_state(1)[0]) for c in children]
        self.index = int(self.np_random.integers(len(self.envs)))
        sub_seed = seed if seed is not None else self._seeds[self.index]
        self._seeds[self.index] = None  # a part continues its own stream after its first episode
        obs, info = self.current.reset(seed=sub_seed, options=options)
        return obs, {**info, "permutation": self.permutation}

    def step(self, action):
        obs, reward, terminated, truncated, info = self.current.step(action)
        return obs, reward, terminated, truncated, {**info, "permutation": self.permutation}

    def render(self):
        return self.current.render()

    def close(self) -> None:
        for env in self.envs:
            env.close()

    def __getattr__(self, name: str) -> Any:
        # only reached for attributes the mixture itself lacks: the current permutation's env answers
        if name.startswith("_") or name in ("envs", "names", "index"):
            raise AttributeError(name)
        return getattr(self.envs[self.index].unwrapped, name)
