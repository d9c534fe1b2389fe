"""A sweep's full-order configurations as Dask tasks (``epa reduce --workers N``).

:class:`DaskSweep` is a :class:`reduction.sweep.Sweep` whose :meth:`~DaskSweep.run` sends each
group of configurations (:meth:`reduction.sweep.Sweep.full_orders`, whose statics and zeros solve
together) to a ``dask.distributed`` cluster as one task and returns the
:class:`~reduction.sweep.FullOrder` results in configuration order. Each worker re-creates the
system once from a :class:`SystemRecipe` (a system file, a model-building function and its
arguments, or the pickled :class:`~reduction.system.System`, scattered once), builds its own
:class:`~reduction.sweep.Sweep` (the assembly cache and the components' factorisations of
``K_c - sigma M_c``) on its first task and reuses it for every later one.

**Bit-identical to the serial run.** A configuration's result depends on the shift, on the
thread counts of the floating-point kernels, on the sweep's warm-start source and on the
configurations of its lockstep group (one task, grouped as the serial run groups them), never
on which configurations ran before it on the same worker:

* the shift is fixed by the driver (:meth:`Sweep.fix_shift`: :func:`reduction.eigen.default_shift`
  of the first configuration's assembled pencil, the value a serial sweep takes too);
* every task runs inside :func:`reduction.factor.pinned_threads` with the same count
  (``threads``): MKL, OpenBLAS and the concurrent component solves;
* the eigensolver's start (:meth:`Sweep.full_order`) is the same for every configuration.

A serial sweep run under ``pinned_threads(threads)`` (``epa reduce --threads``) then gives the same
bits, which ``tests/test_distributed.py`` checks with two workers.

    >>> with cluster(workers=2) as client:                                 # doctest: +SKIP
    ...     sweep = DaskSweep(system, settings, 24, client=client,
    ...                       recipe=SystemRecipe.of_file("galileo.toml"))
    ...     fulls = sweep.run(system.design_configurations())

Dask is optional (``pip install epa-reduction[dask]``); without it :func:`cluster` raises a
:class:`fe.ModelError` naming the extra, and the serial sweep needs nothing new.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
import uuid
from dataclasses import dataclass, field

from fe import ModelError
from fe.resources import STUDY_BYTES_PER_DOF, keep_freed_memory

from .factor import pinned_threads
from .settings import Settings
from .sweep import FullOrder, Sweep, describe
from .system import System

DASK_EXTRA = "pip install 'epa-reduction[dask]'"


def _distributed():
    """``dask.distributed``, or a :class:`fe.ModelError` naming the extra to install."""
    try:
        import distributed
    except ImportError as e:
        raise ModelError(f"--workers/--scheduler: Dask distributed is not installed ({e}); "
                         f"install it with `{DASK_EXTRA}`") from None
    return distributed


@dataclass(frozen=True)
class SystemRecipe:
    """How a worker re-creates the system: ``build(*args)`` with a module-level ``build``.

    ``SystemRecipe.of_file(path)`` reads a system file (:func:`reduction.io.read_system`);
    ``SystemRecipe(galileo_system, ("large",))`` builds a model from code;
    ``SystemRecipe.of(system)`` ships the pickled :class:`~reduction.system.System` itself.
    """

    build: object
    args: tuple = ()
    system: System | None = field(default=None, repr=False)
    hashes: dict | None = field(default=None, repr=False)  # absolute path -> SHA-256

    @classmethod
    def of_file(cls, path, hashes: dict | None = None) -> SystemRecipe:
        """The system file at ``path``; ``hashes`` (``System.file_sha256`` of the driver's
        read) are checked against the files a worker reads: a file edited while the run
        went on had given the workers another model than the driver's, exit 0 (fuzz round
        15)."""
        from .io import read_system

        # absolute: a worker started in another folder (dask-jobqueue's, a scheduler's own
        # workers) found no system file at a relative path that exists here (fuzz round 15)
        return cls(read_system, (os.path.abspath(str(path)),),
                   hashes={os.path.abspath(k): v for k, v in (hashes or {}).items()} or None)

    @classmethod
    def of(cls, system: System) -> SystemRecipe:
        return cls(None, (), system)

    def __call__(self) -> System:
        if self.system is not None:
            return self.system
        system = self.build(*self.args)
        if self.hashes:
            got = {os.path.abspath(k): v for k, v in
                   (getattr(system, "file_sha256", None) or {}).items()}
            for f, h in sorted(self.hashes.items()):
                if got.get(f) != h:
                    raise ModelError(f"{f}: changed during the run (its SHA-256 is not the one "
                                     "epa read at the start, so a worker would reduce another "
                                     "model): run again once the files are final")
        return system


def _check_scheduler(address: str) -> None:
    """A Dask scheduler answers Dask's ``identity`` at ``address`` within the connect timeout
    (``distributed.comm.timeouts.connect``, 30 s): ``distributed.Client`` waited forever on a
    port that accepts and never answers, and read a web server's HTTP reply as the length of a
    3 EiB frame (an internal MemoryError). Run on a thread of its own: an event loop may be
    running on this one (a notebook)."""
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    import dask
    from dask.utils import parse_timedelta
    from distributed.comm import connect

    timeout = parse_timedelta(dask.config.get("distributed.comm.timeouts.connect"), "s")

    async def identity():
        # (connect's own timeout covers the TCP connection, a refused one an OSError; not the
        # handshake after it, which waited forever on a port that never answers)
        comm = await asyncio.wait_for(connect(address, timeout=timeout), timeout + 2.0)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await asyncio.wait_for(comm.read(), timeout)
        finally:
            comm.abort()

    where = f"--scheduler {address}"
    with ThreadPoolExecutor(1) as pool:
        try:
            info = pool.submit(asyncio.run, identity()).result()
        except TimeoutError:  # (not a refused connection: distributed's OSError below)
            raise ModelError(f"{where}: no answer {timeout + 2.0:g} s after connecting: not a Dask "
                             "scheduler (distributed.comm.timeouts.connect)") from None
        except (OSError, ValueError, TypeError) as e:  # no one there, a malformed address
            raise ModelError(f"{where}: cannot connect ({type(e).__name__}: {e})") from None
        except Exception as e:  # noqa: BLE001 - whatever a foreign service's reply makes of it
            raise ModelError(f"{where}: answers, but not as a Dask scheduler "
                             f"({type(e).__name__}: {str(e)[:120]})") from None
    kind = info.get("type") if isinstance(info, dict) else type(info).__name__
    if kind != "Scheduler":
        raise ModelError(f"{where}: answers as a Dask {kind}, not a scheduler: give the "
                         "scheduler's address")


# how long a running scheduler without workers is given for its first one (a batch queue's
# workers start when their jobs do); EPA_WORKER_WAIT=SECONDS sets it
WORKER_WAIT_S = 60.0


def worker_wait_s() -> float:
    """``EPA_WORKER_WAIT`` (seconds, a number >= 0), else :data:`WORKER_WAIT_S`."""
    text = os.environ.get("EPA_WORKER_WAIT", "").strip()
    if not text:
        return WORKER_WAIT_S
    try:
        wait = float(text)
    except ValueError:
        wait = float("nan")
    if not (wait >= 0 and wait < float("inf")):
        raise ModelError(f"EPA_WORKER_WAIT={text!r}: expected a number of seconds >= 0")
    return wait


def _wait_for_a_worker(client, address: str, progress=None) -> None:
    """A scheduler without workers gets :func:`worker_wait_s` for its first one; then a
    :class:`ModelError` saying so (the scattered system waited 30 s, then Dask's "No valid
    workers found", naming nothing)."""
    if client.scheduler_info().get("workers"):
        return
    wait = worker_wait_s()
    if progress:
        progress(f"dask: no worker at {address} yet: waiting up to {wait:g} s for one "
                 "(EPA_WORKER_WAIT)")
    try:
        client.wait_for_workers(1, timeout=wait)
    except TimeoutError:
        raise ModelError(f"--scheduler {address}: no worker joined the scheduler within "
                         f"{wait:g} s: start one (dask worker {address}), or wait longer "
                         "with EPA_WORKER_WAIT=SECONDS") from None


@contextlib.contextmanager
def cluster(workers: int | None = None, scheduler: str | None = None,
            threads: int | None = None, progress=None):
    """A ``distributed.Client``: on a new ``LocalCluster`` of ``workers`` single-threaded worker
    processes (each task pins its own thread count, :class:`DaskSweep` ``threads``) or on the
    running scheduler at ``scheduler`` (dask-jobqueue, dask-mpi, Kubernetes...). Closed on exit.

    Bits: the local workers start with this process's ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS``
    and ``OPENBLAS_NUM_THREADS``. OpenBLAS initialised on one thread and OpenBLAS initialised on
    every core then pinned to one do not give the same bits; workers of a remote cluster must be
    started with the same variables as the serial run they are compared with (Dask's nanny sets
    all three to 1 unless told otherwise: ``distributed.nanny.pre-spawn-environ``).

    A running scheduler without workers is given :func:`worker_wait_s` for its first one
    (``progress``, a function of a message, hears of the wait)."""
    if (workers is None) == (scheduler is None):
        raise ModelError("give either --workers N or --scheduler ADDRESS")
    distributed = _distributed()
    if scheduler is not None:
        _check_scheduler(scheduler)
        try:
            client = distributed.Client(scheduler)
        except (OSError, ValueError, TypeError) as e:  # no scheduler there, a malformed address
            raise ModelError(f"--scheduler {scheduler}: cannot connect ({type(e).__name__}: "
                             f"{e})") from None
        with client:
            _wait_for_a_worker(client, scheduler, progress)
            yield client
        return
    if workers < 1:
        raise ModelError(f"--workers must be >= 1, got {workers}")
    # the workers start their BLAS as this process did (Dask's nanny would set the counts to 1):
    # OpenBLAS started on one thread gives other bits than one started on every core and pinned
    # to one (measured: 4e-11 in the frequencies), and each task is pinned to ``threads`` anyway
    import dask

    env = {k: os.environ.get(k, "") for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS",
                                              "OPENBLAS_NUM_THREADS")}
    pre = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **env}
    with dask.config.set({"distributed.nanny.pre-spawn-environ": pre}), \
            distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                     dashboard_address=None) as lc, \
            distributed.Client(lc) as client:
        yield client


# -- the worker side -------------------------------------------------------------------------------
_SWEEPS: dict[str, tuple[Sweep, threading.Lock]] = {}  # token -> this worker's sweep
_LOCK = threading.Lock()


def _worker_sweep(token, recipe, settings, configurations, shift, group):
    with _LOCK:
        if token not in _SWEEPS:
            system = recipe()
            # (as the command line does, for a model small beside the memory: fe.resources)
            keep_freed_memory(system.p * STUDY_BYTES_PER_DOF)
            _SWEEPS[token] = (Sweep(system, settings, configurations, shift=shift,
                                    group=group), threading.Lock())
        return _SWEEPS[token]


def _full_order_task(token, recipe, settings, configurations, shift, group, threads, configs,
                     design) -> list[FullOrder]:
    """One group of configurations on a worker (:meth:`Sweep.full_orders`): its sweep built on
    the first task, reused after (one task at a time per sweep: a worker with several threads
    serialises them)."""
    sweep, lock = _worker_sweep(token, recipe, settings, configurations, shift, group)
    with lock, pinned_threads(threads):
        return sweep.full_orders(configs, design)


def _release(token) -> None:
    """Free this worker's sweep (its factorisations)."""
    with _LOCK:
        entry = _SWEEPS.pop(token, None)
    if entry is not None:
        entry[0].free()


# -- the driver side -------------------------------------------------------------------------------
class DaskSweep(Sweep):
    """A :class:`~reduction.sweep.Sweep` whose configurations run as Dask tasks (module text).

    Parameters
    ----------
    system, settings, configurations, dense_below, shift, group : as
        :class:`~reduction.sweep.Sweep` (``shift=None``: fixed here from the first configuration
        run; each task is one ``group`` of configurations, as the serial run groups them).
    client : distributed.Client
    recipe : SystemRecipe
        How a worker re-creates ``system`` (default: the pickled system, scattered once).
    threads : int
        Thread count pinned on the workers for every task (default 1).

    The driver keeps what the reductions need (the attachment flexibilities, the stacked mass);
    the factorisations live on the workers only.
    """

    def __init__(self, system: System, settings: Settings, configurations: int = 2,
                 dense_below: int = 600, shift: float | None = None, *, client,
                 recipe: SystemRecipe | None = None, threads: int | None = 1,
                 group: int | None = None):
        super().__init__(system, settings, configurations, dense_below, shift, group)
        self.client = client
        self.recipe = recipe or SystemRecipe.of(system)
        self.threads = threads
        self.token = uuid.uuid4().hex
        self._recipe_future = None
        self.task_s = 0.0

    def run(self, configs: list[dict], design: bool = True, progress=None) -> list[FullOrder]:
        """Each of :meth:`~reduction.sweep.Sweep.groups` (the serial run's) as one task; the
        results in configuration order."""
        if not configs:
            return []
        distributed = _distributed()
        t0 = time.perf_counter()
        self.fix_shift(configs[0])
        if self._recipe_future is None:
            self._recipe_future = self.client.scatter(self.recipe, broadcast=True)
        groups = self.groups(configs)
        futures = [self.client.submit(_full_order_task, self.token, self._recipe_future,
                                      self.settings, self.configurations, self.shift,
                                      self.group, self.threads, g, design, pure=False)
                   for g in groups]
        index = {f.key: k for k, f in enumerate(futures)}
        out: list[list[FullOrder] | None] = [None] * len(groups)
        for fut in distributed.as_completed(futures):
            out[index[fut.key]] = self._result(fut)
            if progress:
                for fo in out[index[fut.key]]:
                    progress(describe(fo) + " (dask)")
        self.task_s += time.perf_counter() - t0
        return [fo for g in out for fo in g]

    def _result(self, fut):
        """A task's result; its own error as raised on the worker, a lost task (the scheduler
        gone, a worker killed: an internal 'FutureCancelledError', exit 3) a :class:`ModelError`
        naming the cluster."""
        from concurrent.futures import CancelledError

        killed = getattr(_distributed(), "KilledWorker", ())
        try:
            return fut.result()
        except (CancelledError, killed) as e:
            where = getattr(getattr(self.client, "scheduler", None), "address", "")
            raise ModelError(f"the Dask cluster {where} lost a configuration's task "
                             f"({type(e).__name__}: {e}): its scheduler stopped or a worker "
                             "died (out of memory?)") from None

    def stream_count(self, jobs: list, group: int | None = None, columns: int | None = None) -> int:
        """1: the groups are the cluster's tasks, and the driver holds no factorisation."""
        return 1

    def free(self) -> None:
        """Free every worker's sweep and the scattered system."""
        with contextlib.suppress(Exception):  # a cluster already gone has nothing to free
            self.client.run(_release, self.token)
        if self._recipe_future is not None:
            with contextlib.suppress(Exception):
                self._recipe_future.release()
            self._recipe_future = None
        super().free()
