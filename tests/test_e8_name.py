"""E8 is called what it is — a 0.1-ms sampled loop — with its continuous-time limit beside it.

Canudas de Wit et al. computed E8 in continuous time. The package's default E8 is a fine
sampled loop (0.1 ms, interval-mean ẑ', no clip), 6e-5 m from the continuous solution in the
peak: its title, the report and the figure say so, and each puts the continuous-time limit
extrapolated from the convergence study next to the loop's numbers. (How close that limit is
to an independent BDF solution: tests/test_e8_continuous.py.)
"""

from __future__ import annotations

import pytest

from frictionlab.experiments import canudas1995 as c95
from frictionlab.experiments import canudas1995_report as c95r


def _e8(**kwargs):
    return c95.e8_observer_compensation(duration=6.0, settle_window=(5.0, 6.0), **kwargs)


@pytest.fixture(scope="module")
def e8():
    return _e8(convergence_dts=(1e-4, 5e-5, 2.5e-5))


def test_e8_is_named_a_sampled_loop_not_continuous_time(e8):
    assert e8.metrics["implementation"] == "fine"
    assert e8.title.endswith("(0.1 ms sampled loop)") and "continuous" not in e8.title
    assert c95.E8_FINE_DT == 1e-4
    with pytest.raises(ValueError, match="'fine' \\(the 0.1-ms loop\\) or 'digital'"):
        _e8(implementation="continuous")


def test_the_limit_is_the_richardson_extrapolation_beside_the_loop(e8):
    m, conv = e8.metrics, e8.metrics["convergence"]
    for key in ("peak", "t_peak", "zhat_max"):
        # first order: the error at h is twice the error at h/2, so the limit is 2 x(h/2) − x(h)
        assert m["continuous_limit"][key] == pytest.approx(
            2.0 * conv[key][-1] - conv[key][-2], rel=1e-15)
    assert m["fine_minus_limit"]["peak"] == pytest.approx(m["peak"] - m["continuous_limit"]["peak"])
    # the 0.1-ms loop's own peak is the convergence study's first period's
    assert m["peak"] == pytest.approx(conv["peak"][0], rel=1e-12)
    assert 3e-5 < m["fine_minus_limit"]["peak"] < 1.5e-4              # measured 6.3e-5 m


def test_report_table_has_the_limit_column(e8):
    lines = c95r.what_it_shows("E8", e8.metrics)
    limit = e8.metrics["continuous_limit"]
    assert ("| metric | 0.1 ms sampled loop | continuous-time limit (Richardson) | 1 ms digital |"
            in lines)
    (row,) = [line for line in lines if line.startswith("| peak |")]
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert [float(c) for c in cells[1:]] == pytest.approx(
        [e8.metrics["peak"], limit["peak"], e8.metrics["digital_1ms"]["peak"]], rel=1e-6)
    (row,) = [line for line in lines if line.startswith("| limit_cycle |")]
    assert row.split("|")[3].strip() == "—"                    # not extrapolated
    text = "\n".join(lines)
    assert "Metrics of the 0.1 ms sampled loop." in text
    assert f"{e8.metrics['fine_minus_limit']['peak']:+.2g} m" in text
    assert f"continuous-time limit, {limit['peak']:.7g} m" in text


def test_figure_table_puts_the_limit_beside_the_loop(e8):
    fig = c95.figure_e8(e8)
    (table,) = fig.axes[0].tables
    cells = {(r, c): cell.get_text().get_text() for (r, c), cell in table.get_celld().items()}
    rows = [cells[r, -1] for r in (1, 2, 3)]
    assert rows == ["0.1 ms sampled loop", "continuous-time limit (Richardson)",
                    "1 ms digital loop"]
    assert float(cells[2, 0]) == pytest.approx(e8.metrics["continuous_limit"]["peak"], rel=1e-7)
    assert float(cells[1, 0]) == pytest.approx(e8.metrics["peak"], rel=1e-7)


def test_without_the_convergence_study_no_limit_is_claimed():
    m = _e8(convergence_dts=()).metrics
    assert "continuous_limit" not in m and "fine_minus_limit" not in m
    lines = c95r.what_it_shows("E8", m)
    (row,) = [line for line in lines if line.startswith("| peak |")]
    assert row.split("|")[3].strip() == "—"
    assert not any("Richardson extrapolation" in line for line in lines)
