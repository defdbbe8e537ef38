"""TOML configs → validated simulate arguments (frictionlab.config)."""

import math
import pathlib
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import frictionlab as fl
from frictionlab import config
from frictionlab.config import from_dict

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"
SMC = {"controller": {"type": "smc"}}


def test_minimal_config_keeps_the_package_defaults():
    cfg = from_dict(SMC)
    assert cfg.plant == fl.TABLE1_CORRECTED
    assert cfg.controller == fl.SMC()
    assert cfg.reference == fl.PAPER_REFERENCE
    assert cfg.disturbance == fl.Signal()
    assert cfg.sensor == fl.SensorParams() and cfg.actuator == fl.ActuatorParams()
    assert (cfg.duration, cfg.T, cfg.substeps, cfg.x0, cfg.window) == (
        20.0, 0.004, 10, (0.0, 0.0, 0.0), None)
    assert cfg.source == SMC and cfg.title == ""


def test_scenario_m1_example_builds_the_spec_scenario():
    cfg = config.load(EXAMPLES / "scenario_m1_smc_ob.toml")
    nominal = fl.TABLE1_CORRECTED
    assert cfg.plant == nominal.with_friction(Fc=1.3, Fs=1.3, vs=0.8, sigma0=0.8, sigma1=1.3,
                                              sigma2=1.3)
    assert cfg.controller == fl.SMC(J=nominal.J, k1=40.0, alpha=0.02, K_sw=0.0, phi=0.1,
                                    u_max=5.208,
                                    observer=fl.LuGreObserver(nominal=nominal.friction,
                                                              eta=(10.0, 0.1, 10.0)))
    assert cfg.reference == fl.sine(0.1, 0.2)
    assert cfg.disturbance == fl.paper_disturbance(0.002)
    assert cfg.sensor == fl.SensorParams()
    assert cfg.actuator == fl.ActuatorParams(gain=0.5208)
    assert (cfg.duration, cfg.window) == (60.0, (20.0, 60.0))
    assert cfg.title.startswith("Scenario M1")


def test_pid_example_is_experiment_e7():
    cfg = config.load(EXAMPLES / "pid_hunting_canudas1995.toml")
    assert cfg.plant == fl.CANUDAS1995
    assert cfg.controller == fl.PID(kp=3.0, ki=4.0, kd=6.0)
    assert cfg.reference == fl.step(1.0)
    assert cfg.sensor.ideal and cfg.actuator == fl.ActuatorParams(gain=1.0, v_max=math.inf)
    assert (cfg.T, cfg.duration) == (0.001, 100.0)


def test_plant_overrides_then_scale_factors():
    cfg = from_dict({**SMC, "plant": {"preset": "canudas1995", "J": 2.0, "Fs": 2.0,
                                      "spring": 2, "scale": {"Fs": 1.5, "J": 0.5}}})
    assert cfg.plant.J == 1.0 and cfg.plant.spring == 2.0
    assert cfg.plant.friction == fl.CANUDAS1995.friction.replace(Fs=3.0)
    assert cfg.plant.kind == "translational"


def test_nominal_preset_fixes_the_controllers_model_but_explicit_J_wins():
    plant = {"scale": {"J": 1.2}}
    exact = from_dict({"controller": {"type": "smc_ob"}, "plant": plant}).controller
    assert exact.J is None and exact.observer == fl.LuGreObserver(eta=(10.0, 0.1, 10.0))
    c = from_dict({"controller": {"type": "smc_ob", "nominal": "table1_printed"},
                   "plant": plant}).controller
    assert c.J == fl.TABLE1_PRINTED.J and c.observer.nominal == fl.TABLE1_PRINTED.friction
    c = from_dict({"controller": {"type": "smc", "nominal": "table1_printed",
                                  "J": 3e-4}}).controller
    assert c.J == 3e-4 and c.observer is None


@pytest.mark.parametrize("table, expected", [
    ({"type": "smc", "k1": 30, "K_sw": 0.01}, fl.SMC(k1=30.0, K_sw=0.01)),
    ({"type": "smc_ob", "observer": {"k": 5.0, "rate": "instantaneous", "z_max": 0.1}},
     fl.SMC(observer=fl.LuGreObserver(k=5.0, rate="instantaneous", z_max=0.1,
                                     eta=(10.0, 0.1, 10.0)))),
    ({"type": "pid", "kp": 2, "ki": 1, "u_max": 1.0}, fl.PID(kp=2.0, ki=1.0, u_max=1.0)),
    ({"type": "pid", "observer": {"k": 10}}, fl.PID(observer=fl.LuGreObserver(k=10.0))),
    ({"type": "open_loop", "amplitude": 0.02, "frequency": 0.5, "sampled": False},
     fl.OpenLoop(fl.Signal(amplitude=0.02, frequency=0.5), sampled=False)),
    ({"type": "open_loop", "times": [0, 1], "values": [0, 0.01]},
     fl.OpenLoop(fl.Signal.piecewise_linear([0.0, 1.0], [0.0, 0.01]))),
])
def test_controller_types(table, expected):
    assert from_dict({"controller": table}).controller == expected


@pytest.mark.parametrize("table, expected", [
    ({"type": "sine", "amplitude": 0.2}, fl.sine(0.2, 0.2)),
    ({"type": "step", "amplitude": 1, "t0": 0.5}, fl.step(1.0, 0.5)),
    ({"type": "ramp", "slope": 0.1}, fl.ramp(0.1)),
])
def test_reference_types(table, expected):
    assert from_dict({**SMC, "reference": table}).reference == expected


def test_sensor_actuator_disturbance_and_simulation_fields():
    cfg = from_dict({**SMC, "sensor": {"noise_std": 1e-4, "seed": 7, "counts_per_rev": 0},
                     "actuator": {"dac_bits": 12}, "disturbance": {"offset": -0.002},
                     "simulation": {"duration": 2, "T": 0.001, "substeps": 4,
                                    "x0": [0.1, 0, 0], "window": [1, 2]}})
    assert cfg.sensor == fl.SensorParams(noise_std=1e-4, seed=7, counts_per_rev=0)
    assert cfg.actuator == fl.ActuatorParams(dac_bits=12)
    assert cfg.disturbance == fl.Signal(offset=-0.002)
    kwargs = cfg.simulate_kwargs()
    assert (kwargs["duration"], kwargs["T"], kwargs["substeps"], kwargs["x0"]) == (
        2.0, 0.001, 4, (0.1, 0.0, 0.0))
    assert cfg.window == (1.0, 2.0)


def _with(section, table):
    return {**SMC, section: table} if section != "controller" else {section: table}


@pytest.mark.parametrize("data, message", [
    # structure: unknown sections and keys name the key and list the allowed ones
    ({**SMC, "plnat": {}}, r"^unknown section or key 'plnat'; allowed: title, \[actuator\],"),
    (_with("controller", {"type": "smc", "k2": 1.0}),
     r"^\[controller\] unknown key 'k2'; allowed: J, K_sw, alpha, k1, nominal, phi, type, u_max$"),
    (_with("controller", {"type": "smc", "observer": {}}),
     r"^\[controller\] unknown key 'observer'"),
    (_with("controller", {"type": "smc_ob", "observer": {"gain": 1}}),
     r"^\[controller.observer\] unknown key 'gain'; allowed: eta, k, law"),
    (_with("controller", {"type": "open_loop", "kp": 1}), r"^\[controller\] unknown key 'kp'"),
    (_with("plant", {"scale": {"kind": 2}}), r"^\[plant.scale\] unknown key 'kind'; allowed: Fc,"),
    (_with("sensor", {"bits": 12}), r"^\[sensor\] unknown key 'bits'"),
    (_with("simulation", {"dt": 1e-3}), r"^\[simulation\] unknown key 'dt'"),
    (_with("reference", {"type": "sine", "t0": 1}),
     r"^\[reference\] unknown key 't0'; allowed: amplitude, frequency, type$"),
    ({}, r"^missing section \[controller\]"),
    ({"controller": {}},
     r"^\[controller\] missing key 'type' \(one of: open_loop, pid, smc, smc_ob, smc_rfns\)"),
    (_with("reference", {"amplitude": 1}), r"^\[reference\] missing key 'type'"),
    (_with("reference", {"type": "ramp"}), r"^\[reference\] missing key 'slope'$"),
    # types name the field
    ({**SMC, "plant": 3}, r"^\[plant\] must be a table, not int 3$"),
    (_with("plant", {"scale": 1.3}), r"^\[plant.scale\] must be a table"),
    ({**SMC, "title": 1}, r"^title = 1: must be a string$"),
    (_with("plant", {"J": "big"}), r"^\[plant\] J = 'big': must be a number$"),
    (_with("plant", {"preset": 1}), r"^\[plant\] preset = 1: must be a string$"),
    (_with("controller", {"type": "smc", "k1": True}),
     r"^\[controller\] k1 = True: must be a number"),
    (_with("sensor", {"counts_per_rev": 8000.5}),
     r"^\[sensor\] counts_per_rev = 8000.5: must be an integer$"),
    (_with("sensor", {"ideal": 1}), r"^\[sensor\] ideal = 1: must be a boolean"),
    (_with("disturbance", {"times": [0, "a"]}),
     r"^\[disturbance\] times = \[0, 'a'\]: must be an array of numbers$"),
    (_with("simulation", {"substeps": 2.0}),
     r"^\[simulation\] substeps = 2.0: must be an integer$"),
    # choices
    (_with("plant", {"preset": "table2"}), r"^\[plant\] preset = 'table2': unknown; choose one of: "
                                           r"canudas1995, table1_corrected, table1_printed$"),
    (_with("controller", {"type": "lqr"}), r"^\[controller\] type = 'lqr': unknown"),
    (_with("controller", {"type": "smc", "nominal": "exact"}),
     r"^\[controller\] nominal = 'exact': unknown; choose one of: canudas1995, plant,"),
    (_with("reference", {"type": "chirp"}),
     r"^\[reference\] type = 'chirp': unknown; choose one of: ramp, sine, step$"),
    # the package's own validation, passed through with the section
    (_with("plant", {"sigma0": -1.0}),
     r"^\[plant\] LuGreParams.sigma0 = -1.0: bristle stiffness must be > 0$"),
    (_with("plant", {"J": 0}), r"^\[plant\] PlantParams.J = 0.0: inertia must be > 0$"),
    (_with("plant", {"scale": {"Fc": 1.5}}),
     r"^\[plant.scale\] LuGreParams.Fs = 0.011: stiction level below"),
    (_with("controller", {"type": "smc", "phi": 0}),
     r"^\[controller\] SMC.phi = 0.0: boundary layer must be > 0$"),
    (_with("controller", {"type": "pid", "kd": -1}),
     r"^\[controller\] PID.kd = -1.0: must be >= 0$"),
    (_with("controller", {"type": "smc_ob", "observer": {"rate": "mean"}}),
     r"^\[controller.observer\] LuGreObserver.rate = 'mean'"),
    (_with("controller", {"type": "open_loop", "amplitude": math.inf}),
     r"^\[controller\] Signal.amplitude = inf: must be finite \(not NaN or inf\)$"),
    (_with("reference", {"type": "ramp", "slope": math.nan}),
     r"^\[reference\] ramp.slope = nan: must be finite \(not NaN\)$"),
    (_with("disturbance", {"times": [1, 0], "values": [0, 0]}),
     r"^\[disturbance\] Signal.times: breakpoints must be strictly increasing$"),
    (_with("sensor", {"velocity_cutoff_hz": -5}),
     r"^\[sensor\] SensorParams.velocity_cutoff_hz = -5.0: must be > 0"),
    (_with("sensor", {"seed": -1}), r"^\[sensor\] seed = -1: must be >= 0$"),
    (_with("actuator", {"dac_bits": 40}),
     r"^\[actuator\] ActuatorParams.dac_bits = 40: must be an integer in 0..32"),
    (_with("simulation", {"T": 0}), r"^\[simulation\] T = 0.0: must be > 0 s$"),
    (_with("simulation", {"duration": math.inf}),
     r"^\[simulation\] duration = inf: must be > 0 s$"),
    (_with("simulation", {"substeps": 0}), r"^\[simulation\] substeps = 0: must be >= 1$"),
    (_with("simulation", {"x0": [0, 0]}),
     r"^\[simulation\] x0 = \[0.0, 0.0\]: must be three finite numbers"),
    (_with("simulation", {"window": [30, 40]}),
     r"^\[simulation\] window = \[30.0, 40.0\]: must be \[t_start, t_end\] .* \(20 s\)$"),
    (_with("simulation", {"window": [2, 1]}), r"^\[simulation\] window = \[2.0, 1.0\]"),
])
def test_invalid_configs_raise_one_line_naming_the_field(data, message):
    with pytest.raises(ValueError, match=message) as info:
        from_dict(data)
    assert "\n" not in str(info.value)


@settings(max_examples=60, deadline=None)
@given(st.dictionaries(st.sampled_from(["k1", "alpha", "K_sw", "phi", "u_max", "J"]),
                       st.floats(allow_nan=False, min_value=-1e3, max_value=1e3)))
def test_smc_gains_pass_through_exactly_as_the_dataclass_sees_them(gains):
    try:
        expected = fl.SMC(**gains)
    except ValueError as exc:
        with pytest.raises(ValueError) as info:
            from_dict({"controller": {"type": "smc", **gains}})
        assert str(info.value) == f"[controller] {exc}"
    else:
        assert from_dict({"controller": {"type": "smc", **gains}}).controller == expected


def test_load_prefixes_errors_with_the_path(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[controller]\ntype = "smc"\nk1 = -2.0\n')
    with pytest.raises(ValueError, match=rf"^{path}: \[controller\] SMC.k1 = -2.0: "):
        config.load(path)


def test_load_reports_bad_toml_syntax_with_its_position(tmp_path):
    path = tmp_path / "syntax.toml"
    path.write_text('[controller]\ntype = smc\n')
    with pytest.raises(ValueError, match=rf"^{path}: invalid TOML: .*line 2"):
        config.load(path)


def test_load_rejects_binary_files(tmp_path):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00title")
    with pytest.raises(ValueError, match=rf"^{path}: not a UTF-8 text file$"):
        config.load(path)


def test_load_missing_file_raises_oserror(tmp_path):
    with pytest.raises(FileNotFoundError):
        config.load(tmp_path / "nope.toml")


def test_without_tomllib_or_tomli_the_error_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "tomllib", None)
    monkeypatch.setitem(sys.modules, "tomli", None)
    with pytest.raises(ModuleNotFoundError, match="pip install tomli"):
        config.load("unused.toml")


def test_smc_rfns_type_builds_observer_network_and_bound():
    cfg = from_dict({"controller": {
        "type": "smc_rfns", "observer": {"law": "psv"},
        "rfnn": {"rules": "diag", "inputs": ["s", "s_dot"], "eta_w": 0.2},
        "bound": {"law": "printed", "E_max": 0.01}}})
    c = cfg.controller
    assert c.observer == fl.LuGreObserver(law="psv", eta=(10.0, 0.1, 10.0), k=3.0)
    assert c.rfnn == fl.RFNN(rules="diag", inputs=("s", "s_dot"), eta_w=0.2)
    assert c.bound == fl.AdaptiveBound(law="printed", E_max=0.01)
    assert fl.simulate(**{**cfg.simulate_kwargs(), "duration": 0.2}).n_samples == 50


@pytest.mark.parametrize("table, message", [
    ({"type": "smc_rfns", "rfnn": {"inputs": ["theta", "omega"]}},
     r"^\[controller.rfnn\] inputs = \['theta', 'omega'\]: choose one of"),
    ({"type": "smc_rfns", "rfnn": {"rules": "all"}}, r"^\[controller.rfnn\] RFNN.rules = 'all'"),
    ({"type": "smc_rfns", "bound": {"lag": 1}}, r"^\[controller.bound\] unknown key 'lag'"),
    ({"type": "smc_ob", "rfnn": {}}, r"^\[controller\] unknown key 'rfnn'"),
    ({"type": "smc_ob", "observer": {"law": "best"}}, r"LuGreObserver.law = 'best'"),
])
def test_smc_rfns_errors_name_the_field(table, message):
    with pytest.raises(ValueError, match=message):
        from_dict({"controller": table})
