"""Where trials run: in this process, in a pool of local processes, or as Ray tasks.

Every executor takes the same :class:`Task` objects and yields ``(key, record)`` pairs as
trials finish (in any order). A task carries everything its trial depends on (configuration,
seed, placement), so the records are the same whichever executor and however many workers run
them; each worker process keeps one :class:`~sct_sim.trials.runner.TrialRunner` per
configuration and reuses it across tasks (loading a scenario costs more than a reset).

Ray is optional (``pip install 'sct_sim[ray]'``) and imported only by :class:`RayExecutor`.
"""

from __future__ import annotations

import logging
import os
import socket
from collections import OrderedDict
from collections.abc import Hashable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import get_context
from typing import TYPE_CHECKING, Any, Protocol

from sct_sim.errors import InvalidInputError, MissingExtraError, SctSimError, check_int

if TYPE_CHECKING:
    from sct_sim.trials.episodes import EpisodeOutputs
    from sct_sim.trials.runner import TrialConfig, TrialRunner

#: Executor names accepted by :func:`make_executor`.
EXECUTORS = ("pool", "ray")
#: Tasks kept in flight per worker: enough to keep workers busy, few enough that a huge sweep
#: is streamed instead of submitted at once.
IN_FLIGHT_PER_WORKER = 4
#: Runners a worker keeps (one per configuration; a sweep uses (SCTs + 1) x users of them).
MAX_RUNNERS = 16


@dataclass(frozen=True)
class Task:
    """One trial to run: ``key`` comes back with its record; ``episodes``: where its episode,
    video and plot go (none by default)."""

    key: Hashable
    config: TrialConfig
    seed: int
    object_xy: tuple[float, float] | None = None
    episodes: EpisodeOutputs | None = None


_RUNNERS: OrderedDict[TrialConfig, TrialRunner] = OrderedDict()


def run_task(task: Task) -> tuple[Hashable, dict[str, Any]]:
    """Run one task in this process (the function every executor's workers call)."""
    # Imported here: ``sct-sim sweep --help`` reads EXECUTORS without MuJoCo and mink.
    from sct_sim.trials.episodes import EpisodeWriter, trial_meta
    from sct_sim.trials.runner import TrialRunner

    key = task.config.runner_key()
    runner = _RUNNERS.get(key)
    if runner is None:
        runner = _RUNNERS[key] = TrialRunner(key)
        while len(_RUNNERS) > MAX_RUNNERS:
            _RUNNERS.popitem(last=False)
    else:
        _RUNNERS.move_to_end(key)
    object_xy = task.object_xy if task.object_xy is not None else task.config.object_xy
    observer = EpisodeWriter(task.episodes, trial_meta(task.config)) if task.episodes else None
    return task.key, runner.run(task.seed, object_xy, observer)


def available_cpus() -> int:
    """CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class Executor(Protocol):
    """What a run of trials needs of an executor."""

    workers: int

    def run(self, tasks: Iterable[Task]) -> Iterator[tuple[Hashable, dict[str, Any]]]:
        """Run the tasks; yield ``(key, record)`` as each finishes."""
        ...

    def close(self) -> None:
        """Release the workers."""
        ...


class SerialExecutor:
    """Runs the tasks one after the other in this process."""

    workers = 1

    def run(self, tasks: Iterable[Task]) -> Iterator[tuple[Hashable, dict[str, Any]]]:
        for task in tasks:
            yield run_task(task)

    def close(self) -> None:
        pass


def _streamed(submit, done_of, tasks: Iterable[Task], limit: int) -> Iterator[Any]:
    """Keep at most ``limit`` tasks submitted; yield finished handles' results in turn."""
    it = iter(tasks)
    pending: list[Any] = []
    exhausted = False
    while True:
        while not exhausted and len(pending) < limit:
            task = next(it, None)
            if task is None:
                exhausted = True
            else:
                pending.append(submit(task))
        if not pending:
            return
        finished, pending = done_of(pending)
        yield from finished


class PoolExecutor:
    """A pool of ``workers`` local processes (spawned: no fork of a process holding MuJoCo or
    threads)."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"))

    def run(self, tasks: Iterable[Task]) -> Iterator[tuple[Hashable, dict[str, Any]]]:
        def done_of(pending: list[Future]) -> tuple[list, list[Future]]:
            finished, rest = wait(pending, return_when=FIRST_COMPLETED)
            return [f.result() for f in finished], list(rest)

        submit = lambda task: self._pool.submit(run_task, task)  # noqa: E731
        return _streamed(submit, done_of, tasks, IN_FLIGHT_PER_WORKER * self.workers)

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise MissingExtraError(
            "the ray executor needs Ray, which is not installed: pip install 'sct_sim[ray]'"
        ) from None
    return ray


#: Seconds to wait for a Ray head's port to answer before giving up (Ray itself retries for
#: minutes against an address where nothing listens).
RAY_CONNECT_TIMEOUT_S = 10.0


def _check_reachable(address: str) -> None:
    """Refuse a ``HOST:PORT`` cluster address whose port does not accept a connection, in one
    line and within :data:`RAY_CONNECT_TIMEOUT_S`; other forms (``auto``, ``ray://``) are left
    to Ray."""
    host, sep, port = address.rpartition(":")
    if not sep or not host or "://" in address or not port.isdigit():
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)),
                                 timeout=RAY_CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise InvalidInputError(
            f"--ray-address {address}: no Ray cluster answers there ({reason}); start one "
            "with 'ray start --head --port=PORT'"
        ) from None


class RayExecutor:
    """Trials as Ray tasks (one CPU each).

    Args:
        workers: CPUs of the local Ray started when ``address`` is None (``ray.init(num_cpus=
            workers)``); with an address, the cluster's CPUs decide and ``workers`` only bounds
            the tasks in flight.
        address: An existing Ray cluster (``ray start --head`` prints it), or None.

    A Ray already initialized in this process (by the caller) is used as it is and left running.
    """

    def __init__(self, workers: int, address: str | None = None) -> None:
        ray = self._ray = _import_ray()
        self._owned = not ray.is_initialized()
        if self._owned:
            kwargs: dict[str, Any] = {
                "include_dashboard": False,
                "log_to_driver": False,  # workers print nothing a user needs
                "logging_level": logging.WARNING,  # not Ray's start-up notices
            }
            if address:
                _check_reachable(address)
                ray.init(address=address, **kwargs)
            else:
                ray.init(num_cpus=workers, **kwargs)
        cpus = int(ray.cluster_resources().get("CPU", workers))
        self.workers = max(1, cpus if address else min(workers, cpus))
        self._remote = ray.remote(num_cpus=1)(run_task)

    def run(self, tasks: Iterable[Task]) -> Iterator[tuple[Hashable, dict[str, Any]]]:
        ray = self._ray

        def done_of(pending: list) -> tuple[list, list]:
            finished, rest = ray.wait(pending, num_returns=1)
            try:
                return ray.get(finished), rest
            except ray.exceptions.RayTaskError as exc:
                # A worker's own one-line error, not Ray's wrapped traceback.
                if isinstance(exc.cause, SctSimError):
                    raise exc.cause from None
                raise

        return _streamed(self._remote.remote, done_of, tasks, IN_FLIGHT_PER_WORKER * self.workers)

    def close(self) -> None:
        if self._owned and self._ray.is_initialized():
            self._ray.shutdown()


def make_executor(kind: str = "pool", workers: int = 1, address: str | None = None) -> Executor:
    """An executor by name: ``"pool"`` (1 worker: this process) or ``"ray"``.

    Raises:
        InvalidInputError: On an unknown name, a worker count < 1, or an address for the pool.
        MissingExtraError: For ``"ray"`` when Ray is not installed.
    """
    if kind not in EXECUTORS:
        raise InvalidInputError(
            f"unknown executor {kind!r}; valid executors: {', '.join(EXECUTORS)}"
        )
    check_int("workers", workers, 1)
    if kind == "ray":
        return RayExecutor(workers, address)
    if address:
        raise InvalidInputError("a Ray address needs the ray executor")
    return SerialExecutor() if workers == 1 else PoolExecutor(workers)


__all__ = [
    "EXECUTORS",
    "Executor",
    "PoolExecutor",
    "RayExecutor",
    "SerialExecutor",
    "Task",
    "available_cpus",
    "make_executor",
    "run_task",
]
