"""Saving the reproductions' figures: one format option for all of them, drawn on threads."""

from __future__ import annotations

import gc
import pathlib

import numpy as np

from .. import _png

__all__ = ["FORMATS", "PNG_DPI", "DRAW_THREADS", "check_format", "save_figure", "write_png",
           "write", "FigureWriter"]

#: Figure formats ``reproduce`` writes.
FORMATS = ("png", "svg", "pdf")
#: Resolution of PNG figures, dots per inch (print resolution).
PNG_DPI = 300


def check_format(fmt: str) -> str:
    """``fmt`` if it is one of :data:`FORMATS`, else ValueError."""
    if fmt not in FORMATS:
        raise ValueError(f"figure format {fmt!r}: choose one of {', '.join(FORMATS)}")
    return fmt


def save_figure(fig, path) -> None:
    """Write ``fig`` to ``path`` (format from the suffix; PNG at :data:`PNG_DPI`) and close it.

    Its log and symlog axes are labelled in plain Unicode first
    (:func:`frictionlab.plotting.unicode_log_labels`: "10⁻³" drawn as text, not parsed as
    mathtext, the same ticks labelled). A PNG is drawn by Agg and written by the package's
    one encoder (:func:`frictionlab._png.figure_png`): the same pixels as ``savefig``, RGB
    for an opaque figure, faster than Pillow and with the GIL released while it compresses.
    A figure of :func:`frictionlab.plotting.report_figure` has no pyplot manager: nothing to
    close, and pyplot is not touched (safe in a worker thread).
    """
    from ..plotting import unicode_log_labels

    try:
        unicode_log_labels(*fig.axes)
        if str(path).lower().endswith(".png"):
            pathlib.Path(path).write_bytes(_png.figure_png(fig, PNG_DPI))
        else:
            fig.savefig(path, dpi=PNG_DPI)
    finally:
        if fig.canvas.manager is not None:
            import matplotlib.pyplot as plt

            plt.close(fig)


def write_png(rgb: np.ndarray, path, dpi: float) -> None:
    """Write an 8-bit RGB image (rows × columns × 3) to ``path`` as PNG, ``dpi`` recorded.

    Encoded by the package's one PNG encoder, :func:`frictionlab._png.encode` (the "Up"
    filter and zlib at its fastest level, the GIL released while it compresses, so that
    figures on several threads encode at once). Lossless: the file decodes to ``rgb``.
    """
    pathlib.Path(path).write_bytes(_png.encode(rgb, dpi, caller="write_png"))


#: Threads that draw and encode the reproductions' figures (measured on 2 cores,
#: docs/benchmarks.md, section ``reproductions``).
DRAW_THREADS = 2


def write(figure, path, writer=None) -> None:
    """Save ``figure`` (a Figure, or a function that builds one) to ``path``: through
    ``writer`` (a :class:`FigureWriter`) when given, else now (:func:`save_figure`)."""
    if writer is not None:
        writer.save(figure, path)
    else:
        save_figure(figure() if callable(figure) else figure, path)


def _import_drawing() -> None:
    """Import matplotlib's figure and Agg modules (≈ 0.15 s in a fresh interpreter)."""
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401


class FigureWriter:
    """Draws and writes figures on a thread pool while the caller goes on.

    ``save(figure, path)`` takes a Figure, or a function that builds one (then the
    building happens on the pool too), and returns at once. Leaving the ``with`` block
    waits for every file and raises the first error; leaving it on an exception (Ctrl-C)
    cancels the figures not started and waits for the ones being drawn. The figures must be
    :func:`frictionlab.plotting.report_figure`'s: no pyplot state is shared between
    threads. ``threads`` (default :data:`DRAW_THREADS`) = 1 draws in the calling thread.
    The pool starts by importing what drawing needs (:func:`_import_drawing`), while the
    caller computes the first figure's data.

    While the ``with`` block is open, the objects that existed before it are left out of
    the cyclic garbage collector's passes (:func:`gc.freeze`, undone on leaving; not done
    when something else holds objects frozen): drawing makes many short-lived objects, and
    each full pass would otherwise walk the whole heap of matplotlib's, numpy's and the
    package's modules again (≈ 0.1–0.3 s a figure set, docs/benchmarks.md, section
    ``reproductions``). Garbage made inside the block is collected as usual.
    """

    def __init__(self, threads: int | None = None):
        from concurrent.futures import ThreadPoolExecutor

        threads = DRAW_THREADS if threads is None else threads
        self._pool = ThreadPoolExecutor(max_workers=threads) if threads > 1 else None
        self._pending = []
        self._froze = False
        if self._pool is not None:
            self._pool.submit(_import_drawing)     # an import error shows at the first save

    def save(self, figure, path) -> None:
        if self._pool is None:
            write(figure, path)
        else:
            self._pending.append(self._pool.submit(write, figure, path))

    def __enter__(self):
        self._froze = gc.get_freeze_count() == 0
        if self._froze:
            gc.freeze()
        return self

    def __exit__(self, exc_type, *_):
        try:
            if exc_type is None:
                for future in self._pending:
                    future.result()
        finally:
            if self._pool is not None:
                self._pool.shutdown(cancel_futures=True)
            if self._froze:
                gc.unfreeze()
        return False
