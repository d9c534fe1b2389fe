"""A Bode figure drawn again and again, and a series of them shared with a helper process.

Kept out of :mod:`reduction.report` (whose imports, scipy.signal among them, take 1.5 s) so that
the helper, a fresh interpreter, starts with numpy and matplotlib only.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import subprocess
import sys
import tempfile
import threading
from contextlib import closing
from pathlib import Path
from typing import NamedTuple

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def preload() -> threading.Thread:
    """Import matplotlib (Agg) on a thread of its own, started now: a job that draws its
    figures at its end imports it while it builds its model, on the core the build leaves
    (0.7 s of the main process' part of the figures' writing at the Galileo model's end).

    ``matplotlib.style`` is imported here, on the calling thread, first (0.2 s): it reads its
    style files inside ``warnings.catch_warnings(record=True)``, which holds for every thread,
    and re-logs what it caught as ``In <style file>: ...``, so a warning of the model's build
    issued meanwhile came out under a matplotlib file's name (3 runs in 8)."""
    import matplotlib.style  # noqa: F401

    thread = threading.Thread(target=_plt, name="epa-matplotlib", daemon=True)
    thread.start()
    return thread


DPI = 110  # every figure of a report


def png_options() -> dict:
    """PIL's PNG options of every figure: zlib level 1, not its default 6 (a Bode figure's
    encoding 27 ms to 17 ms, a third of its drawing, for files 8% larger)."""
    return {"compress_level": 1}


def save(fig, path: Path) -> str:
    """Save and close ``fig`` as ``path`` (inside the run's temporary folder)."""
    fig.savefig(path, dpi=DPI, pil_kwargs=png_options())
    _plt().close(fig)
    return str(path)


class BodeJob(NamedTuple):
    """One figure of a :class:`BodeSeries`: :meth:`BodeCanvas.draw`'s arguments.

    ``frame``: the axes' limits ``((f_lo, f_hi), (dB_lo, dB_hi), (deg_lo, deg_hi))`` the figure
    shares with others (:func:`bode_frame`), or ``None``: its own, from its curves.
    """

    freqs: np.ndarray
    band: tuple
    Hf: np.ndarray
    curves: list
    title: str
    path: Path
    frame: tuple | None = None


MARGIN = 0.05  # matplotlib's default axes margins (axes.xmargin, axes.ymargin)


def bode_traces(H) -> tuple[np.ndarray, np.ndarray]:
    """``(magnitude [dB], phase [deg])`` of a frequency response, as the figures draw it (the
    phase unwrapped from the first frequency on)."""
    H = np.asarray(H)
    with np.errstate(divide="ignore"):
        return 20 * np.log10(np.abs(H)), np.degrees(np.unwrap(np.angle(H)))


def bode_frame(freqs, band, responses) -> tuple | None:
    """The limits that fit every one of ``responses`` (frequency responses over ``freqs``) and
    the shaded ``band``, with matplotlib's margins: figures of one pair at several
    configurations share them (the same scale from one to the next, and one background to draw
    them on, :meth:`BodeCanvas.draw`); ``None`` when no response has a finite value."""
    mag, ph = zip(*(bode_traces(H) for H in responses), strict=True)
    mag, ph = np.concatenate(mag), np.concatenate(ph)
    mag, ph = mag[np.isfinite(mag)], ph[np.isfinite(ph)]
    f = np.asarray(freqs, dtype=float)
    lo, hi = f[0], max(f[-1], _span(f, band)[1])
    if not (len(mag) and len(ph) and 0 < lo < hi and np.isfinite(hi)):
        return None
    return (tuple(10.0 ** np.asarray(_padded(np.log10(lo), np.log10(hi)))),
            _padded(mag.min(), mag.max()), _padded(ph.min(), ph.max()))


def _padded(lo: float, hi: float) -> tuple[float, float]:
    """``[lo, hi]`` widened by :data:`MARGIN` of its span each side, as matplotlib's autoscale
    does; a span of round-off (one flat response) by 1 each side."""
    lo, hi = float(lo), float(hi)
    if hi - lo <= 1e-12 * max(1.0, abs(lo), abs(hi)):
        return lo - 1.0, hi + 1.0
    d = MARGIN * (hi - lo)
    return lo - d, hi + d


class BodeCanvas:
    """One two-axes Bode figure drawn again for every plot of a series: building the axes,
    ticks and grid is half of a figure's cost, and a report draws dozens of them (one per
    configuration and pair). :meth:`draw` replaces the curves, title and legend and saves.

    Figures that share a frame (:func:`bode_frame`) are drawn on one background: the axes,
    ticks, labels, grid and band are drawn once and copied, and each figure restores the copy
    and draws its curves, then the spines (above the curves, as in a whole draw), title and
    legend: the same bytes as :meth:`draw` without the frame would save on those limits, at
    0.07 s a figure instead of 0.16 s.
    """

    def __init__(self):
        plt = _plt()
        # fixed margins: tight_layout measured every tick label and cost half of each figure;
        # drawn at the saved resolution, so that a background's pixels are the saved ones
        self.fig, self.axes = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True, dpi=DPI,
                                           gridspec_kw={"left": 0.11, "right": 0.97,
                                                        "top": 0.94, "bottom": 0.09,
                                                        "hspace": 0.08})
        a1, a2 = self.axes
        from matplotlib.collections import LineCollection
        from matplotlib.ticker import NullLocator

        self._minor = []
        for ax in (a1, a2):
            ax.set_xscale("log")
            ax.grid(True, which="major", lw=0.3)
            # the minor grid as one collection, not a tick each: matplotlib lays out every
            # tick of every axis again at each draw, and the log axis' minor ticks were a
            # quarter of a figure's cost (0.15 to 0.11 s); the lines look the same, without
            # the short minor tick marks on the spine
            ax.xaxis.set_minor_locator(NullLocator())
            grid = ax.xaxis.get_gridlines()[0]
            self._minor.append(ax.add_collection(LineCollection(
                [], transform=ax.get_xaxis_transform(), colors=[grid.get_color()],
                linewidths=0.3, zorder=grid.get_zorder()), autolim=False))
        a1.set_ylabel("magnitude [dB]")
        a2.set_ylabel("phase [deg]")
        a2.set_xlabel("frequency [Hz]")
        self._drawn = []
        self._spans = []  # the background's band (a frame's)
        self._background = self._frame = None

    def draw(self, freqs, band, Hf, curves, title: str, path: Path, frame=None) -> str:
        """The full-order ``Hf`` in black, ``curves = [(label, H, colour, style)]``, the band of
        interest shaded, saved as ``path``; on ``frame``'s limits (:func:`bode_frame`), else on
        its own."""
        for artist in self._drawn:
            artist.remove()
        self._drawn = []
        if frame is None:
            self._own_frame()
            return self._draw_whole(freqs, band, Hf, curves, title, path)
        self._restore(freqs, band, tuple(map(tuple, frame)))
        a1, a2 = self.axes
        self._plot(freqs, Hf, curves)
        for ax in (a1, a2):
            for artist in [*self._drawn_on(ax), *ax.spines.values()]:
                ax.draw_artist(artist)
        a1.set_title(title, y=1.0)
        a1.draw_artist(a1.title)
        self._drawn.append(a1.legend(fontsize=8, loc="best"))
        a1.draw_artist(self._drawn[-1])
        import matplotlib.image

        # what savefig writes (its PNG path: imsave of the canvas' buffer), without its draw
        matplotlib.image.imsave(path, np.asarray(self.fig.canvas.buffer_rgba()), format="png",
                                origin="upper", dpi=DPI, pil_kwargs=png_options())
        return str(path)

    def _plot(self, freqs, Hf, curves) -> None:
        a1, a2 = self.axes
        for lab, H, c, ls, lw in [("full order", Hf, "k", "-", 1.6)] + \
                [(lab, H, c, ls, 1.2) for lab, H, c, ls in curves]:
            mag, phase = bode_traces(H)
            self._drawn += a1.plot(freqs, mag, color=c, ls=ls, lw=lw, label=lab)
            self._drawn += a2.plot(freqs, phase, color=c, ls=ls, lw=lw)

    def _drawn_on(self, ax) -> list:
        return [a for a in self._drawn if a.axes is ax]

    def _draw_whole(self, freqs, band, Hf, curves, title: str, path: Path) -> str:
        a1, a2 = self.axes
        self._plot(freqs, Hf, curves)
        for ax in (a1, a2):
            self._drawn.append(ax.axvspan(*_span(freqs, band), color="0.92", zorder=0))
            ax.relim()
            ax.autoscale_view()
        self._minor_grid()
        a1.set_title(title, y=1.0)  # where it goes anyway: saves measuring the axis (15%)
        self._drawn.append(a1.legend(fontsize=8, loc="best"))
        self.fig.savefig(path, dpi=DPI, pil_kwargs=png_options())
        return str(path)

    def _minor_grid(self) -> None:
        lo, hi = self.axes[1].get_xlim()
        for lines in self._minor:
            lines.set_segments([[(x, 0.0), (x, 1.0)] for x in _log_minor(lo, hi)])

    def _own_frame(self) -> None:
        """Back to limits of each figure's own curves (after a shared frame)."""
        if self._frame is None:
            return
        for artist in self._spans:
            artist.remove()
        self._spans, self._background, self._frame = [], None, None
        for ax in self.axes:
            ax.set_autoscale_on(True)

    def _restore(self, freqs, band, frame: tuple) -> None:
        """The background of ``frame`` and ``band`` in the canvas (drawn when it is new)."""
        key = (frame, *_span(freqs, band))
        if self._frame != key:
            self._own_frame()
            a1, a2 = self.axes
            self._spans = [ax.axvspan(key[1], key[2], color="0.92", zorder=0)
                           for ax in (a1, a2)]
            a2.set_xlim(*frame[0])
            a1.set_ylim(*frame[1])
            a2.set_ylim(*frame[2])
            self._minor_grid()
            a1.set_title("", y=1.0)
            # the spines (above the curves) are each figure's, as in a whole draw
            spines = [sp for ax in self.axes for sp in ax.spines.values()]
            for sp in spines:
                sp.set_visible(False)
            self.fig.canvas.draw()
            self._background = self.fig.canvas.copy_from_bbox(self.fig.bbox)
            for sp in spines:
                sp.set_visible(True)
            self._frame = key
        self.fig.canvas.restore_region(self._background)

    def close(self) -> None:
        _plt().close(self.fig)


def _span(freqs, band) -> tuple[float, float]:
    """The shaded band of a figure: ``band`` from the first frequency on."""
    return float(max(band[0], freqs[0])), float(band[1])


def _log_minor(lo: float, hi: float) -> list[float]:
    """The minor ticks of a log axis from ``lo`` to ``hi`` (2..9 times each power of ten)."""
    if not (0 < lo < hi and np.isfinite(hi)):
        return []
    e = np.arange(np.floor(np.log10(lo)), np.ceil(np.log10(hi)) + 1)
    x = (np.arange(2.0, 10.0)[:, None] * 10.0 ** e[None, :]).ravel()
    return sorted(float(v) for v in x[(x >= lo) & (x <= hi)])


# from this many figures a helper process shares them: a figure is about 0.2 s of one core, the
# helper's start (an interpreter importing numpy, then matplotlib) about 0.3-0.5 s
HELPER_FROM = 6


class BodeSeries:
    """A series of Bode figures drawn by this process and a helper process, from the two ends.

    ``jobs``: :meth:`BodeCanvas.draw`'s arguments, one tuple a figure. On two or more cores, a
    series of :data:`HELPER_FROM` or more starts a helper at once (``python -m reduction.canvas
    DIR``: a fresh interpreter, not a fork of this multithreaded one, and no re-import of the
    user's ``__main__`` as multiprocessing's spawn would do), which draws from the last figure
    back while this process does other work (the configuration maps); :meth:`finish` draws from
    the first on until the two meet, each figure claimed by creating its file in ``DIR``
    (``O_EXCL``: one of the two wins), so the share follows the speed of each. The helper only
    saves time: any figure it did not report drawn is drawn here, so a real error (a full disk)
    is raised here. The figures are the same bytes whoever draws them. ``helper``: a
    :class:`Helper` started ahead, used instead of a new one (when it is still there).
    """

    def __init__(self, jobs, helper: Helper | None = None):
        self.jobs = list(jobs)
        self._dir = self._helper = None
        if len(self.jobs) < HELPER_FROM or _cores() < 2:
            return
        # a helper started ahead (its interpreter and matplotlib loaded meanwhile), else one now
        self._dir, self._helper = helper.take() if helper is not None else (None, None)
        if self._helper is not None:
            _write_jobs(self.jobs, Path(self._dir.name))
            with contextlib.suppress(OSError):  # (one that died: its figures are drawn here)
                self._helper.stdin.close()  # its signal to start
            self._helper.stdin = None
            return
        self._dir = tempfile.TemporaryDirectory(prefix="epa-plots-")
        _write_jobs(self.jobs, Path(self._dir.name))
        try:
            self._helper = _start_helper(Path(self._dir.name))
        except (OSError, ValueError, TypeError):  # no interpreter to start (embedded)
            self._helper = None

    def __enter__(self) -> BodeSeries:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def finish(self) -> list[str]:
        """Every figure's path, in order, once all are drawn."""
        with closing(BodeCanvas()) as canvas:
            # with a helper, from the first figure on until one the helper has (and all after)
            mine = {} if self._helper is None else _draw_claimed(
                canvas, self.jobs, range(len(self.jobs)), Path(self._dir.name))
            theirs = self._collect()
            for i, job in enumerate(self.jobs):
                if i not in mine and i not in theirs:
                    mine[i] = canvas.draw(*job)
        self.close()
        return [mine.get(i) or theirs[i] for i in range(len(self.jobs))]

    def _collect(self) -> dict:
        """``{index: path}`` of the figures the helper drew (none if it failed)."""
        if self._helper is None:
            return {}
        try:
            stdout, _ = self._helper.communicate(timeout=60.0 + 5.0 * len(self.jobs))
            drawn = pickle.loads(stdout) if self._helper.returncode == 0 else {}
        except (subprocess.TimeoutExpired, pickle.UnpicklingError, EOFError):
            drawn = {}
        return drawn if isinstance(drawn, dict) else {}

    def close(self) -> None:
        _stop(self._helper, self._dir)
        self._helper = self._dir = None


class Helper:
    """A :class:`BodeSeries` helper process started ahead of its series (``BodeSeries(jobs,
    helper=...)``): its interpreter, numpy and matplotlib load (about 0.8 s of a core) while
    this process does other work (a job's model build, on one core), and it waits for the
    series. Unused, it is stopped on :meth:`close`; on one core there is none."""

    def __init__(self):
        self._dir = self._process = None
        if _cores() < 2:
            return
        self._dir = tempfile.TemporaryDirectory(prefix="epa-plots-")
        try:
            self._process = _start_helper(Path(self._dir.name), wait=True)
        except (OSError, ValueError, TypeError):  # no interpreter to start (embedded)
            self._process = None

    def take(self) -> tuple:
        """``(folder, process)`` for a series, or ``(None, None)`` when the helper is gone;
        the series owns them after."""
        if self._process is None or self._process.poll() is not None:
            self.close()
            return None, None
        out, self._dir, self._process = (self._dir, self._process), None, None
        return out

    def close(self) -> None:
        _stop(self._process, self._dir)
        self._process = self._dir = None

    def __enter__(self) -> Helper:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _stop(process, folder) -> None:
    """Kill a helper ``process`` still running and remove its ``folder`` (either may be
    ``None``)."""
    if process is not None and process.poll() is None:
        process.kill()
        process.communicate()
    if folder is not None:
        folder.cleanup()


def draw_bodes(jobs) -> list[str]:
    """Draw every one of ``jobs`` (:class:`BodeSeries`) and return the paths, in order."""
    with BodeSeries(jobs) as series:
        return series.finish()


def _cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _claim(folder: Path, i: int) -> bool:
    """Figure ``i`` is this process's to draw (no other has claimed it)."""
    try:
        os.close(os.open(folder / f"{i}.claim", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return False
    return True


def _write_jobs(jobs: list[tuple], folder: Path) -> None:
    (folder / "jobs.pickle").write_bytes(pickle.dumps(jobs, protocol=pickle.HIGHEST_PROTOCOL))


def _start_helper(folder: Path, wait: bool = False) -> subprocess.Popen:
    """The helper process drawing the jobs pickled into ``folder`` (``wait``: once its stdin
    is closed, :class:`Helper`); it finds this package where this process did."""
    root = str(Path(__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [root, *filter(None, [os.environ.get("PYTHONPATH")])])}
    return subprocess.Popen([sys.executable, "-m", "reduction.canvas", str(folder),
                             str(os.getpid())], env=env,
                            stdin=subprocess.PIPE if wait else subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)


def _draw_claimed(canvas: BodeCanvas, jobs: list[tuple], order, folder: Path,
                  parent: int | None = None) -> dict:
    """``{index: path}``: the figures drawn in ``order`` up to the first one claimed already
    (or, ``parent`` given, up to the death of that process: a helper whose run was killed
    went on drawing into the run's staged folder, which it so recreated after the next run
    had removed it as abandoned)."""
    drawn = {}
    for i in order:
        if parent is not None and os.getppid() != parent:
            break
        if not _claim(folder, i):
            break
        drawn[i] = canvas.draw(*jobs[i])
    return drawn


def _help(folder: Path, canvas: BodeCanvas, parent: int | None = None) -> dict:
    """The helper's part: from the last figure back, each one it can claim while its
    ``parent`` lives; ``{index: path}`` (none when no series came: a :class:`Helper` stopped
    unused, or its run killed: its closed stdin looks like the signal to start)."""
    path = folder / "jobs.pickle"
    if not path.exists() or (parent is not None and os.getppid() != parent):
        return {}
    jobs = pickle.loads(path.read_bytes())
    return _draw_claimed(canvas, jobs, range(len(jobs) - 1, -1, -1), folder, parent)


if __name__ == "__main__":  # the helper of BodeSeries
    _parent = int(sys.argv[2])  # (this run's process: drawing stops with it)
    with closing(BodeCanvas()) as _canvas:  # (matplotlib loaded before its series comes)
        sys.stdin.read()  # a helper started ahead (Helper) waits here for its series
        _drawn = _help(Path(sys.argv[1]), _canvas, _parent)
    sys.stdout.buffer.write(pickle.dumps(_drawn))
