"""Parameter validation: every rule raises ValueError naming the field and the rule."""

import math

import pytest

from frictionlab import params as P


GOOD = dict(sigma0=0.225, sigma1=0.0055, sigma2=0.00023, Fc=0.0088, Fs=0.011, vs=0.025)


@pytest.mark.parametrize("field, value, rule", [
    ("sigma0", -1.0, "bristle stiffness must be > 0"),
    ("sigma0", 0.0, "bristle stiffness must be > 0"),
    ("sigma0", math.nan, "must be finite"),
    ("sigma1", -1e-3, "bristle damping must be >= 0"),
    ("sigma2", -1e-3, "viscous coefficient must be >= 0"),
    ("Fc", 0.0, "Coulomb level must be > 0"),
    ("Fs", -0.01, "stiction level must be > 0"),
    ("vs", 0.0, "Stribeck velocity must be > 0"),
    ("vs", math.inf, "must be finite"),
    ("Fs", 0.0011, "stiction level below the Coulomb level"),
    ("sigma0", "stiff", "must be a real number"),
])
def test_lugre_rules(field, value, rule):
    with pytest.raises(ValueError, match=rf"LuGreParams\.{field} = .*{rule}"):
        P.LuGreParams(**{**GOOD, field: value})


def test_inverse_stribeck_needs_opt_in():
    p = P.LuGreParams(**{**GOOD, "Fs": 0.0011}, allow_inverse_stribeck=True)
    assert p.Fs < p.Fc and p.F_max == p.Fc


@pytest.mark.parametrize("field, value, rule", [
    ("J", -1.0, "inertia must be > 0"), ("J", math.nan, "must be finite"),
    ("spring", -2.0, "stiffness must be >= 0"), ("kind", "linear", "must be 'rotary'"),
    ("friction", None, "must be a LuGreParams"),
])
def test_plant_rules(field, value, rule):
    with pytest.raises(ValueError, match=rf"PlantParams\.{field} = .*{rule}"):
        P.TABLE1_CORRECTED.replace(**{field: value})


@pytest.mark.parametrize("cls, field, value", [
    (P.ActuatorParams, "gain", 0.0), (P.ActuatorParams, "v_max", -1.0),
    (P.ActuatorParams, "v_max", math.nan), (P.ActuatorParams, "dac_bits", -1),
    (P.ActuatorParams, "dac_bits", 1.5),
    (P.SensorParams, "counts_per_rev", -8000), (P.SensorParams, "counts_per_rev", 8000.5),
    (P.SensorParams, "velocity_cutoff_hz", 0.0), (P.SensorParams, "noise_std", -1e-4),
    (P.SensorParams, "phase_offset", math.nan),
])
def test_io_rules(cls, field, value):
    with pytest.raises(ValueError, match=rf"{cls.__name__}\.{field} = "):
        cls(**{field: value})


def test_dac_needs_finite_range():
    with pytest.raises(ValueError, match="ActuatorParams.v_max .*finite range"):
        P.ActuatorParams(v_max=math.inf, dac_bits=12)


def test_presets_match_the_paper_and_the_errata():
    printed, corrected = P.TABLE1_PRINTED, P.TABLE1_CORRECTED
    assert printed.friction.Fs == 0.0011 and corrected.friction.Fs == 0.011   # erratum 24
    for name in ("sigma0", "sigma1", "sigma2", "Fc", "vs"):
        assert getattr(printed.friction, name) == getattr(corrected.friction, name)
    assert printed.J == corrected.J == 0.000246
    c = P.CANUDAS1995
    assert (c.J, c.friction.sigma0, c.friction.sigma1) == (1.0, 1e5, math.sqrt(1e5))
    assert P.preset("Table1_Corrected") is corrected
    with pytest.raises(ValueError, match="unknown plant preset 'table2'"):
        P.preset("table2")


def test_scaling_for_mismatch_scenarios():
    m1 = P.TABLE1_CORRECTED.with_friction(Fc=1.3, Fs=1.3, vs=0.8, sigma0=0.8, sigma1=1.3,
                                          sigma2=1.3)
    assert m1.friction.Fc == pytest.approx(0.0088 * 1.3)
    assert m1.friction.sigma0 == pytest.approx(0.225 * 0.8)
    assert P.TABLE1_CORRECTED.scaled(J=1.2).J == pytest.approx(0.000246 * 1.2)
    with pytest.raises(ValueError, match="has no field 'mass'"):
        P.TABLE1_CORRECTED.scaled(mass=2)
    with pytest.raises(ValueError, match="LuGreParams.sigma0"):
        P.TABLE1_CORRECTED.with_friction(sigma0=-1)


def test_derived_quantities():
    a = P.ActuatorParams()
    assert a.u_max == pytest.approx(10 * 0.24 * 2.17)
    assert P.ActuatorParams(dac_bits=12).dac_step == pytest.approx(20 / 4096)
    s = P.SensorParams()
    assert s.resolution == pytest.approx(2 * math.pi / 8000)
    assert s.filter_pole(0.004) == pytest.approx(0.6049, abs=1e-4)   # docs/models.md §b.4


@pytest.mark.parametrize("build, message", [
    (lambda: P.ActuatorParams(dac_bits=True), "ActuatorParams.dac_bits = True: must be an integer"),
    (lambda: P.SensorParams(seed=-1), "SensorParams.seed = -1: must be an integer >= 0"),
    (lambda: P.SensorParams(seed=1.5), "SensorParams.seed = 1.5: must be an integer"),
    (lambda: P.LuGreParams(**{**GOOD, "Fc": True}), "LuGreParams.Fc = True: must be a real number"),
])
def test_booleans_and_bad_seeds_are_refused(build, message):
    with pytest.raises(ValueError, match=message):
        build()


def test_non_numbers_in_controller_settings_are_value_errors():
    import frictionlab as fl

    for build in (lambda: fl.SMC(u_max="x"), lambda: fl.PID(kd=None),
                  lambda: fl.LuGreObserver(k="fast"), lambda: fl.RFNN(width="wide"),
                  lambda: fl.AdaptiveBound(eta=[1])):
        with pytest.raises(ValueError, match="must be a real number"):
            build()
