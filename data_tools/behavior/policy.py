"""A trained behaviour policy loaded from a snapshot, as dataset generation runs it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from data_tools.behavior import catalogue
from data_tools.behavior.networks import Actors, actor_inputs
from data_tools.common.digests import read_verified, sha256_hex, verified_bytes
from data_tools.common.tensor_files import load_tensor_file
from mcgd_envs.rollout import ActFunction

DAMAGED_POLICY_FIX = (
    "restore the file (reinstall the package for a shipped policy), or train and export the "
    "levels again ('mcgd data train-behavior', 'mcgd data export-behavior')."
)


class BehaviorPolicy:
    """Frozen MATD3 actors with optional Gaussian action noise.

    A centralised policy (actors reading the global state) also serves another partition of the
    same robot: its joint action, the agents' actions concatenated, is split into the agents
    of the observations it is given (Ant 2x4's two 4-joint actions are Ant 4x2's four 2-joint
    actions, in the same actuator order).

    >>> policy = BehaviorPolicy.load(path, noise_std=0.2)
    >>> actions = policy.act(observations, states, rng)   # (B, N, act_dim) in [-1, 1]
    """

    def __init__(self, snapshot: dict, noise_std: float = 0.0, fingerprint: str = ""):
        sizes = snapshot["sizes"]
        self.centralised = bool(snapshot["config"]["centralised_actor"])
        in_dim = sizes["state_dim"] if self.centralised else sizes["obs_dim"]
        self.actors = Actors(
            sizes["num_agents"], in_dim, sizes["act_dim"], snapshot["config"]["hidden_dim"]
        )
        self.num_actors = sizes["num_agents"]
        self.actors.load_state_dict(snapshot["actors"])
        self.actors.requires_grad_(False)
        self.noise_std = float(noise_std)
        self.fingerprint = fingerprint
        self.eval_return = float(snapshot.get("eval_return_mean", float("nan")))

    @classmethod
    def load(
        cls,
        path: Path,
        noise_std: float = 0.0,
        *,
        sha256: str | None = None,
        recorded_in: str = "",
    ) -> BehaviorPolicy:
        """Reads a snapshot file; ``fingerprint`` is the SHA-256 of its bytes.

        Args:
            path: the snapshot.
            noise_std: Gaussian action-noise std.
            sha256: the digest recorded for the file, in ``recorded_in`` (e.g. its
                ``levels.json``). Without it, the file's own sidecar (a run's snapshots, see
                :mod:`data_tools.common.digests`) is checked, if it has one.
            recorded_in: where ``sha256`` was recorded, for the message.

        Raises:
            DigestMismatchError: the file does not match its recorded SHA-256.
        """
        if sha256 is None:
            data = read_verified(path, DAMAGED_POLICY_FIX)
        else:
            data = verified_bytes(path, {sha256}, recorded_in, DAMAGED_POLICY_FIX)
        snapshot = load_tensor_file(data, path)
        return cls(snapshot, noise_std, sha256_hex(data))

    @classmethod
    def shipped(cls, env_id: str, level: str, noise_std: float = 0.0) -> BehaviorPolicy:
        """The shipped policy of a trained ``level`` of ``env_id`` (the file its ``levels.json``
        names).

        Raises:
            FileNotFoundError: no behaviour policies are shipped for ``env_id``.
            KeyError: ``env_id`` has no such trained level.
            DigestMismatchError: the file does not match the SHA-256 its ``levels.json``
                records.
        """
        entry = catalogue.shipped_levels(env_id)["levels"][level]
        return load_shipped_policy(env_id, entry["file"], noise_std)

    def with_noise_from(self, rng: np.random.Generator) -> ActFunction:
        """:meth:`act` as a rollout's ``(observations, states) -> actions``, its noise drawn
        from ``rng``."""
        return lambda observations, states: self.act(observations, states, rng)

    def reset(self, seed: int | None = None) -> None:
        """Nothing to reset (the evaluation harness's ``BatchedPolicy.reset``): a noiseless
        policy is a function of its inputs, and a noisy one draws from the rng ``act`` is given."""

    def act_batch(self, observations: np.ndarray, states: np.ndarray | None = None) -> np.ndarray:
        """:meth:`act` of a noiseless policy, as the evaluation harness calls it
        (``mcgd_envs.policies.BatchedPolicy``)."""
        return self.act(observations, states)

    @torch.no_grad()
    def act(
        self, observations: np.ndarray, states: np.ndarray, rng: np.random.Generator | None = None
    ) -> np.ndarray:
        """Actions ``(B, N, act_dim)`` for ``observations (B, N, obs_dim)``, ``states (B, S)``
        (``N`` and ``act_dim`` those of the observations' task).

        With ``noise_std > 0``, ``rng`` draws the Gaussian noise (required then).
        """
        inputs = actor_inputs(
            torch.as_tensor(observations, dtype=torch.float32),
            torch.as_tensor(states, dtype=torch.float32),
            self.centralised,
            self.num_actors,
        )
        joint = self.actors(inputs).numpy().astype(np.float64)
        actions = joint.reshape(*np.shape(observations)[:2], -1)
        if self.noise_std > 0.0:
            if rng is None:
                raise ValueError("a noisy behaviour policy needs an rng to draw its noise from.")
            actions = np.clip(actions + rng.normal(0.0, self.noise_std, actions.shape), -1, 1)
        return actions


def load_shipped_policy(env_id: str, file: str, noise_std: float = 0.0) -> BehaviorPolicy:
    """The shipped policy ``file`` of ``env_id`` (relative to its folder, as ``levels.json``
    names it), checked against the SHA-256 ``levels.json`` records for it (a ``levels.json``
    exported before digests were recorded has none: the file loads unchecked).

    Raises:
        FileNotFoundError: no behaviour policies are shipped for ``env_id``.
        DigestMismatchError: the file does not match its recorded SHA-256.
    """
    folder = catalogue.POLICY_ROOT / catalogue.task_slug(env_id)
    return BehaviorPolicy.load(
        folder / file,
        noise_std,
        sha256=catalogue.shipped_levels(env_id).get("sha256", {}).get(file),
        recorded_in=f"'{folder / 'levels.json'}'",
    )
