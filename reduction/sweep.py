"""A sweep of configurations at full order: what they share, and what each one gives.

A :class:`Sweep` owns everything its configurations share, for its lifetime: the slave choice and
the stacked blocks of the assembly (:class:`reduction.system.AssemblyCache`), the shift and the
components' factorisations of ``K_c - sigma M_c`` (:mod:`reduction.coupled`), the warm-start
synthesis (:mod:`reduction.warmstart`, with ``eigensolver = "warm"`` or "auto"), the components'
attachment flexibilities (for the component-level bases) and the stacked mass. Each configuration
gives a :class:`FullOrder`: modes, pseudo-static gain (from the Krylov space of the remainder that
its zeros use too, :mod:`reduction.remainder`), MIC selection, and (with ``responses``) the FRF
and the transmission zeros; its large operators are dropped at once, so a sweep holds one
configuration's factorisation at a time.

A configuration's result never depends on which configurations came before it (every eigensolve
starts from the same seeded block or the same synthesis; the factors' joint columns are solved in
one block up front), only on the others of its group: :meth:`Sweep.run` takes the configurations
``lockstep`` (a setting, default 4) at a time, and a group's statics and zeros solve together
(:meth:`Sweep.full_orders`), a block solve's columns differing in the last bits with its width.
:class:`reduction.distributed.DaskSweep` runs the same groups as Dask tasks and gets the serial
run's bits at the same thread counts.

**Streams.** On a machine of several cores, :meth:`Sweep.run_all` runs the groups on
:meth:`Sweep.stream_count` concurrent threads, each on one core's worth of threads (inside
:func:`reduction.factor.pinned_threads`). At ``medium`` a component's solve gets nothing from a
second thread (the same bits and the same time on one and two), and a solve through one factor
cannot be split (its handle allows one solve at a time:
:attr:`reduction.factor.Factor.exclusive`), so with one group at a time a core waits whenever
the rotor's factor is streamed. Two streams keep both busy: one stream's eigensolves (products,
dense Rayleigh-Ritz) run beside the other's statics and zeros (solves). Each configuration takes
longer than alone (the two share the memory bandwidth and take turns at the rotor's factor), the
sweep less: at ``medium`` the 23 configurations after the first took 35.0 and 30.4 s on one
stream, 30.0 and 26.6 s on two (alternating runs). The components are factorised, and the warm
start built, before the streams start: the solves on every core, the dense products on a
stream's thread count (:meth:`Sweep._prepare`). A configuration's bits then depend on its
group and on the per-stream thread count only, never on the timing: the same as a serial run
inside ``pinned_threads(1)`` (tested). Under pinned threads (``epa reduce --threads``, a Dask
worker) or with ``EPA_SWEEP_STREAMS=1`` the groups run one at a time, as before; where two
groups in flight would not fit in the available memory (:data:`COLUMNS_IN_FLIGHT`), two
streams of smaller groups that fit (:meth:`Sweep.stream_plan`: at 1e6 DOFs on 24 GiB, two of 2
for one of 4), else one at a time.
:meth:`Sweep.side_by_side` applies a rule of the same kind to the reductions
(:func:`reduction.study.run_studies`), with what a reduction holds.

    >>> sweep = Sweep(system, settings_of(system))              # doctest: +SKIP
    >>> fulls = sweep.run(system.design_configurations())       # doctest: +SKIP
"""

from __future__ import annotations

import contextlib
import gc
import os
import threading
import time
import warnings
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from fe import ModelError
from fe.resources import STUDY_BYTES_PER_DOF

from . import coupled, eigen, projection, response, selection, statics
from .factor import (
    FactorizationError,
    blas_threads,
    cpu_count,
    mkl_local_threads,
    pinned_threads,
    solves_beside_others,
    spmm,
    threads_pinned,
)
from .lockstep import Lockstep
from .remainder import RemainderBasis
from .settings import WARM_DOFS, WARM_FROM, Settings
from .system import (
    Assembled,
    AssemblyCache,
    System,
    assemble,
    describe_configuration,
    lockable_rigid_modes,
    rigid_count_error,
    rigid_modes,
)
from .warmstart import ComponentModeStart

VANISHING = 1e-6  # a gain below this fraction of its Cauchy-Schwarz bound vanishes
# a signal whose flexibility per unit of its coefficients is below this fraction of the largest
# signal's has no elastic response at all (an output that sees only a mechanism: round-off,
# 1e-20 of the others'), nor a pair every mode of whose MIC is below it of the pair's
# Cauchy-Schwarz bound: their gains, scores and zeros are round-off
NO_RESPONSE = 1e-10
WARM_GUARDS = 8  # the warm eigensolve's columns beyond the wanted modes (at least)
WARM_TOL = 1e-9  # the warm start's convergence (reduction.eigen._subspace; and the Lanczos it falls back to)
STREAMS = 2  # concurrent groups of a sweep (module text), at most one per core
# dense n x COLUMNS_IN_FLIGHT doubles a configuration holds at most while it runs (modes, their
# products, the remainder's Krylov basis; measured: about 170 at `medium`, 290 at `large`, where
# four in flight took the peak to 17.3 GiB over the 8 GiB of the model, its factors and the
# warm start): streams start only when every group in flight fits in STREAM_SHARE of the
# memory available before the factorisations (the rest for them and the results)
COLUMNS_IN_FLIGHT = 350
STREAM_SHARE = 0.6
# dense n-columns a reduction holds at most beside a factorisation of its own (the composite
# sets and the bases; 89 measured at `medium`, with a margin): reductions run side by side when
# two of them, each with one factorisation of the largest component (an EP&A attachment
# flexibility's), fit in REDUCTION_SHARE of the available memory
REDUCTION_COLUMNS = 200
REDUCTION_SHARE = 0.9
# the attachment flexibilities computed ahead (Sweep._compute_ahead) start where one
# factorisation of the largest component (its working memory 30% above the factor) and
# REDUCTION_COLUMNS dense columns fit in this share of the memory available after the sweep's
# factorisations
AHEAD_SHARE = 0.3
CB_AHEAD_SHARE = 0.25
"""Craig-Bampton's bases are built ahead, beside the streams (:meth:`Sweep._compute_ahead`),
where the whole study's estimate (``fe.resources.STUDY_BYTES_PER_DOF`` a DOF) is at most this
share of the memory available: `medium`'s 1.4 GB, not `large`'s 15 GB."""
GC_FROM_BYTES = 256 * 2**20  # a configuration's K and M from this size: collected at once


@dataclass
class FullOrder:
    """Full-order results at one configuration (the large operators already dropped).

    ``modes`` keeps the rigid-body and the selected modes only (``selected_local`` indexes the
    latter in ``modes.Phi``); ``selected`` indexes the selected ones among all computed modes
    (``frequencies_hz``). ``zeros[(i, j)]`` are the transmission zeros of output ``i`` and input
    ``j`` (:class:`reduction.response.Zeros`).
    """

    config: dict
    design: bool
    asm: Assembled
    modes: eigen.Modes
    frequencies_hz: np.ndarray  # every computed mode's
    gain: np.ndarray  # m x a pseudo-static gain
    selected: np.ndarray
    score: np.ndarray
    requested: int  # the count asked for (the band may hold fewer candidates)
    F_e_G: np.ndarray  # n x a inertia-relief static response
    G: np.ndarray  # n x a, dense
    max_residual: float
    timings_s: dict = field(default_factory=dict)
    X_targets: np.ndarray | None = None  # selected modes on the stacked component DOFs
    MX_targets: np.ndarray | None = None  # M times them (for the MAC of every method)
    selected_local: np.ndarray | None = None
    frf: np.ndarray | None = None  # (nf, m, a) modal + residual FRF
    zeros: dict | None = None
    zeros_error: str | None = None
    # m x a: sqrt((h_i^T F_e h_i)(g_j^T F_e g_j)), the Cauchy-Schwarz bound of |gain_ij|
    gain_scale: np.ndarray | None = None
    # (outputs, inputs): h^T F_e h / h^T h and g^T F_e g / g^T g, each signal's own flexibility
    signal_flexibility: tuple | None = None

    @property
    def n_rigid(self) -> int:
        return int(self.modes.n_rigid)

    def vanishing(self) -> np.ndarray:
        """``m x a`` bool: pairs whose flexible response vanishes (by symmetry): a pseudo-static
        gain below ``VANISHING`` times its Cauchy-Schwarz bound. Their zeros are undefined
        (round-off places them) and are not reported."""
        if self.gain_scale is None:
            return np.zeros(self.gain.shape, bool)
        return vanishing(self.gain, self.gain_scale, self.signal_flexibility)

    def no_response(self) -> np.ndarray:
        """``m x a`` bool: pairs of an output or an input without elastic response: its own
        flexibility per unit of its coefficients (``h^T F_e h / h^T h``, the same in any units
        of the signal) at most :data:`NO_RESPONSE` of the largest signal's, 0 included (an
        output that sees only a mechanism: round-off, 1e-20 of the others')."""
        if self.signal_flexibility is None:
            return np.zeros(self.gain.shape, bool)
        return _without_response(self.signal_flexibility)

    @property
    def lowest_flexible_omega2(self) -> float:
        md = self.modes
        return float(md.omega2[md.n_rigid]) if len(md.omega2) > md.n_rigid else 1.0

    @property
    def selected_hz(self) -> np.ndarray:
        return self.frequencies_hz[self.selected]


class Sweep:
    """What the configurations of one sweep share (see the module text).

    The first configuration large enough for a sparse eigensolve fixes the shift
    (:func:`reduction.eigen.default_shift` of its assembled pencil, unless ``shift`` is given:
    a distributed sweep fixes it in the driver) and every component's ``K_c - sigma M_c`` is
    factorised once; each configuration then solves through a
    :class:`~reduction.coupled.CoupledFactor`. A component that cannot be factorised alone leaves
    every configuration to its own factor, and so does a sweep of one configuration.

    ``group``: the configurations :meth:`run` takes together (:meth:`full_orders`); default the
    ``lockstep`` setting.
    """

    def __init__(self, system: System, settings: Settings, configurations: int = 2,
                 dense_below: int = 600, shift: float | None = None,
                 group: int | None = None):
        self.system, self.settings = system, settings
        self.group = max(1, int(settings.lockstep if group is None else group))
        self.configurations = configurations
        self.dense_below = dense_below
        self.shift = shift
        self.cache = AssemblyCache.of(system)
        self.parts = None
        self.tried = False
        self.factorisation_s = 0.0
        self.factor_bytes = None  # the largest component factor's entries x 8, once factorised
        self._attachment: dict = {}  # name -> Future of its attachment flexibility
        self._attachment_lock = threading.Lock()
        # components whose attachment flexibilities the reductions will ask for (component-level
        # EP&A): computed beside the warm start and the streams (_compute_ahead)
        self.ahead: list[str] = []
        # Craig-Bampton's (cb_spec, svd_rtol), when a study will build it: its bases need the
        # sweep's factorisations and warm start only, and are built ahead too (_compute_ahead)
        self.ahead_cb: tuple | None = None
        self._cb: dict = {}  # (spec, rtol) -> Future of craig_bampton.cb_bases' result
        self._start_ready = threading.Event()  # the warm start is built (or will not be)
        self._ahead_thread = None
        self._stacked_mass = None
        self._signals = None  # (stacked [G, H^T], A_c^-1 of each component's part)
        self._signals_lock = threading.Lock()
        self.start = None  # reduction.warmstart.ComponentModeStart, with the factorisations
        self._scale_checked = False
        self._short_warned = False  # ([reduction] modes short of the selection band: said)
        self._finite = None  # (the pencil's finite modes, the rank of M: once, small models)
        self._overdamped_warned = False  # (Rayleigh damping overdamping the band: said)
        self.start_s = 0.0

    # -- shared objects ------------------------------------------------------------------------
    def assemble(self, config: dict) -> Assembled:
        return assemble(self.system, config, self.cache)

    def shares_factors(self, asm: Assembled) -> bool:
        """Whether configurations of ``asm``'s size solve through the shared factorisations."""
        return asm.n > self.dense_below and self.configurations >= 2

    def fix_shift(self, config: dict) -> float | None:
        """Fix the shift from ``config``'s assembled pencil (:func:`reduction.eigen.default_shift`),
        the value :meth:`factor` takes when ``config`` comes first; a distributed sweep fixes it
        in the driver so that every worker factorises at the same shift."""
        if self.shift is None:
            asm = self.assemble(config)
            if self.shares_factors(asm):
                self.shift = eigen.default_shift(asm.K, asm.M)
        return self.shift

    def factor(self, asm: Assembled):
        """The shared factorisation at ``asm``'s configuration, or ``None`` (solve on its own)."""
        if not self.shares_factors(asm):
            return None
        if not self.tried:
            self.tried = True
            t0 = time.perf_counter()
            sigma = self.shift if self.shift is not None else eigen.default_shift(asm.K, asm.M)
            self.parts = coupled.component_factors(self.system, sigma)
            self.factorisation_s = time.perf_counter() - t0
            if self.parts is not None:
                sizes = [f.nnz_factor for f in self.parts.factors]
                self.factor_bytes = 8 * max(sizes) if None not in sizes else None
        return None if self.parts is None else self.parts.at(asm)

    @property
    def stacked_mass(self) -> sp.csr_matrix:
        """``blkdiag(M_c)`` over the stacked component DOFs."""
        if self._stacked_mass is None:
            self._stacked_mass = sp.block_diag([c.M for c in self.system.components.values()],
                                               format="csr")
        return self._stacked_mass

    def signal_solves(self) -> tuple | None:
        """``(B_s, [A_c^-1 B_s,c])``: the stacked loads of every input and output
        ``B_s = [G, H^T]`` and each component's solve of its part, once a sweep (one block
        solve): a configuration's ``A(alpha)^-1 P^T B_s``, the first Krylov block of its
        statics and zeros (:mod:`reduction.remainder`), then needs no solve
        (:meth:`reduction.coupled.CoupledFactor.solve_given`); ``None`` without shared
        factors."""
        if self.parts is None or not self.parts.factors:
            return None
        with self._signals_lock:
            if self._signals is None:
                B = sp.hstack([self.system.G(), self.system.H().T]).toarray()
                X = self.parts.solve(B)
                self._signals = (B, [np.ascontiguousarray(X[s]) for s in self.parts.blocks])
        return self._signals

    def attachment_flexibility(self, name: str, F_a, ahead: bool = False) -> np.ndarray:
        """``P^T S P F_a`` of component ``name``, once per sweep: it depends on the component and
        its interface and input loads only, so every method and study of the sweep shares it
        (:func:`reduction.projection.attachment_flexibility`); one computed :attr:`ahead` is
        waited for. ``ahead``: computed ahead (:meth:`_compute_ahead`), where a failure (no
        memory beside the streams, say) is not the reductions': they compute it again."""
        return self._once(self._attachment, name, ahead,
                          lambda: projection.attachment_flexibility(self.system, name, F_a))

    def craig_bampton(self, spec, rtol: float, ahead: bool = False) -> tuple:
        """Craig-Bampton's bases (:func:`reduction.craig_bampton.cb_bases`, on the sweep's
        factorisations and warm start), once per sweep and ``(spec, rtol)``: one built
        :meth:`_compute_ahead` is waited for (``ahead``: as :meth:`attachment_flexibility`'s)."""
        from .craig_bampton import cb_bases

        return self._once(self._cb, _cb_key(spec, rtol), ahead,
                          lambda: cb_bases(self.system, spec, rtol, self.component_factor,
                                           self.component_start))

    def _once(self, store: dict, key, ahead: bool, compute):
        """``compute()``'s result, computed once for ``key`` in ``store`` (a dict of Futures):
        a caller finding it in progress waits for it (reductions side by side). The first
        caller's error is every caller's, but one computed ``ahead`` that fails is forgotten
        and raised there as :class:`_AgainError`: the next caller computes it again."""
        while True:
            with self._attachment_lock:
                done = store.get(key)
                mine = done is None
                if mine:
                    done = store[key] = Future()
            if mine:
                try:
                    done.set_result(compute())
                except BaseException as e:
                    if ahead:
                        with self._attachment_lock:
                            del store[key]
                    done.set_exception(_AgainError() if ahead else e)
            try:
                return done.result()
            except _AgainError:
                if ahead:
                    raise
                continue  # (the next one computes it)

    def _compute_ahead(self) -> None:
        """:attr:`ahead`'s attachment flexibilities on a thread of its own, at the lowest
        priority: it takes the core the warm start leaves idle while the largest component's
        basis is built last (40 s of one core at 1e6 DOFs), and then what the streams leave,
        instead of a share of the reductions' cores. One MKL thread and the streams' OpenBLAS
        count (:meth:`run_all`), its solves as beside other threads': the bits of the same
        computation in a reduction pinned to one thread. Started only where its
        factorisation and dense columns fit in :data:`AHEAD_SHARE` of the memory available
        after the sweep's factorisations (at 1e6 DOFs: 4.0 GB estimated, 3.8 GB measured, of
        15.9 GB; it is done before the streams have their groups in flight).

        Then, once the warm start is built, Craig-Bampton's bases (:attr:`ahead_cb`,
        :meth:`craig_bampton`: the factorisations and the warm start are all they need), for a
        model small beside the memory (:data:`CB_AHEAD_SHARE`): at `medium` they were the
        reductions' longest task, 4 s of the tail after the sweep, and are built in the cycles
        the streams leave."""
        names = [n for n in self.ahead if n not in self._attachment]
        free = _available_bytes()
        # Craig-Bampton's bases beside the streams only for a model small beside the memory:
        # the streams' groups are sized to what is available when they start (at 1e6 DOFs the
        # study's peak is 21 of 24 GiB), and its interior modes and solves would come on top
        cb = self.ahead_cb if self.ahead_cb is not None and free is not None and \
            self.system.p * STUDY_BYTES_PER_DOF <= CB_AHEAD_SHARE * free and \
            _cb_key(*self.ahead_cb) not in self._cb else None
        need = 1.3 * (self.factor_bytes or 0) + self.system.p * REDUCTION_COLUMNS * 8
        if not (names or cb) or self._ahead_thread is not None or free is None or \
                need > AHEAD_SHARE * free:
            return

        def body():
            _lowest_priority()
            with mkl_local_threads(1), solves_beside_others():
                for name in names:
                    with contextlib.suppress(Exception):  # (the reductions compute it again)
                        self.attachment_flexibility(
                            name, projection.attachment_loads(self.system, name), ahead=True)
                if cb is not None:
                    self._start_ready.wait()
                    with contextlib.suppress(Exception):
                        self.craig_bampton(*cb, ahead=True)

        self._ahead_thread = threading.Thread(target=body, name="sweep-ahead", daemon=True)
        self._ahead_thread.start()

    def warm_start(self, asm: Assembled):
        """The sweep's :class:`reduction.warmstart.ComponentModeStart` (built with the shared
        factorisations, components cut at 4 times the top the modes must reach), or ``None``
        (no shared factorisations, or ``eigensolver`` is neither "warm" nor "auto" for a sweep
        of at least :data:`reduction.settings.WARM_FROM` configurations of at least
        ``WARM_DOFS`` DOFs)."""
        solver = self.settings.eigensolver
        if solver == "auto":
            solver = "warm" if self.configurations >= WARM_FROM and asm.n >= WARM_DOFS \
                else "lanczos"
        if self.parts is None or solver != "warm":
            return None
        if self.start is None:
            t0 = time.perf_counter()
            self.start = ComponentModeStart(self.system, self.parts,
                                            coupled.joint_dofs(self.system), 4.0 * self.top_hz)
            self.start_s = time.perf_counter() - t0
        return self.start

    @property
    def top_hz(self) -> float:
        """The frequency the computed modes must reach: 1.5 times the top of the response and
        selection bands."""
        s = self.settings
        return 1.5 * max(s.band_hz[1], s.selection_band[1])

    def component_factor(self, name: str):
        """The shared factorisation of component ``name``'s ``K_c - sigma M_c`` with its
        ``sigma`` attribute, while the sweep holds them (:func:`reduction.study.run_studies`
        keeps them for Craig-Bampton's interior solves), else ``None``."""
        if self.parts is None or not self.parts.factors:
            return None
        return self.parts.factors[list(self.system.components).index(name)]

    def component_start(self, name: str):
        """The warm start's basis of component ``name``
        (:meth:`reduction.warmstart.ComponentModeStart.component`) while the sweep holds it
        (:func:`reduction.study.run_studies` keeps it for Craig-Bampton's fixed-interface
        modes), else ``None``."""
        if self.start is None or self.parts is None or not self.parts.factors:
            return None
        return self.start.component(name)

    def free(self) -> None:
        self.start = self._signals = None
        if self.parts is not None:
            self.parts.free()
            self.parts = None

    # -- the configurations --------------------------------------------------------------------
    def groups(self, configs: list[dict], group: int | None = None) -> list[list[dict]]:
        """``configs`` in consecutive groups of ``group`` (default :attr:`group`): what
        :meth:`run` takes together (and a :class:`reduction.distributed.DaskSweep` sends as one
        task: the same groups, the same bits)."""
        g = self.group if group is None else max(1, int(group))
        return [configs[i:i + g] for i in range(0, len(configs), g)]

    def run(self, configs: list[dict], design: bool = True, progress=None) -> list[FullOrder]:
        """:meth:`full_orders` of every one of :meth:`groups`, in order."""
        return [fo for g in self.groups(configs) for fo in self.full_orders(g, design, progress)]

    def run_all(self, batches: list[tuple[list[dict], bool]], progress=None) -> list:
        """``[run(configs, design) for configs, design in batches]``, every batch's groups on
        :meth:`stream_count` concurrent streams (module text); the results in order."""
        k, group = self.stream_plan(sum(len(configs) for configs, _ in batches))
        jobs = [(g, design) for configs, design in batches
                for g in self.groups(configs, group)]
        threads = max(1, cpu_count() // k)
        if k < 2:
            return [self.run(configs, design, progress) for configs, design in batches]
        # (OpenBLAS at the streams' count from the warm start on, for the work ahead too)
        with blas_threads(threads):
            first = self._prepare(jobs[0][0][0], threads)
            if self.parts is not None:
                with pinned_threads(threads):
                    pool = ThreadPoolExecutor(k, thread_name_prefix="sweep-stream")
                    try:
                        done = list(pool.map(lambda job: self.full_orders(job[0], job[1],
                                                                          progress), jobs))
                    finally:  # an error (or Ctrl-C) stops the groups not yet started
                        pool.shutdown(wait=True, cancel_futures=True)
                if self._ahead_thread is not None:  # (before OpenBLAS is another count)
                    self._ahead_thread.join()
        if self.parts is None:  # (no shared factors after all: one at a time, as before)
            return [self.run(configs, design, progress) for configs, design in batches]
        done[0][0].timings_s.update(first)
        out, it = [], iter(done)
        for configs, _ in batches:
            out.append([fo for _ in self.groups(configs, group) for fo in next(it)])
        return out

    def side_by_side(self, tasks: int) -> int:
        """Concurrent streams for ``tasks`` independent pieces of work on this sweep's model
        (the reductions of :func:`reduction.study.run_studies`).

        As :meth:`stream_count`, but a reduction holds less than a configuration: up to
        :data:`REDUCTION_COLUMNS` dense columns of the stacked size and one factorisation of
        the largest component (its PARDISO working memory 30% above the factor), and the
        streams need them to fit in :data:`REDUCTION_SHARE` of the available memory. (Under
        the configurations' rule, the 1e6-DOF model's reductions ran one at a time.) Before
        any factorisation of this sweep's (unknown factor size): the configurations' rule.
        """
        if self.factor_bytes is None:
            return self._streams(tasks, COLUMNS_IN_FLIGHT)
        k = min(_streams_setting(), cpu_count(), tasks)
        if k < 2 or threads_pinned():
            return 1
        free = _available_bytes()
        each = self.system.p * REDUCTION_COLUMNS * 8 + 1.3 * self.factor_bytes
        return k if free is not None and k * each <= REDUCTION_SHARE * free else 1

    def stream_count(self, jobs: list, group: int | None = None,
                     columns: int = COLUMNS_IN_FLIGHT) -> int:
        """Concurrent streams for ``jobs`` (groups of ``group`` configurations, default
        :attr:`group`): :data:`STREAMS` (``EPA_SWEEP_STREAMS`` if set), at most one per core
        and per group; 1 under :func:`reduction.factor.pinned_threads`, for a sweep that does
        not share its factors, or when the groups in flight would not fit in
        :data:`STREAM_SHARE` of the memory available (``columns`` a configuration)."""
        g = self.group if group is None else group
        k = self._streams(len(jobs), g * columns)
        # (the assembled n is p less a few slaves: p tells whether the factors are shared)
        if self.configurations < 2 or self.system.p <= self.dense_below or \
                self.parts is None and self.tried:
            return 1
        return k

    def stream_plan(self, configs: int) -> tuple[int, int]:
        """``(streams, group)`` for :meth:`run_all`'s ``configs`` configurations: the
        :meth:`stream_count` of groups of :attr:`group`; where only the memory keeps two of them
        from running at once, two streams of the largest smaller group that fit (at 1e6 DOFs
        on 24 GiB, groups of 2 for the setting's 4: as many configurations in flight as one
        stream of 4, and the second core busy, 1.33x faster over 8 configurations; a
        configuration's bits are then those of a serial run with ``lockstep`` that group),
        else one stream of :attr:`group`."""
        def count(g: int, columns: int = COLUMNS_IN_FLIGHT) -> int:
            return self.stream_count([None] * -(-configs // g), g, columns)

        k = count(self.group)
        if k > 1 or count(self.group, 0) < 2:  # (streams, or none whatever the memory)
            return k, self.group
        group = self.group
        while group > 1:
            group = (group + 1) // 2 if group > 2 else 1
            k = count(group)
            if k > 1:
                return k, group
        return 1, self.group

    def _streams(self, tasks: int, columns: int) -> int:
        """:data:`STREAMS` (``EPA_SWEEP_STREAMS`` if set), at most one per core and per task;
        1 under pinned threads, or when that many tasks of ``columns`` dense columns of the
        stacked size each would not fit in :data:`STREAM_SHARE` of the memory available
        (unknown, without ``/proc/meminfo``: 1)."""
        k = min(_streams_setting(), cpu_count(), tasks)
        if k < 2 or threads_pinned():
            return 1
        free = _available_bytes()
        return k if free is not None and \
            k * self.system.p * columns * 8 <= STREAM_SHARE * free else 1

    def _prepare(self, config: dict, threads: int) -> dict:
        """Factorise the components and build the warm start at ``config`` before the streams
        start (once; the solves on every core, the dense products on the streams' ``threads``:
        numpy's OpenBLAS sums some products in another order on another thread count, and the
        streams' bits are those of a serial run pinned to ``threads``); their times, for the
        first configuration's timings."""
        asm = self.assemble(config)
        if not self._scale_checked:  # (a NaN stops here, before any factorisation)
            eigen.check_scale(sp.csr_matrix(asm.K), sp.csr_matrix(asm.M))
            self._scale_checked = True
        fresh = not self.tried
        with blas_threads(threads):
            self.factor(asm)
            if self.parts is None:
                return {}
            self._compute_ahead()
            t = {"factorisation": self.factorisation_s} if fresh else {}
            try:
                if self.start is None and self.warm_start(asm) is not None:
                    t["warm_start"] = self.start_s
            finally:  # (Craig-Bampton ahead waits for it: built, or not to be)
                self._start_ready.set()
        return t

    def full_order(self, config: dict, design: bool = True, progress=None) -> FullOrder:
        """Assemble, solve modes, pseudo-static gain, MIC selection, FRF and zeros at one angle."""
        return self.full_orders([config], design, progress)[0]

    def full_orders(self, configs: list[dict], design: bool = True,
                    progress=None) -> list[FullOrder]:
        """:meth:`full_order` of a group of configurations, their statics and zeros in lockstep.

        The eigensolves run one after the other; then, when the configurations solve through
        the shared component factors, their statics and zeros (a sequence of Krylov block
        solves of ``a + m`` columns each, :mod:`reduction.remainder`) run as turn-taking tasks
        whose solves are made together (:class:`reduction.lockstep.Lockstep`,
        :func:`reduction.coupled.solve_together`): one pass over the factors for the group's
        step. A configuration's result depends on the configurations of its group only. One
        with a factorisation of its own (no shared factors, or the dense path) is finished at
        once, so that no two such factorisations are held together.
        """
        out: list[FullOrder | None] = [None] * len(configs)
        heads = {}
        for k, c in enumerate(configs):
            t, asm, md = self._head(c)
            if isinstance(md.factor, coupled.CoupledFactor):
                heads[k] = (t, asm, md)
            else:
                out[k] = self._tail(c, design, asm, md, t, time.perf_counter, progress)
        if len(heads) == 1:
            (k, (t, asm, md)), = heads.items()
            out[k] = self._tail(configs[k], design, asm, md, t, time.perf_counter, progress)
        elif heads:
            order = sorted(heads)
            ls = Lockstep(_solve_many)

            def task(j):
                k = order[j]
                t, asm, md = heads[k]
                own = md.factor
                md.factor = ls.factor(j, own)
                try:
                    return self._tail(configs[k], design, asm, md, t, lambda: ls.clock(j),
                                      progress, own)
                finally:
                    md.factor = None if md.factor is None else own

            for k, fo in zip(order, ls.run([task] * len(order)), strict=True):
                fo.modes.info["lockstep"] = {"group": len(order), "batches": ls.batches}
                out[k] = fo
        return out

    def _head(self, config: dict):
        """``(timings, Assembled, Modes)``: the assembly and the eigensolve at ``config``."""
        t = {}
        t0 = time.perf_counter()
        asm = self.assemble(config)
        t["assembly"] = time.perf_counter() - t0
        first = not self.tried
        t0 = time.perf_counter()
        md = self._modes(asm)
        t["eigensolve"] = time.perf_counter() - t0
        if first and self.tried:  # this configuration factorised the components
            t["eigensolve"] -= self.factorisation_s + self.start_s
            t["factorisation"] = self.factorisation_s
            t["warm_start"] = self.start_s
        return t, asm, md

    def _tail(self, config, design, asm, md, t, clock, progress=None, own=None) -> FullOrder:
        """Pseudo-static gain, MIC selection, FRF and zeros after the eigensolve (``clock``
        times the stages; ``own``: the configuration's own factor where ``md.factor`` is a
        group's turn at it)."""
        t0 = clock()
        G = asm.G.toarray()
        Ht = asm.H.T.toarray()
        basis = self._remainder(asm, md, G, Ht, md.factor if own is None else own)
        info = {"converged": False}
        if basis is not None:  # both loads' statics from one Krylov space (reduction.remainder)
            a = G.shape[1]
            F_e, info = basis.elastic_response(np.arange(a + Ht.shape[1]), md.n_rigid)
            F_e_G, F_e_H = F_e[:, :a], F_e[:, a:]
            md.info["statics_blocks"] = info["blocks"]
        if not info["converged"]:  # no shifted factor, or a Krylov space that did not settle
            md.info["statics"] = "separate solves" if basis is None else "separate solves: " \
                "the Krylov space did not settle"
            try:
                F_e_G = statics.elastic_response(asm.K, asm.M, md, G)
                F_e_H = statics.elastic_response(asm.K, asm.M, md, Ht)
            except FactorizationError as e:  # (was an internal error after every eigensolve)
                raise ModelError(
                    f"{self.system.source}: at {describe_configuration(asm.config)}: the "
                    f"stiffness with its {md.n_rigid} rigid-body and mechanism DOFs held is not "
                    "positive definite: the model has a zero-energy motion that is none of its "
                    "rigid-body motions or joint mechanisms (a part joined to the rest along one "
                    f"direction only, a mechanism inside a component) ({e})") from None
        t["statics"] = clock() - t0
        hh, gg = np.einsum("ij,ij->j", Ht, F_e_H), np.einsum("ij,ij->j", G, F_e_G)
        scale, flex = pair_bounds(hh, gg, np.einsum("ij,ij->j", Ht, Ht),
                                  np.einsum("ij,ij->j", G, G))
        fo = self._select(config, design, asm, md, G, F_e_G, scale, flex)
        if self.settings.responses:
            self._responses(fo, t, basis, clock)
        fo.timings_s = t
        del basis
        self._drop(fo)
        if progress:
            progress(describe(fo))
        return fo

    def _modes(self, asm: Assembled) -> eigen.Modes:
        """:meth:`_solve_modes`, a rigid-body count that is not the joints' an error naming the
        system and the configuration (it was an internal error)."""
        try:
            return self._solve_modes(asm)
        except eigen.RigidBodyCountError as e:
            raise rigid_count_error(self.system, asm.config, e.found, e.expected) from None
        except np.linalg.LinAlgError as e:
            if "have no mass" not in str(e) and "no mass and no stiffness" not in str(e):
                raise
            asked = f" [reduction] modes = {self.settings.modes}:" \
                if self.settings.modes is not None else ""
            raise ModelError(f"{self.system.source}:{asked} at "
                             f"{describe_configuration(asm.config)}: {e}") from None

    def _solve_modes(self, asm: Assembled) -> eigen.Modes:
        """Rigid + max(3 count, 20) modes by default, doubled until they reach 1.5 times the
        top of the response (and selection) band, as a modal solution for a band would: every
        mode in it is a MIC candidate, and the zeros' projection needs them all."""
        s, nr = self.settings, asm.expected_rigid
        ceiling = self._finite_modes(asm)
        nmodes = min(s.modes or (nr or 0) + max(3 * s.count, 20), ceiling)
        if s.modes is not None and s.modes > ceiling and ceiling < asm.n - 1 and \
                not self._short_warned:
            self._short_warned = True
            warnings.warn(f"{self.system.source}: [reduction] modes = {s.modes}: the model has "
                          f"{ceiling} finite-frequency modes (the rank of its mass; DOFs without "
                          f"mass are static): {ceiling} are computed", stacklevel=2)
        factor = self.factor(asm)
        exact = rigid_modes(self.system, asm)
        # the exact rigid-body (and, supported, mechanism) modes are kept out of the iteration
        # where they are all of them: the near-zero cluster is then exact, whatever the round-off
        # of the solves (a soft mode beside a mechanism cannot blur the count)
        lock = lockable_rigid_modes(exact, nr)
        r = 0 if lock is None else lock.shape[1]
        # "lanczos" and "warm" are "auto" (dense below dense_below DOFs, Lanczos above, the
        # warm iterations when a start is given); ARPACK where a sparse solver runs at all
        kw = {"method": "arpack" if s.eigensolver == "arpack" and asm.n > self.dense_below
              else "auto", "deflate": lock}
        start = self.warm_start(asm) if factor is not None else None
        top = self.top_hz
        if start is not None:
            # synthesis frequencies are upper bounds: at least as many modes lie below the top,
            # so the count is doubled as the cold path would, before the solve
            w, q = start.ritz(asm, min(asm.n - 1, 4 * nmodes + 16))
            below = int(np.sum(w < (2 * np.pi * top) ** 2))
            while s.modes is None and below + 1 > nmodes and nmodes < ceiling:
                nmodes = min(2 * nmodes, ceiling)
            # guard columns: the synthesis' own residual decides convergence, the guards only
            # the one inverse iteration's margin; 8 gave the frequencies of 16 (within 1e-10 of
            # a block Lanczos to 1e-13 at `medium`), the eigensolve 20% faster
            guard = max(WARM_GUARDS, (nmodes - (nr or 0)) // 4)
            if q.shape[1] < nmodes + guard:  # (a count doubled past the first Ritz pairs)
                w, q = start.ritz(asm, min(asm.n - 1, nmodes + guard))
            q = q[:, :min(nmodes + guard, q.shape[1])]
            # (the synthesis' first r Ritz vectors are its rigid-body modes: the exact ones
            # are deflated instead, so they are not lifted)
            X, MX = start.lift(asm, q[:, r:], mass=True)
            # the first block solve finds the synthesis converged when its shift-inverted
            # residual is within WARM_TOL (block Lanczos: 1e-10 and then a refinement): the
            # returned pairs are one inverse iteration beyond it. That block, A^-1 M X, comes
            # from the components' solves of their bases (ComponentModeStart.inverted): no
            # pass over the factors at a configuration whose synthesis has converged
            kw.update(start=X, start_m=MX, tol=WARM_TOL)
            if start.inverts(factor):
                kw["start_op"] = lambda T, q=q[:, r:], MX=MX: start.inverted(factor, q, MX, T)
        sigma = self.parts.sigma if self.parts is not None else None
        scale_check = not self._scale_checked
        while True:
            try:
                md = eigen.modes(asm.K, asm.M, nmodes, expected_rigid=nr, factor=factor,
                                 sigma=sigma, scale_check=scale_check, split_check=False,
                                 rigid_count=nr, **kw)
                break
            except eigen.ModeMemoryError as e:  # (the file and the setting that asked)
                asked = f" [reduction] modes = {s.modes}:" if s.modes is not None else ""
                raise ModelError(f"{self.system.source}:{asked} {e}") from None
            except eigen.ModeAccuracyError as e:
                if "start" not in kw and isinstance(factor, coupled.CoupledFactor) and \
                        not factor.refine:
                    # (the components' coupled solve lost digits here: once more with each
                    # solve refined on the assembled operator, this configuration only, so
                    # a distributed sweep gives the same bits)
                    factor.refine = True
                    scale_check = False
                    continue
                if "start" not in kw:
                    raise ModelError(f"{self.system.source}: at "
                                     f"{describe_configuration(asm.config)}: {e}") from None
                # (a start the synthesis got wrong, a component's rigid motions not exact: a
                # spring between grids apart; the block Lanczos solve from scratch instead)
                for k in ("start", "start_m", "start_op", "tol"):
                    kw.pop(k, None)
                scale_check = False
        self._scale_checked = True  # the joints change no entry's magnitude: once a sweep
        while s.modes is None and md.frequencies_hz[-1] < top and nmodes < ceiling:
            nmodes = min(2 * nmodes, ceiling)
            md = eigen.modes(asm.K, asm.M, nmodes, expected_rigid=nr, factor=md.factor,
                             sigma=md.sigma, method=kw["method"], deflate=kw["deflate"],
                             scale_check=False, split_check=False, rigid_count=nr)
        if s.modes is not None and md.frequencies_hz[-1] < s.selection_band[1] and \
                len(md.frequencies_hz) < asm.n and not self._short_warned:
            self._short_warned = True  # (once a sweep: the first configuration says it)
            # (the band's modes above the last computed were missing from the selection, and
            # the report said the band held fewer candidates than asked for)
            warnings.warn(f"{self.system.source}: [reduction] modes = {s.modes}: at "
                          f"{describe_configuration(asm.config)} the computed modes reach "
                          f"{md.frequencies_hz[-1]:.4g} Hz, below the selection band's top "
                          f"{s.selection_band[1]:g} Hz: the band's modes above it are not "
                          "candidates (leave modes out: enough to reach the band)",
                          stacklevel=2)
        # warn of the modes kept, not of a solve whose count was then doubled: in it a soft
        # near-mechanism may still carry a trace of the rigid-body modes that the larger
        # solve removes (the test stand's 0.24 Hz mode, 1.5e-13 against 2.7e-10)
        eigen.check_split(md)
        if exact is not None and exact.shape[1] == md.n_rigid:
            # the eigensolver's near-zero cluster is accurate to its tolerance only; the
            # geometric rigid-body modes are exact, and the gains and residuals depend on them
            md.Phi[:, : md.n_rigid] = exact
        return md

    def _finite_modes(self, asm: Assembled) -> int:
        """The most modes a default count may ask for: ``n - 1``, and on a small model (the
        dense eigensolver's, or one asked for a quarter of its DOFs) the rank of ``M``, the
        pencil's finite modes (a lumped-mass deck of 11 DOFs, 9 with mass, was refused: '2 of
        the 11 requested modes have no mass', naming no file; fuzz round 16). ``M``'s rank is
        the same at every configuration (the joints turn the components)."""
        if self._finite is None:
            s, nr = self.settings, asm.expected_rigid
            asked = s.modes or (nr or 0) + max(3 * s.count, 20)
            small = asm.n <= self.dense_below or 4 * asked > asm.n
            self._finite = min(asm.n - 1, eigen.mass_rank(asm.M) if small else asm.n)
        return max(self._finite, 1)

    def _remainder(self, asm, md, G, Ht, own=None, max_blocks: int = 40):
        """The modes and a Krylov basis of the rest started from every input and output
        (:class:`reduction.remainder.RemainderBasis`), or ``None`` without a shifted factor.
        Its first block ``A^-1 [G, H^T]`` from the sweep's :meth:`signal_solves` where
        ``own`` is a coupled factor of the sweep's components."""
        if md.factor is None or md.sigma is None or not md.sigma < 0:
            return None
        B = np.hstack([G, Ht])
        first = None
        signals = self.signal_solves() if isinstance(own, coupled.CoupledFactor) and \
            own.parts is self.parts else None
        if signals is not None:
            Bs, W = signals
            rows = [Bs[self.parts.blocks[c]][local] for c, local in own.joint_rows()]
            first = own.solve_given(B, rows, W)
        return RemainderBasis(asm.K, asm.M, md.factor, md.omega2, md.Phi, B,
                              max_vectors=max_blocks * B.shape[1], first=first)

    def _select(self, config, design, asm, md, G, F_e_G, scale, flex) -> FullOrder:
        """MIC selection; ``scale`` and ``flex`` are the pairs' Cauchy-Schwarz bounds and the
        signals' flexibilities (:attr:`FullOrder.gain_scale`, ``signal_flexibility``)."""
        s = self.settings
        mic = selection.modal_influence(md.omega2, md.Phi, G, asm.H, md.n_rigid)
        # a pair without response (by symmetry, or an output that sees only a mechanism) has
        # MICs of round-off, which its own normalisation made scores up to 1 for modes no
        # signal sees (the arm at shoulder 90: 255 Hz scored 1.0 for 2.7e-26)
        dead = _without_response(flex) | (mic.max(axis=0, initial=0.0) <= NO_RESPONSE * scale)
        score = selection.mic_score(mic, live=~dead)
        try:
            # count = 0 with a threshold: by the threshold alone
            count = None if s.count == 0 and s.threshold is not None else s.count
            sel = selection.select(md.frequencies_hz, score, md.n_rigid, count=count,
                                   threshold=s.threshold, band_hz=s.selection_band)
        except ModelError as e:
            raise ModelError(f"{self.system.source}: [reduction] at {config}: {e}") from None
        res = md.residuals[md.n_rigid:]
        fo = FullOrder(config, design, asm, md, md.frequencies_hz.copy(),
                       np.asarray(asm.H @ F_e_G), sel, score, s.count, F_e_G, G,
                       float(np.max(res)) if len(res) else 0.0, gain_scale=scale,
                       signal_flexibility=flex)
        fo.X_targets = spmm(asm.P, md.Phi[:, sel])
        fo.MX_targets = spmm(self.stacked_mass, fo.X_targets)
        return fo

    def _check_overdamped(self, om: np.ndarray, config) -> None:
        """A warning, once a sweep, where Rayleigh damping makes a flexible mode in the band
        overdamped (``zeta = (alpha / omega + beta omega) / 2 > 1``): its resonance is gone from
        the responses (``rayleigh = [0, 1]`` gave ratios up to 13.7, silently, where a modal
        ratio of 1 or more is an error)."""
        s = self.settings
        if self._overdamped_warned or s.damping.kind != "rayleigh" or not len(om):
            return
        f = om / (2 * np.pi)
        inband = (f >= s.band_hz[0]) & (f <= s.band_hz[1])
        zeta = s.damping.ratios(om)
        over = inband & (zeta >= 1.0)
        if over.any():
            self._overdamped_warned = True
            i = int(np.flatnonzero(over)[np.argmax(zeta[over])])
            warnings.warn(f"{self.system.source}: [response] damping rayleigh = "
                          f"{list(s.damping.values)}: at {describe_configuration(config)} "
                          f"{int(over.sum())} flexible mode(s) in the band are overdamped "
                          f"(zeta >= 1; {f[i]:.4g} Hz: zeta = {zeta[i]:.3g}): their resonances "
                          "are gone from the responses (C = alpha M + beta K, alpha in 1/s and "
                          "beta in s)", stacklevel=2)

    def _responses(self, fo: FullOrder, t: dict, basis=None, clock=time.perf_counter) -> None:
        """The modal + residual FRF over the settings' grid, and the zeros in the band."""
        s, md, asm = self.settings, fo.modes, fo.asm
        t0 = clock()
        fl = slice(md.n_rigid, None)
        R = fo.F_e_G - md.Phi[:, fl] @ ((md.Phi[:, fl].T @ fo.G) / md.omega2[fl][:, None])
        om = np.sqrt(np.clip(md.omega2, 0.0, None))
        om[: md.n_rigid] = 0.0
        self._check_overdamped(om[fl], fo.asm.config)
        fo.frf = response.modal_frf(s.frf_grid(), md.omega2, md.Phi, fo.G, asm.H,
                                    s.damping.ratios(om), md.n_rigid,
                                    residual=np.asarray(asm.H @ R),
                                    modal_damping=s.damping.coefficients(om))
        t["frf"] = clock() - t0
        t0 = clock()
        if {"all": True, "design": fo.design, "none": False}[s.zeros_at]:
            gone = fo.vanishing()
            try:
                zeros = response.pair_zeros(asm.K, asm.M, fo.G, asm.H, s.band_hz, md, basis,
                                            skip=gone)
                fo.zeros = {p: (None if gone[p] else z) for p, z in zeros.items()}
            except Exception as e:  # noqa: BLE001 - a failed zero solve must not lose the study
                fo.zeros, fo.zeros_error = None, f"{type(e).__name__}: {e}"
                warnings.warn(f"{self.system.source}: at {describe_configuration(fo.config)} "
                              f"the full-order transmission zeros failed ({fo.zeros_error}): "
                              "that configuration's zeros are left out of the comparison "
                              "(summary.json: zeros_error)", stacklevel=2)
        t["zeros"] = clock() - t0

    def _drop(self, fo: FullOrder) -> None:
        """Drop ``K``, ``M``, the factorisation and the modes neither rigid nor selected (at 1e6
        DOFs each column is 8 MB): the comparisons need none of them."""
        md = fo.modes
        held = sum(getattr(A, "data", np.empty(0)).nbytes for A in (fo.asm.K, fo.asm.M))
        fo.asm.K = fo.asm.M = None
        if md.factor is not None and hasattr(md.factor, "free"):
            md.factor.free()  # PARDISO's memory now, not at some later garbage collection
        md.factor = None
        if held >= GC_FROM_BYTES:  # (a full collection costs 60 ms: where it frees much)
            gc.collect()
        keep = np.concatenate([np.arange(md.n_rigid), fo.selected])
        md.Phi = md.Phi[:, keep] if fo.design else None
        md.omega2 = md.omega2[keep]
        fo.selected_local = np.arange(md.n_rigid, len(keep))


def pair_bounds(hh, gg, h_norm2, g_norm2) -> tuple:
    """The pairs' Cauchy-Schwarz bounds ``sqrt((h^T F_e h)(g^T F_e g))`` (m x a) and the
    signals' flexibilities per unit of their coefficients, ``h^T F_e h / h^T h`` (the same in
    any units of a signal), from ``hh = h^T F_e h``, ``gg = g^T F_e g`` and the coefficients'
    squared norms: :attr:`FullOrder.gain_scale` and ``signal_flexibility``."""
    scale = np.sqrt(np.abs(np.outer(hh, gg)))
    flex = (np.abs(hh) / np.maximum(h_norm2, 1e-300), np.abs(gg) / np.maximum(g_norm2, 1e-300))
    return scale, flex


def vanishing(gain, scale, flex) -> np.ndarray:
    """``m x a`` bool: a gain at most :data:`VANISHING` of its bound, or a pair whose output
    or input has no response (:func:`_without_response`; ``flex`` None: none)."""
    dead = _without_response(flex) if flex is not None else np.zeros(np.shape(gain), bool)
    return (np.abs(gain) <= VANISHING * scale) | dead


def _without_response(flex) -> np.ndarray:
    """``m x a`` bool (:meth:`FullOrder.no_response`) from the signals' flexibilities
    ``(outputs, inputs)``: a pair whose output or input has at most :data:`NO_RESPONSE` of the
    largest signal's."""
    fh, fg = (np.asarray(f, dtype=float) for f in flex)
    top = max(float(fh.max(initial=0.0)), float(fg.max(initial=0.0)))
    return np.logical_or.outer(fh <= NO_RESPONSE * top, fg <= NO_RESPONSE * top)


def _cb_key(spec, rtol: float) -> tuple:
    """:meth:`Sweep.craig_bampton`'s key of its bases (``cb_spec`` may be a dict)."""
    return repr(spec), float(rtol)


class _AgainError(Exception):
    """An attachment flexibility computed ahead failed: the caller computes it again."""


def _lowest_priority() -> None:
    """This thread at the lowest scheduling priority (Linux: a thread is a task of its own;
    elsewhere nothing)."""
    with contextlib.suppress(AttributeError, OSError):
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 19)


def _streams_setting() -> int:
    """``EPA_SWEEP_STREAMS``, else :data:`STREAMS`."""
    text = os.environ.get("EPA_SWEEP_STREAMS", "").strip()
    try:
        return int(text) if text else STREAMS
    except ValueError:
        raise ValueError(f"EPA_SWEEP_STREAMS={text!r}: expected a whole number of concurrent "
                         "streams (1: one thing at a time)") from None


def _available_bytes() -> int | None:
    """``MemAvailable`` of ``/proc/meminfo`` in bytes, or ``None`` where there is none."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _solve_many(factors, B) -> list:
    """:func:`reduction.coupled.solve_together` for factors sharing their components' factors,
    else one solve each."""
    parts = getattr(factors[0], "parts", None)
    if len(factors) > 1 and all(isinstance(f, coupled.CoupledFactor) and f.parts is parts
                                for f in factors):
        return coupled.solve_together(factors, B)
    return [f.solve(b) for f, b in zip(factors, B, strict=True)]


def describe(fo: FullOrder) -> str:
    """One progress line for a configuration's full-order result."""
    return (f"full order at {fo.config}: {fo.asm.n} DOFs, {fo.n_rigid} rigid, "
            f"{len(fo.selected)} selected, {sum(fo.timings_s.values()):.1f} s")
