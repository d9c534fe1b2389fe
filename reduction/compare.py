"""A reduced model against the full order at one configuration, as typed results.

:func:`compare` reassembles the model at a full-order result's configuration and matches the
configuration's MIC-selected modes to the reduced modes by mass-weighted MAC (greedy, best
first), the rest of the reduced model's flexible modes being extraneous; it compares the
pseudo-static gains and, with responses, the FRFs over the band and the transmission zeros.

Gain errors are relative, ``|E_r - E| / max(|E|, 1e-6 b)``, with the floor ``b`` the
Cauchy-Schwarz bound ``sqrt((h_i^T F_e h_i)(g_j^T F_e g_j))`` of the pair (``F_e``
semidefinite): a gain that is zero by symmetry is measured on the scale of its output and input,
not on its own round-off. The band FRF error's denominator has the same floor (per point).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import response
from .model import ReducedModel, ReducedSystem
from .sweep import VANISHING, FullOrder

GAIN_FLOOR = VANISHING  # of the Cauchy-Schwarz bound of the pair
EXTRANEOUS_TOP = 1.5  # extraneous modes are listed up to this multiple of the band's top


@dataclass
class KeptMode:
    """A selected full-order mode and the reduced mode it matches."""

    full_hz: float
    reduced_hz: float
    rel_error: float
    mac: float


@dataclass
class Comparison:
    """One method's reduced model against the full order at one configuration."""

    method: str
    config: dict
    design: bool
    dofs: int
    rigid_body_modes: int
    frequencies_hz: np.ndarray
    kept: list[KeptMode]
    extraneous_hz: list[float]
    gain: np.ndarray  # m x a
    gain_rel_error: np.ndarray  # m x a
    extraneous_out_of_band: int = 0  # extraneous modes above EXTRANEOUS_TOP x the band's top
    system: ReducedSystem | None = field(default=None, repr=False)
    frf: np.ndarray | None = field(default=None, repr=False)  # (nf, m, a)
    frf_band_rel_rms: np.ndarray | None = None  # m x a
    zeros: dict | None = None  # (i, j) -> Zeros
    zeros_max_rel_mismatch: np.ndarray | None = None  # m x a

    @property
    def kept_max_rel_error(self) -> float:
        return max((k.rel_error for k in self.kept), default=0.0)

    @property
    def kept_min_mac(self) -> float:
        return min((k.mac for k in self.kept), default=1.0)


def reduced_mac(fo: FullOrder, model: ReducedModel, rs: ReducedSystem, Q: np.ndarray) \
        -> np.ndarray:
    """Mass-weighted MAC of the full-order targets against the reduced modes ``V Q``, without
    forming ``V Q``: with ``x`` the targets on the stacked component DOFs,

        x^T M (V q) = sum_c (V_c^T M_c x_c)^T q_c,    (V q)^T M (V q) = sum_c q_c^T M^_c q_c

    (``M^_c = V_c^T M_c V_c``), so the only full-size products are ``M x`` (once per
    configuration: ``fo.MX_targets``) and ``V_c^T (M x)_c``.
    """
    Xf, MXf = fo.X_targets, fo.MX_targets
    num = np.zeros((Xf.shape[1], Q.shape[1]))
    yy = np.zeros(Q.shape[1])
    for n, rc in model.components.items():
        q = Q[rs.blocks[n]]
        num += (rc.V.T @ MXf[fo.asm.blocks[n]]).T @ q
        yy += np.einsum("ij,ij->j", q, rc.M @ q)
    xx = np.einsum("ij,ij->j", Xf, MXf)
    return num**2 / np.outer(xx, yy)


def mac_matrix(X, Y, Mb) -> np.ndarray:
    """Mass-weighted MAC between columns: ``(x^T M y)^2 / (x^T M x)(y^T M y)``."""
    MY = Mb @ Y
    num = (X.T @ MY) ** 2
    return num / np.outer(np.einsum("ij,ij->j", X, Mb @ X), np.einsum("ij,ij->j", Y, MY))


def match_modes(fo: FullOrder, rs: ReducedSystem, mac: np.ndarray) -> tuple[list, list]:
    """Greedy MAC matching of the selected modes (rows) to reduced flexible modes (columns);
    the other flexible modes are extraneous."""
    nr = rs.rigid_body_modes
    f = rs.frequencies_hz
    kept, used = [], set()
    for i, ff in enumerate(fo.selected_hz):
        j = next((int(k) for k in np.argsort(-mac[i]) if int(k) not in used), None)
        if j is None:
            continue
        used.add(j)
        fr = float(f[nr + j])
        kept.append(KeptMode(float(ff), fr, abs(fr - ff) / ff, float(mac[i, j])))
    extraneous = [float(f[nr + j]) for j in range(len(f) - nr) if j not in used]
    return kept, extraneous


def _gain_floor(fo: FullOrder) -> np.ndarray | float:
    """``m x a``: the scale below which a gain error is measured absolutely, ``GAIN_FLOOR``
    times the pair's Cauchy-Schwarz bound; for a pair without elastic response
    (:meth:`reduction.sweep.FullOrder.no_response`: loads cancelling across a locked joint, an
    output that sees only a mechanism) that of the largest pair, whose scale its round-off
    has (a floor of 1e-300 made it 1e277)."""
    if fo.gain_scale is None:
        return 1e-300
    scale = np.asarray(fo.gain_scale, dtype=float)
    dead = fo.no_response()
    top = float(scale[~dead].max(initial=0.0))
    if top == 0.0:  # no pair responds at all: every gain is round-off, and so its error
        return np.inf
    # (also where the bound is round-off: an output that sees only a mechanism, 1e-20 of the
    # others', gave errors of 1e5)
    return GAIN_FLOOR * np.where(dead, top, scale)


def compare(fo: FullOrder, model: ReducedModel, band_hz=None) -> Comparison:
    """Reassemble ``model`` at ``fo.config`` and compare modes, MAC and gains (module text).

    Extraneous modes above ``EXTRANEOUS_TOP`` times the band's top are counted, not listed:
    they are the stiff directions of the bases, which the SVD tolerance keeps and round-off
    places (they move by percents between thread counts), not modes of the band.
    """
    rs = model.at(fo.config)
    nr = rs.rigid_body_modes
    Q = rs.P @ rs.modes[:, nr:]  # the reduced flexible modes on the stacked reduced coordinates
    mac = reduced_mac(fo, model, rs, Q) if len(fo.selected) and Q.shape[1] else \
        np.zeros((len(fo.selected), 0))
    kept, extraneous = match_modes(fo, rs, mac)
    gain = rs.gain()
    floor = _gain_floor(fo)
    rel = np.abs(gain - fo.gain) / np.maximum(np.abs(fo.gain), np.maximum(floor, 1e-300))
    top = EXTRANEOUS_TOP * band_hz[1] if band_hz is not None else np.inf
    inband = [f for f in extraneous if f <= top]
    return Comparison(model.method, dict(fo.config), fo.design, rs.n, nr, rs.frequencies_hz,
                      kept, inband, gain, rel, len(extraneous) - len(inband), rs)


def add_responses(c: Comparison, fo: FullOrder, freqs: np.ndarray, band_hz) -> None:
    """The reduced FRF over ``freqs``, its relative RMS error in the band against the full
    order's (``sqrt(sum |H_r - H_f|^2 / sum |H_f|^2)``; ``None`` where no point of ``freqs`` is
    in the band: every pair read exactly 0.0), and the reduced zeros (in place)."""
    rs = c.system
    c.frf = rs.frf(freqs)
    inb = (freqs >= band_hz[0]) & (freqs <= band_hz[1])
    gone = fo.vanishing()
    if fo.frf is not None and inb.any():  # (no point in the band: no measure, not 0.0)
        H, Hr = fo.frf[inb], c.frf[inb]
        # each pair on the scale of its own peak: the squares of a response of 1e-150 (inputs
        # scaled so) underflowed, and the measure fell from 2.1e-6 to 3.4e-8 (fuzz round 10)
        s = np.abs(H).max(axis=0)
        s = np.where(s > 0, s, 1.0)
        num = np.sum(np.abs((Hr - H) / s) ** 2, axis=0)
        den = np.sum(np.abs(H / s) ** 2, axis=0)
        # the gains' floor: a pair whose response vanishes by symmetry is measured on the scale
        # of its output and input, not on its round-off
        floor = inb.sum() * (_gain_floor(fo) / s) ** 2 if fo.gain_scale is not None else 0.0
        if gone.any() and (~gone).any():
            # a pair whose response vanishes by symmetry is measured on the responding pairs'
            # largest FRF (its static bound misses the resonances' round-off: 2e2 was
            # reported for 1e-10 against a full order of 1e-18)
            peak = float(np.abs(H[:, ~gone]).max(initial=0.0))
            floor = np.where(gone, inb.sum() * (GAIN_FLOOR * peak / s) ** 2, floor)
        c.frf_band_rel_rms = np.sqrt(num / np.maximum(np.maximum(den, floor), 1e-300))
    # (the full order's judgement of which pairs vanish, not the reduced system's own:
    # every method is compared on the same pairs)
    # a pair the reduced model cannot see at all (its basis holds no motion along an input or
    # output: an axial load on a basis of bending modes) has no zeros of its own, and it
    # misses every full-order one: 'an input g or output h is zero', naming nothing, stopped
    # the whole study (fuzz round 16)
    Gr, Hr = np.asarray(rs.G), np.asarray(rs.H)
    blind = ~np.any(Gr != 0, axis=0)[None, :] | ~np.any(Hr != 0, axis=1)[:, None]
    c.zeros = rs.pair_zeros(band_hz, gone | blind)
    if fo.zeros is not None:
        c.zeros_max_rel_mismatch = zero_mismatch(fo.zeros, c.zeros, band_hz, blind & ~gone)


def zero_frequencies(z: response.Zeros, band_hz) -> np.ndarray:
    """The frequencies (Hz) of the transmission zeros on the imaginary axis (anti-resonances)
    in the band, those at ``w = 0`` left out (rigid-body modes the pair does not see come out at
    round-off level: not part of the band's pattern). Real pairs and complex quartets are not
    frequencies: :func:`typed_zeros` lists them with their kind."""
    f = np.array([x.hz for x in typed_zeros(z, band_hz) if x.kind == "imaginary"])
    return np.sort(f)


def typed_zeros(z: response.Zeros, band_hz) -> list[response.Zero]:
    """The transmission zeros with their kind (imaginary pair, real pair, complex quartet),
    those at ``w = 0`` left out (:func:`zero_frequencies`)."""
    # (below 1e-3 of the band's top only the decoupled ones: rigid-body modes the pair does not
    # see at round-off level; a band reaching 1e6 Hz lost every genuine zero below 1 kHz)
    return [x for x in z.classified(transmission=True)
            if x.hz > 0 and not (x.decoupled and x.hz <= 1e-3 * band_hz[1])]


def zero_mismatch(zf: dict, zr: dict, band_hz, blind=None) -> np.ndarray:
    """Per pair, the largest relative distance ``|s_f - s_r| / |s_f|`` from a full-order zero to
    the nearest reduced zero of the same kind (a kind the reduced model lacks counts 1):
    :func:`reduction.response.zero_set_mismatch`. ``blind`` (m, a): pairs the reduced model
    does not see at all (no zeros of its own): each full-order zero counts 1."""
    keys = sorted(zf)
    m, a = max(i for i, _ in keys) + 1, max(j for _, j in keys) + 1
    E = np.zeros((m, a))
    for i, j in keys:
        if blind is not None and blind[i, j] and zf[i, j] is not None:
            E[i, j] = response.zero_set_mismatch(zf[i, j], [], band_hz)["max"]
            continue
        E[i, j] = np.nan if zf[i, j] is None or zr[i, j] is None else \
            response.zero_set_mismatch(zf[i, j], zr[i, j], band_hz)["max"]
    return E
