"""The package's one PNG encoder: rendered pixels (or an Agg figure) to PNG bytes.

Every PNG the package writes goes through :func:`encode`: the reproductions' figures
(:func:`frictionlab.experiments.figures.write_png`), the output sets' figures
(:func:`frictionlab._output.png_bytes`) and the explorers' frames
(:mod:`frictionlab.widgets`). It stores each row with the PNG "Up" filter (the difference
to the row above: plots are mostly runs of identical rows) and compresses with
:func:`zlib.compress` at :data:`COMPRESS_LEVEL`, which releases the GIL, so that figures on
several threads encode at once. ``frictionlab bench`` (section ``png``,
docs/benchmarks.md) measures it against Pillow and matplotlib's own writer on the same
pixels; it is the fastest of the three.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

__all__ = ["COMPRESS_LEVEL", "encode", "figure_png"]

#: zlib level of every PNG (1: fastest; lossless at every level; the files ~10 % larger
#: than at the default 6).
COMPRESS_LEVEL = 1

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_RGB, _RGBA = 2, 6                          # PNG colour types


def _chunk(tag: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))


def encode(pixels, dpi: float | None = None, caller: str = "encode") -> bytes:
    """An 8-bit RGB or RGBA image (rows × columns × 3 or 4) as PNG bytes.

    Parameters
    ----------
    pixels : array_like of uint8
        Rows from the top. An RGBA image whose alpha is 255 everywhere (an opaque figure)
        is stored as RGB: the same pixels, a quarter fewer bytes to compress.
    dpi : float, optional
        Resolution recorded in the file (``pHYs``); None records none.
    caller : str
        Names the caller in the error message.

    Returns
    -------
    bytes
        A PNG that decodes to ``pixels`` (lossless).

    Raises
    ------
    ValueError
        ``pixels`` is not a non-empty uint8 array of 3 or 4 channels.
    """
    pixels = np.asarray(pixels)
    if (pixels.dtype != np.uint8 or pixels.ndim != 3 or pixels.shape[2] not in (3, 4)
            or 0 in pixels.shape[:2]):
        raise ValueError(f"{caller}: need a non-empty uint8 array of shape (rows, columns, 3) "
                         f"or (rows, columns, 4), got {pixels.dtype} {pixels.shape}")
    if pixels.shape[2] == 4 and (pixels[:, :, 3] == 255).all():
        pixels = pixels[:, :, :3]
    height, width, channels = pixels.shape
    rows = pixels.reshape(height, width * channels)
    filtered = np.empty((height, width * channels + 1), np.uint8)
    filtered[:, 0] = 2                                      # filter type Up
    filtered[0, 1:] = rows[0]                               # above the first row: zeros
    np.subtract(rows[1:], rows[:-1], out=filtered[1:, 1:])  # modulo 256
    colour = _RGB if channels == 3 else _RGBA
    header = _chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, colour, 0, 0, 0))
    if dpi is not None:
        per_metre = int(dpi / 0.0254 + 0.5)
        header += _chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1))
    return (_SIGNATURE + header + _chunk(b"IDAT", zlib.compress(filtered, COMPRESS_LEVEL))
            + _chunk(b"IEND", b""))


def figure_png(fig, dpi: float) -> bytes:
    """A matplotlib figure drawn by Agg at ``dpi`` and :func:`encode`-d, ``dpi`` recorded.

    The same pixels as ``fig.savefig(..., format="png", dpi=dpi)``. A figure on another
    canvas (a GUI backend) is drawn on a temporary Agg canvas and given its own back; the
    figure's dpi is restored afterwards.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas, old_dpi = fig.canvas, fig.dpi
    agg = canvas if isinstance(canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    try:
        fig.dpi = dpi
        agg.draw()
        return encode(np.asarray(agg.buffer_rgba()), dpi, caller="figure_png")
    finally:
        fig.dpi = old_dpi
        if agg is not canvas:
            fig.set_canvas(canvas)
