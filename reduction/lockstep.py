"""Several configurations' block solves as one: tasks that take turns and meet at every solve.

A sweep's configurations solve through the same component factors
(:mod:`reduction.coupled`), and after their eigensolves each one's statics and zeros are a
sequence of narrow block solves (:mod:`reduction.remainder`: one input and one output make two
columns a Krylov step). A solve of a few columns streams the whole factor from memory for little
arithmetic, so the same pass can serve every configuration's step.

:class:`Lockstep` runs one task per configuration, each on its own thread, **one at a time**: a
task runs until it asks for a solve (or ends), then the next task in order takes the turn; when
every task still running is waiting for a solve, their right-hand sides are solved together
(``solve_many``) and the first task goes on. The threads are coroutines, not parallelism:

* the tasks' own work (products, orthogonalisation, small dense problems) runs in the same
  order and with the same thread counts as a serial run would, never two at once: a task's
  thread counts (:func:`reduction.factor.thread_state`, which a task inside
  :func:`reduction.factor.blas_threads` has changed) are put back when its turn comes, and the
  caller's when all have ended;
* the solves meet deterministically: the ``j``-th batch holds the ``j``-th solve of every task
  still running, in task order, whatever the timing; so a task's bits depend only on the tasks
  of its group (a block solve's columns may differ in the last bits with the block's width).

    >>> ls = Lockstep(solve_many)                                              # doctest: +SKIP
    >>> results = ls.run([lambda k, f=f: work(ls.factor(k, f)) for f in factors])  # doctest: +SKIP
"""

from __future__ import annotations

import threading
import time

import numpy as np

from .factor import Factor, set_thread_state, thread_state


class Lockstep:
    """Turn-taking tasks whose solves are batched (module text).

    Parameters
    ----------
    solve_many : callable
        ``solve_many(factors, B) -> [X_i]``: ``X_i = factors[i]^-1 B[i]``, as one block solve
        where it can (e.g. :func:`reduction.coupled.solve_together`).
    """

    def __init__(self, solve_many):
        self._solve_many = solve_many
        self._cv = threading.Condition()
        self.batches = 0  # block solves made, each for every waiting task

    def run(self, tasks: list) -> list:
        """``[task(k) for k, task in enumerate(tasks)]``, taking turns (module text); the first
        task's exception, if any, is raised after every task has ended."""
        n = len(tasks)
        self._alive = list(range(n))
        self._waiting: dict[int, tuple] = {}
        self._out: dict[int, object] = {}
        self._turn = 0 if n else None
        self._own = [0.0] * n
        self._since: list[float | None] = [None] * n
        start = thread_state()
        self._state = [start] * n  # each task's thread counts while it waits
        results, errors = [None] * n, [None] * n

        def body(k):
            with self._cv:
                self._wait_turn(k)
            try:
                results[k] = tasks[k](k)
            except BaseException as e:  # noqa: BLE001 - re-raised in the caller's thread
                errors[k] = e
            finally:
                with self._cv:
                    self._stop(k)
                    self._alive.remove(k)
                    self._advance()

        threads = [threading.Thread(target=body, args=(k,), name=f"lockstep-{k}", daemon=True)
                   for k in range(n)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        set_thread_state(start)
        for e in errors:
            if e is not None:
                raise e
        return results

    def factor(self, k: int, inner: Factor) -> Factor:
        """``inner`` as task ``k`` sees it: its solves go through the batch."""
        return _TurnFactor(self, k, inner)

    def clock(self, k: int) -> float:
        """Task ``k``'s own seconds: its turns and its columns' share of the batched solves
        (for its stage timings, which a wall clock would fill with the other tasks' turns)."""
        with self._cv:
            since = self._since[k]
            return self._own[k] + (time.perf_counter() - since if since is not None else 0.0)

    def solve(self, k: int, inner: Factor, b: np.ndarray) -> np.ndarray:
        """Task ``k``'s solve: wait for the batch, then for the turn."""
        with self._cv:
            self._stop(k)
            self._state[k] = thread_state(self._state[k][0])
            self._waiting[k] = (inner, b)
            self._advance()
            self._wait_turn(k)
            x = self._out.pop(k)
        if isinstance(x, BaseException):
            raise x
        return x

    # -- with the lock held --------------------------------------------------------------------
    def _wait_turn(self, k: int) -> None:
        while self._turn != k:
            self._cv.wait()
        set_thread_state(self._state[k])
        self._since[k] = time.perf_counter()

    def _stop(self, k: int) -> None:
        if self._since[k] is not None:
            self._own[k] += time.perf_counter() - self._since[k]
            self._since[k] = None

    def _advance(self) -> None:
        """Give the turn to the first running task not waiting; when none is left, solve the
        batch and give it to the first task."""
        free = [j for j in self._alive if j not in self._waiting]
        if not free and self._waiting:
            self._batch()
            free = self._alive
        self._turn = free[0] if free else None
        self._cv.notify_all()

    def _batch(self) -> None:
        order = sorted(self._waiting)
        inners = [self._waiting[j][0] for j in order]
        B = [self._waiting[j][1] for j in order]
        t0 = time.perf_counter()
        try:
            X = self._solve_many(inners, B)
        except BaseException as e:  # noqa: BLE001 - every waiting task raises it
            X = [e] * len(order)
        dt = time.perf_counter() - t0
        cols = np.array([b.shape[1] for b in B], dtype=float)
        for j, x, c in zip(order, X, cols, strict=True):
            self._out[j] = x
            self._own[j] += dt * c / max(cols.sum(), 1.0)
        self._waiting.clear()
        self.batches += 1


class _TurnFactor(Factor):
    """A task's view of a factor whose solves go through a :class:`Lockstep`."""

    backend = "lockstep"

    def __init__(self, lockstep: Lockstep, k: int, inner: Factor):
        super().__init__(inner.n, inner.spd)
        self.lockstep, self.k, self.inner = lockstep, k, inner
        self.sigma = inner.sigma
        self.nnz_factor = inner.nnz_factor

    def _solve(self, b: np.ndarray) -> np.ndarray:
        return self.lockstep.solve(self.k, self.inner, b)
