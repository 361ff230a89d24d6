"""``mcgd data export FILE --format minari``: a dataset file as a local Minari dataset.

The Minari dataset holds the file's episodes in the joint view
(:mod:`data_tools.exchange.minari_episodes`
says how each array maps), and records as its environment the Gymnasium spec of the file's
``env_id`` with the file's ``env_kwargs`` (a shift and its options), so
``minari.load_dataset(dataset_id).recover_environment()`` builds the env the data came from.
The file's reference returns become ``ref_min_score`` / ``ref_max_score`` where both are known.

Minari writes into a hidden folder inside its datasets root (``MINARI_DATASETS_PATH``, else
``~/.minari/datasets``); the finished dataset is moved into place only once every episode is
in, replacing an existing one only with ``overwrite``, so a failed or interrupted export leaves
no dataset behind, and a replaced one stays as it was until the new one is complete.

>>> export_minari("spread-expert.h5", "mcgd/spread-expert-v0")  # doctest: +SKIP
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.metadata
import math
import os
import shutil
import tempfile
import warnings
from collections.abc import Iterator
from pathlib import Path

import gymnasium

from data_tools.exchange.minari_episodes import episode_buffers
from data_tools.loading.dataset import OfflineDataset, load
from mcgd_envs.package_version import PACKAGE, install_line, package_version

INSTALL_HINT = install_line("minari")
EPISODES_PER_WRITE = 1024
"""Episodes converted and written at a time, which bounds the memory of the conversion."""


class MinariExportError(ValueError):
    """The export cannot run: Minari is missing, or the dataset id is malformed or taken."""


def export_minari(
    path: str | os.PathLike,
    dataset_id: str,
    *,
    overwrite: bool = False,
    author: str | None = None,
    code_permalink: str | None = None,
) -> Path:
    """Writes the dataset file ``path`` as the local Minari dataset ``dataset_id``.

    Args:
        path: the ``.h5`` file, checked as :func:`data_tools.load` checks it.
        dataset_id: Minari's ``(namespace/)name-v<version>``, e.g. ``"mcgd/spread-expert-v0"``.
        overwrite: replace an existing dataset of that id.
        author: Minari's ``author``; default: the package and version that wrote the file.
        code_permalink: Minari's ``code_permalink``, where the code that made the data lives;
            default: the installed package's ``Source`` project URL, where its metadata names
            one (none else).

    Returns:
        The dataset's folder.

    Raises:
        MinariExportError: Minari is not installed, ``dataset_id`` is malformed, or the
            dataset exists and ``overwrite`` is false.
        FileNotFoundError, DatasetError: the file is missing or unusable.
    """
    _require_minari()
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.namespace import create_namespace, list_local_namespaces
    from minari.storage import get_dataset_path

    try:
        namespace = parse_dataset_id(dataset_id)[0]
    except (TypeError, ValueError):  # TypeError: Minari's parser on an id without a version
        raise MinariExportError(
            f"{dataset_id!r} is not a Minari dataset id; use (namespace/)name-v<version>, e.g. "
            "'mcgd/spread-expert-v0'."
        ) from None
    target = get_dataset_path(dataset_id)
    if target.exists() and not overwrite:
        raise _exists_error(dataset_id, target)
    dataset = load(path)
    env = gymnasium.make(_env_spec(dataset))
    try:
        with _staging_root(get_dataset_path()) as staging:
            with _datasets_root(staging):
                _write(dataset, dataset_id, env, author, code_permalink)
            _publish(staging / dataset_id, target, staging / ".replaced", dataset_id, overwrite)
    finally:
        env.close()
    if namespace is not None and namespace not in list_local_namespaces():
        create_namespace(namespace)
    return target


def _require_minari() -> None:
    try:
        import minari  # noqa: F401
    except ImportError:
        raise MinariExportError(
            f"exporting to Minari needs the minari package; install it with {INSTALL_HINT}."
        ) from None


def _exists_error(dataset_id: str, folder: Path) -> MinariExportError:
    return MinariExportError(
        f"Minari dataset {dataset_id!r} already exists ('{folder}'); choose another "
        "--dataset-id, or pass --overwrite to replace it."
    )


def _env_spec(dataset: OfflineDataset) -> gymnasium.envs.registration.EnvSpec:
    """The Gymnasium spec of the file's env id, with the file's ``env_kwargs`` added."""
    spec = gymnasium.spec(dataset.env_id)
    return dataclasses.replace(spec, kwargs={**spec.kwargs, **dataset.env_kwargs})


def _write(
    dataset: OfflineDataset,
    dataset_id: str,
    env: gymnasium.Env,
    author: str | None,
    code_permalink: str | None,
) -> None:
    """Creates the Minari dataset in the current datasets root, a batch of episodes at a time."""
    from minari import create_dataset_from_buffers

    references = (dataset.ref_random_return, dataset.ref_expert_return)
    known = all(math.isfinite(value) for value in references)
    policy = dataset.behavior_policy
    total = dataset.num_episodes
    first, *later = (
        range(start, min(start + EPISODES_PER_WRITE, total))
        for start in range(0, total, EPISODES_PER_WRITE)
    )
    with warnings.catch_warnings():  # Minari warns of every metadata field left unset
        warnings.filterwarnings("ignore", message=r".*is set to None", category=UserWarning)
        created = create_dataset_from_buffers(
            dataset_id,
            episode_buffers(dataset, env.observation_space, first),
            env=env,
            algorithm_name=str(policy.get("algorithm", policy.get("name", "unknown"))),
            description=_description(dataset, dataset_id),
            author=author or _default_author(dataset),
            code_permalink=code_permalink or source_url(),
            ref_min_score=references[0] if known else None,
            ref_max_score=references[1] if known else None,
        )
    for episodes in later:
        created.update_dataset_from_buffer(
            episode_buffers(dataset, env.observation_space, episodes)
        )


def _description(dataset: OfflineDataset, dataset_id: str) -> str:
    """What the data are and how to make them again: the file's own command (no dataset hub
    holds them), then the export."""
    made_by = dataset.metadata.created_by or "mcgd data generate (the file records no command)"
    return (
        f"{dataset.env_id} {dataset.quality} data in the joint view of "
        f"gymnasium.make({dataset.env_id!r}) ({dataset.num_episodes} episodes, "
        f"{dataset.num_transitions} steps). Regenerate it with the mcgd-suite: `{made_by}`, "
        f"then `mcgd data export FILE.h5 --format minari --dataset-id {dataset_id}`."
    )


def _default_author(dataset: OfflineDataset) -> str:
    version = dataset.metadata.package_version or package_version()
    return f"{PACKAGE} {version}"


def source_url() -> str | None:
    """The installed package's ``Source`` project URL (``Project-URL: Source, ...``), if its
    metadata names one."""
    try:
        urls = importlib.metadata.metadata(PACKAGE).get_all("Project-URL") or []
    except importlib.metadata.PackageNotFoundError:
        return None
    named = dict(entry.split(", ", 1) for entry in urls if ", " in entry)
    return named.get("Source")


@contextlib.contextmanager
def _staging_root(parent: Path) -> Iterator[Path]:
    """A hidden folder in ``parent`` (Minari's listings skip it), deleted afterwards."""
    staging = Path(tempfile.mkdtemp(prefix=".mcgd-export-", dir=parent))
    try:
        yield staging
    finally:
        shutil.rmtree(staging, ignore_errors=True)


@contextlib.contextmanager
def _datasets_root(root: Path) -> Iterator[None]:
    """Minari's datasets root is ``root`` inside the block (it reads it from the environment)."""
    previous = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = os.fspath(root)
    try:
        yield
    finally:
        if previous is None:
            del os.environ["MINARI_DATASETS_PATH"]
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous


def _publish(staged: Path, target: Path, trash: Path, dataset_id: str, overwrite: bool) -> None:
    """Moves the finished dataset ``staged`` to ``target``; an existing ``target`` is moved to
    ``trash`` first with ``overwrite`` (and back if the move fails), else refused."""
    target.parent.mkdir(parents=True, exist_ok=True)
    replaced = overwrite and target.exists()
    if replaced:
        target.rename(trash)
    try:
        staged.rename(target)
    except OSError:
        if replaced:
            trash.rename(target)
        if target.exists():
            raise _exists_error(dataset_id, target) from None
        raise
