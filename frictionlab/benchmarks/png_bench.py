"""The ``png`` section of ``frictionlab bench``: the package's PNG encoder against the others.

The same rendered pixels (a two-axes plot drawn by Agg, once at the reproductions' 300 dpi
and once at the explorers' 72 dpi) are encoded, in interleaved rounds, by

* ``package``: :func:`frictionlab._png.encode`, the one encoder every PNG goes through;
* ``pillow``: Pillow at ``compress_level=1`` from the RGBA buffer (the explorers' former path);
* ``matplotlib``: ``matplotlib.image.imsave`` (Pillow at its default level), the writer
  behind ``savefig(format="png")`` that the output sets used.

Reported: median ms per encode, the ratios of the other two to ``package`` (> 1: the
package's encoder is faster) and whether each file decodes (Pillow) to the same pixels.
"""

from __future__ import annotations

import io
import random
import statistics
import time

__all__ = ["run", "ENCODERS"]

ENCODERS = ("package", "pillow", "matplotlib")


def _pixels(dpi: float):
    """RGBA pixels of a plot like the reproductions' (two axes, long lines, text)."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.8), dpi=dpi)
    FigureCanvasAgg(fig)
    top, bottom = fig.subplots(2, 1)
    t = np.linspace(0.0, 20.0, 5000)
    top.plot(t, 0.1 * np.sin(2 * np.pi * 0.2 * t), label="θ_d")
    top.plot(t, 0.1 * np.sin(2 * np.pi * 0.2 * t - 0.05), label="θ")
    top.legend(loc="upper right")
    bottom.plot(t, 1e-3 * np.sign(np.sin(2 * np.pi * 0.2 * t)) * np.exp(-t / 10))
    bottom.set_xlabel("time [s]")
    fig.canvas.draw()
    return np.array(fig.canvas.buffer_rgba())


def _encoders(rgba, dpi):
    import matplotlib.image
    from PIL import Image

    from .. import _png

    height, width, _ = rgba.shape

    def package():
        return _png.encode(rgba, dpi)

    def pillow():
        buf = io.BytesIO()
        Image.frombuffer("RGBA", (width, height), rgba, "raw", "RGBA", 0, 1).save(
            buf, format="png", compress_level=1)
        return buf.getvalue()

    def matplotlib_():
        buf = io.BytesIO()
        matplotlib.image.imsave(buf, rgba, format="png", dpi=dpi)
        return buf.getvalue()

    return {"package": package, "pillow": pillow, "matplotlib": matplotlib_}


def _decodes_to(data: bytes, rgba) -> bool:
    import numpy as np
    from PIL import Image

    with Image.open(io.BytesIO(data)) as im:
        return bool(np.array_equal(np.asarray(im.convert("RGBA")), rgba))


def run(quick: bool = False) -> dict:
    """Median ms per encode of each encoder and the ratios; returns the bench JSON section."""
    rounds = 3 if quick else 15
    out = {"rounds": rounds}
    for name, dpi in (("report_300dpi", 300), ("explorer_72dpi", 72)):
        rgba = _pixels(dpi)
        encoders = _encoders(rgba, dpi)
        times = {k: [] for k in ENCODERS}
        sizes, lossless = {}, {}
        for k, fn in encoders.items():              # a warm-up encode, checked
            data = fn()
            sizes[k], lossless[k] = len(data), _decodes_to(data, rgba)
        order = list(ENCODERS)
        for _ in range(rounds):
            random.shuffle(order)
            for k in order:
                t0 = time.perf_counter()
                encoders[k]()
                times[k].append((time.perf_counter() - t0) * 1e3)
        ms = {k: statistics.median(v) for k, v in times.items()}
        out[name] = {"pixels": list(rgba.shape[:2]), "ms_per_encode": ms,
                     "min_ms": {k: min(v) for k, v in times.items()}, "bytes": sizes,
                     "lossless": lossless,
                     "ratios": {f"{k}_over_package": ms[k] / ms["package"]
                                for k in ENCODERS if k != "package"}}
    return out
