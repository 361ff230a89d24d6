"""Every user error of the ``mcgd`` command is one stderr line ``mcgd <command>: error: ...``
naming the option or file, with exit code 2, found before any work starts (docs/errors.md);
Ctrl-C is one line with exit code 130."""

import errno
import json
import signal
import subprocess
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

import pytest

from data_tools.common.atomic import NoSpaceError
from mcgd_agent.base.checkpoint import load_checkpoint
from mcgd_agent.commands import train_eval as agent_commands
from mcgd_agent.commands.cli import main

from ..processes import running
from .agent_testing import write_scripted_spread

SLOW_MACHINE_SECONDS = 180
"""How long a signalled command may take to reach its state, and then to stop, on a slow and
busy machine (it takes a few seconds on an idle one)."""
SPREAD = ["--env", "mcgd/Spread-v0"]
EVAL = ["eval", "--policy", "random", *SPREAD, "--episodes", "1", "--seeds", "0"]
TINY_MCGD = [
    "--batch-size", "16", "--eval-every", "0", "--hidden-dim", "16", "--num-heads", "2",
    "--critic-hidden-dim", "16", "--diffusion-steps", "25", "--sampling-steps", "3",
    "--target-sampling-steps", "2", "--num-candidates", "4", "--no-progress",
]  # fmt: skip


def read_only_folder() -> Path:
    """A folder this process cannot write to, even as root (sysfs refuses new files)."""
    folder = Path("/sys")
    try:
        (folder / "mcgd-probe").touch()
    except OSError:
        return folder
    (folder / "mcgd-probe").unlink()
    pytest.skip("no read-only folder on this machine")


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    return write_scripted_spread(tmp_path_factory.mktemp("data") / "spread.h5", 8, seed=0)


@pytest.fixture(scope="module")
def mcgd_run(dataset, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "mcgd"
    assert (
        main(["train", "--dataset", str(dataset), "--out", str(out), "--steps", "1", *TINY_MCGD])
        == 0
    )
    return out


def error_line(capsys, command: str) -> str:
    """The one stderr line, a ``mcgd <command>`` error."""
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"mcgd {command}: error: ")
    return lines[0]


@pytest.fixture
def folder(tmp_path) -> Path:
    """``tmp_path`` with a file ``a-file`` and a folder ``a-folder``."""
    (tmp_path / "a-file").write_text("x")
    (tmp_path / "a-folder").mkdir()
    return tmp_path


@pytest.mark.parametrize(
    ("arguments", "command", "message"),
    [
        (["train", "--dataset", "{tmp}/absent.h5", "--out", "{tmp}/run"], "train",
         "--dataset '{tmp}/absent.h5' does not exist"),
        (["data", "info", "{tmp}/a-folder"], "data", "No dataset file at '{tmp}/a-folder'"),
        (["train", "--dataset", "{data}", "--out", "{tmp}/run", "--config", "{tmp}/a-folder"],
         "train", "--config '{tmp}/a-folder' is a folder"),
        (["data", "import-omar", "{tmp}/a-file", "-o", "{tmp}/x.h5", *SPREAD, "--quality",
          "expert"], "data", "directory '{tmp}/a-file' is a file; pass a folder"),
        ([*EVAL, "--json", "{tmp}/a-folder"], "eval", "--json '{tmp}/a-folder' is a folder"),
        ([*EVAL, "--markdown", "{tmp}/absent/x.md"], "eval",
         "the folder of --markdown '{tmp}/absent/x.md' does not exist"),
        (["train", "--dataset", "{data}", "--out", "{tmp}/a-file"], "train",
         "--out '{tmp}/a-file' cannot be made: '{tmp}/a-file' is a file"),
        (["demo", "--out", "{tmp}/a-file/sub"], "demo", "'{tmp}/a-file' is a file"),
        (["plot", "trajectories", "--policy", "random", *SPREAD, "-o", "{tmp}/a-folder"], "plot",
         "--out '{tmp}/a-folder' is a folder"),
        (["reproduce", "--out", "{tmp}/run", "--report", "{tmp}/absent/results.md"], "reproduce",
         "the folder of --report"),
        (["data", "export-behavior", "{tmp}/absent"], "data", "run '{tmp}/absent' does not exist"),
    ],
)  # fmt: skip
def test_a_bad_path_is_one_line_before_any_work(
    folder, dataset, capsys, arguments, command, message
):
    def fill(text: str) -> str:
        return text.format(tmp=folder, data=dataset)

    before = sorted(folder.iterdir())
    assert main([fill(argument) for argument in arguments]) == 2
    assert fill(message) in error_line(capsys, command)
    assert sorted(folder.iterdir()) == before


@pytest.mark.parametrize(
    ("arguments", "command", "option"),
    [
        (["--json", "{ro}/scores.json"], "eval", "--json"),
        (["--plot", "{ro}/scores.png"], "eval", "--plot"),
    ],
)
def test_an_unwritable_report_is_refused_before_the_evaluation(capsys, arguments, command, option):
    ro = read_only_folder()
    assert main([*EVAL, *(argument.format(ro=ro) for argument in arguments)]) == 2
    line = error_line(capsys, command)
    assert f"{option} '{ro}/scores." in line and f"'{ro}' is not writable" in line


def test_an_unwritable_run_directory_is_refused(dataset, capsys):
    ro = read_only_folder()
    assert main(["train", "--dataset", str(dataset), "--out", f"{ro}/run"]) == 2
    assert f"--out '{ro}/run' cannot be written: '{ro}' is not writable" in error_line(
        capsys, "train"
    )


@pytest.mark.parametrize(
    ("arguments", "command", "message"),
    [
        (["eval", "--policy", "random", *SPREAD, "--episodes", "0"], "eval",
         "--episodes must be at least 1, got 0."),
        (["eval", "--policy", "random", *SPREAD, "--episodes", "ten"], "eval",
         "--episodes 'ten' is not an integer."),
        (["eval", "--policy", "random", *SPREAD, "--torch-threads", "0"], "eval",
         "--torch-threads must be at least 1, got 0."),
        (["data", "generate", "mcgd/Spread-v0", "--quality", "expert", "--episodes", "-3",
          "-o", "x.h5"], "data", "--episodes must be at least 1, got -3."),
        (["data", "generate", "mcgd/Spread-v0", "--quality", "expert", "--episodes", "3",
          "--num-envs", "0", "-o", "x.h5"], "data", "--num-envs must be at least 1, got 0."),
        (["data", "generate", "mcgd/Spread-v0", "--quality", "expert", "--episodes", "3",
          "--seed", "-1", "-o", "x.h5"], "data", "--seed must be at least 0, got -1."),
        (["demo", "--steps", "0"], "demo", "--steps must be at least 1, got 0."),
        (["reproduce", "--gpus-per-run", "inf"], "reproduce",
         "--gpus-per-run must be a finite number, got 'inf'."),
        (["data", "import-omar", ".", "-o", "x.h5", "--env", "mcgd/Spread-v0", "--quality",
          "expert", "--ref-random", "nan"], "data",
         "--ref-random must be a finite number, got 'nan'."),
        (["data", "export-behavior", ".", "--rescore", "-2"], "data",
         "--rescore must be at least 0, got -2."),
    ],
)  # fmt: skip
def test_an_out_of_range_number_is_one_line(capsys, arguments, command, message):
    assert main(arguments) == 2
    assert error_line(capsys, command).endswith(message)


@pytest.mark.parametrize(
    ("arguments", "command", "message"),
    [
        (["nosuchcommand"], "", "invalid choice: 'nosuchcommand'"),
        (["eval", "--policy", "random", "--no-such-option"], "",
         "unrecognized arguments: --no-such-option"),
        (["eval"], "eval", "the following arguments are required: --policy"),
        (["envs", "--family", "fish"], "envs", "invalid choice: 'fish'"),
        (["data", "generate", "mcgd/Nope-v0", "--quality", "expert", "--episodes", "1",
          "-o", "x.h5"], "data", "Unknown environment id 'mcgd/Nope-v0'"),
        (["eval", "--policy", "random", "--env", "mcgd/Nope-v0"], "eval",
         "Unknown environment id 'mcgd/Nope-v0'"),
    ],
)  # fmt: skip
def test_a_bad_command_line_is_one_line_without_usage(capsys, arguments, command, message):
    assert main(arguments) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"mcgd {command}".strip() + ": error: ")
    assert message in lines[0]


def test_huge_seed_ranges_are_refused_without_listing_them(capsys):
    tracemalloc.start()
    try:
        assert main(["eval", "--policy", "random", *SPREAD, "--seeds", "0-100000000"]) == 2
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert "--seeds '0-100000000' names 100000001 seeds" in error_line(capsys, "eval")
    assert peak < 50 * 2**20  # a list of 10^8 seeds would take gigabytes


def test_more_episodes_than_an_evaluation_plays_name_the_options(capsys):
    arguments = ["--episodes", "1000000", "--seeds", "0"]
    assert main(["eval", "--policy", "random", *SPREAD, *arguments]) == 2
    line = error_line(capsys, "eval")
    assert "3 shift(s) x 1 seed(s) x 1000000 episodes is 3000000 episodes" in line
    assert "--episodes" in line and "--seeds" in line and "--shift" in line


def test_a_wrong_type_in_the_config_file_names_the_field(dataset, tmp_path, capsys):
    config = tmp_path / "config.json"
    config.write_text(json.dumps({"steps": "ten", "q_weight": True}))
    arguments = ["--dataset", str(dataset), "--out", str(tmp_path / "run"), "--config", str(config)]
    assert main(["train", *arguments]) == 2
    line = error_line(capsys, "train")
    assert f"config file '{config}': steps must be an int, got 'ten' (str)" in line
    assert "q_weight must be a float, got True (bool)" in line
    assert not (tmp_path / "run").exists()


def test_a_wrong_type_in_a_behavior_config_file_names_the_field(tmp_path, capsys):
    config = tmp_path / "matd3.json"
    config.write_text(json.dumps({"total_steps": 1.5}))
    out = tmp_path / "run"
    assert (
        main(
            ["data", "train-behavior", "mcgd/Spread-v0", "--out", str(out), "--config", str(config)]
        )
        == 2
    )
    assert "total_steps must be an int, got 1.5 (float)" in error_line(capsys, "data")
    assert not out.exists()


def test_an_option_the_algorithm_does_not_read_is_an_error(dataset, tmp_path, capsys):
    arguments = ["--dataset", str(dataset), "--out", str(tmp_path / "run"), "--algo", "bc"]
    assert main(["train", *arguments, "--q-weight", "2", "--steps", "1"]) == 2
    line = error_line(capsys, "train")
    assert "--algo bc does not read --q-weight (read by mcgd, diffusion-ql)" in line
    assert not (tmp_path / "run").exists()


def test_resume_with_another_algorithm_names_the_stored_one(mcgd_run, dataset, capsys):
    arguments = ["--dataset", str(dataset), "--out", str(mcgd_run), "--resume", "--algo", "bc"]
    assert main(["train", *arguments]) == 2
    assert f"'{mcgd_run}' holds a 'mcgd' run; resume it with --algo mcgd" in error_line(
        capsys, "train"
    )


def test_export_of_a_folder_that_is_no_behavior_run_is_an_error(tmp_path, capsys):
    assert main(["data", "export-behavior", str(tmp_path), "--to", str(tmp_path / "out")]) == 2
    assert f"'{tmp_path}' is not a train-behavior run" in error_line(capsys, "data")


def test_resume_of_a_behavior_run_that_does_not_exist_is_an_error(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["data", "train-behavior", "mcgd/Spread-v0", "--out", str(out), "--resume"]) == 2
    assert "--resume: " in error_line(capsys, "data") and not out.exists()


@pytest.mark.parametrize(
    ("error", "message"),
    [
        (NoSpaceError("scores.json"), "no space left on device writing 'scores.json'"),
        (OSError(errno.EDQUOT, "Disk quota exceeded", "runs"), "'runs': Disk quota exceeded"),
        (PermissionError(errno.EACCES, "Permission denied", "x.h5"), "'x.h5': Permission denied"),
        (OSError(errno.EROFS, "Read-only file system", "x.h5"), "'x.h5': Read-only file system"),
        (FileExistsError(errno.EEXIST, "File exists", "x.h5"), "'x.h5': File exists"),
        (FileNotFoundError(errno.ENOENT, "No such file or directory", "a.h5"),
         "'a.h5': No such file or directory; check the path"),
        (MemoryError("Unable to allocate 40.2 GiB"), "out of memory (Unable to allocate 40.2 GiB)"),
        (ValueError("a bad value."), "a bad value."),
    ],
)  # fmt: skip
def test_the_users_os_and_memory_errors_are_one_line(monkeypatch, capsys, error, message):
    def fail(args):
        raise error

    monkeypatch.setattr(agent_commands, "_evaluate", fail)
    assert main(EVAL) == 2
    assert message in error_line(capsys, "eval")


@pytest.mark.parametrize(
    "error", [OSError(errno.EIO, "Input/output error", "x"), RuntimeError("a bug")]
)
def test_an_internal_error_keeps_its_traceback(monkeypatch, error):
    def fail(args):
        raise error

    monkeypatch.setattr(agent_commands, "_evaluate", fail)
    with pytest.raises(type(error)):
        main(EVAL)


def test_ctrl_c_in_a_command_is_one_line_and_exit_130(monkeypatch, capsys):
    def interrupt(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(agent_commands, "_evaluate", interrupt)
    assert main(EVAL) == 130
    assert capsys.readouterr().err == "mcgd eval: interrupted; finished files are kept.\n"


def interrupted(
    arguments: list[str],
    cwd: Path,
    after: float,
    until: Callable[[int], bool],
    signal_number: int = signal.SIGINT,
) -> tuple[int, str]:
    """Runs ``mcgd arguments`` in ``cwd``, sends ``signal_number`` (SIGINT: Ctrl-C) once ``after``
    seconds have passed and
    ``until(pid)`` holds, and returns the exit code and stderr. Waiting on ``until`` rather than
    on time alone keeps the signal out of the interpreter's own start-up, which no program can
    catch, on a loaded machine. The command runs in a session of its own, and whatever of it is
    still running when this returns or fails (a timeout included) is killed."""
    command = [sys.executable, "-m", "mcgd_agent.commands.cli", *arguments]
    with running(
        command, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    ) as process:
        time.sleep(after)
        deadline = time.perf_counter() + SLOW_MACHINE_SECONDS
        while process.poll() is None and not until(process.pid):
            assert time.perf_counter() < deadline, f"mcgd {arguments[0]} never reached the state"
            time.sleep(0.1)
        process.send_signal(signal_number)
        _, err = process.communicate(timeout=SLOW_MACHINE_SECONDS)
        return process.returncode, err


def test_ctrl_c_while_generate_writes_leaves_no_partial_file(tmp_path):
    arguments = ["data", "generate", "mcgd/Spread-v0", "--quality", "expert"]
    arguments += ["--episodes", "1000000", "-o", "big.h5", "--quiet"]
    code, err = interrupted(arguments, tmp_path, 0.5, until=lambda pid: any(tmp_path.iterdir()))
    assert (code, err) == (130, "mcgd data: interrupted; finished files are kept.\n")
    assert list(tmp_path.iterdir()) == []


def is_loading_torch(pid: int) -> bool:
    """Whether process ``pid`` has begun to load torch's library: ``mcgd`` is then inside its
    command, importing what training needs. A process that has just exited has not."""
    try:
        return "libtorch" in Path(f"/proc/{pid}/maps").read_text()
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs Linux's /proc")
def test_ctrl_c_during_the_start_of_train_is_one_line(dataset, tmp_path):
    arguments = ["train", "--dataset", str(dataset), "--out", "run", "--no-progress"]
    code, err = interrupted(arguments, tmp_path, 0.0, until=is_loading_torch)
    assert code == 130
    assert len(err.strip().splitlines()) == 1 and "interrupted" in err
    assert not (tmp_path / "run" / "checkpoint.pt").exists()


def test_sigterm_while_generate_writes_leaves_no_partial_file(tmp_path):
    arguments = ["data", "generate", "mcgd/Spread-v0", "--quality", "expert"]
    arguments += ["--episodes", "1000000", "-o", "big.h5", "--quiet"]
    code, err = interrupted(
        arguments, tmp_path, 0.5, lambda pid: any(tmp_path.iterdir()), signal.SIGTERM
    )
    assert (code, err) == (143, "mcgd data: terminated; finished files are kept.\n")
    assert list(tmp_path.iterdir()) == []


def test_sigterm_during_training_writes_the_checkpoint(dataset, tmp_path):
    run = tmp_path / "run"
    arguments = ["train", "--dataset", str(dataset), "--out", "run", "--no-progress"]
    arguments += ["--algo", "bc", "--steps", "1000000", "--log-every", "1", "--eval-every", "0"]
    code, err = interrupted(
        arguments, tmp_path, 0.0, lambda pid: (run / "progress.jsonl").exists(), signal.SIGTERM
    )
    assert code == 143
    assert err.startswith("mcgd train: terminated at step ") and "checkpoint saved" in err
    step = int(err.split("at step ")[1].split(";")[0])
    assert load_checkpoint(run)["step"] == step >= 1
