"""One reductor per method, on one base: component bases -> reduced components -> ReducedModel.

Like pyMOR's ``ProjectionBasedReductor``, a reductor owns the bases it builds; :meth:`Reductor.reduce`
projects every component on its basis (``M^_c = V_c^T M_c V_c``, ...: METHOD.md 4) and returns a
:class:`reduction.model.ReducedModel`. Subclasses say what goes into the bases:

* :class:`PA`: each design configuration's rigid and selected modes, projected onto the
  components (``Psi_c = P_c(alpha_j) Phi_nk(alpha_j)``, own-configuration projection, or every
  set with one configuration's ``P_c``: the paper's variant), orthonormalised (METHOD.md 4);
* :class:`EPASystem`: the same vectors plus each design configuration's truncation residuals
  ``F_e G - Phi_kf Lambda_kf^-1 Phi_kf^T G`` (METHOD.md 6);
* :class:`EPAComponent`: the P&A basis with the component's own rigid-body modes, then its
  residual inertia-relief attachment modes (METHOD.md 7);
* :class:`CraigBampton`: each component's fixed-interface normal modes and the static constraint
  modes of its connection DOFs (:mod:`reduction.craig_bampton`): no system modes at all.

    >>> model = EPAComponent(system, settings, sweep).reduce(fulls)   # doctest: +SKIP
    >>> model.at(clock=75).frequencies_hz                              # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np

from . import craig_bampton, projection, statics
from .model import ReducedModel, Topology
from .projection import Basis
from .reassembly import reduce_component
from .settings import Settings
from .sweep import FullOrder, Sweep
from .system import System


class Reductor:
    """Base: bases from the design configurations' full-order results, then the reduced model.

    Parameters
    ----------
    system, settings : the system and the study's :class:`~reduction.settings.Settings`.
    sweep : the :class:`~reduction.sweep.Sweep` that computed the full-order results (its shared
        objects, e.g. the components' attachment flexibilities, are reused), or ``None``.
    provenance : dict recorded on the model (system, file hashes, settings, version).
    """

    name = ""

    def __init__(self, system: System, settings: Settings, sweep: Sweep | None = None,
                 provenance: dict | None = None):
        self.system, self.settings, self.sweep = system, settings, sweep
        self.provenance = dict(provenance or {})
        self.bases_: dict[str, Basis] = {}

    def vectors(self, fo: FullOrder) -> np.ndarray:
        """What a design configuration contributes (n x k, minimal coordinates)."""
        return fo.modes.Phi  # rigid + selected (the rest was dropped after the full order)

    def bases(self, fulls: list[FullOrder], projection_fo: FullOrder | None = None) \
            -> dict[str, Basis]:
        raise NotImplementedError

    def projected(self, fulls, projection_fo) -> dict[str, np.ndarray]:
        """``Psi_c``: every design configuration's vectors on every component."""
        return projection.project_sets(self.system, [(fo.asm, self.vectors(fo)) for fo in fulls],
                                       None if projection_fo is None else projection_fo.asm)

    def reduce(self, fulls: list[FullOrder], projection_fo: FullOrder | None = None) \
            -> ReducedModel:
        """The reduced model: every component projected on its basis (METHOD.md 4)."""
        self.bases_ = self.bases(fulls, projection_fo)
        comps = {n: reduce_component(self.system, n, b.V) for n, b in self.bases_.items()}
        rigid_ref = min((fo.lowest_flexible_omega2 for fo in fulls), default=None)
        return ReducedModel(self.name, comps, Topology.of(self.system), self.settings.damping,
                            rigid_ref, {**self.provenance, "method": self.name},
                            {n: {"dofs": b.r, "projected": b.projected, "dropped": b.dropped,
                                 "parts": b.parts} for n, b in self.bases_.items()})


class PA(Reductor):
    """Projection and assembly: the composite mode set on the components (METHOD.md 4)."""

    name = "pa"

    def bases(self, fulls, projection_fo=None):
        return projection.pa_bases(self.system, self.projected(fulls, projection_fo),
                                   self.settings.svd_rtol)


class EPASystem(PA):
    """EP&A at system level: the composite set and the truncation residuals (METHOD.md 6)."""

    name = "epa-system"

    def vectors(self, fo: FullOrder) -> np.ndarray:
        at = self.settings.residual_at
        if at != "all" and fo.config not in at:
            return fo.modes.Phi
        Phi_kf = fo.modes.Phi[:, fo.selected_local]
        Phi_na = statics.truncation_residual(fo.F_e_G, Phi_kf,
                                             fo.modes.omega2[fo.selected_local], fo.G)
        return np.hstack([fo.modes.Phi, Phi_na])


class EPAComponent(PA):
    """EP&A at component level: the P&A basis with the component's rigid-body modes and its
    residual inertia-relief attachment modes (METHOD.md 7)."""

    name = "epa-component"

    def bases(self, fulls, projection_fo=None):
        pa = projection.pa_bases(self.system, self.projected(fulls, projection_fo),
                                 self.settings.svd_rtol, add_rigid=True)
        flex = self.sweep.attachment_flexibility if self.sweep is not None else None
        return projection.epa_component_bases(self.system, pa, self.settings.svd_rtol, flex)


class CraigBampton(Reductor):
    """Craig-Bampton: fixed-interface modes (``cb_modes`` per component) and the constraint
    modes of every connection DOF (:mod:`reduction.craig_bampton`). Its bases need no full-order
    result: ``reduce([])`` builds the model from the components alone."""

    name = "cb"

    def bases(self, fulls=(), projection_fo=None):
        # the sweep's component factorisations, where it still holds them: no factorisation
        # of CB's own (craig_bampton.InteriorFactor); its warm start's component bases start
        # the fixed-interface modes
        shared = getattr(self.sweep, "craig_bampton", None)
        if shared is not None:  # (once per sweep: perhaps built beside it, Sweep._compute_ahead)
            bases, self.cb_ = shared(self.settings.cb_spec, self.settings.svd_rtol)
            return bases
        factors = getattr(self.sweep, "component_factor", None)
        starts = getattr(self.sweep, "component_start", None)
        bases, self.cb_ = craig_bampton.cb_bases(self.system, self.settings.cb_spec,
                                                 self.settings.svd_rtol, factors, starts)
        return bases

    def reduce(self, fulls=(), projection_fo=None) -> ReducedModel:
        model = super().reduce(list(fulls), projection_fo)
        for n, cb in self.cb_.items():  # what an engineer checks of a CB model: the cut-off
            model.bases[n]["fixed_interface_hz"] = cb.frequencies_hz.tolist()
            model.bases[n]["rigid_span_error"] = cb.rigid_span_error
            model.bases[n]["timings_s"] = cb.timings_s
            model.bases[n]["interior"] = cb.interior
            model.bases[n]["fixed_interface_method"] = cb.method
        return model


REDUCTORS = {r.name: r for r in (PA, EPASystem, EPAComponent, CraigBampton)}
