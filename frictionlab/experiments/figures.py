"""Saving the reproductions' figures: one format option for all of them, drawn on threads."""

from __future__ import annotations

__all__ = ["FORMATS", "PNG_DPI", "DRAW_THREADS", "check_format", "save_figure", "write",
           "FigureWriter"]

#: Figure formats ``reproduce`` writes.
FORMATS = ("png", "svg", "pdf")
#: Resolution of PNG figures, dots per inch (print resolution).
PNG_DPI = 300
#: zlib level of the PNG files (1: fastest; lossless at every level).
PNG_COMPRESS_LEVEL = 1


def check_format(fmt: str) -> str:
    """``fmt`` if it is one of :data:`FORMATS`, else ValueError."""
    if fmt not in FORMATS:
        raise ValueError(f"figure format {fmt!r}: choose one of {', '.join(FORMATS)}")
    return fmt


def save_figure(fig, path) -> None:
    """Write ``fig`` to ``path`` (format from the suffix; PNG at :data:`PNG_DPI`) and close it.

    A PNG of an Agg figure is written as RGB at zlib level :data:`PNG_COMPRESS_LEVEL`: the
    same pixels as ``savefig`` (the figures are opaque), a quarter less to compress, and a
    faster level than the default 6 (the reproductions' PNGs ~10 % larger). A figure of
    :func:`frictionlab.plotting.report_figure` has no pyplot manager: nothing to close, and
    pyplot is not touched (safe in a worker thread).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    try:
        if str(path).lower().endswith(".png") and isinstance(fig.canvas, FigureCanvasAgg):
            _save_png(fig, path)
        else:
            fig.savefig(path, dpi=PNG_DPI)
    finally:
        if fig.canvas.manager is not None:
            import matplotlib.pyplot as plt

            plt.close(fig)


def _save_png(fig, path) -> None:
    from PIL import Image

    fig.set_dpi(PNG_DPI)
    canvas = fig.canvas
    canvas.draw()
    Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba(), "raw", "RGBA", 0,
                     1).convert("RGB").save(path, format="png", dpi=(PNG_DPI, PNG_DPI),
                                            compress_level=PNG_COMPRESS_LEVEL)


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


class FigureWriter:
    """Draws and writes figures on a thread pool while the caller goes on.

    ``save(figure, path)`` takes a Figure, or a function that builds one (then the
    building happens on the pool too), and returns at once. Leaving the ``with`` block
    waits for every file and raises the first error; leaving it on an exception (Ctrl-C)
    cancels the figures not started and waits for the ones being drawn. The figures must be
    :func:`frictionlab.plotting.report_figure`'s: no pyplot state is shared between
    threads. ``threads`` (default :data:`DRAW_THREADS`) = 1 draws in the calling thread.
    """

    def __init__(self, threads: int | None = None):
        from concurrent.futures import ThreadPoolExecutor

        threads = DRAW_THREADS if threads is None else threads
        self._pool = ThreadPoolExecutor(max_workers=threads) if threads > 1 else None
        self._pending = []

    def save(self, figure, path) -> None:
        if self._pool is None:
            write(figure, path)
        else:
            self._pending.append(self._pool.submit(write, figure, path))

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *_):
        try:
            if exc_type is None:
                for future in self._pending:
                    future.result()
        finally:
            if self._pool is not None:
                self._pool.shutdown(cancel_futures=True)
        return False
