"""One PNG encoder (frictionlab._png) behind every PNG the package writes; Pillow decodes."""

import io

import numpy as np
import pytest
from PIL import Image

from frictionlab import _output, _png


def decoded(data: bytes):
    with Image.open(io.BytesIO(data)) as im:
        return im.mode, im.info.get("dpi"), np.asarray(im)


def test_opaque_rgba_is_stored_as_rgb_and_transparent_rgba_keeps_its_alpha():
    rng = np.random.default_rng(8)
    rgba = rng.integers(0, 256, (23, 31, 4), dtype=np.uint8)
    rgba[:, :, 3] = 255
    mode, dpi, pixels = decoded(_png.encode(rgba, 144))
    assert mode == "RGB" and dpi == pytest.approx((144, 144), abs=0.01)   # stored per metre
    assert np.array_equal(pixels, rgba[:, :, :3])
    rgba[3, 4, 3] = 17                                  # one pixel not opaque
    mode, dpi, pixels = decoded(_png.encode(rgba))
    assert mode == "RGBA" and dpi is None and np.array_equal(pixels, rgba)


@pytest.mark.parametrize("bad", [np.zeros((4, 5, 3)), np.zeros((4, 5, 2), np.uint8),
                                 np.zeros((0, 5, 3), np.uint8), np.zeros((4, 5), np.uint8)])
def test_bad_pixels_are_refused_naming_the_caller(bad):
    with pytest.raises(ValueError, match=r"^figures\.write_png: need a non-empty uint8"):
        _png.encode(bad, caller="figures.write_png")


def _pyplot_figure():
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(3.2, 2.4))
    ax.plot([0, 1, 2], [0, 1, 0.5], label="a line")
    ax.set_title("θ and a title")
    ax.legend()
    return fig


def savefig_pixels(fig, dpi):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    with Image.open(buf) as im:
        return np.asarray(im.convert("RGB"))


def test_output_sets_figures_are_the_pixels_of_savefig_and_closed():
    import matplotlib.pyplot as plt

    fig = _pyplot_figure()
    expected = savefig_pixels(fig, 110)
    data = _output.png_bytes(fig, dpi=110)
    mode, dpi, pixels = decoded(data)
    assert mode == "RGB" and dpi == pytest.approx((110, 110), abs=0.01)
    assert np.array_equal(pixels, expected)
    assert not plt.fignum_exists(fig.number)


def test_a_figure_on_another_canvas_is_drawn_by_agg_and_gets_its_canvas_back():
    from matplotlib.backends.backend_svg import FigureCanvasSVG
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2.0, 1.5), dpi=50)
    fig.subplots().plot([0, 1], [1, 0])
    svg = FigureCanvasSVG(fig)
    expected = savefig_pixels(fig, 90)
    _, _, pixels = decoded(_png.figure_png(fig, 90))
    assert np.array_equal(pixels, expected)
    assert fig.canvas is svg and fig.dpi == 50


def test_explorer_frames_are_the_canvas_pixels():
    from frictionlab.widgets import LuGreView

    view = LuGreView()
    view.update(sigma0=1e5, sigma1=316.2, sigma2=0.4, Fc=1.0, Fs=1.5, vs=1e-3)
    for _ in range(2):                                  # the full draw, then a blit
        data = view.png()
        mode, _, pixels = decoded(data)
        rgba = np.asarray(view.fig.canvas.buffer_rgba())
        assert mode == "RGB" and (rgba[:, :, 3] == 255).all()
        assert np.array_equal(pixels, rgba[:, :, :3])
        view.update(sigma0=1.2e5, sigma1=316.2, sigma2=0.4, Fc=1.0, Fs=1.5, vs=1e-3)


def test_png_bench_section_measures_every_encoder_losslessly():
    from frictionlab.benchmarks import png_bench

    out = png_bench.run(quick=True)
    for size in ("report_300dpi", "explorer_72dpi"):
        section = out[size]
        assert section["lossless"] == dict.fromkeys(png_bench.ENCODERS, True)
        assert set(section["ratios"]) == {"pillow_over_package", "matplotlib_over_package"}
        assert section["pixels"] == ([1440, 1920] if size == "report_300dpi" else [345, 460])
