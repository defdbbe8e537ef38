"""Monte-Carlo tables: the heat map's binned medians by a hand-made table, and to_dataframe."""


import numpy as np
import pytest

from frictionlab import montecarlo as mc


def test_binned_medians_by_a_hand_table():
    # two bins per factor over [0, 1]: edges 0, 0.5, 1; a bin is closed on the left, the
    # last one on both sides, so x = 0.5 lands in the upper bin and x = 1 in the last one
    x = np.array([0.0, 0.0, 0.5, 1.0, 0.25, 1.0, 1.0])
    y = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
    v = np.array([1.0, 2.0, 3.0, 5.0, 7.0, 9.0, 11.0])
    grid, x_edges, y_edges = mc._binned_medians(x, y, v, 2)
    np.testing.assert_array_equal(x_edges, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(y_edges, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(grid, [[1.5, 4.0],       # row y in [0, 0.5): medians
                                         [7.0, 10.0]])     # row y in [0.5, 1]


def test_binned_medians_of_one_value_and_of_empty_cells():
    # y constant: its range is widened by 1e-9 and every row falls in the first y bin; the
    # empty cells are NaN (drawn blank), never 0
    x = np.array([0.0, 0.1, 0.9, 3.0])
    y = np.full(4, 2.0)
    grid, _, y_edges = mc._binned_medians(x, y, np.array([4.0, 6.0, 8.0, 1.0]), 3)
    assert y_edges[0] == 2.0 and y_edges[-1] == pytest.approx(2.0 + 1e-9, abs=1e-15)
    np.testing.assert_array_equal(grid[0], [6.0, np.nan, 1.0])
    assert np.isnan(grid[1:]).all()
