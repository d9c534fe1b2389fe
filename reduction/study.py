"""One reduction study: full order at every angle, selection, bases, reassembly, comparisons.

This is what ``epa reduce`` runs. It returns plain data (a :class:`Study` with a JSON-ready
``summary``) plus the reduced component models; it never prints (progress goes through the
``progress`` callback) and never plots.
"""

from __future__ import annotations

import gc
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from fe import ModelError

from . import coupled, eigen, projection, selection, statics
from .reassembly import ReducedComponent, reassemble, reduce_component
from .system import System, assemble, rigid_modes

METHODS = ("pa", "epa-system", "epa-component")

DEFAULTS = {
    "count": 6,  # flexible modes kept per design configuration, by MIC
    "threshold": None,  # normalised MIC threshold (0..1), optional
    "selection_band_hz": None,  # candidates restricted to a band; default: the response band
    "modes": None,  # full-order modes per configuration; default: rigid + max(3 count, 20),
    # more if they do not reach 1.5 times the band's top
    "methods": list(METHODS),
    "projection": "own",  # or "clock=300": the paper's one-angle variant
    "svd_rtol": 1e-8,
    "residual_at": "all",  # EP&A system level: residual vectors at all design configurations
    "responses": True,  # full-order FRF and zeros at every configuration
    "zeros_at": "all",  # full-order transmission zeros at "all", "design" or "none" configurations
    "frf_points": 400,
    "frf_range_hz": [0.1, 100.0],
}


def settings_of(system: System, overrides: dict | None = None) -> dict:
    """Reduction settings: defaults, then the system file's [reduction], then ``overrides``."""
    s = dict(DEFAULTS)
    unknown = set(system.reduction) - set(DEFAULTS)
    if unknown:
        raise ModelError(f"{system.source}: [reduction] unknown key(s) {sorted(unknown)} "
                         f"(valid: {sorted(DEFAULTS)})")
    s.update(system.reduction)
    s.update({k: v for k, v in (overrides or {}).items() if v is not None})
    bad = [m for m in s["methods"] if m not in METHODS]
    if bad:
        raise ModelError(f"unknown method(s) {bad}: valid methods are {', '.join(METHODS)}")
    return s


def parse_config(text: str, system: System) -> dict:
    """``"clock=300"`` -> ``{"clock": 300.0}`` (several as ``a=1,b=2``)."""
    out = {}
    for part in str(text).split(","):
        if "=" not in part:
            raise ModelError(f"configuration {text!r}: expected name=value, e.g. clock=300")
        k, v = part.split("=", 1)
        try:
            out[k.strip()] = float(v)
        except ValueError:
            raise ModelError(f"configuration {text!r}: {v!r} is not a number") from None
    system.angles(out)
    return out


class Sweep:
    """What the configurations of one sweep share: the components' factorisations.

    The first configuration large enough for a sparse eigensolve fixes the shift
    (:func:`reduction.eigen.default_shift` of its assembled pencil) and every component's
    ``K_c - sigma M_c`` is factorised once (:mod:`reduction.coupled`); each configuration,
    the first included, then gets a :class:`~reduction.coupled.CoupledFactor` without a
    factorisation of its own. A component that cannot be factorised alone leaves every
    configuration to its own factor. A single configuration is left to its own factor too (the
    components' factors would cost as much and serve nothing else).
    """

    def __init__(self, system: System, configurations: int, dense_below: int = 600):
        self.system = system
        self.configurations = configurations
        self.dense_below = dense_below
        self.parts = None
        self.tried = False
        self.factorisation_s = 0.0

    def factor(self, asm):
        """The shared factorisation at ``asm``'s configuration, or ``None`` (solve on its own)."""
        if asm.n <= self.dense_below or self.configurations < 2:
            return None
        if not self.tried:
            self.tried = True
            t0 = time.perf_counter()
            self.parts = coupled.component_factors(self.system, eigen.default_shift(asm.K, asm.M))
            self.factorisation_s = time.perf_counter() - t0
        return None if self.parts is None else self.parts.at(asm)

    def free(self) -> None:
        if self.parts is not None:
            self.parts.free()
            self.parts = None


@dataclass
class FullOrder:
    """Full-order results at one configuration."""

    config: dict
    asm: object
    modes: eigen.Modes
    gain: np.ndarray  # m x a pseudo-static gain
    selected: np.ndarray  # indices into modes (flexible, by MIC)
    score: np.ndarray
    F_e_G: np.ndarray  # n x a inertia-relief static response
    timings_s: dict = field(default_factory=dict)
    X_targets: np.ndarray | None = None  # selected modes on the stacked component DOFs
    selected_local: np.ndarray | None = None  # columns of the trimmed modes.Phi that are selected
    frf: np.ndarray | None = None  # (nf, m, a) modal + residual FRF
    zeros: dict | None = None
    zeros_error: str | None = None


def full_order(system: System, config: dict, s: dict, progress=None,
               design: bool = True, sweep: Sweep | None = None) -> FullOrder:
    """Assemble, solve modes, pseudo-static gain, MIC selection, FRF and zeros at one angle.

    Everything the comparisons need later is computed here, so that the large operators (``K``,
    ``M``, the factorisation) can be dropped at once: a sweep keeps one configuration's
    factorisation in memory at a time. With a ``sweep``, the eigensolve, statics and zeros use
    the components' factorisations kept across configurations instead of one of their own.
    """
    from . import response

    t = {}
    t0 = time.perf_counter()
    asm = assemble(system, config)
    t["assembly"] = time.perf_counter() - t0
    nr = asm.expected_rigid
    count = s["count"] or 0
    nmodes = min(s["modes"] or (nr or 0) + max(3 * count, 20), asm.n - 1)
    # the components' factorisation, at the first configuration, is timed by the sweep itself
    factor = sweep.factor(asm) if sweep is not None else None
    t0 = time.perf_counter()
    md = eigen.modes(asm.K, asm.M, nmodes, expected_rigid=nr, factor=factor)
    # by default the modes must reach 1.5 times the top of the response (and selection) band,
    # as a modal solution for a band would: every mode in it is a MIC candidate, and the
    # zeros' projection needs them all; twice as many until they do
    top = 1.5 * max(float(system.response.get("band_hz", [0.0, 10.0])[1]),
                    float((s["selection_band_hz"] or [0.0, 0.0])[1]))
    while s["modes"] is None and md.frequencies_hz[-1] < top and nmodes < asm.n - 1:
        nmodes = min(2 * nmodes, asm.n - 1)
        md = eigen.modes(asm.K, asm.M, nmodes, expected_rigid=nr, factor=md.factor,
                         sigma=md.sigma)
    t["eigensolve"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    exact = rigid_modes(system, asm)
    if exact is not None and exact.shape[1] == md.n_rigid:
        # the eigensolver's near-zero cluster is accurate to its tolerance only; the geometric
        # rigid-body modes are exact, and the static gains and residual vectors depend on them
        md.Phi[:, : md.n_rigid] = exact
    Phi_r = md.Phi[:, : md.n_rigid]
    G = asm.G.toarray()
    F_e_G = _elastic(asm, md, Phi_r, G)
    gain = np.asarray(asm.H @ F_e_G)
    t["statics"] = time.perf_counter() - t0
    mic = selection.modal_influence(md.omega2, md.Phi, G, asm.H, md.n_rigid)
    score = selection.mic_score(mic)
    band = s["selection_band_hz"] or system.response.get("band_hz")
    sel = selection.select(md.frequencies_hz, score, md.n_rigid, count=s["count"],
                           threshold=s["threshold"], band_hz=band)
    fo = FullOrder(config, asm, md, gain, sel, score, F_e_G, t)
    fo.X_targets = np.asarray(asm.P @ md.Phi[:, sel])
    if s["responses"]:
        t0 = time.perf_counter()
        rband = system.response.get("band_hz", [0.0, 10.0])
        fl = slice(md.n_rigid, None)
        R = F_e_G - md.Phi[:, fl] @ ((md.Phi[:, fl].T @ G) / md.omega2[fl][:, None])
        fo.frf = response.modal_frf(frf_grid(s), md.omega2, md.Phi, G, asm.H,
                                    float(system.response.get("damping", 0.0025)), md.n_rigid,
                                    residual=np.asarray(asm.H @ R))
        t["frf"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        want = {"all": True, "design": design, "none": False}.get(s["zeros_at"])
        if want is None:
            raise ModelError(f"[reduction] zeros_at must be 'all', 'design' or 'none', got "
                             f"{s['zeros_at']!r}")
        try:
            fo.zeros = _zeros(system, response, asm.K, asm.M, G, asm.H, rband,
                              md) if want else None
        except Exception as e:  # noqa: BLE001 - a failed zero solve must not lose the study
            fo.zeros, fo.zeros_error = None, f"{type(e).__name__}: {e}"
        t["zeros"] = time.perf_counter() - t0
    # drop the large operators: K, M and the factorisation are not needed any more, nor the
    # modes that are neither rigid nor selected (at 1e6 DOFs each column is 8 MB)
    asm.K = asm.M = None
    if md.factor is not None and hasattr(md.factor, "free"):
        md.factor.free()  # PARDISO's memory now, not at some later garbage collection
    md.factor = None
    gc.collect()
    keep = np.concatenate([np.arange(md.n_rigid), sel])
    md.Phi = md.Phi[:, keep] if design else None
    fo.selected_local = np.arange(md.n_rigid, len(keep))
    if progress:
        progress(f"full order at {config}: {asm.n} DOFs, {md.n_rigid} rigid, "
                 f"{len(sel)} selected, {sum(t.values()):.1f} s")
    return fo


def _elastic(asm, md, Phi_r, G) -> np.ndarray:
    """``F_e G``, reusing the eigensolve's factorisation of ``K - sigma M`` when there is one.

    With the computed modes deflated, ``F_e G = Phi_f Lambda_f^-1 Phi_f^T G + Y`` where ``Y``
    solves ``K Y = (I - M Phi Phi^T) G`` on the M-orthogonal complement of all computed modes
    ``Phi``: preconditioned by ``(K - sigma M)^-1`` its condition number is
    ``1 + |sigma| / omega_(k+1)^2`` instead of ``1 + |sigma| / omega_1^2``, so a few solves do.
    """
    factor = getattr(md, "factor", None)
    sigma = getattr(md, "sigma", None)
    if factor is not None and sigma is not None and sigma < 0:
        try:
            Y = statics.elastic_flexibility_apply(asm.K, asm.M, md.Phi, G, factor=factor,
                                                  method="shifted", sigma=sigma)
            fl = slice(md.n_rigid, None)
            Pf = md.Phi[:, fl]
            return Pf @ ((Pf.T @ G) / md.omega2[fl][:, None]) + Y.reshape(asm.n, -1)
        except statics.ConvergenceError:
            pass  # fall back to the support method's own factorisation
    return statics.elastic_flexibility_apply(asm.K, asm.M, Phi_r, G).reshape(asm.n, -1)


def design_sets(fulls: list[FullOrder], method: str, s: dict):
    """The vectors each design configuration contributes: rigid + selected (+ residuals)."""
    sets = []
    for fo in fulls:
        md = fo.modes
        Phi = md.Phi  # rigid + selected (the rest was dropped after the full-order step)
        if method == "epa-system" and (s["residual_at"] == "all" or fo.config in s["residual_at"]):
            Phi_kf = md.Phi[:, fo.selected_local]
            Phi_na = statics.truncation_residual(fo.F_e_G, Phi_kf, md.omega2[fo.selected],
                                                 fo.asm.G.toarray())
            Phi = np.hstack([Phi, Phi_na])
        sets.append((fo.asm, Phi))
    return sets


def build_reduced(system: System, fulls: list[FullOrder], method: str, s: dict,
                  projection_fo: FullOrder | None = None):
    """Component bases and reduced components for one method."""
    sets = design_sets(fulls, "epa-system" if method == "epa-system" else "pa", s)
    Psi = projection.project_sets(system, sets,
                                  None if projection_fo is None else projection_fo.asm)
    if method == "epa-component":
        pa = projection.pa_bases(system, Psi, s["svd_rtol"], add_rigid=True)
        bases = projection.epa_component_bases(system, pa, s["svd_rtol"])
    else:
        bases = projection.pa_bases(system, Psi, s["svd_rtol"])
    reduced = {n: reduce_component(system, n, b.V) for n, b in bases.items()}
    return bases, reduced


def mac_matrix(X, Y, Mb) -> np.ndarray:
    """Mass-weighted MAC between columns: ``(x^T M y)^2 / (x^T M x)(y^T M y)``."""
    MY = Mb @ Y
    num = (X.T @ MY) ** 2
    return num / np.outer(np.einsum("ij,ij->j", X, Mb @ X), np.einsum("ij,ij->j", Y, MY))


def rigid_threshold(w, rigid_ref: float) -> float:
    """Largest ``omega^2`` counted as a rigid-body mode of a reduced model.

    ``1e-6`` of the lowest full-order flexible ``omega^2``, or the round-off of the dense
    eigensolver, ``10 n eps max|omega^2|``, if larger: a basis with very stiff extraneous
    directions (the one-angle projection's connection-node kinks) leaves its rigid-body modes at
    ``~ eps max|omega^2|`` instead of zero. By interlacing, the reduced model has no flexible mode
    below the full order's lowest, so nothing that far below ``rigid_ref`` is flexible.
    """
    w = np.asarray(w, float)
    floor = 10 * len(w) * np.finfo(float).eps * float(np.abs(w).max()) if len(w) else 0.0
    return max(1e-6 * rigid_ref, floor)


def reduced_mac(system, fo: FullOrder, reduced, rs, Q, Mb) -> np.ndarray:
    """:func:`mac_matrix` of the full-order targets against the reduced modes ``V Q``, without
    forming ``V Q``: with ``x`` the targets on the stacked component DOFs,

        x^T M (V q) = sum_c (V_c^T M_c x_c)^T q_c,    (V q)^T M (V q) = sum_c q_c^T M^_c q_c

    (``M^_c = V_c^T M_c V_c``), so the only full-size products are ``M x`` (once per
    configuration, shared by every method and study) and ``V_c^T (M x)_c``.
    """
    Xf = fo.X_targets
    MXf = fo.__dict__.get("_MX_targets")
    if MXf is None:
        MXf = fo.__dict__["_MX_targets"] = np.asarray(Mb @ Xf)
    num = np.zeros((Xf.shape[1], Q.shape[1]))
    yy = np.zeros(Q.shape[1])
    for n in system.components:
        q = Q[rs.blocks[n]]
        num += (reduced[n].V.T @ MXf[fo.asm.blocks[n]]).T @ q
        yy += np.einsum("ij,ij->j", q, reduced[n].M @ q)
    xx = np.einsum("ij,ij->j", Xf, MXf)
    return num**2 / np.outer(xx, yy)


def compare(system, fo: FullOrder, reduced: dict[str, ReducedComponent], targets, s,
            Mb, rigid_ref: float) -> dict:
    """Reassemble at ``fo.config`` and compare with the full order: modes, MAC, gain."""
    rs = reassemble(system, reduced, fo.config)
    w, Z = sla.eigh(rs.K, rs.M)
    nr = int(np.sum(w < rigid_threshold(w, rigid_ref)))
    f = np.sqrt(np.clip(w, 0, None)) / (2 * np.pi)
    f[:nr] = 0.0
    # full-order shapes of the reduced modes on the stacked component DOFs
    Q = rs.P @ Z[:, nr:]
    mac = reduced_mac(system, fo, reduced, rs, Q, Mb) if len(targets) and Q.shape[1] else \
        np.zeros((len(targets), 0))
    kept, used = [], set()
    for i, ti in enumerate(targets):
        order = np.argsort(-mac[i])
        j = next((int(k) for k in order if int(k) not in used), None)
        if j is None:
            continue
        used.add(j)
        ff, fr = float(fo.modes.frequencies_hz[ti]), float(f[nr + j])
        kept.append({"full_hz": ff, "reduced_hz": fr, "rel_error": abs(fr - ff) / ff,
                     "mac": float(mac[i, j])})
    extraneous = [float(f[nr + j]) for j in range(Q.shape[1]) if j not in used]
    Zr = reduced_rigid_modes(system, reduced, rs)
    if Zr is not None and Zr.shape[1] == nr:
        gain = np.asarray(rs.H @ statics.elastic_flexibility_apply(rs.K, rs.M, Zr, rs.G))
    else:
        gain = statics.modal_gain(w, Z, rs.G, rs.H, nr)
    rel = np.abs(gain - fo.gain) / np.maximum(np.abs(fo.gain), 1e-300)
    return {"reduced": rs, "w": w, "Z": Z, "n_rigid": nr, "frequencies_hz": f,
            "kept": kept, "extraneous_hz": extraneous, "gain": gain, "gain_rel_error": rel}


def reduced_rigid_modes(system, reduced, rs) -> np.ndarray | None:
    """Exact rigid-body modes of a reduced system: the components' rigid motions it contains.

    Each component's rigid motions in reduced coordinates are ``V_c^T M_c R_c`` (exact when the
    basis spans them); those the joints allow are ``null(D Y)``; ``z = P_js^T Y``.
    """
    comps = system.components
    if any(c.supported or c.bodies != 1 or reduced[n].V is None for n, c in comps.items()):
        return None
    blocks, scale = [], max(float(np.abs(c.nodes).max()) for c in comps.values())
    for n, c in comps.items():
        rc = reduced[n]
        if "_rigid_y" not in rc.__dict__:  # the same at every configuration: once per model
            R = c.rigid_body_vectors(c.nodes.mean(axis=0))
            y = rc.V.T @ (c.M @ R)  # V^T M V = I: the coefficients of R's projection
            # the basis must contain the rigid motions for them to be modes of the reduced model
            ok = np.abs(rc.V @ y - R).max() <= 1e-8 * max(scale, 1.0)
            rc.__dict__["_rigid_y"] = y if ok else None
        if rc.__dict__["_rigid_y"] is None:
            return None
        blocks.append(rc.__dict__["_rigid_y"])
    Y = sla.block_diag(*blocks)
    from .reassembly import _ReducedRows
    from .system import constraint_matrix

    C, _, _ = constraint_matrix(system, rs.config, _ReducedRows(reduced))
    D = C.toarray()
    N = sla.null_space(D @ Y, rcond=1e-10) if D.shape[0] else np.eye(Y.shape[1])
    Z = rs.P.T @ (Y @ N)
    Mz = Z.T @ rs.M @ Z
    L = np.linalg.cholesky(0.5 * (Mz + Mz.T))
    return np.linalg.solve(L, Z.T).T


def targets_at(fo: FullOrder) -> np.ndarray:
    """The modes a reduced model is judged on at a configuration: the MIC selection there."""
    return fo.selected


@dataclass
class Study:
    """Everything a report needs, as plain data, plus the reduced component models."""

    summary: dict
    reduced: dict  # method -> {component: ReducedComponent}
    fulls: list
    full: tuple = ()  # (design FullOrders, evaluate FullOrders), to reuse in another study


def run_study(system: System, overrides: dict | None = None, progress=None,
              full: tuple | None = None) -> Study:
    """Full order at every design and evaluate configuration, then every method's reduction.

    ``full`` = ``(design FullOrders, evaluate FullOrders)`` of an earlier study with the same
    selection settings reuses its full-order results (a second projection variant, say).
    """
    s = settings_of(system, overrides)
    timings = {}
    t0 = time.perf_counter()
    designs = system.design_configurations() or [{}]
    evals = system.evaluate_configurations()
    if full is None:
        sweep = Sweep(system, len(designs) + len(evals))
        try:
            fulls = [full_order(system, c, s, progress, sweep=sweep) for c in designs]
            evfulls = [full_order(system, c, s, progress, design=False, sweep=sweep)
                       for c in evals]
        finally:
            sweep.free()
        timings["component_factorisation"] = sweep.factorisation_s
    else:
        fulls, evfulls = full
    timings["full_order"] = time.perf_counter() - t0
    proj = s["projection"]
    proj_fo = None
    if proj != "own":
        pc = parse_config(proj, system)
        proj_fo = next((fo for fo in fulls if fo.config == pc), None)
        if proj_fo is None:
            raise ModelError(f"projection configuration {proj!r} is not one of the design "
                             f"configurations {[fo.config for fo in fulls]}")
    Mb = _stacked_mass(system)
    reduced_all, per_method = {}, {}
    for method in s["methods"]:
        t1 = time.perf_counter()
        bases, reduced = build_reduced(system, fulls, method, s, proj_fo)
        reduced_all[method] = reduced
        per_method[method] = {"bases": bases}
        timings[f"reduce_{method}"] = time.perf_counter() - t1
        if progress:
            progress(f"{method}: component sizes "
                     + ", ".join(f"{n} {b.r}" for n, b in bases.items()))
    results = []
    t1 = time.perf_counter()
    for fo, design in [(f, True) for f in fulls] + [(f, False) for f in evfulls]:
        ref = float(fo.modes.omega2[fo.modes.n_rigid]) if len(fo.modes.omega2) > fo.modes.n_rigid else 1.0
        entry = {"at": fo.config, "design": design, "full": full_entry(system, fo), "methods": {}}
        for method in s["methods"]:
            cmp_ = compare(system, fo, reduced_all[method], targets_at(fo), s, Mb, ref)
            entry["methods"][method] = method_entry(system, cmp_)
            entry["methods"][method]["_cmp"] = cmp_
        results.append(entry)
    timings["compare"] = time.perf_counter() - t1
    summary = {
        "system": system.name,
        "settings": {k: v for k, v in s.items()},
        "inputs": [i.name for i in system.inputs],
        "outputs": [o.name for o in system.outputs],
        "components": {n: {"dofs": c.n} for n, c in system.components.items()},
        "reduced_components": {m: {n: {"dofs": b.r, "projected": b.projected, "dropped": b.dropped,
                                       "parts": b.parts}
                                   for n, b in per_method[m]["bases"].items()}
                               for m in s["methods"]},
        "composite_set": {
            "rigid": int(fulls[0].modes.n_rigid) if fulls else 0,
            "selected_per_configuration": [int(len(fo.selected)) for fo in fulls],
            "selected_total": int(sum(len(fo.selected) for fo in fulls)),
        },
        "results": results,
        "timings_s": {**timings, "per_configuration": [
            {"at": fo.config, **fo.timings_s} for fo in fulls + evfulls]},
    }
    study = Study(summary, reduced_all, fulls + evfulls)
    study.full = (fulls, evfulls)
    return study


def _stacked_mass(system):
    import scipy.sparse as sp

    return sp.block_diag([c.M for c in system.components.values()], format="csr")


def gain_dict(system, E) -> dict:
    """``{output: {input: value}}``."""
    return {o.name: {i.name: float(E[r, c]) for c, i in enumerate(system.inputs)}
            for r, o in enumerate(system.outputs)}


def full_entry(system, fo: FullOrder) -> dict:
    md = fo.modes
    return {"dofs": int(fo.asm.n), "rigid_body_modes": int(md.n_rigid),
            "frequencies_hz": [float(x) for x in md.frequencies_hz],
            "selected_hz": [float(md.frequencies_hz[i]) for i in fo.selected],
            "pseudo_static_gain": gain_dict(system, fo.gain),
            "max_residual": float(np.max(md.residuals[md.n_rigid:])) if len(md.residuals) > md.n_rigid else 0.0}


def method_entry(system, c: dict) -> dict:
    kept = c["kept"]
    return {
        "dofs": int(c["reduced"].n),
        "rigid_body_modes": int(c["n_rigid"]),
        "frequencies_hz": [float(x) for x in c["frequencies_hz"]],
        "kept": kept,
        "extraneous_hz": c["extraneous_hz"],
        "pseudo_static_gain": gain_dict(system, c["gain"]),
        "pseudo_static_gain_rel_error": gain_dict(system, c["gain_rel_error"]),
        "kept_max_rel_error": max((k["rel_error"] for k in kept), default=0.0),
        "kept_min_mac": min((k["mac"] for k in kept), default=1.0),
    }


def frf_grid(s: dict) -> np.ndarray:
    """Log-spaced frequencies over ``frf_range_hz`` (``frf_points`` of them)."""
    lo, hi = s["frf_range_hz"]
    return np.geomspace(lo, hi, int(s["frf_points"]))


def responses(system: System, study: Study, progress=None) -> None:
    """Frequency responses, band errors and transmission zeros for every result (in place).

    Full order: modal superposition over the computed modes plus the residual flexibility of the
    rest, ``H (F_e G - Phi_f Lambda_f^-1 Phi_f^T G)``. Reduced: all of its modes. The band error is
    the relative RMS ``sqrt(sum |H_r - H_f|^2 / sum |H_f|^2)`` over the log-spaced points in the
    band. Zeros: finite eigenvalues of the bordered pencil, each model its own (full order sparse).
    """
    from . import response

    s = study.summary["settings"]
    damping = float(system.response.get("damping", 0.0025))
    band = system.response.get("band_hz", [0.0, 10.0])
    freqs = frf_grid(s)
    inb = (freqs >= band[0]) & (freqs <= band[1])
    study.summary["frf_hz"] = freqs.tolist()
    fos = {json_key(fo.config): fo for fo in study.fulls}
    for entry in study.summary["results"]:
        fo = fos[json_key(entry["at"])]
        Hf = fo.frf
        entry["_frf"] = Hf
        zf = fo.zeros
        entry["full"]["zeros_hz"] = zf
        if fo.zeros_error:
            entry["full"]["zeros_error"] = fo.zeros_error
        for me in entry["methods"].values():
            c = me["_cmp"]
            rs = c["reduced"]
            Hr = response.modal_frf(freqs, c["w"], c["Z"], rs.G, rs.H, damping, c["n_rigid"])
            me["_frf"] = Hr
            num = np.sum(np.abs(Hr[inb] - Hf[inb]) ** 2, axis=0)
            den = np.sum(np.abs(Hf[inb]) ** 2, axis=0)
            me["frf_band_rel_rms"] = gain_dict(system, np.sqrt(num / np.maximum(den, 1e-300)))
            zr = _zeros(system, response, rs.K, rs.M, rs.G, rs.H, band)
            me["zeros_hz"] = zr
            me["zeros_max_rel_mismatch"] = _zero_mismatch(system, zf, zr)
        if progress:
            progress(f"responses at {entry['at']} done")


def json_key(config: dict) -> str:
    return ",".join(f"{k}={float(v):g}" for k, v in sorted(config.items()))


def _zeros(system, response, K, M, G, H, band, md=None) -> dict:
    """``{output: {input: [zero frequencies in Hz]}}`` of the transmission zeros in the band."""
    out = {}
    G = np.asarray(G.toarray() if hasattr(G, "toarray") else G)
    Hd = H.toarray() if hasattr(H, "toarray") else np.asarray(H)
    for i in range(Hd.shape[0]):
        row = out[system.outputs[i].name] = {}
        for j in range(G.shape[1]):
            # reuse the eigensolve's factorisation of K - sigma M (sigma < 0) where there is one,
            # and its modes: the zeros then come from the modes and a few Krylov vectors of the
            # remainder, verified in full order (response._projection_zeros)
            f, sg = getattr(md, "factor", None), getattr(md, "sigma", None)
            kw = {"sigma": sg, "factor": f, "modes": md} if f is not None and sg is not None \
                and sg < 0 else {}
            z = response.transmission_zeros(K, M, G[:, j], Hd[i], band, **kw)
            f = np.sqrt(np.abs(z.transmission)) / (2 * np.pi)
            # zeros at w = 0 (rigid-body modes the pair does not see) come out at round-off
            # level; they are not part of the band's zero pattern
            f = f[f > 1e-3 * band[1]]
            row[system.inputs[j].name] = sorted(float(v) for v in f)
    return out


def _zero_mismatch(system, zf, zr) -> dict | None:
    """Largest relative distance from a full-order zero to the nearest reduced zero, per pair."""
    if zf is None:
        return None
    E = np.full((len(system.outputs), len(system.inputs)), np.nan)
    for i, o in enumerate(system.outputs):
        for j, u in enumerate(system.inputs):
            f, r = np.array(zf[o.name][u.name]), np.array(zr[o.name][u.name])
            f = f[f > 0]
            if len(f) == 0:
                E[i, j] = 0.0
            elif len(r) == 0:
                E[i, j] = 1.0
            else:
                E[i, j] = float(np.max(np.min(np.abs(f[:, None] - r[None]), axis=1) / f))
    return gain_dict(system, E)


def system_modes(system: System, config: dict | None, count: int) -> dict:
    """What ``epa modes SYSTEM.toml --at ...`` prints: modes and pseudo-static gain at one angle."""
    t0 = time.perf_counter()
    asm = assemble(system, config)
    md = eigen.modes(asm.K, asm.M, min(count, asm.n - 1), expected_rigid=asm.expected_rigid)
    G = asm.G.toarray()
    exact = rigid_modes(system, asm)
    Phi_r = exact if exact is not None and exact.shape[1] == md.n_rigid else md.Phi[:, : md.n_rigid]
    F_e_G = statics.elastic_flexibility_apply(asm.K, asm.M, Phi_r, G)
    gain = np.asarray(asm.H @ F_e_G.reshape(asm.n, -1))
    return {"system": system.name, "at": dict(config or {}), "dofs": int(asm.n),
            "rigid_body_modes": int(md.n_rigid),
            "expected_rigid_body_modes": asm.expected_rigid,
            "frequencies_hz": [float(f) for f in md.frequencies_hz],
            "pseudo_static_gain": gain_dict(system, gain),
            "max_residual": float(np.max(md.residuals)) if len(md.residuals) else 0.0,
            "timings_s": {**md.timings_s, "total": time.perf_counter() - t0}}


def reduce_job(system: System, out, overrides: dict | None = None, progress=None,
               plots: bool = True, title: str | None = None, full: tuple | None = None) -> Study:
    """``epa reduce``: the study, its responses and every output file."""
    from .report import write_outputs

    t0 = time.perf_counter()
    study = run_study(system, overrides, progress, full)
    t1 = time.perf_counter()
    responses(system, study, progress)
    study.summary["timings_s"]["responses"] = time.perf_counter() - t1
    study.summary["timings_s"]["total_before_report"] = time.perf_counter() - t0
    write_outputs(system, study, out, float(system.response.get("damping", 0.0025)), plots, title)
    return study
