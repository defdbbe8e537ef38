"""Issue 6, item 9: fuzzing the parameter values (hypothesis; profiles in conftest.py).

Whatever a user passes, a parameter dataclass is either built with the invariants its
docs promise or refused with a ValueError naming the class and the field: never a
TypeError, OverflowError or AttributeError.
"""

import dataclasses
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import frictionlab as fl
from frictionlab.controllers import OpenLoop

N = settings().max_examples

#: Anything a user might pass for one field.
anything = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=1e-300, max_value=1e300).flatmap(lambda x: st.sampled_from([x, -x])),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([10**400, -(10**400), 2**64, 2**53 + 1]),
    st.booleans(),
    st.none(),
    st.text(max_size=4),
    st.lists(st.floats(allow_nan=False), max_size=3),
    st.tuples(st.floats(), st.floats()),
    st.floats(allow_nan=False, width=32).map(np.float32),
    st.integers(-(2**40), 2**40).map(np.int64),
    st.booleans().map(np.bool_),
)


def _fields(cls):
    return [f.name for f in dataclasses.fields(cls)]


def _try(build, owner):
    """``build()``, or None after checking it raised a ValueError naming ``owner``."""
    try:
        return build()
    except ValueError as exc:
        assert owner in str(exc), exc
        return None


@settings(max_examples=N * 3)
@given(st.dictionaries(st.sampled_from(_fields(fl.LuGreParams)), anything, max_size=7))
def test_lugre_params_are_built_valid_or_refused(changes):
    base = dict(sigma0=0.225, sigma1=0.0055, sigma2=0.00023, Fc=0.0088, Fs=0.011, vs=0.025)
    p = _try(lambda: fl.LuGreParams(**{**base, **changes}), "LuGreParams")
    if p is not None:
        for name in ("sigma0", "sigma1", "sigma2", "Fc", "Fs", "vs"):
            assert type(getattr(p, name)) is float and math.isfinite(getattr(p, name))
        assert p.sigma0 > 0 and p.Fc > 0 and p.Fs > 0 and p.vs > 0
        assert p.sigma1 >= 0 and p.sigma2 >= 0
        assert p.allow_inverse_stribeck in (True, False)
        assert p.Fs >= p.Fc or p.allow_inverse_stribeck
        assert p.Fc + (p.Fs - p.Fc) > 0                     # S(v) never rounds to 0


@settings(max_examples=N * 2)
@given(st.dictionaries(st.sampled_from(["J", "spring", "kind", "friction"]), anything,
                       max_size=4))
def test_plant_params_are_built_valid_or_refused(changes):
    p = _try(lambda: fl.TABLE1_CORRECTED.replace(**changes), "PlantParams")
    if p is not None:
        assert type(p.J) is float and math.isfinite(p.J) and p.J > 0
        assert isinstance(p.friction, fl.LuGreParams)


@settings(max_examples=N * 2)
@given(st.sampled_from(["J", "spring", "sigma0", "sigma1", "Fc", "Fs", "vs", "kind", "nope"]),
       anything)
def test_scaling_is_valid_or_refused(name, factor):
    plant = fl.TABLE1_CORRECTED
    if name in ("J", "spring", "kind", "nope"):
        p = _try(lambda: plant.scaled(**{name: factor}), "PlantParams")
    else:
        p = _try(lambda: plant.with_friction(**{name: factor}), "LuGreParams")
    if p is not None:
        assert isinstance(p, fl.PlantParams)


@settings(max_examples=N * 2)
@given(st.dictionaries(st.sampled_from(_fields(fl.SensorParams)), anything, max_size=6))
def test_sensor_params_are_built_valid_or_refused(changes):
    s = _try(lambda: fl.SensorParams(**changes), "SensorParams")
    if s is not None:
        assert type(s.counts_per_rev) is int and 0 <= s.counts_per_rev <= 2**53
        assert s.ideal in (True, False) and s.seed is None or type(s.seed) is int
        assert math.isfinite(s.resolution) and 0 <= s.filter_pole(0.004) <= 1


@settings(max_examples=N * 2)
@given(st.dictionaries(st.sampled_from(_fields(fl.ActuatorParams)), anything, max_size=3))
def test_actuator_params_are_built_valid_or_refused(changes):
    a = _try(lambda: fl.ActuatorParams(**changes), "ActuatorParams")
    if a is not None:
        assert type(a.dac_bits) is int and 0 <= a.dac_bits <= 32
        assert math.isfinite(a.dac_step) and a.gain > 0 and a.v_max > 0


@settings(max_examples=N * 2)
@given(st.dictionaries(st.sampled_from(_fields(fl.SMC)[:6]), anything, max_size=6),
       st.dictionaries(st.sampled_from(["eta", "sigma_mu", "k", "mu0_box", "z_max",
                                        "rate_includes_injection"]), anything, max_size=3))
def test_controllers_are_built_valid_or_refused(gains, observer):
    obs = _try(lambda: fl.LuGreObserver(**observer), "LuGreObserver")
    c = _try(lambda: fl.SMC(observer=obs, **gains), "SMC")
    if c is not None:
        for name in ("k1", "alpha", "K_sw", "phi", "u_max"):
            assert type(getattr(c, name)) is float


@settings(max_examples=N * 2)
@given(st.dictionaries(st.sampled_from(_fields(fl.Signal)), anything, max_size=7),
       st.sampled_from(["sine", "step", "ramp", "callable", "square", 3]), anything)
def test_signals_and_references_are_built_valid_or_refused(fields, kind, amplitude):
    s = _try(lambda: fl.Signal(**fields), "Signal")
    if s is not None:
        assert len(s.times) == len(s.values)
        assert all(math.isfinite(v) for v in s.times + s.values)
        assert math.isfinite(s(0.5)) or not math.isfinite(s.slope * 0.5)
    _try(lambda: fl.Reference(kind, amplitude=amplitude), "Reference")
    _try(lambda: OpenLoop(sampled=amplitude), "OpenLoop")
    _try(lambda: fl.preset(amplitude), "preset")
