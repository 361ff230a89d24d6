"""What a user's policy does wrong: what it *is* or *returns* is one ``ValueError`` line naming
the policy and the fix; what its own code raises is a ``PolicyCodeError`` that keeps the
traceback of that code and none of the harness's frames."""

import io
import sys
import textwrap

import numpy as np
import pytest

from mcgd_agent.commands.cli import main
from mcgd_envs.evaluation import evaluate_under_shifts
from mcgd_envs.policies import EnvInfo, PolicyCodeError, RandomPolicy, batched_act, resolve_policy

SPREAD = EnvInfo.of("mcgd/Spread-v0")
OBSERVATIONS = np.zeros((1, 3, SPREAD.obs_dim))

ACT_BATCH_ZEROS = "        return np.zeros((len(observations), 3, 2))\n"


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    """Writes a module ``user_policy_<n>.py`` of the given source and returns its name."""
    monkeypatch.syspath_prepend(str(tmp_path))
    written = []

    def write(source: str) -> str:
        name = f"user_policy_{len(written)}"
        (tmp_path / f"{name}.py").write_text(textwrap.dedent(source))
        written.append(name)
        return name

    yield write
    for name in written:
        sys.modules.pop(name, None)


def policy_class(reset: str = "reset(self, seed=None)", act: str = ACT_BATCH_ZEROS) -> str:
    """The source of a module with a class ``P`` acting with ``act`` (its body)."""
    return (
        "import numpy as np\n\n\nclass P:\n"
        "    def __init__(self, env):\n        pass\n\n"
        f"    def {reset}:\n        pass\n\n"
        "    def act_batch(self, observations, states=None):\n" + act
    )


def test_a_module_with_a_syntax_error_is_one_line_naming_file_and_line(user_module):
    name = user_module("def broken(:\n    pass\n")
    with pytest.raises(ValueError) as error:
        resolve_policy(f"{name}:P", SPREAD)
    assert f"{name}.py line 1: " in str(error.value) and "\n" not in str(error.value)


def test_an_error_while_importing_the_module_keeps_its_traceback(user_module):
    name = user_module("import numpy\n\nvalue = undefined_name\n")
    with pytest.raises(PolicyCodeError) as error:
        resolve_policy(f"{name}:P", SPREAD)
    trace = error.value.user_traceback
    assert f'{name}.py", line 3, in <module>' in trace
    assert "NameError: name 'undefined_name' is not defined" in trace
    assert "importlib" not in trace and "mcgd_envs" not in trace


def test_a_factory_that_raises_keeps_its_traceback(user_module):
    name = user_module("def make(env):\n    raise RuntimeError('no weights file')\n")
    with pytest.raises(PolicyCodeError, match=r"raised RuntimeError in .*make\(env\)") as error:
        resolve_policy(f"{name}:make", SPREAD)
    assert "line 2, in make" in error.value.user_traceback


def test_a_reset_without_seed_is_refused_before_any_episode(user_module):
    name = user_module(policy_class(reset="reset(self)"))
    with pytest.raises(
        ValueError, match=r"its reset\(\) cannot be called .* reset\(self, seed=None\)"
    ):
        resolve_policy(f"{name}:P", SPREAD)


def test_an_act_batch_without_states_is_refused(user_module):
    source = policy_class().replace(
        "act_batch(self, observations, states=None)", "act_batch(self, observations)"
    )
    name = user_module(source)
    with pytest.raises(ValueError, match=r"define act_batch\(self, observations, states=None\)"):
        resolve_policy(f"{name}:P", SPREAD)


def test_act_batch_returning_a_dict_names_the_policy_and_the_shape(user_module):
    name = user_module(policy_class(act="        return {'agent_0': 1.0}\n"))
    act = batched_act(resolve_policy(f"{name}:P", SPREAD), SPREAD, f"{name}:P")
    with pytest.raises(ValueError) as error:
        act(OBSERVATIONS, None)
    assert str(error.value) == (
        f"policy '{name}:P': act_batch returned a dict, not an array of floats of shape "
        "(1, 3, 2); return a numpy array of that shape."
    )


def test_act_returning_a_word_for_an_agent_names_the_agent():
    class Words:  # acts one world at a time
        def reset(self, seed=None):
            pass

        def act(self, observations):
            return {agent: "left" for agent in observations}

    act = batched_act(Words(), SPREAD, "words")
    with pytest.raises(ValueError, match=r"act for 'agent_0' returned a str, not .* \(2,\)"):
        act(OBSERVATIONS, None)


def test_a_value_error_inside_act_batch_is_the_users_traceback(user_module):
    name = user_module(policy_class(act="        raise ValueError('my own bug')\n"))
    policy = resolve_policy(f"{name}:P", SPREAD)
    with pytest.raises(PolicyCodeError) as error:
        evaluate_under_shifts("mcgd/Spread-v0", policy, ["none"], episodes=1, seeds=[0])
    assert isinstance(error.value.error, ValueError)
    trace = error.value.user_traceback
    assert trace.splitlines()[1].endswith("line 12, in act_batch")
    assert trace.splitlines()[-1] == "ValueError: my own bug"
    assert "mcgd_envs" not in trace


def test_the_command_prints_the_users_traceback_then_one_line(user_module, capsys):
    name = user_module(policy_class(act="        raise ValueError('my own bug')\n"))
    arguments = ["--env", "mcgd/Spread-v0", "--episodes", "1", "--seeds", "0"]
    assert main(["eval", "--policy", f"{name}:P", *arguments, "--shift", "none"]) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[0] == "Traceback (most recent call last):"
    assert f"{name}.py" in lines[1] and "ValueError: my own bug" in lines
    assert lines[-1] == (
        f"mcgd eval: error: policy '{name}:P' raised ValueError in act_batch (its traceback is "
        "above); fix the policy's code."
    )
    assert not any("mcgd_envs" in line or "mcgd_agent" in line for line in lines[:-1])


def test_an_evaluation_shows_its_progress_on_a_terminal(monkeypatch):
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    policy = RandomPolicy(SPREAD)
    evaluate_under_shifts("mcgd/Spread-v0", policy, ["none", "dropout"], 3, [0], progress=True)
    assert "6/6" in terminal.getvalue() and "episode" in terminal.getvalue()


def test_an_evaluation_without_progress_writes_nothing(monkeypatch, capsys):
    policy = RandomPolicy(SPREAD)
    evaluate_under_shifts("mcgd/Spread-v0", policy, ["none"], 2, [0], progress=False)
    assert capsys.readouterr().err == ""
