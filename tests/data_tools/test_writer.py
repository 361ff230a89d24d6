"""The writer: bit-exact round trips, batch appends, atomic files, and checked inputs."""

from __future__ import annotations

import hashlib
import math

import h5py
import numpy as np
import pytest

from data_tools import DatasetError, DatasetWriter, SchemaError, load, write_dataset
from data_tools.file_format import schema
from data_tools.file_format.schema import FORMAT_NAME, FORMAT_VERSION

TRANSITION_ARRAYS = (
    "observations",
    "actions",
    "rewards",
    "terminations",
    "truncations",
    "states",
)
PER_EPISODE_ARRAYS = ("lengths", "final_observations", "final_states", "seeds")


def test_round_trip_is_bit_exact_for_every_array(dataset_path, episodes):
    dataset = load(dataset_path)
    for name in TRANSITION_ARRAYS:
        stored = getattr(dataset, name)
        assert stored.dtype == np.asarray(episodes[name]).dtype
        assert np.array_equal(stored, episodes[name])
    for name, values in episodes["attributes"].items():
        assert np.array_equal(dataset.attributes[name], values)
    assert np.array_equal(dataset.episodes.final_observations, episodes["final_observations"])
    assert np.array_equal(dataset.episodes.final_states, episodes["final_states"])
    assert np.array_equal(dataset.episodes.seed, episodes["seeds"])
    assert np.array_equal(
        dataset.episodes.shift["dropout_agent"], episodes["shift"]["dropout_agent"]
    )
    assert np.array_equal(dataset.episodes.length, [6, 3, 1, 10])
    assert np.array_equal(dataset.episodes.start, [0, 6, 9, 10])


def test_edge_values_keep_their_bits(dataset_path, episodes):
    edge = episodes["observations"].reshape(-1)[:10]
    assert edge[1] == 0 and np.signbit(edge[1])  # -0.0
    assert edge[7] == np.finfo(np.float32).smallest_subnormal
    stored = load(dataset_path).observations.reshape(-1)[:10]
    assert stored.tobytes() == edge.tobytes()


def test_metadata_round_trip(dataset_path):
    dataset = load(dataset_path)
    assert dataset.env_id == "mcgd/Spread-v0"
    assert dataset.env_kwargs == {"shift": "none"}
    assert dataset.quality == "medium"
    assert dataset.agents == ("agent_0", "agent_1", "agent_2")
    assert dataset.behavior_policy == {"name": "synthetic", "noise": 0.1}
    assert dataset.metadata.seed == 7
    assert (dataset.ref_random_return, dataset.ref_expert_return) == (-10.0, 30.0)
    assert dataset.metadata.created_by == "pytest"
    assert (dataset.num_episodes, dataset.num_transitions) == (4, 20)
    with h5py.File(dataset_path, "r") as file:
        assert file.attrs["format"] == FORMAT_NAME
        assert file.attrs["format_version"] == FORMAT_VERSION


def test_returns_are_float64_sums_of_rewards(dataset_path, episodes):
    dataset = load(dataset_path)
    team = episodes["rewards"].mean(axis=1, dtype=np.float64).astype(np.float32)
    assert np.array_equal(dataset.team_rewards, team)
    assert dataset.episode_returns.dtype == np.float64
    assert dataset.episode_returns[1] == pytest.approx(team[6:9].astype(np.float64).sum(), 1e-12)
    assert dataset.episodes.agent_returns[3] == pytest.approx(
        episodes["rewards"][10:20].astype(np.float64).sum(axis=0), 1e-12
    )


def test_explicit_team_rewards_are_kept(tmp_path, episodes, writer_options):
    team = np.arange(20, dtype=np.float32)
    path = write_dataset(tmp_path / "t.h5", {**episodes, "team_rewards": team}, **writer_options())
    dataset = load(path)
    assert np.array_equal(dataset.team_rewards, team)
    assert dataset.episode_returns.tolist() == [15.0, 21.0, 9.0, 145.0]


def test_same_input_gives_identical_files(tmp_path, episodes, writer_options):
    first = write_dataset(tmp_path / "a.h5", episodes, **writer_options())
    second = write_dataset(tmp_path / "b.h5", episodes, **writer_options())
    assert (
        hashlib.sha256(first.read_bytes()).digest() == hashlib.sha256(second.read_bytes()).digest()
    )


def episode_slice(whole: dict, lengths, first: int, last: int) -> dict:
    """The ``append_episodes`` arguments of episodes ``first`` to ``last - 1`` of ``whole``."""
    rows = slice(sum(lengths[:first]), sum(lengths[:last]))
    episodes = slice(first, last)
    per_step = {name: whole[name][rows] for name in TRANSITION_ARRAYS}
    per_episode = {name: whole[name][episodes] for name in PER_EPISODE_ARRAYS}
    return {
        **per_step,
        **per_episode,
        "attributes": {name: values[rows] for name, values in whole["attributes"].items()},
        "shift": {name: values[episodes] for name, values in whole["shift"].items()},
    }


def test_appending_in_batches_equals_one_batch(
    tmp_path, make_episodes, writer_options, open_writer
):
    lengths = [4, 7, 2, 5, 5, 1]
    whole = make_episodes(lengths, seed=3)
    one_shot = load(write_dataset(tmp_path / "one.h5", whole, **writer_options()))
    with open_writer(tmp_path / "batched.h5") as writer:
        for first, last in ((0, 2), (2, 5), (5, 6)):
            writer.append_episodes(**episode_slice(whole, lengths, first, last))
    batched = load(tmp_path / "batched.h5")
    for name in (*TRANSITION_ARRAYS, "team_rewards", "next_observations", "next_states"):
        assert np.array_equal(getattr(batched, name), getattr(one_shot, name)), name
    assert np.array_equal(batched.episodes.start, one_shot.episodes.start)
    assert np.array_equal(batched.episode_returns, one_shot.episode_returns)


def test_chunks_are_clipped_to_a_small_file(dataset_path):
    with h5py.File(dataset_path, "r") as file:
        assert file["observations"].chunks == (20, 3, 18)
        assert file["episodes/start"].chunks == (4,)
        assert file["observations"].compression == "gzip"


def test_exception_inside_with_leaves_no_file(tmp_path, episodes, open_writer):
    target = tmp_path / "broken.h5"
    with pytest.raises(RuntimeError, match="generator failed"):
        with open_writer(target) as writer:
            writer.append_episodes(**episodes)
            raise RuntimeError("generator failed")
    assert list(tmp_path.iterdir()) == []


def test_keyboard_interrupt_leaves_no_file(tmp_path, episodes, open_writer):
    with pytest.raises(KeyboardInterrupt):
        with open_writer(tmp_path / "interrupted.h5") as writer:
            writer.append_episodes(**episodes)
            assert writer.temp_path.exists() and not writer.path.exists()
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_rejected_batch_inside_with_leaves_no_file(tmp_path, episodes, open_writer):
    with pytest.raises(SchemaError):
        with open_writer(tmp_path / "bad.h5") as writer:
            writer.append_episodes(**{**episodes, "lengths": [6, 3, 1, 9]})
    assert list(tmp_path.iterdir()) == []


def test_closing_without_episodes_writes_nothing(tmp_path, open_writer):
    with pytest.raises(DatasetError, match="received no episodes"):
        with open_writer(tmp_path / "empty.h5"):
            pass
    assert list(tmp_path.iterdir()) == []


def test_existing_file_is_kept_unless_overwrite(
    dataset_path, episodes, writer_options, open_writer
):
    before = dataset_path.read_bytes()
    with pytest.raises(FileExistsError, match="already exists; .*--overwrite"):
        open_writer(dataset_path)
    assert dataset_path.read_bytes() == before
    write_dataset(dataset_path, episodes, **writer_options(quality="expert"), overwrite=True)
    assert load(dataset_path).quality == "expert"


def test_missing_folder_is_reported(tmp_path, open_writer):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        open_writer(tmp_path / "no" / "such.h5")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"observations": np.zeros((20, 3, 6), np.float32)}, r"observations of shape \(20, 3, 6\)"),
        ({"actions": np.zeros((20, 3, 2), complex)}, r"actions of dtype complex128"),
        ({"terminations": np.zeros(20, np.int8)}, r"terminations of dtype int8, expected bool"),
        (
            {"rewards": np.full((20, 3), np.nan, np.float32)},
            r"NaN or inf in rewards \(first at row 0",
        ),
        (
            {"states": np.full((20, 54), 1e300)},
            r"NaN or inf in states .* beyond the range of float32",
        ),
        ({"lengths": [6, 3, 0, 11]}, r"episode 2 of length 0"),
        (
            {"lengths": [6, 3, 1, 9]},
            r"rewards of shape \(20, 3\), expected \(19, 3\) \(transitions, agents\)",
        ),
        ({"final_states": np.zeros((3, 54))}, r"episodes/final_states of shape"),
        ({"truncations": np.zeros(20, bool)}, r"episode 0 ending at transition 5 with neither"),
        ({"seeds": [1, 2, 3]}, r"episodes/seed of shape \(3,\)"),
    ],
)
def test_bad_batches_raise_schema_errors(tmp_path, episodes, change, message, open_writer):
    writer = open_writer(tmp_path / "x.h5")
    with pytest.raises(SchemaError, match=message):
        writer.append_episodes(**{**episodes, **change})
    writer.abort()
    assert not writer.temp_path.exists()


def test_flag_inside_an_episode_is_rejected(tmp_path, episodes, open_writer):
    truncations = episodes["truncations"].copy()
    truncations[2] = True
    with pytest.raises(SchemaError, match="at transition 2, which ends no episode"):
        open_writer(tmp_path / "x.h5").append_episodes(**{**episodes, "truncations": truncations})


def test_attribute_names_must_match_the_declared_ones(tmp_path, episodes, open_writer):
    attributes = {"speed": episodes["attributes"]["speed"]}
    with pytest.raises(
        SchemaError, match=r"attributes \['speed'\], but .* \['friction', 'speed'\]"
    ):
        open_writer(tmp_path / "x.h5").append_episodes(**{**episodes, "attributes": attributes})


def test_shift_names_are_fixed_by_the_first_batch(tmp_path, episodes, open_writer):
    writer = open_writer(tmp_path / "x.h5")
    writer.append_episodes(**episodes)
    with pytest.raises(SchemaError, match=r"shift arrays \[\], but the first batch had"):
        writer.append_episodes(**{**episodes, "shift": {}})
    writer.abort()


def test_bad_metadata_fails_at_construction(tmp_path, writer_options, open_writer):
    with pytest.raises(ValueError, match="quality must be one of"):
        open_writer(tmp_path / "x.h5", quality="great")
    with pytest.raises(ValueError, match="behavior_policy must hold only JSON values"):
        open_writer(tmp_path / "x.h5", behavior_policy={"net": object()})
    with pytest.raises(ValueError, match=r"attribute 'speed' has per-step shape \(2,\)"):
        DatasetWriter(
            tmp_path / "x.h5",
            obs_dim=1,
            act_dim=1,
            state_dim=1,
            attribute_shapes={"speed": (2,)},
            **writer_options(),
        )
    assert list(tmp_path.iterdir()) == []


def test_unknown_references_are_stored_as_nan(tmp_path, episodes, writer_options):
    path = write_dataset(tmp_path / "x.h5", episodes, **writer_options(ref_returns=(math.nan, 5.0)))
    dataset = load(path)
    assert math.isnan(dataset.ref_random_return) and dataset.ref_expert_return == 5.0


def test_many_chunks_written_from_uneven_batches_round_trip(
    tmp_path, make_episodes, open_writer, monkeypatch
):
    monkeypatch.setattr(schema, "CHUNK_BYTES", 16384)  # 64 rows of observations per chunk
    lengths = [25] * 13 + [7] * 5 + [40] * 3
    whole = make_episodes(lengths, seed=4)
    bounds = [0, 5, 6, 14, 21]  # batches of 5, 1, 8 and 7 episodes
    with open_writer(tmp_path / "chunks.h5") as writer:
        for first, last in zip(bounds, bounds[1:]):
            writer.append_episodes(**episode_slice(whole, lengths, first, last))
    dataset = load(tmp_path / "chunks.h5")
    with h5py.File(tmp_path / "chunks.h5", "r") as file:
        assert file["observations"].chunks[0] == 64
        assert file["observations"].id.get_num_chunks() == -(-dataset.num_transitions // 64)
    assert dataset.num_transitions == sum(lengths) == 480
    assert np.array_equal(dataset.observations, whole["observations"])
    assert np.array_equal(dataset.states, whole["states"])
    assert np.array_equal(dataset.episodes.final_observations, whole["final_observations"])


def test_caller_may_reuse_its_buffers_after_appending(tmp_path, make_episodes, open_writer):
    first, second = make_episodes([4, 4], seed=1), make_episodes([4, 4], seed=2)
    buffer = first["observations"].copy()
    with open_writer(tmp_path / "reuse.h5") as writer:
        writer.append_episodes(**{**first, "observations": buffer})
        buffer[:] = second["observations"]  # a generator refilling its wave buffer
        writer.append_episodes(**{**second, "observations": buffer})
    stored = load(tmp_path / "reuse.h5").observations
    assert np.array_equal(stored[:8], first["observations"])
    assert np.array_equal(stored[8:], second["observations"])


def test_the_recorded_command_line_names_the_program_without_its_folder(monkeypatch):
    from data_tools.file_format.writer import command_line

    arguments = ["/opt/venv/bin/mcgd", "data", "generate", "mcgd/Spread-v0", "-o", "my file.h5"]
    monkeypatch.setattr("sys.argv", arguments)
    assert command_line() == "mcgd data generate mcgd/Spread-v0 -o 'my file.h5'"
