"""The motion as an animation: GIF (Pillow, always available with matplotlib) or MP4 (needs ffmpeg)."""

from __future__ import annotations

import logging
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from reissner.plotting.figures import (
    STYLE,
    _axis,
    _segments,
    _title,
    is_static,
    node_names,
    unit_of,
    with_unit,
)

__all__ = ["animate", "ffmpeg_available"]

log = logging.getLogger(__name__)


def ffmpeg_available() -> bool:
    """True if an ``ffmpeg`` executable is on the PATH (needed for MP4)."""
    return shutil.which("ffmpeg") is not None


def animate(
    ds,
    path: str | Path,
    *,
    fps: int = 20,
    max_frames: int = 300,
    dpi: int = 100,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Write the deformed shape over time to ``path`` (``.gif`` or ``.mp4``) and return it.

    At most ``max_frames`` evenly spaced stored steps are drawn, ``fps`` frames per second. The axes
    cover the whole motion, with equal scales, in a figure of the motion's aspect ratio; the reference
    shape is dashed; traces, named in the legend by the model (``path of beam.end (node 10)``), show the
    paths of the first and last nodes. ``progress(done, total)`` is called after each frame. Raises
    ``RuntimeError`` for MP4 without ffmpeg.
    """
    import matplotlib as mpl
    from matplotlib.animation import FFMpegWriter, FuncAnimation

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"animation format must be .gif or .mp4, got {path.name!r}")
    if suffix == ".mp4" and not ffmpeg_available():
        raise RuntimeError("MP4 needs ffmpeg, which is not on the PATH; use the gif format or install ffmpeg")
    t, xlabel = _axis(ds)
    nt = len(t)
    if nt == 0:
        raise ValueError("the results hold no stored steps to animate")
    frames = np.unique(np.linspace(0, nt - 1, min(nt, max_frames)).round().astype(int))
    conn = ds["connectivity"].values
    x, y = ds["x"].values, ds["y"].values
    ends = sorted({0, x.shape[1] - 1})
    ulen = unit_of(ds, "x")
    lo = np.array([np.nanmin(x), np.nanmin(y)])
    hi = np.array([np.nanmax(x), np.nanmax(y)])
    pad = 0.05 * max(float((hi - lo).max()), 1e-9)
    span = np.maximum(hi - lo + 2 * pad, 1e-9)
    width = 6.0
    # the axes box takes the motion's aspect ratio: the figure's height follows it (no empty bands)
    height = float(np.clip(0.82 * width * span[1] / span[0] + 1.3, 2.4, 7.0))
    with mpl.rc_context(STYLE):
        fig = Figure(figsize=(width, height), layout="constrained", dpi=dpi)
        FigureCanvasAgg(fig)
        ax = fig.subplots()
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(with_unit("$x$", ulen))
        ax.set_ylabel(with_unit("$y$", ulen))
        fig.suptitle(_title(ds))
        x0, y0 = _segments(ds["x0"].values, conn), _segments(ds["y0"].values, conn)
        ax.plot(x0[:, :1], y0[:, :1], color="0.6", ls="--", lw=0.8, label="reference shape")
        ax.plot(x0[:, 1:], y0[:, 1:], color="0.6", ls="--", lw=0.8)
        names = node_names(ds, ends)
        traces = [
            ax.plot([], [], color=f"C{k + 1}", lw=0.7, alpha=0.8, label=f"path of {name}")[0]
            for k, name in enumerate(names)
        ]
        (beam,) = ax.plot([], [], color="C0", lw=2.0, solid_capstyle="round", label="deformed shape")
        (dots,) = ax.plot([], [], ls="none", marker="o", ms=2.5, color="C0")
        fig.legend(loc="outside lower center", ncols=2, fontsize=7)
        unit = "" if is_static(ds) or not unit_of(ds, "time") else f" {unit_of(ds, 'time')}"
        name = r"$\lambda$" if is_static(ds) else "$t$"
        label = ax.text(0.02, 0.96, f"{name} = {t[-1]:.3f}{unit}", transform=ax.transAxes, va="top")
        # lay the figure out once, with the longest label, and keep it: constrained layout would run
        # again at every frame (the artists move inside fixed axes)
        fig.canvas.draw()
        fig.set_layout_engine("none")

        def draw(i):
            xs = _segments(x[i], conn).T.ravel()
            ys = _segments(y[i], conn).T.ravel()
            beam.set_data(xs, ys)
            dots.set_data(x[i], y[i])
            for trace, n in zip(traces, ends, strict=True):
                trace.set_data(x[: i + 1, n], y[: i + 1, n])
            label.set_text(f"{name} = {t[i]:.3f}{unit}")
            return [beam, dots, label, *traces]

        def report(done, total):
            if progress is not None:
                progress(done + 1, total)
            if (done + 1) % 50 == 0 or done + 1 == total:
                log.debug("%s: frame %d of %d", path.name, done + 1, total)

        path.parent.mkdir(parents=True, exist_ok=True)
        if suffix == ".gif":
            _gif(fig, draw, frames, path, fps=fps, dpi=dpi, report=report)
        else:
            anim = FuncAnimation(fig, draw, frames=frames, blit=False)
            anim.save(path, writer=FFMpegWriter(fps=fps), dpi=dpi, progress_callback=report)
    log.info("wrote %s (%d frames)", path, len(frames))
    return path


def _gif(fig, draw, frames, path: Path, *, fps: int, dpi: int, report) -> None:
    """Write the frames as a GIF: the still parts (axes, ticks, titles, legend) are rendered once and each
    frame draws only the moving artists over them (blitting), in one palette made from the last frame."""
    from PIL import Image

    moving = draw(int(frames[-1]))
    for artist in moving:
        artist.set_animated(True)
    canvas = fig.canvas
    canvas.draw()  # the background, without the animated artists
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for k, i in enumerate(frames):
        canvas.restore_region(background)
        for artist in draw(int(i)):
            artist.axes.draw_artist(artist)
        rgba = Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba())
        images.append(rgba.convert("RGB"))
        report(k, len(frames))
    palette = images[-1].quantize(colors=128, method=Image.Quantize.MEDIANCUT)
    frames_p = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    frames_p[0].save(
        path, save_all=True, append_images=frames_p[1:], duration=round(1000 / fps), loop=0, optimize=False
    )
