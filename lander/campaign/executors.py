"""Where a campaign's runs execute: processes on this machine, or a Ray cluster.

Both call the same :meth:`RunContext.run` with the same (cell, seed), so the per-run results are
identical whichever executes them.  Both ship the cells once per worker (a process pool's
initializer; a Ray actor's constructor, from one object in Ray's store), send each run as two
integers, and yield records as runs finish, in any order.  Ray is imported only here, only when
asked for: it is an optional extra (``pip install 'lander[ray]'``).
"""

from __future__ import annotations

import logging
import multiprocessing
import os
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, Protocol

from lander.campaign.runs import CellRef, RunContext

Task = tuple[int, int]  # (cell index, seed)


class Executor(Protocol):
    name: str

    def run(self, cells: list[CellRef], tasks: list[Task]) -> Iterator[dict[str, Any]]:
        """Records as their runs finish."""
        ...


class ExecutorError(Exception):
    pass


# ---------------------------------------------------------------------- local processes
_context: RunContext | None = None


def _init_worker(cells: list[CellRef], record_dir: str | None) -> None:
    global _context
    _context = RunContext(cells, record_dir)
    _context.warm_up()


def _run_in_worker(task: Task) -> dict[str, Any]:
    assert _context is not None
    return _context.run(*task)


class LocalExecutor:
    """``jobs`` processes on this machine (one run in this process when ``jobs`` is 1)."""

    name = "local"

    def __init__(self, jobs: int | None = None, record_dir: str | None = None) -> None:
        self.jobs = max(1, jobs or os.cpu_count() or 1)
        self.record_dir = record_dir

    def run(self, cells: list[CellRef], tasks: list[Task]) -> Iterator[dict[str, Any]]:
        if not tasks:
            return
        if self.jobs == 1:
            context = RunContext(cells, self.record_dir)
            for task in tasks:
                yield context.run(*task)
            return
        # Compile (or load) perception's kernels here first: the workers then load the cache
        # instead of each compiling for ~12 s on a machine's first run.
        RunContext(cells[:1]).warm_up()
        ctx = multiprocessing.get_context("forkserver")
        with ProcessPoolExecutor(
            max_workers=self.jobs, mp_context=ctx, initializer=_init_worker, initargs=(cells, self.record_dir)
        ) as pool:
            # a few runs queued per worker, not all: a kill loses only what is in flight
            pending: set[Future[dict[str, Any]]] = set()
            queue = iter(tasks)
            for task in queue:
                pending.add(pool.submit(_run_in_worker, task))
                if len(pending) >= 2 * self.jobs:
                    break
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    yield future.result()  # RunContext.run never raises: failures are records
                    nxt = next(queue, None)
                    if nxt is not None:
                        pending.add(pool.submit(_run_in_worker, nxt))


# ---------------------------------------------------------------------- Ray
class RayExecutor:
    """Ray tasks on a cluster: ``address`` is ``auto`` (a cluster started with ``ray start``), a
    ``host:port``, or ``local`` (a private cluster of ``jobs`` CPUs in this process)."""

    name = "ray"

    def __init__(self, address: str = "auto", jobs: int | None = None, record_dir: str | None = None) -> None:
        self.address = address
        self.jobs = jobs
        self.record_dir = record_dir

    def run(self, cells: list[CellRef], tasks: list[Task]) -> Iterator[dict[str, Any]]:
        try:
            import ray
        except ImportError:
            raise ExecutorError(
                "the ray executor needs Ray: pip install 'lander[ray]' (on every machine of the cluster)"
            ) from None
        if not tasks:
            return
        started_here = not ray.is_initialized()
        if started_here:
            try:
                if self.address == "local":
                    ray.init(
                        num_cpus=self.jobs or os.cpu_count(),
                        include_dashboard=False,
                        log_to_driver=False,
                        logging_level=logging.WARNING,  # its start-up chatter would bury the results
                    )
                else:
                    ray.init(address=self.address, log_to_driver=False, logging_level=logging.WARNING)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise ExecutorError(f"cannot reach a Ray cluster at {self.address!r}: {exc}") from None
        try:
            yield from self._run(ray, cells, tasks)
        finally:
            if started_here:
                ray.shutdown()

    def _run(self, ray: Any, cells: list[CellRef], tasks: list[Task]) -> Iterator[dict[str, Any]]:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        workers = max(1, min(self.jobs or cpus, cpus, len(tasks)))

        @ray.remote(num_cpus=1)
        class Worker:
            def __init__(self, cells: list[CellRef], record_dir: str | None) -> None:
                self.context = RunContext(cells, record_dir)
                self.context.warm_up()

            def run(self, cell_index: int, seed: int) -> dict[str, Any]:
                return self.context.run(cell_index, seed)

        shared = ray.put(cells)  # once in the object store; each actor fetches it once
        actors = [Worker.remote(shared, self.record_dir) for _ in range(workers)]  # type: ignore[attr-defined]
        queue = iter(tasks)
        in_flight: dict[Any, Any] = {}  # object ref -> the actor running it
        for actor in actors:
            for _ in range(2):  # two queued per actor: it never waits for the driver
                task = next(queue, None)
                if task is not None:
                    in_flight[actor.run.remote(*task)] = actor
        while in_flight:
            done, _ = ray.wait(list(in_flight), num_returns=1)
            for ref in done:
                actor = in_flight.pop(ref)
                try:
                    yield ray.get(ref)
                except ray.exceptions.RayError as exc:
                    raise ExecutorError(f"a Ray worker failed: {exc}") from None
                task = next(queue, None)
                if task is not None:
                    in_flight[actor.run.remote(*task)] = actor
        for actor in actors:
            ray.kill(actor)
