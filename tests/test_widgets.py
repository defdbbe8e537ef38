"""The explorers' sliders: every slider can return to its default value.

A slider moves on the grid ``min + k·step`` (``FloatLogSlider``: on the exponents). A default
off that grid can never be selected again once the slider has moved (the k1 slider stepped
40.0 → 44.7 → 39.8), so each default must lie on its slider's grid.
"""

from __future__ import annotations

import math

import pytest

pytest.importorskip("ipywidgets")

from frictionlab import widgets  # noqa: E402


def _sliders(widget):
    import ipywidgets as w

    if isinstance(widget, (w.FloatSlider, w.FloatLogSlider)):
        return [widget]
    return [s for child in getattr(widget, "children", ()) for s in _sliders(child)]


def _grid_index(slider):
    import ipywidgets as w

    x = math.log10(slider.value) if isinstance(slider, w.FloatLogSlider) else slider.value
    return (x - slider.min) / slider.step


@pytest.mark.parametrize("build", [lambda: widgets.explore_lugre("canudas1995"),
                                   lambda: widgets.explore_lugre("table1_corrected"),
                                   lambda: widgets.explore_smc("A", duration=2.0)],
                         ids=["lugre-canudas1995", "lugre-table1", "smc"])
def test_every_slider_default_lies_on_its_grid(build):
    sliders = _sliders(build())
    assert len(sliders) >= 2
    for s in sliders:
        k = _grid_index(s)
        assert abs(k - round(k)) < 1e-6, f"{s.description}: default {s.value} is off the grid"
        assert s.min < (math.log10(s.value) if "Log" in type(s).__name__ else s.value) < s.max


def test_k1_steps_back_to_40():
    k1 = next(s for s in _sliders(widgets.explore_smc("A", duration=2.0))
              if s.description.startswith("k1"))
    exponents = [k1.min + k * k1.step for k in range(round((k1.max - k1.min) / k1.step) + 1)]
    values = [10 ** e for e in exponents]
    assert min(abs(v - 40.0) for v in values) < 1e-9 * 40.0
    assert 10 ** 0.5 * 0.9 < values[0] and values[-1] < 10 ** 2.5 * 1.1    # the range kept


def test_grids_hold_the_value():
    lo, hi = widgets.log_grid(0.02, 1.3, 1.2)
    k = (math.log10(0.02) - lo) / 0.05
    assert abs(k - round(k)) < 1e-9 and lo < math.log10(0.02) < hi
    lo, hi, step = widgets.linear_grid(1.5, positive=True)
    assert lo == step > 0 and abs(1.5 / step - round(1.5 / step)) < 1e-12 and hi == 4.5
