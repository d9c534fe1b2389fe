"""A reduction study: sweep -> selection -> reductors -> comparisons (what ``epa reduce`` runs).

    >>> study = run_study(system)                                     # doctest: +SKIP
    >>> study.models["epa-component"].at(clock=75).frequencies_hz     # doctest: +SKIP
    >>> [c.kept_max_rel_error for c in study.comparisons["pa"]]       # doctest: +SKIP

:func:`run_study` checks every setting first (:mod:`reduction.settings`), computes the full order
at every design and evaluate configuration (:class:`reduction.sweep.Sweep`), builds one
:class:`reduction.model.ReducedModel` per method (:mod:`reduction.reductors`) and compares each
with the full order at every configuration (:mod:`reduction.compare`). It returns typed objects
and never prints (progress goes through the ``progress`` callback), plots or writes: the files
are :mod:`reduction.report`'s.
"""

from __future__ import annotations

import hashlib
import os
import threading
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fe import ModelError

from . import compare as cmp
from . import eigen, statics
from .compare import Comparison
from .factor import cpu_count, pinned_threads
from .model import ReducedModel, file_hashes
from .projection import keeps_whole
from .reductors import REDUCTORS
from .settings import (
    METHODS,
    Settings,
    complete_configuration,
    projection_design,
    settings_of,
)
from .sweep import FullOrder, Sweep
from .system import (
    System,
    assemble,
    configuration_key,
    describe_configuration,
    lockable_rigid_modes,
    rigid_modes,
)

assert set(METHODS) == set(REDUCTORS), "every method named in the settings has a reductor"


@dataclass
class Study:
    """A study's results: full order per configuration, one model and its comparisons per method.

    ``comparisons[method]`` follows ``fulls``: the design configurations, then the evaluate ones.
    """

    system: System
    settings: Settings
    designs: list[FullOrder]
    evaluates: list[FullOrder]
    models: dict[str, ReducedModel]
    comparisons: dict[str, list[Comparison]]
    timings_s: dict = field(default_factory=dict)
    sweep: Sweep | None = field(default=None, repr=False)

    @property
    def fulls(self) -> list[FullOrder]:
        return self.designs + self.evaluates

    @property
    def frf_hz(self) -> np.ndarray:
        return self.settings.frf_grid()

    def results(self):
        """``(FullOrder, {method: Comparison})`` for every configuration, in order."""
        for k, fo in enumerate(self.fulls):
            yield fo, {m: c[k] for m, c in self.comparisons.items()}


def run_study(system: System, overrides: dict | None = None, progress=None,
              full: Study | None = None, sweep_factory=None) -> Study:
    """Full order at every design and evaluate configuration, then every method's reduction.

    ``full``, an earlier study with the same selection settings, lends its full-order results
    and its sweep's shared objects (a second projection variant, say). ``sweep_factory(system,
    settings, configurations)`` makes the sweep (default :class:`Sweep`, serial; e.g. a
    :class:`reduction.distributed.DaskSweep`).
    """
    system = _as_system(system)
    if full is None:
        return run_studies(system, [overrides], progress, sweep_factory)[0]
    s = settings_of(system, overrides)
    # (a count or band of its own was taken without a check: the files then recorded settings
    # the lent full-order results were not computed with)
    _check_shared(system, [full.settings, s], "run_study()'s settings differ from those of "
                  "the study given as full=")
    return _reduce_and_compare(system, [s], (full.designs, full.evaluates, full.sweep),
                               [{"full_order": 0.0}], time.perf_counter(), progress)[0]


# the settings a study's reductions read and its full-order sweep does not: studies that differ
# in these only can share one sweep (run_studies)
REDUCTION_ONLY = ("methods", "projection", "svd_rtol", "residual_at", "cb_modes", "save_bases")


def run_studies(system: System, variants: list[dict | None], progress=None,
                sweep_factory=None) -> list[Study]:
    """One :class:`Study` per entry of ``variants`` (overrides, as :func:`run_study` takes),
    all on one full-order sweep: ``run_study`` of each, the full order computed once.

    The variants may differ in :data:`REDUCTION_ONLY` settings (the methods, the projection,
    ...) only; every other setting shapes the full-order results they share. Every
    (variant, method) is one task, its reduction and then its comparisons, run on the sweep's
    streams side by side (:func:`_reduce_and_compare`), so that a short study's reductions fill
    the core a long one's (Craig-Bampton's) leaves idle. Each model and comparison has the bits
    it has from :func:`run_study` alone (one thread per task, whatever the timing).

    ``timings_s``: the first study's ``full_order`` is the sweep's wall time (the others
    ``0.0``: lent), each study's ``reduce_<method>``, ``compare`` and ``responses`` the times
    of its own tasks, its ``total`` the wall time of the whole call.
    """
    system = _as_system(system)
    if not len(variants):  # (an IndexError deep inside)
        raise ValueError(f"{system.source}: run_studies() needs at least one variant "
                         "(overrides, or None for the system's own settings)")
    settings = [settings_of(system, o) for o in variants]
    _check_shared(system, settings)
    _check_connection_nodes(system)
    if all(getattr(c, "rigid", False) for c in system.components.values()):
        # (two [rigid] bodies on a hinge: "the stiffness ... is not positive definite: a
        # zero-energy motion that is none of its rigid-body motions", fuzz round 9)
        raise ModelError(f"{system.source}: every component is rigid ([rigid]): the system "
                         "has rigid-body and mechanism modes only, no flexible one, and there "
                         "is nothing to reduce (epa modes lists them)")
    nr = system.expected_rigid()
    if settings[0].modes is not None and nr is not None and settings[0].modes <= nr:
        # (the selection then said count, threshold and band leave nothing)
        raise ValueError(f"{system.source}: [reduction] modes = {settings[0].modes}: the "
                         f"full-order modes per configuration must reach past the system's {nr} "
                         "rigid-body modes (give more, or leave it out: enough to reach the band)")
    t0 = time.perf_counter()
    # Craig-Bampton solves its interiors through the sweep's component factorisations, and
    # starts its fixed-interface modes from the sweep's warm start
    cb = any("cb" in s.methods for s in settings)
    designs, evaluates, sweep = full_order_sweep(
        system, settings[0], progress, sweep_factory=sweep_factory, keep_factors=cb,
        ahead=any("epa-component" in s.methods for s in settings),
        ahead_cb=next(((s.cb_spec, s.svd_rtol) for s in settings if "cb" in s.methods), None))
    try:
        first = {"component_factorisation": sweep.factorisation_s or sum(
            fo.timings_s.get("factorisation", 0.0) for fo in designs + evaluates),
            "full_order": time.perf_counter() - t0}
        timings = [first] + [{"full_order": 0.0} for _ in settings[1:]]
        return _reduce_and_compare(system, settings, (designs, evaluates, sweep), timings, t0,
                                   progress)
    finally:
        sweep.free()


def _as_system(system) -> System:
    """A :class:`System`, or the path of a system TOML file read (``run_study("system.toml")``
    had been an AttributeError); anything else is named."""
    if isinstance(system, (str, os.PathLike)):
        from .io import read_system

        return read_system(system)
    if not isinstance(system, System):
        raise ModelError(f"expected a System (reduction.read_system) or the path of a system "
                         f"file, got {type(system).__name__}")
    return system


def _check_connection_nodes(system: System) -> None:
    """Two connections of one component at one node are an error before any work: a reduced
    component keeps one name a node (its file's ``connection_names``), so the model written
    could not be read back, and a signal at one was saved under the other's name (fuzz
    round 13)."""
    for name, c in system.components.items():
        seen: dict[int, str] = {}
        for cn, conn in c.connections.items():
            node = int(conn.node)
            if node in seen:
                raise ModelError(f"{c.source}: connections {seen[node]!r} and {cn!r} of "
                                 f"component {name!r} are one node ({c.node_label(node)}): a "
                                 "reduced model keeps one connection a node; give one (joints "
                                 "and signals may all name it)")
            seen[node] = cn


def _check_shared(system: System, settings: list[Settings], what: str | None = None) -> None:
    """The variants of :func:`run_studies` (or a :func:`run_study` and the earlier study it
    borrows from) differ in :data:`REDUCTION_ONLY` settings only."""
    base = settings[0].as_dict()
    for k, s in enumerate(settings[1:], start=1):
        other = s.as_dict()
        differ = [n for n in base if n not in REDUCTION_ONLY and base[n] != other[n]]
        if differ:
            head = what or f"study variant {k} differs from the first"
            raise ValueError(f"{system.source}: {head} in "
                             f"{', '.join(differ)}: settings of the full-order sweep they "
                             "would share (only " + ", ".join(REDUCTION_ONLY) + " may differ)")


def configurations_of(system: System) -> tuple[list[dict], list[dict]]:
    """The design configurations (one, ``{}``, for a system without articulations) and the
    evaluate ones; a system with articulation parameters needs design configurations."""
    designs = system.design_configurations()
    if not designs and system.parameters:
        raise ModelError(f"{system.source}: [configurations]: no design configurations for the "
                         f"articulation parameter(s) {', '.join(system.parameters)}")
    keys = {configuration_key(c) for c in designs}
    evaluates = system.evaluate_configurations()
    again = [c for c in evaluates if configuration_key(c) in keys]
    if again:
        # (compared there already: solved twice, every result twice in the reports, and the
        # second's files in place of the first's)
        what = "is a design configuration" if len(again) == 1 else \
            "are design configurations"
        warnings.warn(f"{system.source}: [configurations] evaluate: "
                      f"{'; '.join(describe_configuration(c) for c in again)} {what}, compared "
                      "as one (evaluate lists the configurations to check a reduced model at "
                      "besides the design ones)", stacklevel=2)
        evaluates = [c for c in evaluates if configuration_key(c) not in keys]
    return designs or [{}], evaluates


def full_order_sweep(system: System, s: Settings, progress=None, shift=None,
                     sweep_factory=None, keep_factors: bool = False, ahead: bool = False,
                     ahead_cb: tuple | None = None):
    """``(design FullOrders, evaluate FullOrders, Sweep)``; the sweep's factorisations and warm
    start freed (``keep_factors``: kept, for Craig-Bampton; the caller frees them).
    ``ahead``: the flexible components' attachment flexibilities (component-level EP&A's) are
    computed beside the sweep (:attr:`reduction.sweep.Sweep.ahead`)."""
    designs, evals = configurations_of(system)
    make = sweep_factory or Sweep
    sweep = make(system, s, len(designs) + len(evals), shift=shift)
    if ahead and hasattr(sweep, "ahead"):
        sweep.ahead = [n for n, c in system.components.items() if not keeps_whole(c)]
    if ahead_cb is not None and hasattr(sweep, "ahead_cb"):
        sweep.ahead_cb = ahead_cb
    kept = False
    try:
        if hasattr(sweep, "run_all"):  # (a sweep of its own with run only: one batch each)
            d, e = sweep.run_all([(designs, True), (evals, False)], progress)
        else:
            d, e = sweep.run(designs, True, progress), sweep.run(evals, False, progress)
        kept = keep_factors
        _check_influence(system, s, d)
        return d, e, sweep
    finally:
        if not kept:  # (an error frees them in any case)
            sweep.free()


INFLUENCE_FLOOR = 1e-10
"""Selected modes whose normalised modal influence is at most this (of the largest flexible
mode's, every pair): the signals neither excite nor observe them (a warning)."""


def _check_influence(system: System, s: Settings, designs: list) -> None:
    """A warning when the modes selected at design configurations carry no influence: the
    two-link arm's 0-40 Hz band held only out-of-plane modes (normalised MIC 5e-24) that its
    in-plane torque and sensors do not see; P&A's gain was then identically 0, and the kept
    modes' exactness said nothing."""
    weak = []  # (configuration, largest normalised MIC of its selected modes)
    for fo in designs:
        sel = np.asarray(fo.selected, int) - fo.n_rigid
        top = float(np.max(fo.score[sel])) if len(sel) and len(fo.score) else None
        if top is not None and top <= INFLUENCE_FLOOR:
            weak.append((fo, top))
    if not weak:
        return
    fo, top = weak[0]
    best = int(np.argmax(fo.score))
    where = describe_configuration(fo.config) if fo.config else "the configuration"
    warnings.warn(
        f"{system.source}: at {len(weak)} of the {len(designs)} design configurations (first: "
        f"{where}) the modes selected in "
        f"{s.selection_band[0]:g}-{s.selection_band[1]:g} Hz have a modal influence at round-off "
        f"(at most {top:.1e} of the most influential mode's, at "
        f"{fo.frequencies_hz[fo.n_rigid + best]:.4g} Hz): the inputs and outputs neither excite "
        "nor observe them; widen the band or check the signals", stacklevel=3)


def _check_rigid_count(system: System, method: str, fulls: list, rows: list,
                       svd_rtol: float = 1e-8) -> None:
    """A warning when a reduced model has another rigid-body count than the full order at a
    configuration: a component basis lost a direction the joints need (a Nastran beam with
    lumped mass carries no mass in its torsion: a mass-orthonormal basis drops it, and the
    P&A model had 7 rigid-body modes for 8 and a 0.023 Hz mode, its gains 1e4 off)."""
    for fo, c in zip(fulls, rows, strict=True):
        if c.rigid_body_modes != fo.n_rigid:
            warnings.warn(
                f"{system.source}: at {describe_configuration(fo.config)} the {method} model has "
                f"{c.rigid_body_modes} rigid-body modes where the full order has {fo.n_rigid}: "
                "a component's basis lacks a direction the joints need (DOFs without mass, "
                "e.g. a lumped-mass beam's torsion, drop out of a mass-orthonormal basis, and "
                f"so do directions below svd_rtol = {svd_rtol:g}); its modes and gains there "
                "are not the system's (epa-component adds each component's rigid-body modes; "
                "consistent mass gives those DOFs mass; a smaller svd_rtol keeps more)",
                stacklevel=2)
            return


KEPT_EXACT = 1e-6
"""The relative error of a kept mode at a design configuration beyond which an EP&A model is
not what the method makes (the projected modes are in its span there: exact to round-off)."""


def _check_kept_exact(system: System, method: str, fulls: list, rows: list) -> None:
    """A warning when an EP&A model misses a kept mode at a design configuration, where the
    method puts it in the span: the bases are then numerically broken (nearly dependent
    vectors on DOFs without mass: a lumped three-line chain's kept modes 1.7e-4 off, the
    reduced frequency below the full order's, and nothing said, fuzz round 23)."""
    if not method.startswith("epa"):
        return
    for fo, c in zip(fulls, rows, strict=True):
        err = c.kept_max_rel_error
        if fo.design and np.isfinite(err) and err > KEPT_EXACT:
            warnings.warn(
                f"{system.source}: at {describe_configuration(fo.config)} (a design "
                f"configuration) the {method} model's kept modes are {err:.2g} off, where the "
                "method makes them exact: its bases are numerically ill-conditioned (DOFs "
                "without mass, a lumped-mass beam's rotations, whose nearly dependent "
                "projected vectors the mass-orthonormalisation cannot weigh); its modes and "
                "gains are not to be trusted (consistent mass, PARAM,COUPMASS,1, or rotary "
                "inertia on those DOFs avoids it; cb does not project)", stacklevel=2)
            return


def _check_mode_damping(system: System, s: Settings, method: str, fulls: list,
                        rows: list) -> None:
    """A warning when ``damping = { modes = [...] }`` gives a reduced model's mode another ratio
    than the full-order mode it matches: the ratios go to each model's own flexible modes in
    ascending order, and a model that leaves out modes no signal sees (P&A with ``count = 1``
    on the arm: its first flexible mode is the full order's third) shifts them (its resonance
    4x too high with ratios 0.001, 0.002, 0.004)."""
    if s.damping.kind != "modes":
        return
    for fo, c in zip(fulls, rows, strict=True):
        f_full = fo.frequencies_hz[fo.n_rigid:]
        f_red = c.frequencies_hz[c.rigid_body_modes:]
        for k in c.kept:
            i = int(np.argmin(np.abs(f_full - k.full_hz)))
            j = int(np.argmin(np.abs(f_red - k.reduced_hz)))
            zf = s.damping.values[min(i, len(s.damping.values) - 1)]
            zr = s.damping.values[min(j, len(s.damping.values) - 1)]
            if zf != zr:
                warnings.warn(
                    f"{system.source}: damping = {{ modes = [...] }} damps each model's own "
                    f"flexible modes in ascending order: at {describe_configuration(fo.config)} "
                    f"the {method} model's flexible mode {j + 1} ({f_red[j]:.4g} Hz) is the full "
                    f"order's mode {i + 1}, damped {zr:g} instead of {zf:g}; damp by frequency "
                    "(damping = { table_hz = [[f, zeta], ...] }) or give every model the "
                    "same modes", stacklevel=2)
                return


# the reductions' usual cost, largest first (Craig-Bampton factorises and solves the interiors)
_COST_ORDER = ("cb", "epa-component", "epa-system", "pa")


def _reduce_and_compare(system, settings: list[Settings], full, timings, t0,
                        progress=None) -> list[Study]:
    """The :class:`Study` of each of ``settings`` on the full-order results ``full``
    (``(designs, evaluates, sweep)``).

    One task per (variant, method): the reduction, then its comparison at every configuration
    (and its responses). The tasks are independent: where the sweep allows streams
    (:meth:`reduction.sweep.Sweep.side_by_side`), two run at once on one thread each
    (:func:`_side_by_side`), the costliest first (:data:`_COST_ORDER`, then the variants'
    order), so that a comparison (much Python, little arithmetic) runs beside another
    reduction's factorisations and solves; each model and comparison has the bits of a serial
    run at one thread, whatever the timing. ``timings[k]`` gets ``reduce_<method>`` and the
    sums of the variant's ``compare`` and ``responses``; ``total`` is the time from ``t0``.
    """
    designs, evaluates, sweep = full
    fulls = designs + evaluates
    # the sweep's factorisations and warm start serve Craig-Bampton only: freed after the last
    cb_left = [sum("cb" in s.methods for s in settings)]
    lock = threading.Lock()

    def task(k, method):
        s = settings[k]
        t1 = time.perf_counter()
        model = REDUCTORS[method](system, s, sweep, provenance(system, s, designs)).reduce(
            designs, projection_configuration(system, s, designs))
        if method == "cb":
            with lock:
                cb_left[0] -= 1
                if not cb_left[0]:
                    sweep.free()
        t2 = time.perf_counter()
        if progress:
            progress(f"{method}: component sizes "
                     + ", ".join(f"{n} {b['dofs']}" for n, b in model.bases.items()))
        rows = [cmp.compare(fo, model, s.band_hz) for fo in fulls]
        _check_mode_damping(system, s, method, fulls, rows)
        _check_rigid_count(system, method, fulls, rows, s.svd_rtol)
        if s.projection == "own":  # (the paper's one P_c need not hold other angles' modes)
            _check_kept_exact(system, method, fulls, rows)
        t3 = time.perf_counter()
        if s.responses:
            freqs = s.frf_grid()
            for fo, c in zip(fulls, rows, strict=True):
                cmp.add_responses(c, fo, freqs, s.band_hz)
        return model, rows, (t2 - t1, t3 - t2, time.perf_counter() - t3)

    jobs = sorted(((k, m) for k in range(len(settings)) for m in settings[k].methods),
                  key=lambda j: (_COST_ORDER.index(j[1]) if j[1] in _COST_ORDER else -1, j[0]))
    done = dict(zip(jobs, _side_by_side(sweep, [lambda j=j: task(*j) for j in jobs]),
                    strict=True))
    studies = []
    for k, s in enumerate(settings):
        t = timings[k]
        for m in s.methods:
            t[f"reduce_{m}"] = done[k, m][2][0]
        t["compare"] = sum(done[k, m][2][1] for m in s.methods)
        if s.responses:
            t["responses"] = sum(done[k, m][2][2] for m in s.methods)
            if progress:
                progress(f"responses and zeros of {', '.join(s.methods)} at "
                         f"{len(fulls)} configurations done")
        t["total"] = t["total_before_report"] = time.perf_counter() - t0
        studies.append(Study(system, s, designs, evaluates,
                             {m: done[k, m][0] for m in s.methods},
                             {m: done[k, m][1] for m in s.methods}, t, sweep))
    return studies


def _side_by_side(sweep, jobs: list) -> list:
    """``[job() for job in jobs]``, on :meth:`reduction.sweep.Sweep.side_by_side` concurrent
    threads of one core's worth of threads each (inside :func:`reduction.factor.pinned_threads`)
    where the sweep allows it, taken in order (the costliest first is the caller's)."""
    k = sweep.side_by_side(len(jobs)) if hasattr(sweep, "side_by_side") else 1
    if k < 2:
        return [job() for job in jobs]
    with pinned_threads(max(1, cpu_count() // k)), \
            ThreadPoolExecutor(k, thread_name_prefix="reduce") as pool:
        return list(pool.map(lambda job: job(), jobs))


def projection_configuration(system, s: Settings, designs) -> FullOrder | None:
    """The design configuration whose ``P_c`` projects everything (the paper's variant)."""
    if s.projection == "own":
        return None
    pc = projection_design(system, s.projection, [fo.config for fo in designs])
    return next(fo for fo in designs if fo.config == pc)  # checked by settings_of


def provenance(system: System, s: Settings, designs) -> dict:
    """What a reduced model records of where it came from: the system, a hash of its files, the
    settings, the design configurations and the package version."""
    files = getattr(system, "file_sha256", None) or file_hashes(system.files)
    digest = hashlib.sha256("".join(f"{Path(k).name}:{v};" for k, v in sorted(files.items()))
                            .encode()).hexdigest() if files else None
    src = Path(system.source)
    return {"system": system.name, "source": system.source,
            # (a relative source is relative to the folder epa ran in then: epa export --format
            # vtu run from elsewhere found no system file)
            "source_path": str(src.resolve()) if src.is_file() else None,
            # (the folder the relative names of files are relative to: two files of one name in
            # two folders were one entry to the checks, the last one)
            "working_folder": str(Path.cwd()),
            "files": files, "hash": digest,
            "version": version(), "settings": s.as_dict() if s is not None else None,
            "design_configurations": [fo.config for fo in designs],
            "inputs": [i.name for i in system.inputs],
            "outputs": [o.name for o in system.outputs]}


def version() -> str:
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as v

    try:
        return v("epa-reduction")
    except PackageNotFoundError:  # pragma: no cover - run from a source tree
        return "unknown"


def system_modes(system: System, config: dict | None, count: int,
                 frequency: float | None = None) -> dict:
    """What ``epa modes SYSTEM.toml --at ...`` prints: modes and pseudo-static gain at one
    configuration (every articulation parameter given; none at all means all zero);
    ``frequency``: the eigensolver's shift near it (:func:`reduction.eigen.modes`)."""
    t0 = time.perf_counter()
    config = complete_configuration(config or {p: 0.0 for p in system.parameters},
                                    system.parameters, f"{system.source}: --at")
    asm = assemble(system, config)
    exact = rigid_modes(system, asm)
    nr = asm.expected_rigid
    # a pencil whose M has rank r has r finite frequencies: no more are asked for (the
    # massless DOFs are static; more modes were garbage near 1e9 Hz)
    massive = eigen.mass_rank(asm.M)
    # the exact rigid-body (and mechanism) modes locked out of the solve, as a sweep does
    # (every mode of a small system, as for a component; a large one's last would need the
    # dense path on all of it)
    top = asm.n if asm.n <= 600 else asm.n - 1
    md = eigen.modes(asm.K, asm.M, min(count, top, massive or asm.n), expected_rigid=nr,
                     deflate=lockable_rigid_modes(exact, nr), frequency=frequency)
    G = asm.G.toarray()
    Phi_r = exact if exact is not None and exact.shape[1] == md.n_rigid else md.Phi[:, : md.n_rigid]
    gain = statics.pseudo_static_gain(asm.K, asm.M, G, asm.H, Phi_r)
    return {"system": system.name, "at": config, "dofs": int(asm.n),
            "dofs_with_mass": massive, "rigid_body_modes": int(md.n_rigid),
            "expected_rigid_body_modes": asm.expected_rigid,
            "frequencies_hz": [float(f) for f in md.frequencies_hz],
            "pseudo_static_gain": gain_dict(system, gain),
            "max_residual": float(np.max(md.residuals)) if len(md.residuals) else 0.0,
            "timings_s": {**md.timings_s, "total": time.perf_counter() - t0}}


def gain_dict(system, E) -> dict:
    """``{output: {input: value}}``."""
    return {o.name: {i.name: float(E[r, c]) for c, i in enumerate(system.inputs)}
            for r, o in enumerate(system.outputs)}
