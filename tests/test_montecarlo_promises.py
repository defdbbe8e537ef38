"""The Monte-Carlo study's documented promises, each against a reference written here.

* Per-row seeding (docs/batch.md, "Monte-Carlo studies and sweeps"): row i draws its factors
  from ``numpy.random.default_rng([seed, i])`` in the order the factors are given, so a row
  depends only on (seed, i): not on n, the chunks, ``nominal_first`` (rows i ≥ 1) or the
  other rows, and row i of one seed is never row i ± 1 of a neighbouring seed (as it would be
  with a stream seeded by seed + i).
* The factors: a :class:`~frictionlab.montecarlo.Uniform` draw is lo + (hi − lo)·U, a
  :class:`~frictionlab.montecarlo.Normal` draw mean + std·Z, with U and Z the generator's
  own uniform and standard normal; each multiplies its parameter alone (J on the plant, the
  rest on its friction).
* ``summary``: counts per status and the median, 95th percentile (linear interpolation
  between order statistics) and maximum of the ok rows' RMS errors, on a table whose values
  are known by hand.
* Every documented option changes the result: ``seed``, ``nominal_first=False`` (a sampled
  row 0), the factor's bounds, ``duration``.
"""

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import batch
from frictionlab import montecarlo as mc
from frictionlab.batch import TABLE_DTYPE

P = fl.TABLE1_CORRECTED
FACTORS = {"J": mc.Uniform(0.8, 1.2), "Fc": mc.Normal(1.0, 0.1), "sigma0": mc.Uniform(0.5, 2.0)}
needs_kernel = pytest.mark.skipif(batch._kernel is None, reason="batch kernel not built")


def documented_row(seed, i, factors=FACTORS):
    """Row i's factors as docs/batch.md defines them: default_rng([seed, i]), one draw per
    factor in order; a uniform as lo + (hi − lo)·U, a normal as mean + std·Z."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, i])))
    out = {}
    for name, dist in factors.items():
        if isinstance(dist, mc.Uniform):
            out[name] = dist.lo + (dist.hi - dist.lo) * rng.random()
        else:
            out[name] = dist.mean + dist.std * rng.standard_normal()
    return out


# -- per-row seeding ----------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 7, 2**31 + 5])
def test_row_i_is_drawn_from_the_generator_of_seed_and_i(seed):
    sampler = mc.PlantSampler(P, FACTORS, seed=seed)
    for i in (1, 2, 3, 10, 999):
        got, want = sampler.factors_of(i), documented_row(seed, i)
        assert list(got) == list(FACTORS)
        for name in FACTORS:
            assert got[name] == pytest.approx(want[name], rel=1e-15, abs=0), (i, name)


def test_row_i_is_not_row_i_plus_one_of_a_neighbouring_seed():
    # a stream seeded by seed + i would make row i of seed s row i + 1 of seed s − 1
    for seed in range(1, 6):
        here, below = mc.PlantSampler(P, FACTORS, seed=seed), mc.PlantSampler(P, FACTORS,
                                                                              seed=seed - 1)
        for i in range(1, 20):
            assert here.factors_of(i)["J"] != below.factors_of(i + 1)["J"], (seed, i)
            assert here.factors_of(i)["J"] != below.factors_of(i - 1)["J"] or i == 1, (seed, i)
            # nor the transposed pair (seed, i) -> (i, seed)
            if i != seed:
                assert here.factors_of(i) != mc.PlantSampler(P, FACTORS, seed=i).factors_of(seed)


def test_rows_do_not_depend_on_nominal_first_beyond_row_zero():
    a = mc.PlantSampler(P, FACTORS, seed=4, nominal_first=True)
    b = mc.PlantSampler(P, FACTORS, seed=4, nominal_first=False)
    assert a.factors_of(0) == {"J": 1.0, "Fc": 1.0, "sigma0": 1.0}
    assert b.factors_of(0) == pytest.approx(documented_row(4, 0), rel=1e-15)
    assert all(b.factors_of(0)[k] != 1.0 for k in FACTORS)
    for i in range(1, 30):
        assert a.factors_of(i) == b.factors_of(i)


def test_seeds_at_or_above_two_to_the_32_are_refused():
    # numpy's SeedSequence splits a word ≥ 2**32 in two: [2**32, 0] is the entropy of [0, 1],
    # so row 0 of seed 2**32 would be row 1 of seed 0. The seed is one 32-bit word.
    with pytest.raises(ValueError, match="seed"):
        mc.PlantSampler(P, FACTORS, seed=2**32)
    with pytest.raises(ValueError, match="seed"):
        mc.PlantSampler(P, FACTORS, seed=-1)
    with pytest.raises(ValueError, match="seed"):
        mc.monte_carlo(P, {"SMC": fl.SMC()}, FACTORS, n=2, seed=2**32, duration=0.1)
    top = mc.PlantSampler(P, FACTORS, seed=2**32 - 1)
    assert top.factors_of(3) == pytest.approx(documented_row(2**32 - 1, 3), rel=1e-15)


# -- the factors and what they multiply ---------------------------------------------------
def test_degenerate_factors_are_their_closed_form():
    # Uniform(c, c) is c and Normal(m, 0) is m on every row: the draws' scale is the bound gap
    # and the std (a swapped or squared scale would move them)
    s = mc.PlantSampler(P, {"J": mc.Uniform(1.25, 1.25), "Fc": mc.Normal(0.9, 0.0)}, seed=2)
    for i in range(1, 6):
        assert s.factors_of(i) == {"J": 1.25, "Fc": 0.9}
    wide = mc.PlantSampler(P, {"J": mc.Uniform(0.5, 1.5), "Fc": mc.Normal(1.0, 0.2)}, seed=2)
    for i in range(1, 6):
        want = documented_row(2, i, wide.factors)
        assert wide.factors_of(i) == pytest.approx(want, rel=1e-15)


@pytest.mark.parametrize("name", mc.PARAMETERS)
def test_each_factor_multiplies_its_parameter_alone(name):
    plant = mc.PlantSampler(P, {name: mc.Uniform(1.13, 1.13)}, seed=0)(1)
    for other in mc.PARAMETERS:
        base = P.J if other == "J" else getattr(P.friction, other)
        got = plant.J if other == "J" else getattr(plant.friction, other)
        assert got == pytest.approx(base * (1.13 if other == name else 1.0), rel=1e-15), other


# -- summary on a table known by hand -----------------------------------------------------
def _table(rows):
    t = np.zeros(len(rows), dtype=[("controller", "U32"), ("J", "f8")] + TABLE_DTYPE)
    for k, (name, status, rms) in enumerate(rows):
        t[k]["controller"], t[k]["status"], t[k]["rms_error"] = name, status, rms
        t[k]["row"] = k
    return t


def test_summary_statistics_on_a_hand_made_table():
    # A: ok RMS errors 1 … 19 and 100 (shuffled), plus 2 diverged, 1 invalid, 1 failed (NaN).
    # By hand: median of 20 values = (10 + 11)/2 = 10.5 (the mean is 14.75); the 95th
    # percentile sits at position 0.95·(20 − 1) = 18.05 of the sorted values: 19 + 0.05·(100
    # − 19) = 23.05 (the 90th would be 18.1); the maximum 100.
    ok = [float(v) for v in range(1, 20)] + [100.0]
    order = [7, 19, 0, 13, 3, 18, 11, 5, 16, 1, 9, 14, 2, 17, 6, 12, 4, 15, 8, 10]
    rows = [("A", "ok", ok[j]) for j in order]
    rows[3:3] = [("A", "diverged", np.nan), ("A", "invalid", np.nan)]
    rows += [("B", "ok", 0.25), ("A", "failed", np.nan), ("A", "diverged", np.nan),
             ("C", "diverged", np.nan), ("B", "invalid", np.nan)]
    s = mc.summary(_table(rows))
    assert list(s) == ["A", "B", "C"]                       # in order of first appearance
    assert s["A"] == {"rows": 24, "ok": 20, "invalid": 1, "diverged": 2, "failed": 1,
                      "rms_error_median": 10.5, "rms_error_p95": pytest.approx(23.05, rel=1e-12),
                      "rms_error_max": 100.0}
    # one ok row: every statistic is that row's value
    assert s["B"] == {"rows": 2, "ok": 1, "invalid": 1, "diverged": 0, "failed": 0,
                      "rms_error_median": 0.25, "rms_error_p95": 0.25, "rms_error_max": 0.25}
    # no ok row: no statistic (None), never NaN
    assert s["C"] == {"rows": 1, "ok": 0, "invalid": 0, "diverged": 1, "failed": 0,
                      "rms_error_median": None, "rms_error_p95": None, "rms_error_max": None}


def test_summary_percentile_interpolates_between_order_statistics():
    # 5 ok values 0, 1, 2, 3, 10: the 95th percentile at position 0.95·4 = 3.8: 3 + 0.8·7 = 8.6;
    # the median the middle value 2
    s = mc.summary(_table([("A", "ok", v) for v in (10.0, 0.0, 3.0, 1.0, 2.0)]))["A"]
    assert s["rms_error_median"] == 2.0
    assert s["rms_error_p95"] == pytest.approx(8.6, rel=1e-12)
    assert s["rms_error_max"] == 10.0


# -- every option changes the result ------------------------------------------------------
@needs_kernel
def test_nominal_first_false_gives_a_sampled_row_zero_and_keeps_the_others():
    ctrls = {"SMC": fl.SMC()}
    on = mc.monte_carlo(P, ctrls, FACTORS, n=3, seed=6, duration=0.3)
    off = mc.monte_carlo(P, ctrls, FACTORS, n=3, seed=6, duration=0.3, nominal_first=False)
    want0 = documented_row(6, 0)
    assert [on[name][0] for name in FACTORS] == [1.0, 1.0, 1.0]
    assert [off[name][0] for name in FACTORS] == pytest.approx([want0[k] for k in FACTORS],
                                                               rel=1e-15)
    assert off["rms_error"][0] != on["rms_error"][0]
    # row 0 sampled is the run on that sampled plant, with the controller on the nominal one
    r = fl.simulate(mc.PlantSampler(P, FACTORS, seed=6, nominal_first=False)(0),
                    fl.SMC().bind(P, fl.PAPER_REFERENCE), duration=0.3)
    assert off["rms_error"][0] == pytest.approx(r.metrics()["rms_error"], rel=1e-12)
    for field in ("J", "Fc", "sigma0", "rms_error", "max_error", "theta_end"):
        assert np.array_equal(on[field][1:], off[field][1:]), field


@needs_kernel
def test_a_row_is_the_same_whatever_n_and_the_chunks():
    ctrls = {"SMC": fl.SMC()}
    short = mc.monte_carlo(P, ctrls, FACTORS, n=3, seed=8, duration=0.3)
    long = mc.monte_carlo(P, ctrls, FACTORS, n=6, seed=8, duration=0.3, chunk_size=2)
    for field in ("J", "Fc", "sigma0", "rms_error", "theta_end"):
        assert np.array_equal(short[field], long[field][:3]), field
    for i in range(1, 6):
        assert long["J"][i] == pytest.approx(documented_row(8, i)["J"], rel=1e-15)


@needs_kernel
def test_seed_bounds_and_duration_change_the_table():
    ctrls = {"SMC": fl.SMC()}
    base = mc.monte_carlo(P, ctrls, {"J": mc.Uniform(0.8, 1.2)}, n=3, seed=1, duration=0.3)
    other_seed = mc.monte_carlo(P, ctrls, {"J": mc.Uniform(0.8, 1.2)}, n=3, seed=2,
                                duration=0.3)
    narrow = mc.monte_carlo(P, ctrls, {"J": mc.Uniform(1.1, 1.1)}, n=3, seed=1, duration=0.3)
    longer = mc.monte_carlo(P, ctrls, {"J": mc.Uniform(0.8, 1.2)}, n=3, seed=1, duration=0.6)
    for i in (1, 2):
        assert base["J"][i] == pytest.approx(0.8 + 0.4 * np.random.default_rng([1, i]).random(),
                                             rel=1e-15)
        assert other_seed["J"][i] == pytest.approx(
            0.8 + 0.4 * np.random.default_rng([2, i]).random(), rel=1e-15)
        assert other_seed["rms_error"][i] != base["rms_error"][i]
        assert narrow["J"][i] == 1.1
    assert np.array_equal(base["J"], longer["J"])
    assert np.all(longer["rms_error"] != base["rms_error"])
    # the J column is the factor; the run is on that plant (J = factor · J_nominal)
    r = fl.simulate(P.scaled(J=narrow["J"][2]), fl.SMC().bind(P, fl.PAPER_REFERENCE),
                    duration=0.3)
    assert narrow["rms_error"][2] == pytest.approx(r.metrics()["rms_error"], rel=1e-12)
