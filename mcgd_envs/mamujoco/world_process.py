"""Worlds stepped in a child process, for :class:`~mcgd_envs.mamujoco.worlds.MujocoWorlds`
with ``processes=2``.

``mj_step`` releases the GIL, but every world also needs Python between two calls (writing its
controls, copying its state out), for which two threads hand the GIL to each other; a child
process has a GIL of its own, holds its worlds' ``MjData`` and steps them while the parent steps
the others.

The parent keeps the generators and draws the reset noise, and holds a copy of every model with
the same attributes, so the child only ever runs :class:`MujocoWorlds` methods on the numbers
it is sent, and its worlds follow the very trajectory they would follow in the parent.
Controls go in and the physics rows come back through shared memory; every job is one message
on a pipe and one answer: the exception it raised if it failed, and what it returned; a waiting
side polls the pipe for a moment before it sleeps (``SPIN_SECONDS``).
"""

from __future__ import annotations

import multiprocessing
import pickle
import sys
import time
from multiprocessing import shared_memory
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from mcgd_envs.mamujoco.tasks import Task

_ADVANCE = b"advance"
_ADVANCE_AND_STAY_READY = b"advance, stay ready"
SPIN_SECONDS = 0.002
"""How long a side polls the pipe before it sleeps in ``recv``: on these VMs a sleeping process
takes 50-150 us to wake, a tenth of a 64-world HalfCheetah step. The parent polls while it
waits for the child's answer (it has nothing else to do). The child polls for the next job only
when the parent asked it to stay ready: a polling child holds the second core, which the
caller's own work between two steps (a torch forward pass on two threads) may need; it made
such a loop 4x slower."""


def _start_method() -> str:
    """``fork`` on Linux: it starts in milliseconds and does not re-import the user's main
    module (``spawn`` would, and needs an ``if __name__ == "__main__":`` guard there); the
    child runs only MuJoCo and small numpy copies, no BLAS or torch. ``spawn`` elsewhere
    (macOS's system libraries do not survive a fork)."""
    return "fork" if sys.platform.startswith("linux") else "spawn"


class WorldProcess:
    """``num_worlds`` worlds of ``task`` in a child process.

    Args:
        task: the task.
        num_worlds: worlds in the child, numbered ``0 .. num_worlds - 1`` here.
        nu: controls per world.
        physics_size: length of a world's physics vector.
        worlds_class: the class the child builds its worlds with
            (:class:`~mcgd_envs.mamujoco.worlds.MujocoWorlds`, which starts this process, so
            this module never imports it).
    """

    def __init__(self, task: Task, num_worlds: int, nu: int, physics_size: int, worlds_class: type):
        sizes = (num_worlds * nu, num_worlds * physics_size, num_worlds)
        self._memory = shared_memory.SharedMemory(create=True, size=8 * sum(sizes))
        self._ctrl, self._physics, self._forward = _shared_arrays(
            self._memory, num_worlds, nu, physics_size
        )
        context = multiprocessing.get_context(_start_method())
        self._connection, child_end = context.Pipe()
        self._process = context.Process(
            target=_serve,
            args=(child_end, worlds_class, task, num_worlds, nu, physics_size, self._memory.name),
            name="mujoco-worlds",
            daemon=True,
        )
        self._process.start()
        child_end.close()
        self._closed = False

    def start_advance(
        self, ctrl: np.ndarray, stay_ready: bool = False, moving: np.ndarray | None = None
    ) -> None:
        """Starts :meth:`MujocoWorlds.advance` of the child's worlds with ``ctrl (W, nu)``
        (of the worlds of ``moving``, ``bool (W,)``, where given); :meth:`wait` for it.
        ``stay_ready``: the next job follows at once, so the child polls for it afterwards
        instead of sleeping (``SPIN_SECONDS``)."""
        self._ctrl[:] = ctrl
        if moving is not None:
            self._send(_message("advance_worlds", moving))
        else:
            self._send(_ADVANCE_AND_STAY_READY if stay_ready else _ADVANCE)

    def reset_to(self, worlds: list[int], qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Starts :meth:`MujocoWorlds.reset_to` in the child; :meth:`wait` for it."""
        self._send(_message("reset_to", worlds, qpos, qvel))

    def set_attributes(self, worlds: np.ndarray, values: dict[str, np.ndarray]) -> None:
        """:meth:`MujocoWorlds.set_attributes` in the child (values already checked)."""
        self._send(_message("set_attributes", worlds, values))
        self.wait(None, None)

    def data_copies(self) -> list:
        """:meth:`MujocoWorlds.data_copies` of the child's worlds."""
        self._send(_message("data_copies"))
        return self.wait(None, None)

    def load_datas(self, datas: list) -> None:
        """:meth:`MujocoWorlds.load_datas` of the child's worlds."""
        self._send(_message("load_datas", datas))
        self.wait(None, None)

    def wait(self, physics: np.ndarray | None, forward_positions: np.ndarray | None) -> Any:
        """Waits for the job started last and copies the child's ``physics (W, size)`` and
        ``forward_positions (W,)`` into the given arrays.

        Returns:
            what the job returned (``None`` but for :meth:`data_copies`).

        Raises:
            Exception: the job's own exception, raised again here.
            RuntimeError: the child process died.
        """
        _poll(self._connection, SPIN_SECONDS)
        try:
            error, value = self._connection.recv()
        except EOFError:
            raise self._ended_error() from None
        if error is not None:
            raise error
        if physics is not None:
            physics[:] = self._physics
            forward_positions[:] = self._forward
        return value

    def _send(self, message: bytes) -> None:
        try:
            self._connection.send_bytes(message)
        except OSError:  # BrokenPipeError
            raise self._ended_error() from None

    def _ended_error(self) -> RuntimeError:
        self._process.join(timeout=1)
        return RuntimeError(
            "the child process stepping half of the MuJoCo worlds ended unexpectedly "
            f"(exit code {self._process.exitcode}); create the environment with "
            "processes=1 to step every world in this process."
        )

    def close(self) -> None:
        """Ends the child and frees the shared memory (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._connection.send_bytes(_message("close"))
        except OSError:  # the child is gone already
            pass
        self._process.join(timeout=5)
        if self._process.is_alive():
            self._process.kill()
        self._connection.close()
        self._ctrl = self._physics = self._forward = None  # views into the memory
        self._memory.close()
        self._memory.unlink()


def _shared_arrays(
    memory: shared_memory.SharedMemory, num_worlds: int, nu: int, physics_size: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``ctrl (W, nu)``, ``physics (W, physics_size)`` and ``forward (W,)`` in ``memory``."""
    ctrl = np.ndarray((num_worlds, nu), np.float64, memory.buf)
    physics = np.ndarray((num_worlds, physics_size), np.float64, memory.buf, offset=ctrl.nbytes)
    forward = np.ndarray((num_worlds,), np.float64, memory.buf, ctrl.nbytes + physics.nbytes)
    return ctrl, physics, forward


def _poll(connection: Connection, seconds: float) -> None:
    """Returns once ``connection`` has something to read, or after ``seconds``."""
    deadline = time.perf_counter() + seconds
    while not connection.poll() and time.perf_counter() < deadline:
        pass


def _message(*parts: Any) -> bytes:
    return pickle.dumps(parts)


def _serve(
    connection: Connection,
    worlds_class: type,
    task: Task,
    num_worlds: int,
    nu: int,
    physics_size: int,
    name: str,
) -> None:
    """The child: runs the jobs the parent sends until ``close``, on ``worlds_class(task,
    num_worlds)``."""
    memory = shared_memory.SharedMemory(name=name)  # the parent unlinks it
    ctrl, physics, forward = _shared_arrays(memory, num_worlds, nu, physics_size)
    worlds = worlds_class(task, num_worlds)
    stay_ready = False
    while True:
        if stay_ready:
            _poll(connection, SPIN_SECONDS)
        try:
            message = connection.recv_bytes()
        except EOFError:  # the parent is gone
            break
        stay_ready = message == _ADVANCE_AND_STAY_READY
        advance = stay_ready or message == _ADVANCE
        command, *arguments = (None,) if advance else pickle.loads(message)
        if command == "close":
            break
        error = value = None
        try:
            if advance:
                worlds.advance(ctrl)
            elif command == "advance_worlds":
                worlds.advance(ctrl, *arguments)
            elif command == "set_attributes":
                child_worlds, values = arguments
                worlds.set_attributes(child_worlds, **values)
            else:  # reset_to, data_copies, load_datas
                value = getattr(worlds, command)(*arguments)
            physics[:] = worlds.physics
            forward[:] = worlds.forward_positions
        except Exception as exception:  # handed to the parent, which raises it
            error = exception
        connection.send((error, value))
    del ctrl, physics, forward
    memory.close()
