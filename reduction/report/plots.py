"""Figures of a study: Bode plots (full order against every method) and frequency/gain maps over
configurations (:meth:`reduction.model.ReducedModel.over`). Matplotlib's Agg backend, PNGs."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..canvas import BodeJob, _plt, bode_frame, save

STYLES = {"pa": ("tab:red", "--"), "epa-system": ("tab:green", "-."),
          "epa-component": ("tab:blue", ":"), "cb": ("tab:purple", (0, (3, 1, 1, 1)))}
NAMES = {"pa": "P&A", "epa-system": "EP&A (system)", "epa-component": "EP&A (component)",
         "cb": "Craig-Bampton"}


def config_label(config: dict) -> str:
    """``clock=60`` (``a=1_b=2`` for several; ``base`` for none): file-name safe, and one per
    configuration: an angle that six digits do not give back is written in full
    (``clock=45.0000001``: as ``45`` its files took the place of those of ``clock=45``)."""
    return "_".join(f"{k}={_angle(float(v))}" for k, v in sorted(config.items())) or "base"


def _angle(v: float) -> str:
    short = f"{v:g}"
    return short if float(short) == v else repr(v)


def bode_jobs(study, out: Path, safe=lambda s: s) -> list[BodeJob]:
    """One figure per configuration and pair, full order against every method, band shaded:
    :class:`reduction.canvas.BodeJob` s (:class:`reduction.canvas.BodeSeries`). A pair's
    figures share their axes' limits over the study's configurations (:func:`bode_frame`):
    the same scale from one configuration to the next."""
    system, freqs, band = study.system, study.frf_hz, study.settings.band_hz
    several = len(system.outputs) * len(system.inputs) > 1
    jobs = []
    for fo, row in study.results():
        if fo.frf is None:
            continue
        at = ", ".join(f"{k} = {v:g} deg" for k, v in fo.config.items())
        for i, o in enumerate(system.outputs):
            for j, u in enumerate(system.inputs):
                curves = [(f"{NAMES.get(m, m)} ({c.dofs} DOFs)", c.frf[:, i, j],
                           *STYLES.get(m, ("gray", "-"))) for m, c in row.items()]
                name = f"bode_{config_label(fo.config)}" + \
                    (f"_{safe(o.name)}_{safe(u.name)}" if several else "")
                jobs.append(((i, j), BodeJob(
                    freqs, band, fo.frf[:, i, j], curves,
                    f"{system.name}: {o.name} / {u.name} at {at}"
                    + ("" if fo.design else " (not a design angle)"), out / f"{name}.png")))
    frames = {}
    for pair, job in jobs:
        frames.setdefault(pair, []).extend([job.Hf, *(c[1] for c in job.curves)])
    frames = {pair: bode_frame(freqs, band, H) for pair, H in frames.items()}
    return [job._replace(frame=frames[pair]) for pair, job in jobs]


def configuration_maps(study, out: Path, points: int = 37) -> list[str]:
    """Frequency against angle (one parameter) or a 2-D gain map (two parameters) of every
    method's reduced model, over the span of the design configurations."""
    params = study.system.parameters
    if not params or len(params) > 2 or not study.models:
        return []
    spans = {p: sorted(fo.config[p] for fo in study.fulls) for p in params}
    grid = {p: np.linspace(v[0], v[-1] if v[-1] > v[0] else v[0] + 360.0, points
                           if len(params) == 1 else 25) for p, v in spans.items()}
    plt = _plt()
    written = []
    for method, model in study.models.items():
        sw = model.over(grid=True, **grid)
        if len(params) == 1:
            # fixed margins: tight_layout measured every tick label (0.15 s of each figure)
            fig, ax = plt.subplots(figsize=(7.0, 4.5), gridspec_kw={
                "left": 0.09, "right": 0.97, "top": 0.92, "bottom": 0.11})
            ax.plot(grid[params[0]], sw.flexible_hz(), color=STYLES.get(method, ("k",))[0],
                    lw=1.0)
            top = study.settings.band_hz[1]
            ax.set_ylim(0, 1.5 * top)
            ax.axhspan(study.settings.band_hz[0], top, color="0.94", zorder=0)
            ax.set_xlabel(f"{params[0]} [deg]")
            ax.set_ylabel("frequency [Hz]")
        else:
            fig, ax = plt.subplots(figsize=(6.5, 5.0))
            g = sw.gains[:, 0, 0].reshape(sw.shape)
            im = ax.pcolormesh(grid[params[1]], grid[params[0]], g, shading="auto")
            fig.colorbar(im, ax=ax, label=f"gain {study.system.outputs[0].name} / "
                                          f"{study.system.inputs[0].name}")
            ax.set_xlabel(f"{params[1]} [deg]")
            ax.set_ylabel(f"{params[0]} [deg]")
        for fo in study.designs:
            if len(params) == 1:
                ax.axvline(fo.config[params[0]], color="0.6", lw=0.6, ls=":")
            else:
                ax.plot(fo.config[params[1]], fo.config[params[0]], "w+", ms=8)
        ax.set_title(f"{NAMES.get(method, method)}: reduced model over the configurations")
        if len(params) > 1:  # (the colour bar's label: measured)
            fig.tight_layout()
        written.append(save(fig, out / f"configurations_{method}.png"))
    return written
