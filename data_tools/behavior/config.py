"""Hyper-parameters of the behaviour-policy trainer (MATD3), one dataclass, saved with every run."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

from data_tools.common.config_checks import check_ranges, require


@dataclass
class MATD3Config:
    """MATD3 (Ackermann et al. 2019): TD3's twin critics, target smoothing and delayed actor
    updates, one actor and one pair of centralised critics per agent."""

    env_id: str = "mcgd/Spread-v0"
    """Environment id the behaviour policy is trained in."""
    total_steps: int = 300_000
    """Environment steps to train for, summed over the parallel worlds."""
    num_envs: int = 8
    """Worlds stepped together by ``vector_env``."""
    seed: int = 0
    """Seed of the worlds, the networks and the exploration noise."""
    hidden_dim: int = 64
    """Width of the two hidden layers of actors and critics (OMAR's MPE policies use 64)."""
    torch_threads: int = 1
    """CPU threads of torch; one is fastest for networks this small and leaves a core free."""
    centralised_actor: bool = False
    """Actors read the global state instead of their own observation (one policy for the team)."""
    buffer_size: int = 300_000
    """Replay capacity in environment steps."""
    batch_size: int = 256
    """Mini-batch size of each gradient update."""
    learning_starts: int = 10_000
    """Environment steps of uniform random actions before learning starts."""
    updates_per_step: float = 1.0
    """Gradient updates per environment step (per world step, summed over worlds)."""
    actor_lr: float = 3e-4
    """Adam learning rate of the actors."""
    critic_lr: float = 3e-4
    """Adam learning rate of the critics."""
    gamma: float = 0.99
    """Discount factor."""
    tau: float = 0.005
    """Polyak rate of the target networks."""
    exploration_noise: float = 0.1
    """Std of the Gaussian noise added to actions while collecting."""
    policy_noise: float = 0.2
    """Std of the target-policy smoothing noise."""
    noise_clip: float = 0.5
    """Clip of the target-policy smoothing noise."""
    policy_delay: int = 2
    """Critic updates per actor (and target) update."""
    eval_every: int = 10_000
    """Environment steps between evaluations (and snapshots of the actor)."""
    eval_episodes: int = 10
    """Episodes per evaluation."""
    eval_noise: float = 0.0
    """Std of the Gaussian noise added to the actor's actions in evaluations (0: deterministic).
    Set it to the rollout noise of the datasets the levels will make (0.2 on MuJoCo) so that
    snapshots are scored, and levels chosen, as their data will be."""
    checkpoint_every: int = 20_000
    """Environment steps between resumable checkpoints (networks, optimisers, buffer)."""

    ADJUSTABLE_ON_RESUME = (
        "total_steps",
        "exploration_noise",
        "eval_noise",
        "eval_every",
        "eval_episodes",
        "checkpoint_every",
    )
    """Fields a resumed run may change: how long it runs, how it explores and how it is scored.
    The others shape the networks, the buffer or the learning rule and must stay the same."""

    def __post_init__(self) -> None:
        sizes = ("total_steps", "num_envs", "hidden_dim", "torch_threads", "buffer_size")
        sizes += ("batch_size", "policy_delay", "eval_episodes", "checkpoint_every")
        check_ranges(self, sizes=sizes, rates=("actor_lr", "critic_lr", "updates_per_step"))
        for name in ("seed", "learning_starts", "eval_every"):
            require(getattr(self, name) >= 0, name, getattr(self, name), "0 or more")
        for name in ("exploration_noise", "policy_noise", "noise_clip", "eval_noise"):
            require(getattr(self, name) >= 0, name, getattr(self, name), "0 or more")

    def fixed_fields_differing(self, other: MATD3Config) -> list[str]:
        """Names of the fields outside :attr:`ADJUSTABLE_ON_RESUME` on which ``other`` differs."""
        return [
            field.name
            for field in dataclasses.fields(self)
            if field.name not in self.ADJUSTABLE_ON_RESUME
            and getattr(self, field.name) != getattr(other, field.name)
        ]

    def save(self, path: Path) -> None:
        """Writes the config as JSON to ``path``."""
        Path(path).write_text(json.dumps(dataclasses.asdict(self), indent=2))

    @classmethod
    def load(cls, path: Path) -> MATD3Config:
        """Reads a config written by :meth:`save`; unknown fields are an error."""
        values = json.loads(Path(path).read_text())
        unknown = set(values) - {field.name for field in dataclasses.fields(cls)}
        if unknown:
            raise ValueError(f"{path}: unknown MATD3Config field(s) {sorted(unknown)}.")
        return cls(**values)
