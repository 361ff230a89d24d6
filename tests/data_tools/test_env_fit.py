"""Data must fit the environment it names: a registered id, the env's agent count and its
observation, action and state sizes; loading, validation and OMAR import refuse data that does
not, naming the file, the sizes and the fix."""

import numpy as np
import pytest

from data_tools import EnvMismatchError, import_omar, load, validate, write_dataset
from data_tools.file_format.errors import REGENERATE_HINT
from mcgd_agent.commands.cli import main


@pytest.fixture
def short_observations(tmp_path, episodes, writer_options):
    """A Spread file whose observations have 17 values per agent instead of 18."""
    cut = {
        **episodes,
        "observations": episodes["observations"][..., :17],
        "final_observations": episodes["final_observations"][..., :17],
    }
    return write_dataset(tmp_path / "spread.h5", cut, **writer_options())


def test_observations_of_17_for_spread_are_refused_by_load_and_validate(short_observations):
    expected = (
        f"'{short_observations}' has observations of 17 per agent where mcgd/Spread-v0 "
        f"observes 18. {REGENERATE_HINT}"
    )
    for check in (load, lambda path: load(path, in_memory=False), validate):
        with pytest.raises(EnvMismatchError) as raised:
            check(short_observations)
        assert str(raised.value) == expected


def test_validate_command_prints_the_mismatch_as_one_line(capsys, short_observations):
    code = main(["data", "validate", str(short_observations)])
    captured = capsys.readouterr()
    assert code != 0 and captured.out == ""
    assert captured.err.count("\n") == 1
    assert "observations of 17 per agent where mcgd/Spread-v0 observes 18" in captured.err


def test_every_differing_size_is_named(tmp_path, episodes, writer_options):
    path = write_dataset(
        tmp_path / "cheetah.h5", episodes, **writer_options(env_id="mcgd/HalfCheetah-2x3-v0")
    )
    with pytest.raises(EnvMismatchError) as raised:
        validate(path)
    assert str(raised.value) == (
        f"'{path}' has 3 agents where mcgd/HalfCheetah-2x3-v0 has 2, observations of 18 per "
        "agent where mcgd/HalfCheetah-2x3-v0 observes 12, actions of 2 per agent where "
        "mcgd/HalfCheetah-2x3-v0 takes 3, states of 54 values where mcgd/HalfCheetah-2x3-v0's "
        f"state has 17. {REGENERATE_HINT}"
    )


def test_an_unknown_env_id_is_refused(tmp_path, episodes, writer_options):
    path = write_dataset(tmp_path / "x.h5", episodes, **writer_options(env_id="mcgd/Nowhere-v0"))
    with pytest.raises(
        EnvMismatchError,
        match=r"x\.h5' names an environment this suite does not have: Unknown environment id "
        r"'mcgd/Nowhere-v0'\.",
    ):
        validate(path)


def test_env_kwargs_the_env_does_not_take_are_refused(tmp_path, episodes, writer_options):
    options = writer_options(env_kwargs={"no_such_option": 1})
    path = write_dataset(tmp_path / "x.h5", episodes, **options)
    with pytest.raises(
        EnvMismatchError, match=r"names mcgd/Spread-v0 with env_kwargs \{'no_such_option': 1\}"
    ):
        load(path)


def test_spread_omar_data_imported_as_tag_is_refused_before_writing(tmp_path):
    folder = tmp_path / "simple_spread"
    folder.mkdir()
    rng = np.random.default_rng(0)
    steps = rng.normal(size=(2, 26, 3, 18))  # 2 episodes of 25 steps of Spread's 3 agents
    for i in range(3):
        np.save(folder / f"obs_{i}.npy", steps[:, :-1, i].reshape(50, 18))
        np.save(folder / f"next_obs_{i}.npy", steps[:, 1:, i].reshape(50, 18))
        np.save(folder / f"acs_{i}.npy", rng.uniform(-1, 1, size=(50, 2)))
        np.save(folder / f"rews_{i}.npy", np.zeros(50))
        np.save(folder / f"dones_{i}.npy", np.zeros(50))
    output = tmp_path / "out" / "tag.h5"
    output.parent.mkdir()
    with pytest.raises(EnvMismatchError) as raised:
        import_omar(folder, output, env_id="mcgd/Tag-v0", quality="expert")
    assert str(raised.value) == (
        f"'{folder}' has observations of 18 per agent where mcgd/Tag-v0 observes 16, states of "
        "54 values where mcgd/Tag-v0's state has 48. Pass the environment the data was recorded "
        "in as --env ('mcgd envs' lists them)."
    )
    assert list(output.parent.iterdir()) == []
    assert (
        load(import_omar(folder, output, env_id="mcgd/Spread-v0", quality="expert")).obs_dim == 18
    )
