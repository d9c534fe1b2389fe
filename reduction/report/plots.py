"""Figures of a study: Bode plots (full order against every method) and frequency/gain maps over
configurations (:meth:`reduction.model.ReducedModel.over`). Matplotlib's Agg backend, PNGs."""

from __future__ import annotations

from contextlib import closing
from pathlib import Path

import numpy as np

STYLES = {"pa": ("tab:red", "--"), "epa-system": ("tab:green", "-."),
          "epa-component": ("tab:blue", ":"), "cb": ("tab:purple", (0, (3, 1, 1, 1)))}
NAMES = {"pa": "P&A", "epa-system": "EP&A (system)", "epa-component": "EP&A (component)",
         "cb": "Craig-Bampton"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


DPI = 110  # every figure of a report


def save(fig, path: Path) -> str:
    """Save and close ``fig`` as ``path`` (inside the run's temporary folder)."""
    fig.savefig(path, dpi=DPI)
    _plt().close(fig)
    return str(path)


class BodeCanvas:
    """One two-axes Bode figure drawn again for every plot of a series: building the axes,
    ticks and grid is half of a figure's cost, and a report draws dozens of them (one per
    configuration and pair). :meth:`draw` replaces the curves, title and legend and saves."""

    def __init__(self):
        plt = _plt()
        # fixed margins: tight_layout measured every tick label and cost half of each figure
        self.fig, self.axes = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True,
                                           gridspec_kw={"left": 0.11, "right": 0.97,
                                                        "top": 0.94, "bottom": 0.09,
                                                        "hspace": 0.08})
        a1, a2 = self.axes
        for ax in (a1, a2):
            ax.set_xscale("log")
            ax.grid(True, which="both", lw=0.3)
        a1.set_ylabel("magnitude [dB]")
        a2.set_ylabel("phase [deg]")
        a2.set_xlabel("frequency [Hz]")
        self._drawn = []

    def draw(self, freqs, band, Hf, curves, title: str, path: Path) -> str:
        """The full-order ``Hf`` in black, ``curves = [(label, H, colour, style)]``, the band of
        interest shaded, saved as ``path``."""
        for artist in self._drawn:
            artist.remove()
        self._drawn = []
        a1, a2 = self.axes
        for lab, H, c, ls, lw in [("full order", Hf, "k", "-", 1.6)] + \
                [(lab, H, c, ls, 1.2) for lab, H, c, ls in curves]:
            self._drawn += a1.plot(freqs, 20 * np.log10(np.abs(H)), color=c, ls=ls, lw=lw,
                                   label=lab)
            self._drawn += a2.plot(freqs, np.degrees(np.unwrap(np.angle(H))), color=c, ls=ls,
                                   lw=lw)
        for ax in (a1, a2):
            self._drawn.append(ax.axvspan(max(band[0], freqs[0]), band[1], color="0.92",
                                          zorder=0))
            ax.relim()
            ax.autoscale_view()
        a1.set_title(title)
        self._drawn.append(a1.legend(fontsize=8, loc="best"))
        self.fig.savefig(path, dpi=DPI)
        return str(path)

    def close(self) -> None:
        _plt().close(self.fig)


def config_label(config: dict) -> str:
    """``clock=60`` (``a=1_b=2`` for several; ``base`` for none): file-name safe."""
    return "_".join(f"{k}={float(v):g}" for k, v in sorted(config.items())) or "base"


def bode_plots(study, out: Path, safe=lambda s: s) -> list[str]:
    """One PNG per configuration and pair: full order against every method, band shaded."""
    system, freqs, band = study.system, study.frf_hz, study.settings.band_hz
    several = len(system.outputs) * len(system.inputs) > 1
    written = []
    with closing(BodeCanvas()) as canvas:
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
                    written.append(canvas.draw(
                        freqs, band, fo.frf[:, i, j], curves,
                        f"{system.name}: {o.name} / {u.name} at {at}"
                        + ("" if fo.design else " (not a design angle)"), out / f"{name}.png"))
    return written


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
            fig, ax = plt.subplots(figsize=(7.0, 4.5))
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
        fig.tight_layout()
        written.append(save(fig, out / f"configurations_{method}.png"))
    return written
