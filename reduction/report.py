"""Files from a study: ``summary.json``, exported models, Bode plots and ``report.md``.

Every file is written to a temporary name and renamed into place, and ``summary.json`` last, so a
crash leaves the previous results or none, never a half-written summary.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from .export import export_method
from .study import Study, json_key


def _atomic_write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def _clean(obj):
    """JSON-ready copy: private keys (``_cmp``, ``_frf``) dropped, NaN -> None."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items() if not str(k).startswith("_")}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    return obj


def label(config: dict) -> str:
    return json_key(config).replace(",", "_") or "base"


def write_outputs(system, study: Study, out, damping: float = 0.0025, plots: bool = True,
                  title: str | None = None) -> dict:
    """Write exported models, plots, ``report.md`` and ``summary.json`` under ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = {"reduced": {}, "plots": []}
    for method, reduced in study.reduced.items():
        systems = {label(e["at"]): e["methods"][method]["_cmp"]["reduced"]
                   for e in study.summary["results"]}
        files["reduced"][method] = export_method(out / "reduced" / method, reduced, systems, damping)
    if plots:
        files["plots"] = bode_plots(system, study, out)
    study.summary["files"] = {k: v for k, v in files.items()}
    _atomic_write(out / "report.md", markdown(system, study, title))
    _atomic_write(out / "summary.json", json.dumps(_clean(study.summary), indent=1))
    return files


STYLES = {"pa": ("tab:red", "--"), "epa-system": ("tab:green", "-."),
          "epa-component": ("tab:blue", ":")}
NAMES = {"pa": "P&A", "epa-system": "EP&A (system)", "epa-component": "EP&A (component)"}


def bode_figure(freqs, band, Hf, curves, title: str, path: Path) -> str:
    """One Bode PNG: the full-order ``Hf`` in black, ``curves = [(label, H, colour, style)]``,
    the band of interest shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True)
    for lab, H, c, ls, lw in [("full order", Hf, "k", "-", 1.6)] + \
            [(lab, H, c, ls, 1.2) for lab, H, c, ls in curves]:
        a1.semilogx(freqs, 20 * np.log10(np.abs(H)), color=c, ls=ls, lw=lw, label=lab)
        a2.semilogx(freqs, np.degrees(np.unwrap(np.angle(H))), color=c, ls=ls, lw=lw)
    for ax in (a1, a2):
        ax.axvspan(max(band[0], freqs[0]), band[1], color="0.92", zorder=0)
        ax.grid(True, which="both", lw=0.3)
    a1.set_title(title)
    a1.set_ylabel("magnitude [dB]")
    a2.set_ylabel("phase [deg]")
    a2.set_xlabel("frequency [Hz]")
    a1.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def bode_plots(system, study: Study, out: Path) -> list[str]:
    """One PNG per configuration and pair: full order against every method, band shaded."""
    freqs = np.asarray(study.summary["frf_hz"])
    band = system.response.get("band_hz", [0.0, 10.0])
    several = len(system.outputs) * len(system.inputs) > 1
    written = []
    for e in study.summary["results"]:
        if "_frf" not in e:
            continue
        at = ", ".join(f"{k} = {v:g} deg" for k, v in e["at"].items())
        for i, o in enumerate(system.outputs):
            for j, u in enumerate(system.inputs):
                curves = [(f"{NAMES.get(m, m)} ({me['dofs']} DOFs)", me["_frf"][:, i, j],
                           *STYLES.get(m, ("gray", "-"))) for m, me in e["methods"].items()]
                name = f"bode_{label(e['at'])}" + (f"_{o.name}_{u.name}" if several else "")
                written.append(bode_figure(
                    freqs, band, e["_frf"][:, i, j], curves,
                    f"{system.name}: {o.name} / {u.name} at {at}"
                    + ("" if e["design"] else " (not a design angle)"), out / f"{name}.png"))
    return written


def _fmt(x, spec=".4g"):
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def markdown(system, study: Study, title: str | None = None) -> str:
    """The report's tables: gains, sizes, kept-mode errors, band errors, zeros, timings."""
    S = study.summary
    methods = S["settings"]["methods"]
    lines = [f"# {title or 'Reduction report: ' + system.name}", ""]
    lines += [f"Composite mode set from {len([r for r in S['results'] if r['design']])} design "
              f"configurations; projection: `{S['settings']['projection']}`; "
              f"{S['settings']['count']} flexible modes per configuration by MIC.", ""]
    lines += ["## Model sizes", "", "| model | DOFs | rigid | selected (kept) | extraneous |",
              "|---|---:|---:|---:|---:|"]
    first = S["results"][0]
    lines.append(f"| full order | {first['full']['dofs']} | {first['full']['rigid_body_modes']} | "
                 f"- | - |")
    for m in methods:
        me = first["methods"][m]
        comps = ", ".join(f"{n} {v['dofs']}" for n, v in S["reduced_components"][m].items())
        lines.append(f"| {m} ({comps}) | {me['dofs']} | {me['rigid_body_modes']} | "
                     f"{len(me['kept'])} | {len(me['extraneous_hz'])} |")
    lines += ["", "(at the first design configuration; the kept count is that configuration's "
              "MIC selection)", ""]
    for o in system.outputs:
        for u in system.inputs:
            lines += [f"## Pseudo-static gain {o.name} / {u.name}", "",
                      "| at | design | full | " + " | ".join(f"{m} | rel. err." for m in methods)
                      + " |", "|---|---|---:|" + "---:|---:|" * len(methods)]
            for r in S["results"]:
                at = ", ".join(f"{k}={v:g}" for k, v in r["at"].items())
                row = f"| {at} | {'yes' if r['design'] else 'no'} | " \
                      f"{_fmt(r['full']['pseudo_static_gain'][o.name][u.name], '.6e')} |"
                for m in methods:
                    me = r["methods"][m]
                    row += (f" {_fmt(me['pseudo_static_gain'][o.name][u.name], '.6e')} | "
                            f"{_fmt(me['pseudo_static_gain_rel_error'][o.name][u.name], '.2e')} |")
                lines.append(row)
            lines.append("")
    lines += ["## Kept modes, band error, zeros", "",
              "Kept: the configuration's MIC-selected modes, matched by mass-weighted MAC. Band "
              "error: relative RMS of the FRF difference over the band. Zero mismatch: largest "
              "relative distance from a full-order zero in the band to the nearest reduced zero.",
              "", "| at | design | method | DOFs | max kept rel. err. | min MAC | extraneous | "
              "band FRF err. | zero mismatch |", "|---|---|---|---:|---:|---:|---:|---:|---:|"]
    o, u = system.outputs[0].name, system.inputs[0].name
    for r in S["results"]:
        at = ", ".join(f"{k}={v:g}" for k, v in r["at"].items())
        for m in methods:
            me = r["methods"][m]
            fe_ = me.get("frf_band_rel_rms", {}).get(o, {}).get(u)
            zm = (me.get("zeros_max_rel_mismatch") or {}).get(o, {}).get(u)
            lines.append(f"| {at} | {'yes' if r['design'] else 'no'} | {m} | {me['dofs']} | "
                         f"{_fmt(me['kept_max_rel_error'], '.2e')} | "
                         f"{_fmt(me['kept_min_mac'], '.7f')} | {len(me['extraneous_hz'])} | "
                         f"{_fmt(fe_, '.2e')} | {_fmt(zm, '.2e')} |")
    lines += ["", "## Timings (s)", ""]
    for k, v in S["timings_s"].items():
        if k != "per_configuration":
            lines.append(f"- {k}: {v:.2f}")
    plots = S.get("files", {}).get("plots", [])
    if plots:
        lines += ["", "## Bode plots", ""]
        lines += [f"![{Path(p).stem}]({Path(p).name})" for p in plots]
    return "\n".join(lines) + "\n"
