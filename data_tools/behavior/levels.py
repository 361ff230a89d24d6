"""Quality levels of the shipped behaviour policies, chosen from the snapshots of a training run.

* MPE (as OMAR): ``expert`` - the best snapshot; ``medium`` - the first snapshot reaching half
  of the expert's return gain over uniform random actions; ``medium-replay`` - every snapshot up
  to medium, in training order, rolled out with the training exploration noise (our stand-in for
  "the replay buffer until medium"); ``random`` - uniform actions, no policy file.
* MuJoCo (as OG-MARL, whose Poor / Medium / Good lie at about 10 %, 25 % and 100 % of the gain of
  its Good policy over random): ``good``, ``medium``, ``poor``; each rolled out with Gaussian
  action noise of std 0.2; and ``random`` (uniform actions) for both families.

The shipped policies live in ``data_tools/behavior/policies/<task>/`` with a ``levels.json``,
whose ``"sha256"`` maps every policy file (``"expert.pt"``, ``"replay/step_000010000.pt"``) to
the SHA-256 of its bytes; :func:`~data_tools.behavior.policy.load_shipped_policy` refuses a file
that does not match.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

import mcgd_envs
from data_tools.behavior import catalogue
from data_tools.behavior.policy import DAMAGED_POLICY_FIX, BehaviorPolicy
from data_tools.common.atomic import write_atomically
from data_tools.common.digests import read_verified, sha256_hex
from mcgd_envs.rollout import run_episodes, uniform_random_policy

LEVEL_GAINS = {
    "mpe": {"expert": 1.0, "medium": 0.5},
    "mamujoco": {"good": 1.0, "medium": 0.25, "poor": 0.1},
}
"""Fraction of the best snapshot's return gain over random that each trained level reaches."""

ROLLOUT_NOISE = {"mpe": 0.1, "mamujoco": 0.2}
"""Gaussian action-noise std used when a level generates data (medium-replay uses the run's own
exploration noise)."""

RANDOM_LEVEL = "random"
REPLAY_LEVEL = "medium-replay"


def levels_of(env_id: str) -> tuple[str, ...]:
    """Every quality level the suite defines for ``env_id``'s family."""
    family = mcgd_envs.spec(env_id).family
    replay = (REPLAY_LEVEL,) if family == "mpe" else ()
    return (*LEVEL_GAINS[family], *replay, RANDOM_LEVEL)


@dataclass(frozen=True)
class SnapshotRecord:
    """One evaluated snapshot of a run: its file, step and mean evaluation return."""

    path: Path
    step: int
    return_mean: float


def read_snapshots(run_dir: Path) -> list[SnapshotRecord]:
    """The snapshots of a run in training order, with their logged evaluation returns."""
    records = []
    for line in (Path(run_dir) / "progress.jsonl").read_text().splitlines():
        entry = json.loads(line)
        path = Path(run_dir) / "snapshots" / f"step_{entry['step']:09d}.pt"
        records.append(SnapshotRecord(path, int(entry["step"]), float(entry["return_mean"])))
    if not records:
        raise ValueError(f"{run_dir} has no evaluated snapshots yet; train it longer.")
    return records


def rescore_snapshots(
    records: list[SnapshotRecord], env_id: str, episodes: int, noise_std: float, seed: int
) -> list[SnapshotRecord]:
    """``records`` with each return measured afresh: ``episodes`` episodes of ``env_id`` (seeds
    ``seed ...``) with Gaussian action noise of ``noise_std`` (drawn from a generator seeded with
    ``seed`` per snapshot), the same episodes for every snapshot.

    For a run whose logged evaluations are not comparable with each other (resumed with another
    ``eval_noise``) or not with its data (scored without the rollout noise).
    """
    env = mcgd_envs.vector_env(env_id, episodes)
    rescored = []
    for record in tqdm(records, desc="re-scoring snapshots", unit="snapshot"):
        policy = BehaviorPolicy.load(record.path, noise_std=noise_std)
        act = policy.with_noise_from(np.random.default_rng(seed))
        results = run_episodes(env, act, seed=seed)
        rescored.append(SnapshotRecord(record.path, record.step, float(results.returns.mean())))
    return rescored


def random_return(env_id: str, episodes: int, seed: int) -> float:
    """Mean team return of uniform random actions over ``episodes`` episodes."""
    env = mcgd_envs.vector_env(env_id, episodes)
    results = run_episodes(env, uniform_random_policy(env.act_dim, seed), seed=seed)
    return float(results.returns.mean())


def choose_levels(
    records: list[SnapshotRecord], family: str, random_mean: float
) -> dict[str, SnapshotRecord]:
    """Picks, for every trained level, the first snapshot reaching its share of the gain."""
    best = max(records, key=lambda record: record.return_mean)
    gain = best.return_mean - random_mean
    chosen = {}
    for level, fraction in LEVEL_GAINS[family].items():
        if fraction == 1.0:
            chosen[level] = best
            continue
        threshold = random_mean + fraction * gain
        chosen[level] = next(r for r in records if r.return_mean >= threshold)
    return chosen


def export_levels(
    run_dir: Path,
    destination: Path | None = None,
    episodes: int = 50,
    env_id: str | None = None,
    rescore_episodes: int = 0,
    overwrite: bool = False,
    replace_shipped: bool = False,
) -> Path:
    """Copies the chosen snapshots of ``run_dir`` into ``destination``, with ``levels.json``
    (steps, returns, the random reference, the files' SHA-256). Returns the folder.

    Args:
        run_dir: a ``train-behavior`` run.
        destination: the folder; ``None`` with ``replace_shipped`` is the package's shipped
            policies of the task, which every later ``generate`` of the task then uses.
        episodes: episodes of uniform random actions for the random reference return.
        env_id: the task the levels are for; by default the run's. Another partition of the
            run's robot is accepted for a centralised run (:func:`check_servable`).
        rescore_episodes: if positive, every snapshot is scored afresh over this many episodes
            with its family's rollout noise (:func:`rescore_snapshots`) and the levels are
            chosen by these returns instead of the logged ones.
        overwrite: replace the levels a folder already holds.
        replace_shipped: write into the package's shipped policies (only where the package is
            a source checkout, installed editable; never into an installed copy).

    Raises:
        DigestMismatchError: a chosen snapshot does not match the SHA-256 the run recorded.
        ValueError: no ``destination`` without ``replace_shipped``, the shipped policies of an
            installed (non-editable) package, or a folder that holds levels already without
            ``overwrite`` (all checked before any work).
    """
    config = json.loads((Path(run_dir) / "config.json").read_text())
    env_id = env_id or config["env_id"]
    folder = _export_folder(env_id, destination, overwrite, replace_shipped)
    if env_id != config["env_id"]:
        check_servable(config, env_id)
    family = mcgd_envs.spec(env_id).family
    records = read_snapshots(run_dir)
    rescored = None
    if rescore_episodes > 0:
        rescored = {"episodes": rescore_episodes, "noise_std": ROLLOUT_NOISE[family]}
        records = rescore_snapshots(records, env_id, **rescored, seed=config["seed"])
    random_mean = random_return(env_id, episodes, seed=config["seed"])
    chosen = choose_levels(records, family, random_mean)
    folder.mkdir(parents=True, exist_ok=True)
    summary = {
        "env_id": env_id,
        "random_return": random_mean,
        "training": config,
        "rescored": rescored,
        "levels": {},
        "sha256": {},
    }
    for level, record in chosen.items():
        summary["sha256"][f"{level}.pt"] = _ship(record.path, folder / f"{level}.pt")
        summary["levels"][level] = {
            "file": f"{level}.pt",
            "step": record.step,
            "eval_return": record.return_mean,
        }
    if family == "mpe":
        (folder / "replay").mkdir(exist_ok=True)
        replay = [r for r in records if r.step <= chosen["medium"].step]
        files = [f"replay/{r.path.name}" for r in replay]
        for record, file in zip(replay, files):
            summary["sha256"][file] = _ship(record.path, folder / file)
        summary["levels"][REPLAY_LEVEL] = {
            "files": files,
            "noise_std": config["exploration_noise"],
        }
    text = json.dumps(summary, indent=2)
    write_atomically(folder / "levels.json", lambda temporary: temporary.write_text(text))
    return folder


def _export_folder(
    env_id: str, destination: Path | None, overwrite: bool, replace_shipped: bool
) -> Path:
    """Where :func:`export_levels` writes, after its checks (see there)."""
    if destination is None:
        if not replace_shipped:
            raise ValueError(
                "give the folder to export the levels to (--to DIR); replacing the package's "
                "shipped policies takes --replace-shipped."
            )
        if not (catalogue.POLICY_ROOT.parents[2] / "pyproject.toml").is_file():
            raise ValueError(
                f"the shipped policies in '{catalogue.POLICY_ROOT}' belong to an installed copy "
                "of the package; export with --to DIR, or replace them in a source checkout "
                "installed with 'pip install -e .'."
            )
        return catalogue.POLICY_ROOT / catalogue.task_slug(env_id)
    folder = Path(destination)
    if (folder / "levels.json").exists() and not (overwrite or replace_shipped):
        raise ValueError(
            f"'{folder}' holds behaviour levels already ('{folder / 'levels.json'}'); pass "
            "--overwrite to replace them, or export to another folder."
        )
    return folder


def _ship(snapshot: Path, destination: Path) -> str:
    """Copies a run's snapshot (checked against its sidecar) to ``destination``; returns the
    SHA-256 of its bytes."""
    data = read_verified(snapshot, DAMAGED_POLICY_FIX)
    write_atomically(destination, lambda temporary: temporary.write_bytes(data))
    return sha256_hex(data)


def check_servable(config: dict, env_id: str) -> None:
    """Refuses to serve ``env_id`` with the run of ``config`` unless its actors are centralised
    and both tasks have the same global state and the same joint action size (two partitions of
    one robot, whose concatenated actions drive the same actuators).

    Raises:
        ValueError: the run cannot act in ``env_id``.
    """
    trained_for = config["env_id"]
    if not config["centralised_actor"]:
        raise ValueError(
            f"the run was trained for {trained_for} with per-agent actors; only a run with "
            f"--centralised-actor can serve another task such as {env_id}."
        )
    source, target = (mcgd_envs.vector_env(name, 1) for name in (trained_for, env_id))
    sizes = [
        (env.state_dim, len(env.possible_agents) * env.act_dim, mcgd_envs.spec(name).family)
        for env, name in ((source, trained_for), (target, env_id))
    ]
    if sizes[0] != sizes[1]:
        raise ValueError(
            f"{trained_for} and {env_id} differ in (state size, joint action size, family): "
            f"{sizes[0]} against {sizes[1]}; the run cannot act in {env_id}."
        )
