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
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import compare as cmp
from . import eigen, statics
from .compare import Comparison
from .factor import cpu_count, pinned_threads
from .model import ReducedModel, file_hashes
from .reductors import REDUCTORS
from .settings import (
    METHODS,
    Settings,
    complete_configuration,
    parse_configuration,
    settings_of,
)
from .sweep import FullOrder, Sweep
from .system import System, assemble, lockable_rigid_modes, rigid_modes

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
    s = settings_of(system, overrides)
    timings = {}
    t0 = time.perf_counter()
    if full is None:
        designs, evaluates, sweep = full_order_sweep(system, s, progress,
                                                     sweep_factory=sweep_factory)
        timings["component_factorisation"] = sweep.factorisation_s or sum(
            fo.timings_s.get("factorisation", 0.0) for fo in designs + evaluates)
    else:
        designs, evaluates, sweep = full.designs, full.evaluates, full.sweep
    timings["full_order"] = time.perf_counter() - t0
    models = reduce_all(system, s, designs, sweep, timings, progress)
    t1 = time.perf_counter()
    comparisons = {m: [cmp.compare(fo, model, s.band_hz) for fo in designs + evaluates]
                   for m, model in models.items()}
    timings["compare"] = time.perf_counter() - t1
    study = Study(system, s, designs, evaluates, models, comparisons, timings, sweep)
    if s.responses:
        t1 = time.perf_counter()
        add_responses(study, progress)
        timings["responses"] = time.perf_counter() - t1
    timings["total"] = timings["total_before_report"] = time.perf_counter() - t0
    return study


def configurations_of(system: System) -> tuple[list[dict], list[dict]]:
    """The design configurations (one, ``{}``, for a system without articulations) and the
    evaluate ones; a system with articulation parameters needs design configurations."""
    designs = system.design_configurations()
    if not designs and system.parameters:
        from fe import ModelError

        raise ModelError(f"{system.source}: [configurations]: no design configurations for the "
                         f"articulation parameter(s) {', '.join(system.parameters)}")
    return designs or [{}], system.evaluate_configurations()


def full_order_sweep(system: System, s: Settings, progress=None, shift=None,
                     sweep_factory=None):
    """``(design FullOrders, evaluate FullOrders, Sweep)``; the sweep's factorisations freed."""
    designs, evals = configurations_of(system)
    make = sweep_factory or Sweep
    sweep = make(system, s, len(designs) + len(evals), shift=shift)
    try:
        if hasattr(sweep, "run_all"):  # (a sweep of its own with run only: one batch each)
            d, e = sweep.run_all([(designs, True), (evals, False)], progress)
        else:
            d, e = sweep.run(designs, True, progress), sweep.run(evals, False, progress)
        return d, e, sweep
    finally:
        sweep.free()


# the reductions' usual cost, largest first (Craig-Bampton factorises and solves the interiors)
_COST_ORDER = ("cb", "epa-component", "epa-system", "pa")


def reduce_all(system, s: Settings, designs, sweep, timings, progress=None) -> dict:
    """One :class:`ReducedModel` per method (timed as ``reduce_<method>``).

    The methods are independent: where the sweep allows streams
    (:meth:`reduction.sweep.Sweep.side_by_side`), two run at once on one thread each (inside
    :func:`reduction.factor.pinned_threads`), the costliest first; each model then has the bits
    of a serial reduction at one thread, whatever the timing.
    """
    proj_fo = projection_configuration(system, s, designs)
    prov = provenance(system, s, designs)

    def reduce(method):
        t1 = time.perf_counter()
        model = REDUCTORS[method](system, s, sweep, prov).reduce(designs, proj_fo)
        dt = time.perf_counter() - t1
        if progress:
            progress(f"{method}: component sizes "
                     + ", ".join(f"{n} {b['dofs']}" for n, b in model.bases.items()))
        return model, dt

    k = sweep.side_by_side(len(s.methods)) if hasattr(sweep, "side_by_side") else 1
    if k < 2:
        done = {m: reduce(m) for m in s.methods}
    else:
        order = sorted(s.methods, key=lambda m: _COST_ORDER.index(m) if m in _COST_ORDER
                       else -1)
        with pinned_threads(max(1, cpu_count() // k)), \
                ThreadPoolExecutor(k, thread_name_prefix="reduce") as pool:
            done = dict(zip(order, pool.map(reduce, order), strict=True))
    models = {}
    for method in s.methods:
        models[method], timings[f"reduce_{method}"] = done[method]
    return models


def projection_configuration(system, s: Settings, designs) -> FullOrder | None:
    """The design configuration whose ``P_c`` projects everything (the paper's variant)."""
    if s.projection == "own":
        return None
    pc = parse_configuration(s.projection, system.parameters, system.source,
                             "[reduction] projection")
    return next(fo for fo in designs if fo.config == pc)  # checked by settings_of


def add_responses(study: Study, progress=None) -> None:
    """Reduced FRFs, band errors and zeros for every comparison (in place)."""
    freqs, band = study.settings.frf_grid(), study.settings.band_hz
    for fo, row in study.results():
        for c in row.values():
            cmp.add_responses(c, fo, freqs, band)
        if progress:
            progress(f"responses at {fo.config} done")


def provenance(system: System, s: Settings, designs) -> dict:
    """What a reduced model records of where it came from: the system, a hash of its files, the
    settings, the design configurations and the package version."""
    files = file_hashes(system.files)
    digest = hashlib.sha256("".join(f"{Path(k).name}:{v};" for k, v in sorted(files.items()))
                            .encode()).hexdigest() if files else None
    return {"system": system.name, "source": system.source, "files": files, "hash": digest,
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


def system_modes(system: System, config: dict | None, count: int) -> dict:
    """What ``epa modes SYSTEM.toml --at ...`` prints: modes and pseudo-static gain at one
    configuration (every articulation parameter given; none at all means all zero)."""
    t0 = time.perf_counter()
    config = complete_configuration(config or {p: 0.0 for p in system.parameters},
                                    system.parameters, f"{system.source}: --at")
    asm = assemble(system, config)
    exact = rigid_modes(system, asm)
    nr = asm.expected_rigid
    # the exact rigid-body (and mechanism) modes locked out of the solve, as a sweep does
    md = eigen.modes(asm.K, asm.M, min(count, asm.n - 1), expected_rigid=nr,
                     deflate=lockable_rigid_modes(exact, nr))
    G = asm.G.toarray()
    Phi_r = exact if exact is not None and exact.shape[1] == md.n_rigid else md.Phi[:, : md.n_rigid]
    gain = statics.pseudo_static_gain(asm.K, asm.M, G, asm.H, Phi_r)
    return {"system": system.name, "at": config, "dofs": int(asm.n),
            "rigid_body_modes": int(md.n_rigid),
            "expected_rigid_body_modes": asm.expected_rigid,
            "frequencies_hz": [float(f) for f in md.frequencies_hz],
            "pseudo_static_gain": gain_dict(system, gain),
            "max_residual": float(np.max(md.residuals)) if len(md.residuals) else 0.0,
            "timings_s": {**md.timings_s, "total": time.perf_counter() - t0}}


def gain_dict(system, E) -> dict:
    """``{output: {input: value}}``."""
    return {o.name: {i.name: float(E[r, c]) for c, i in enumerate(system.inputs)}
            for r, o in enumerate(system.outputs)}
