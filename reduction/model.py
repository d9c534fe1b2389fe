"""The reduced model as a product: reduced components that reassemble at any configuration.

A :class:`ReducedModel` is what a reductor (:mod:`reduction.reductors`) returns and what
:func:`reduction.export.open_reduced` reads back: the reduced components (``M^_c``, ``K^_c``,
connection and signal rows), the :class:`Topology` of the system (joints, signals, articulation
parameters: everything reassembly needs, and no full-order matrix), the damping and the
provenance (system, file hashes, method, settings, version). At any configuration,

    >>> model = open_reduced("out")["epa-component"]                 # doctest: +SKIP
    >>> rs = model.at(clock=75)                                      # doctest: +SKIP
    >>> rs.frequencies_hz, rs.gain("gyro_z", "bearing_torque")       # doctest: +SKIP
    >>> ss = rs.state_space(outputs="velocity")                      # doctest: +SKIP

``model.at(**config)`` is the :class:`ReducedSystem` reassembled there (METHOD.md section 4):
frequencies, rigid-body modes, pseudo-static gains, FRFs and a state-space model in modal form
with the model's damping. A configuration must give every articulation parameter.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg as sla

from fe import ModelError

from . import response, statics
from .damping import Damping
from .reassembly import (
    Reassembled,
    ReducedComponent,
    _ReducedRows,
    reassemble,
    unit_columns,
    unit_rows,
)
from .settings import MAX_HZ, complete_configuration
from .system import Joint, Signal, configurations, constraint_matrix, joint_angles, safe_name

if TYPE_CHECKING:  # (imported where a state space is made: scipy.signal is slow to import)
    from .statespace import NamedStateSpace

OUTPUT_KINDS = ("displacement", "velocity", "acceleration")


@dataclass(frozen=True)
class ComponentInfo:
    """What reassembly needs to know of a component besides its reduced matrices."""

    bodies: int = 1
    supported: bool = False
    rigid: bool = False


@dataclass
class Topology:
    """A system without its full-order matrices: components, joints, inputs and outputs.

    Duck-types :class:`reduction.system.System` for :func:`reduction.reassembly.reassemble`.
    """

    name: str
    components: dict[str, ComponentInfo]
    joints: list[Joint]
    inputs: list[Signal]
    outputs: list[Signal]
    source: str = "<code>"

    @classmethod
    def of(cls, system) -> Topology:
        comps = {n: ComponentInfo(c.bodies, c.supported, c.rigid)
                 for n, c in system.components.items()}
        return cls(system.name, comps, list(system.joints), list(system.inputs),
                   list(system.outputs), system.source)

    @property
    def parameters(self) -> list[str]:
        return sorted({j.articulation for j in self.joints if j.articulation})

    def angles(self, config: dict | None) -> dict[str, float]:
        return joint_angles(self.joints, config, self.source)

    def expected_rigid(self) -> int | None:
        """``6 * bodies - locked joint DOFs``; None when a component is supported."""
        if any(c.supported for c in self.components.values()):
            return None
        return 6 * sum(c.bodies for c in self.components.values()) - \
            sum(6 - len(j.release) for j in self.joints)


@dataclass
class ReducedModel:
    """Reduced components of one method, reassembled at any configuration by :meth:`at`.

    Attributes
    ----------
    method : "pa", "epa-system", "epa-component", ...
    components : dict name -> :class:`reduction.reassembly.ReducedComponent`
    topology : :class:`Topology`
    damping : :class:`reduction.damping.Damping`
    rigid_ref : float or None
        The lowest full-order flexible ``omega^2`` of the design configurations: the scale below
        which a reduced mode counts as rigid when the exact rigid-body modes are not available.
    provenance : dict
        ``system``, ``source``, ``files`` (path -> sha256), ``hash``, ``method``, ``version``,
        ``settings``, ``design_configurations``.
    bases : dict name -> {"dofs", "projected", "dropped", "parts"}
    folder : str or None
        The folder :func:`reduction.export.open_reduced` read it from (None: built here).
    """

    method: str
    components: dict[str, ReducedComponent]
    topology: Topology
    damping: Damping = field(default_factory=lambda: Damping.modal(0.0025))
    rigid_ref: float | None = None
    provenance: dict = field(default_factory=dict)
    bases: dict = field(default_factory=dict)
    folder: str | None = None

    @property
    def parameters(self) -> list[str]:
        return self.topology.parameters

    @property
    def input_names(self) -> list[str]:
        return [s.name for s in self.topology.inputs]

    @property
    def output_names(self) -> list[str]:
        return [s.name for s in self.topology.outputs]

    @property
    def dofs(self) -> int:
        """Reduced coordinates before the joints: the sum of the component sizes."""
        return sum(rc.r for rc in self.components.values())

    def at(self, config: dict | None = None, **values) -> ReducedSystem:
        """The reduced system at a configuration: ``at(clock=75)``, ``at({"clock": 75})``.

        Every articulation parameter must be given (a missing one is an error, never 0).
        """
        if config is not None and not isinstance(config, dict):  # ('shoulder=30': dict()'s)
            raise ModelError(f"{self.method} model of {self.topology.name!r}: at({config!r}): "
                             "give the configuration as at(name=angle, ...) or a dict "
                             "{name: angle}")
        both = sorted(set(config or {}) & set(values))
        if both:  # (at({"elbow": 30}, elbow=31) took 31 without a word)
            raise ModelError(f"{self.method} model of {self.topology.name!r}: at(): {both[0]} "
                             "is given twice, in the dict and as a keyword")
        config = {**dict(config or {}), **values}
        where = f"{self.method} model of {self.topology.name!r}: at({config})"
        config = complete_configuration(config, self.parameters, where)
        return ReducedSystem(self, config, reassemble(self.topology, self.components, config))

    def over(self, grid: bool = False, **values) -> ModelSweep:
        """Frequencies and gains over configurations: lists of values per parameter, zipped or
        (``grid=True``) their cross product, e.g. ``over(clock=np.arange(0, 360, 5))``."""
        where = f"{self.method} model of {self.topology.name!r}: over()"
        if isinstance(grid, dict):  # over({...}): the lists were taken for grid
            raise ModelError(f"{where}: give the lists as over(name=[...], ...) (or "
                             "over(**lists)), grid=True for their cross product")
        if not isinstance(grid, (bool, np.bool_)):  # ('no' was True)
            raise ModelError(f"{where}: grid must be True or False, got {grid!r}")
        if not values:  # (max() of an empty sequence)
            raise ModelError(f"{where}: no configurations: give a list of angles per "
                             f"parameter ({', '.join(self.parameters)})")
        configs = configurations({k: list(np.atleast_1d(v)) for k, v in values.items()}, grid,
                                 self.topology.source, "over()")
        systems = [self.at(c) for c in configs]
        k = max(len(s.frequencies_hz) for s in systems)
        f = np.full((len(systems), k), np.nan)
        for i, s in enumerate(systems):
            f[i, : len(s.frequencies_hz)] = s.frequencies_hz
        shape = tuple(len(np.atleast_1d(v)) for v in values.values()) if grid else \
            (len(configs),)
        return ModelSweep(configs, shape, f, np.array([s.gain() for s in systems]),
                          np.array([s.rigid_body_modes for s in systems]), self)


@dataclass
class ModelSweep:
    """:meth:`ReducedModel.over`: ``frequencies_hz`` (configurations x modes, NaN-padded),
    ``gains`` (configurations x outputs x inputs), ``rigid_body_modes``; ``shape`` reshapes the
    configurations into the grid (one axis per parameter, in the order given)."""

    configs: list[dict]
    shape: tuple
    frequencies_hz: np.ndarray
    gains: np.ndarray
    rigid_body_modes: np.ndarray
    model: ReducedModel

    def flexible_hz(self) -> np.ndarray:
        """The flexible frequencies, configurations x modes (rigid ones dropped, NaN-padded)."""
        nr = int(self.rigid_body_modes.max())
        return self.frequencies_hz[:, nr:]


class ReducedSystem:
    """A reduced model reassembled at one configuration (:meth:`ReducedModel.at`).

    Attributes ``M``, ``K`` (s x s), ``G`` (s x a), ``H`` (m x s), ``P`` (the null space of the
    joint constraints over the stacked reduced coordinates, j x s) and ``blocks`` (component ->
    slice of those); the modes, gains and responses are computed on first use.
    """

    def __init__(self, model: ReducedModel, config: dict, mats: Reassembled):
        self.model, self.config, self.mats = model, dict(config), mats
        self.M, self.K, self.G, self.H = mats.M, mats.K, mats.G, mats.H
        self.P, self.blocks = mats.P, mats.blocks
        for a in (self.M, self.K, self.G, self.H, self.P):  # (as omega2 and modes: `G *= 2`
            if isinstance(a, np.ndarray):                    # changed its gains and FRFs)
                a.flags.writeable = False

    @property
    def n(self) -> int:
        return self.M.shape[0]

    @property
    def input_names(self) -> list[str]:
        return self.model.input_names

    @property
    def output_names(self) -> list[str]:
        return self.model.output_names

    # -- modes ---------------------------------------------------------------------------------
    @functools.cached_property
    def rigid_modes(self) -> np.ndarray | None:
        """Exact rigid-body modes (s x r): the components' rigid motions the joints allow, or
        ``None`` when a component's basis does not hold its rigid motions (or it is supported)."""
        return exact_rigid_modes(self.model.topology, self.model.components, self.mats)

    @functools.cached_property
    def _massless(self):
        """``(T, D0, F0)`` where ``M`` is singular, else ``None``: its massless directions ``Q0``
        (a basis's massless directions, :func:`reduction.projection.orthonormalize`, which no
        neighbour gives mass: a lumped bar's twist between two joints) are static, so the
        dynamics are those of ``x = T a``, ``T = Q_m - Q0 K00^-1 K0m`` (exact: Guyan on
        massless coordinates), and a load on them reaches the outputs at once,
        ``D0 = H Q0 K00^-1 Q0^T G`` (the static part that ``frf``, the state space's ``D`` and
        the modal gain add); ``F0 = Q0 K00^-1 Q0^T``."""
        M = 0.5 * (self.M + self.M.T)
        lam, Q = np.linalg.eigh(M)
        zero = lam <= 1e-12 * max(lam[-1], 1e-300)
        if not zero.any():
            return None
        Qm, Q0 = Q[:, ~zero], Q[:, zero]
        K00 = 0.5 * (Q0.T @ self.K @ Q0 + (Q0.T @ self.K @ Q0).T)
        try:
            inv = sla.cho_solve((np.linalg.cholesky(K00), True), np.eye(len(K00)))
        except np.linalg.LinAlgError:
            # a massless direction without stiffness either (two of a basis's massless
            # directions whose difference the joints leave unloaded): no motion of the model,
            # left out (its round-off "stiffness" inverted gave nonsense)
            mu, E = np.linalg.eigh(K00)
            top = float(np.abs(np.linalg.eigvalsh(0.5 * (self.K + self.K.T))).max())
            live = mu > 1e-12 * max(top, 1e-300)
            inv = (E[:, live] / mu[live]) @ E[:, live].T
        X = inv @ (Q0.T @ self.K @ Qm)
        T = Qm - Q0 @ X
        F0 = Q0 @ inv @ Q0.T
        return T, np.asarray(self.H @ F0 @ self.G), F0

    @functools.cached_property
    def _condensed(self) -> tuple[np.ndarray, np.ndarray]:
        """``(T^T K T, T^T M T)``, symmetric, on the map ``T`` of :attr:`_massless` (which is
        not ``None``): the pencil of the finite-frequency dynamics."""
        T = self._massless[0]
        Kc, Mc = T.T @ self.K @ T, T.T @ self.M @ T
        return 0.5 * (Kc + Kc.T), 0.5 * (Mc + Mc.T)

    @functools.cached_property
    def _eig(self) -> tuple[np.ndarray, np.ndarray, int]:
        cond = self._massless
        if cond is None:
            w, Z = sla.eigh(self.K, self.M)
        else:  # the modes of finite frequency, on the static massless coordinates' map
            w, Zc = sla.eigh(*self._condensed)
            Z = cond[0] @ Zc
        Zr = self.rigid_modes
        counted = int(np.sum(w < rigid_threshold(w, self.model.rigid_ref)))
        # (the joints' rigid motions, and a component's own mechanism beside them: a CBAR's
        # pin flag inside a line, a zero-energy mode no joint gives, which the full order
        # counts too; taken as a flexible mode at round-off, its 1 / omega^2 was the gain)
        nr = counted if Zr is None else max(Zr.shape[1], counted)
        w = w.copy()
        w[:nr] = 0.0
        # read-only: they are handed out as rs.omega2 and rs.modes, and a caller's `Z *= 2`
        # changed every later frf, state space and mode shape of this system
        w.flags.writeable = False
        Z.flags.writeable = False
        return w, Z, nr

    @property
    def omega2(self) -> np.ndarray:
        return self._eig[0]

    @property
    def modes(self) -> np.ndarray:
        """M-orthonormal modes (s x s; s x rank M where M is singular, :attr:`_massless`),
        ascending."""
        return self._eig[1]

    @property
    def rigid_body_modes(self) -> int:
        return self._eig[2]

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.sqrt(np.clip(self.omega2, 0.0, None)) / (2 * np.pi)

    @property
    def flexible_hz(self) -> np.ndarray:
        return self.frequencies_hz[self.rigid_body_modes:]

    # -- gains and responses -------------------------------------------------------------------
    def _index(self, name, names, what) -> int:
        return _signal_index(name, names, what, f"{self.model.topology.name}: ")

    @functools.cached_property
    def _gain(self) -> np.ndarray:
        Zr = self.rigid_modes
        if Zr is not None and Zr.shape[1] == self.rigid_body_modes:
            return statics.pseudo_static_gain(self.K, self.M, self.G, self.H, Zr)
        w, Z, nr = self._eig
        return statics.modal_gain(w, Z, self.G, self.H, nr) + self._static_part

    def _static_paths(self, rows, cols) -> np.ndarray:
        """Where ``D0`` (:attr:`_static_part`) is a static path from input ``cols[j]`` to output
        ``rows[i]`` and not round-off: ``|D0_ij|`` above 1e-8 of the pair's Cauchy-Schwarz bound
        ``sqrt(F_hh F_gg)``, each signal's own static flexibility (its modal part and its
        massless one). The massless directions come from an eigendecomposition of ``M``, and an
        output with mass had a ``D0`` of 1e-12 of its gains: its velocity was refused (fuzz
        round 22)."""
        cond = self._massless
        D0 = self._static_part[np.ix_(rows, cols)]
        if cond is None:
            return np.zeros(D0.shape, bool)
        w, Z, nr = self._eig
        F0 = cond[2]
        H, G = self.H[rows], self.G[:, cols]
        hz, zg = H @ Z[:, nr:], Z[:, nr:].T @ G
        wf = np.where(w[nr:] > 0, w[nr:], np.inf)
        fhh = np.einsum("ik,k,ik->i", hz, 1.0 / wf, hz) + np.einsum("ij,jk,ik->i", H, F0, H)
        fgg = np.einsum("kj,k,kj->j", zg, 1.0 / wf, zg) + np.einsum("ij,ik,kj->j", G, F0, G)
        bound = np.sqrt(np.abs(np.outer(fhh, fgg)))
        return np.abs(D0) > 1e-8 * bound

    @property
    def _static_part(self) -> np.ndarray:
        """``D0`` of :attr:`_massless` (zeros without massless directions)."""
        cond = self._massless
        return np.zeros((self.H.shape[0], self.G.shape[1])) if cond is None else cond[1]

    def gain(self, output=None, input=None):
        """Pseudo-static gain ``H F_e G`` (METHOD.md 5): the m x a matrix, one entry by
        output and input name (or index), or one output's row (``gain(output)``) or one input's
        column (``gain(input=...)``)."""
        if output is None and input is None:
            return self._gain.copy()
        if input is None:  # ('no input None')
            return self._gain[self._index(output, self.output_names, "output")].copy()
        j = self._index(input, self.input_names, "input")
        if output is None:
            return self._gain[:, j].copy()
        i = self._index(output, self.output_names, "output")
        return float(self._gain[i, j])

    def vanishing(self) -> np.ndarray:
        """``m x a`` bool: pairs whose flexible response vanishes here (by symmetry), as the
        study judges them in full order (:meth:`reduction.sweep.FullOrder.vanishing`): a
        pseudo-static gain ``e_ij`` at most ``VANISHING`` (1e-6) of its Cauchy-Schwarz bound

            |e_ij| <= 1e-6 sqrt((h_i^T F_e h_i) (g_j^T F_e g_j)),   F_e = Z_f Omega_f^-2 Z_f^T,

        or an output or input whose own flexibility ``h^T F_e h / h^T h`` is at most 1e-10 of
        the largest signal's. Their zeros are round-off's, and :meth:`zeros` gives ``None``."""
        from .sweep import pair_bounds, vanishing

        w, Z, nr = self._eig
        Zf, wf = Z[:, nr:], np.maximum(w[nr:], 1e-300)
        HZ, ZG = np.asarray(self.H @ Zf), np.asarray(Zf.T @ self.G)
        hh, gg = (HZ**2 / wf).sum(axis=1), (ZG**2 / wf[:, None]).sum(axis=0)
        scale, flex = pair_bounds(hh, gg, np.einsum("ij,ij->i", self.H, self.H),
                                  np.einsum("ij,ij->j", self.G, self.G))
        return vanishing(self._gain, scale, flex)

    def zeros(self, band_hz) -> dict:
        """``{(i, j): Zeros}`` (output ``i``, input ``j``): the transmission zeros in
        ``band_hz`` of every pair (:func:`reduction.response.transmission_zeros`, dense);
        ``.classified()`` gives each with its kind (imaginary pair, real pair: a
        non-minimum-phase zero, complex quartet). A pair whose response vanishes
        (:meth:`vanishing`) is ``None``, as its ``zeros_hz`` in ``summary.json``: round-off
        placed 5 to 8 "zeros" there, real ones among them."""
        from .settings import band

        band_hz = band(band_hz, self.model.topology.name, "zeros() band_hz")
        return self.pair_zeros(band_hz, self.vanishing())

    def pair_zeros(self, band_hz, skip) -> dict:
        """:meth:`zeros` of the pairs not ``skip`` (m x a bool; those ``None``), in a checked
        band (:func:`reduction.response.pair_zeros` on this model)."""
        cond = self._massless
        if cond is None:
            return response.pair_zeros(self.K, self.M, self.G, self.H, band_hz, skip=skip)
        # massless directions: the pairs without a static path on the model of their Guyan
        # condensation (the dynamics, exactly; singular M had let the QZ's vectors of poles a
        # pair does not see pass as zeros: 0.58 to 11.8 Hz where the full order had none, fuzz
        # round 22); a pair with one (its zeros need the instantaneous path) as the model is
        T = cond[0]
        paths = self._static_paths(list(range(self.H.shape[0])), list(range(self.G.shape[1])))
        out = response.pair_zeros(*self._condensed, T.T @ self.G, self.H @ T, band_hz,
                                  skip=skip | paths)
        if (paths & ~skip).any():
            whole = response.pair_zeros(self.K, self.M, self.G, self.H, band_hz,
                                        skip=skip | ~paths)
            out.update({p: z for p, z in whole.items() if paths[p] and not skip[p]})
        return {p: z if z is None else self._cancelled(p, z) for p, z in out.items()}

    def _cancelled(self, pair, z):
        """``z`` with its zeros at a pole that the pair does not see flagged ``decoupled``: a
        zero within 1e-6 of a mode whose residue ``(h phi)(phi^T g)`` is below 1e-8 of the
        pair's largest is that pole cancelled (absent from the FRF). The Guyan map of massless
        directions leaves such residues at 1e-10, not 0, where the bordered pencil's own test
        needs round-off (a P&A model's in-plane modes had been an out-of-plane pair's zeros)."""
        w, Z, nr = self._eig
        i, j = pair
        r = np.abs((self.H[i] @ Z) * (Z.T @ self.G[:, j]))
        if not len(r) or not np.isfinite(r).all():
            return z
        blind = r <= 1e-8 * r.max(initial=0.0)
        if not blind[nr:].any():
            return z
        poles = w[blind]
        lam = np.asarray(z.omega2)
        near = np.array([bool(np.any(np.abs(lam_k - poles) <= 1e-6 * np.maximum(
            np.abs(poles), 1e-300))) for lam_k in lam], bool)
        if not (near & ~z.decoupled).any():
            return z
        return replace(z, decoupled=z.decoupled | near)

    def frf(self, freqs_hz, outputs: str = "displacement") -> np.ndarray:
        """Frequency response ``(nf, m, a)`` in modal form (no transfer-function polynomials):

            H(j w) = sum_i h_i g_i^T / (omega_i^2 - w^2 + j c_i w),   times j w (velocity) or
            -w^2 (acceleration)
        """
        kind = _kind(outputs)
        freqs_hz = _frequencies(freqs_hz, f"{self.model.topology.name}: frf()")
        w, Z, nr = self._eig
        if nr and np.any(freqs_hz == 0):  # (NaN, with a RuntimeWarning only)
            raise ModelError(f"{self.model.topology.name}: frf(): 0 Hz is a pole of the "
                             f"{nr} rigid-body modes; give frequencies > 0 Hz")
        om = np.sqrt(w)
        Hd = response.modal_frf(freqs_hz, w, Z, self.G, self.H, self.model.damping.ratios(om),
                                nr, modal_damping=self.model.damping.coefficients(om))
        Hd = Hd + self._static_part[None]  # (the massless directions' static response)
        jw = 2j * np.pi * np.asarray(freqs_hz, float)
        scale = {"displacement": np.ones_like(jw), "velocity": jw, "acceleration": jw**2}[kind]
        return Hd * scale[:, None, None]

    def state_space(self, outputs="displacement", inputs=None) -> NamedStateSpace:
        """The modal state-space model ``x = [q; q']`` with the model's damping:

            A = [[0, I], [-Omega^2, -C]],  B = [[0], [Z^T G]],
            displacement: C = [H Z, 0];  velocity: [0, H Z];
            acceleration: [-H Z Omega^2, -H Z C] with D = H Z Z^T G

        (``C = diag(c_i)``, ``Z`` the M-orthonormal modes, so ``M^-1 = Z Z^T``). ``outputs``: one
        kind for every output, or a list of output names / ``(name, kind)`` pairs, or a dict
        name -> kind; ``inputs``: a list of input names (default all). Returns a
        ``scipy.signal.StateSpace`` carrying the signal names, the configuration and the damping.
        """
        from .statespace import NamedStateSpace  # (scipy.signal: 0.9 s to import, here only)

        a = self.state_space_arrays(outputs, inputs)
        return NamedStateSpace(a.A, a.B, a.C, a.D, input_names=a.input_names,
                               output_names=a.output_names, config=a.config, damping=a.damping,
                               omega=a.omega, method=a.method)

    def state_space_arrays(self, outputs="displacement", inputs=None) -> SimpleNamespace:
        """:meth:`state_space`'s ``A, B, C, D``, ``input_names``, ``output_names``, ``config``,
        ``damping``, ``omega`` and ``method`` as plain attributes, without ``scipy.signal`` (1-2 s
        to import: the study's files need the arrays only)."""
        if isinstance(outputs, (list, tuple, dict)) and len(outputs) == 0:
            # (as inputs=[]: a state space without outputs, silently)
            raise ModelError(f"{self.model.topology.name}: state space: outputs={outputs!r} "
                             "selects no output (a kind, e.g. \"displacement\": all of them)")
        rows = _output_rows(outputs, self.output_names)
        if isinstance(inputs, str):  # one name (it was split into its letters)
            inputs = [inputs]
        if inputs is not None and len(inputs) == 0:  # ([] gave every input, silently)
            raise ModelError(f"{self.model.topology.name}: state space: inputs=[] selects no "
                             "input (None: all of them)")
        cols = [self._index(u, self.input_names, "input")
                for u in (self.input_names if inputs is None else inputs)]
        for what, picked in (("input", cols), ("output", rows)):
            if len(set(picked)) < len(picked):  # (a state space with two signals of one name)
                twice = next(x for x in picked if picked.count(x) > 1)
                name = (self.input_names[twice] if what == "input"
                        else f"{self.output_names[twice[0]]} ({twice[1]})")
                raise ModelError(f"{self.model.topology.name}: state space: {what} {name} is "
                                 "selected twice")
        w, Z, nr = self._eig
        om = np.sqrt(w)
        c = self.model.damping.coefficients(om)
        k = len(w)
        A = np.block([[np.zeros((k, k)), np.eye(k)], [-np.diag(w), -np.diag(c)]])
        Bq = Z.T @ self.G[:, cols]
        B = np.vstack([np.zeros_like(Bq), Bq])
        HZ = self.H @ Z
        D0 = self._static_part[:, cols]
        outs = sorted({i for i, _ in rows})
        paths = self._static_paths(outs, cols)
        at = {i: k for k, i in enumerate(outs)}
        C, D, names = [], [], []
        for i, kind in rows:
            h = HZ[i]
            C.append({"displacement": np.r_[h, 0 * h], "velocity": np.r_[0 * h, h],
                      "acceleration": np.r_[-h * w, -h * c]}[kind])
            if kind != "displacement" and paths[at[i]].any():
                raise ModelError(f"{self.model.topology.name}: state space: output "
                                 f"{self.output_names[i]} as {kind}: an input reaches it "
                                 "through massless DOFs, at once (a static path), so its "
                                 f"{kind} is the input's derivative: no state space has it; "
                                 "take it as displacement")
            # (a velocity's D is 0: D0 there is round-off, the static paths were refused)
            D.append({"displacement": D0[i], "velocity": np.zeros_like(D0[i]),
                      "acceleration": h @ Bq}[kind])
            names.append(self.output_names[i] + ("" if kind == "displacement" else f"_{kind}"))
        for j, name in enumerate(names):  # (tip_y as velocity beside an output tip_y_velocity)
            if name in names[:j]:
                a, b = rows[names.index(name)], rows[j]
                raise ModelError(f"{self.model.topology.name}: state space: output name "
                                 f"{name!r} stands for two outputs ({self.output_names[a[0]]} as "
                                 f"{a[1]} and {self.output_names[b[0]]} as {b[1]}): rename one "
                                 "of the outputs")
        return SimpleNamespace(A=A, B=B, C=np.array(C).reshape(len(rows), 2 * k),
                               D=np.array(D).reshape(len(rows), len(cols)),
                               input_names=[self.input_names[j] for j in cols],
                               output_names=names, config=self.config,
                               damping=self.model.damping.to_dict(),
                               omega=om, method=self.model.method)

    def to_control(self, outputs="displacement", inputs=None):
        """The :meth:`state_space` as a python-control ``StateSpace`` with named signals."""
        return self.state_space(outputs, inputs).to_control()

    def mode_shapes(self, component: str) -> np.ndarray:
        """Full-order shapes of the reduced modes on a component's DOFs, ``V_c (P Z)_c``
        (only where the basis ``V_c`` is at hand: a model built in this session, or saved with
        its bases)."""
        if component not in self.model.components:
            raise ModelError(f"{self.model.topology.name}: no component {component!r} (have: "
                             f"{', '.join(self.model.components)})")
        rc = self.model.components[component]
        if rc.V is None:
            raise missing_basis(self.model, component)
        return rc.V @ (self.P @ self.modes)[self.blocks[component]]


def missing_basis(model, name: str) -> ModelError:
    """Why component ``name``'s basis ``V_c`` is not at hand: its file missing from the folder
    the model was read from (named; it had been 'open with bases=True' when it was), or the
    folder read without its bases."""
    where = f"{model.method} model of {model.topology.name!r}: component {name!r}"
    folder = getattr(model, "folder", None)
    file = Path(folder) / f"basis_{safe_name(name)}.npy" if folder else \
        f"basis_{safe_name(name)}.npy"
    if folder is not None and not Path(file).is_file():
        why = f"{file} is missing (reduce with save_bases = true, the default, to write it)"
    else:
        why = (f"open the results with open_reduced(DIR, bases=True) ({file}), or reduce with "
               "save_bases = true")
    return ModelError(f"{where}: its basis V_c is not at hand: {why}: the reduced mode shapes "
                      "need it")


def _frequencies(freqs_hz, where: str) -> np.ndarray:
    """Frequencies in Hz as a 1-D float array, each finite and >= 0 (NaN gave NaN responses,
    a string an unnamed ValueError)."""
    if np.iscomplexobj(freqs_hz):  # (a complex array lost its imaginary part, silently)
        raise ModelError(f"{where}: frequencies must be real numbers in Hz, got complex "
                         f"{np.asarray(freqs_hz).ravel()[:4].tolist()!r}")
    if np.asarray(freqs_hz).dtype.kind == "b" or (isinstance(freqs_hz, (list, tuple)) and any(
            isinstance(x, (bool, np.bool_)) for x in freqs_hz)):  # ([True] was 1 Hz)
        raise ModelError(f"{where}: frequencies must be numbers in Hz, got {freqs_hz!r}")
    if np.asarray(freqs_hz).dtype.kind in "US":  # (['1'] was read as 1 Hz)
        raise ModelError(f"{where}: frequencies must be numbers in Hz, got {freqs_hz!r}")
    try:
        f = np.atleast_1d(np.asarray(freqs_hz, dtype=float))
    except (TypeError, ValueError):
        raise ModelError(f"{where}: frequencies must be numbers in Hz, got {freqs_hz!r}") from None
    if f.ndim == 1 and np.any(np.abs(f) > MAX_HZ):  # ((2 pi f)^2 overflowed to inf; the bands' top)
        raise ModelError(f"{where}: frequencies must be at most {MAX_HZ:g} Hz, got "
                         f"{float(np.max(np.abs(f))):g}")
    if f.ndim != 1 or not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ModelError(f"{where}: frequencies must be a list of finite numbers >= 0 Hz, got "
                         f"{np.asarray(freqs_hz).tolist()!r}")
    return f


def _kind(kind: str) -> str:
    if kind not in OUTPUT_KINDS:
        raise ModelError(f"output kind {kind!r}: expected one of {', '.join(OUTPUT_KINDS)}")
    return kind


def _signal_index(name, names, what: str, where: str = "") -> int:
    """The index of an input or output given by name or by index (an index outside
    ``0..len - 1`` is an error: -1 counted from the end named another signal, silently)."""
    if isinstance(name, (int, np.integer)) and not isinstance(name, bool):
        if not 0 <= name < len(names):
            raise ModelError(f"{where}{what} index {int(name)} is not in 0..{len(names) - 1} "
                             f"({', '.join(names)})")
        return int(name)
    if name not in names:
        raise ModelError(f"{where}no {what} {name!r} (have: {', '.join(names)})")
    return names.index(name)


def _output_rows(outputs, names) -> list[tuple[int, str]]:
    """``[(output index, kind), ...]`` from a kind, a list of names or indices / ``(name or
    index, kind)`` pairs, or a dict name -> kind."""
    def index(n):
        return _signal_index(n, names, "output")

    if isinstance(outputs, str):
        return [(i, _kind(outputs)) for i in range(len(names))]
    if isinstance(outputs, dict):
        return [(index(n), _kind(k)) for n, k in outputs.items()]
    try:
        items = list(outputs)
    except TypeError:
        raise ModelError(f"outputs: expected a kind ({', '.join(OUTPUT_KINDS)}), a list of "
                         f"output names or (name, kind) pairs, or a dict, got {outputs!r}") \
            from None
    rows = []
    for o in items:
        if isinstance(o, (tuple, list)):
            if len(o) != 2:
                raise ModelError(f"outputs: {o!r}: expected (name or index, kind)")
            rows.append((index(o[0]), _kind(o[1])))
        else:
            rows.append((index(o), "displacement"))
    return rows


def exact_rigid_modes(topology, components: dict, mats: Reassembled) -> np.ndarray | None:
    """Exact rigid-body modes of a reduced system: the components' rigid motions it allows.

    Each component's rigid motions in reduced coordinates are ``y_c = V_c^T M_c R_c``
    (:attr:`ReducedComponent.rigid`); those the joints allow are ``null(D Y)``; ``z = P^T Y N``,
    mass-orthonormalised (a supported component's ``R_c``: the rigid motions its supports allow,
    perhaps none). ``None`` if a component's are not at hand (several bodies, or a basis without
    its rigid motions).
    """
    blocks = [components[n].rigid for n in topology.components]
    if any(b is None for b in blocks):
        return None
    Y = sla.block_diag(*blocks)
    D = mats.D if mats.D is not None else \
        constraint_matrix(topology, mats.config, _ReducedRows(components), dense=True)[0]
    # columns (a translation, kg^1/2; a rotation, kg^1/2 m) and rows (a joint's forces and
    # moments) to unit norm first: the null space is the same, its relative tolerance then
    # independent of the units (in um-kg-s two flexible modes were counted rigid)
    Y = unit_columns(Y)
    N = sla.null_space(unit_rows(D) @ Y, rcond=1e-10) if D.shape[0] else np.eye(Y.shape[1])
    Z = mats.P.T @ (Y @ N)
    Mz = Z.T @ mats.M @ Z
    L = np.linalg.cholesky(0.5 * (Mz + Mz.T))
    return np.linalg.solve(L, Z.T).T


def sha256_of(path) -> str:
    """The SHA-256 of a file, read in 4 MiB pieces (a basis file is hundreds of MB)."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 22), b""):
            h.update(chunk)
    return h.hexdigest()


def file_hashes(paths) -> dict[str, str]:
    """``{path: sha256}`` of the files that exist (a model's provenance)."""
    from pathlib import Path

    return {str(Path(f)): sha256_of(f) for f in dict.fromkeys(paths) if Path(f).is_file()}


# -- rigid-body modes of a reduced system -----------------------------------------------------
def rigid_threshold(w, rigid_ref: float | None) -> float:
    """Largest ``omega^2`` counted as a rigid-body mode of a reduced model, when its exact rigid
    modes are not at hand.

    ``1e-6`` of the lowest full-order flexible ``omega^2`` (``rigid_ref``), or the round-off of
    the dense eigensolver, ``10 n eps max|omega^2|``, if larger: a basis with very stiff
    extraneous directions (the one-angle projection's connection-node kinks) leaves its
    rigid-body modes at ``~ eps max|omega^2|`` instead of zero. By interlacing, the reduced model
    has no flexible mode below the full order's lowest, so nothing that far below ``rigid_ref``
    is flexible. Without ``rigid_ref``, the round-off floor alone.
    """
    w = np.asarray(w, float)
    floor = 10 * len(w) * np.finfo(float).eps * float(np.abs(w).max()) if len(w) else 0.0
    return max(1e-6 * rigid_ref, floor) if rigid_ref else floor


def __getattr__(name: str):
    """``NamedStateSpace`` from :mod:`reduction.statespace`, imported when first asked for."""
    if name == "NamedStateSpace":
        from .statespace import NamedStateSpace

        return NamedStateSpace
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
