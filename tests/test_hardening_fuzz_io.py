"""Issue 6, item 9: fuzzing configs, the command line and ``load`` (hypothesis).

* a config dict of random sections, keys and values is a SimulationConfig or a
  one-line ValueError naming a section;
* the CLI answers random arguments and random config files with exit status 0 or 2
  and, on 2, exactly one ``frictionlab: error:`` line, never a traceback;
* ``load`` of a damaged result file returns a Result or raises a ValueError naming
  the file.
"""

import contextlib
import io
import math
import pathlib
import tempfile

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import frictionlab as fl
from frictionlab import cli, config

N = settings().max_examples

KEYS = {
    "plant": ["preset", "J", "spring", "kind", "sigma0", "sigma1", "Fc", "Fs", "vs",
              "allow_inverse_stribeck", "scale", "bogus"],
    "controller": ["type", "k1", "alpha", "phi", "u_max", "nominal", "observer", "rfnn",
                   "bound", "sampled", "offset", "bogus"],
    "reference": ["type", "amplitude", "frequency", "t0", "slope", "bogus"],
    "disturbance": ["offset", "amplitude", "frequency", "times", "values", "bogus"],
    "sensor": ["counts_per_rev", "noise_std", "seed", "ideal", "velocity_cutoff_hz", "bogus"],
    "actuator": ["gain", "v_max", "dac_bits", "bogus"],
    "simulation": ["duration", "T", "substeps", "x0", "window", "bogus"],
}
STRINGS = ["smc", "smc_ob", "smc_rfns", "pid", "open_loop", "sine", "step", "ramp", "plant",
           "table1_corrected", "canudas1995", "rotary", "psv", "x", ""]
toml_scalar = st.one_of(st.booleans(), st.integers(-(2**63), 2**63 - 1),
                        st.floats(allow_nan=True, allow_infinity=True),
                        st.floats(1e-300, 1e300), st.sampled_from(STRINGS))
toml_value = st.one_of(toml_scalar, st.lists(toml_scalar, max_size=4),
                       st.dictionaries(st.sampled_from(["eta", "k", "law", "Fc", "rules", "x"]),
                                       toml_scalar, max_size=3))


@st.composite
def configs(draw, short=False):
    data = {}
    for section in draw(st.lists(st.sampled_from([*KEYS, "bogus"]), unique=True, max_size=5)):
        keys = KEYS.get(section, ["x"])
        data[section] = draw(st.one_of(
            st.dictionaries(st.sampled_from(keys), toml_value, max_size=4), toml_scalar))
    if draw(st.booleans()):
        data["controller"] = {"type": draw(st.sampled_from(STRINGS[:5]))}
    if short:                               # keep the runs that do start short
        sim = data.get("simulation")
        data["simulation"] = {**(sim if isinstance(sim, dict) else {}), "duration": 0.04}
    return data


def _toml(data: dict) -> str:
    """A small TOML writer for the values above (tables one level deep, nested tables)."""
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return "nan" if math.isnan(v) else ("inf" if v == math.inf else
                                                 "-inf" if v == -math.inf else repr(v))
        if isinstance(v, str):
            return '"' + v + '"'
        if isinstance(v, list):
            return "[" + ", ".join(map(value, v)) + "]"
        return str(v)

    top, tables = [], []
    for key, v in data.items():
        if not isinstance(v, dict):
            top.append(f"{key} = {value(v)}")
            continue
        lines, subs = [f"[{key}]"], []
        for k, w in v.items():
            if isinstance(w, dict):
                subs.append(f"[{key}.{k}]\n" + "\n".join(f"{a} = {value(b)}"
                                                         for a, b in w.items()))
            else:
                lines.append(f"{k} = {value(w)}")
        tables.append("\n".join(lines + subs))
    return "\n".join(top + tables) + "\n"


@settings(max_examples=N * 3, suppress_health_check=[HealthCheck.too_slow])
@given(configs())
def test_a_random_config_is_valid_or_one_value_error_line(data):
    try:
        cfg = config.from_dict(data)
    except ValueError as exc:
        event("refused")
        assert "\n" not in str(exc) and str(exc)
        return
    event("valid")
    assert cfg.duration > 0 and cfg.T > 0 and cfg.substeps >= 1 and len(cfg.x0) == 3


@settings(max_examples=N * 3, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(STRINGS[:5]), st.sampled_from(sorted(KEYS)), st.data())
def test_one_random_value_in_a_valid_config_is_taken_or_named(kind, section, data):
    key = data.draw(st.sampled_from(KEYS[section][:-1]))
    value = data.draw(toml_value)
    cfg = {"controller": {"type": kind}, "simulation": {"duration": 0.04}}
    cfg.setdefault(section, {})[key] = value
    try:
        config.from_dict(cfg)
    except ValueError as exc:
        event("refused")
        assert str(exc).startswith(f"[{section}") and "\n" not in str(exc), exc
        return
    event("valid")


def _main(argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = cli.main(argv)
    return status, err.getvalue()


@settings(max_examples=max(10, N // 4), deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(configs(short=True))
def test_the_cli_answers_a_random_config_file_with_0_or_one_error_line(data):
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / "fuzz.toml"
        path.write_text(_toml(data))
        status, err = _main(["simulate", "--config", str(path), "--out", f"{tmp}/out",
                             "--no-progress"])
        assert status in (0, 2), err
        event(f"exit {status}")
        if status == 2:
            assert err.count("\n") == 1 and err.startswith("frictionlab: error: "), err
            assert not (pathlib.Path(tmp) / "out").exists()
        else:
            assert sorted(p.name for p in (pathlib.Path(tmp) / "out").iterdir()) == [
                "metrics.json", "result.npz", "result.png"]


TOKENS = ["simulate", "reproduce", "info", "bench", "--config", "--out", "--rounds", "--json",
          "--quick", "--no-progress", "--help", "--version", "paper", "nope", "-x", "0", "3",
          "/nonexistent/x.toml", "", "--config=", "é"]


@settings(max_examples=N * 2, deadline=None)
@given(st.lists(st.sampled_from(TOKENS), max_size=6))
def test_random_arguments_exit_0_or_2_with_one_line(argv):
    if {"bench", "reproduce"} & set(argv) and not {"--help", "--version"} & set(argv):
        argv = [a for a in argv if a not in ("bench", "reproduce")]   # no long runs
    status, err = _main(argv)
    assert status in (0, 2)
    if status == 2:
        assert err.count("\n") == 1 and err.startswith("frictionlab: error: "), err


# -- load ---------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def npz_bytes():
    buffer = io.BytesIO()
    fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(), duration=0.1).save(buffer)
    return buffer.getvalue()


@settings(max_examples=N * 3, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.data())
def test_load_of_a_damaged_file_is_a_result_or_a_value_error(npz_bytes, data):
    blob = bytearray(npz_bytes)
    how = data.draw(st.sampled_from(["truncate", "flip", "insert", "random"]))
    if how == "truncate":
        blob = blob[: data.draw(st.integers(0, len(blob)))]
    elif how == "flip":
        for _ in range(data.draw(st.integers(1, 8))):
            i = data.draw(st.integers(0, len(blob) - 1))
            blob[i] ^= data.draw(st.integers(1, 255))
    elif how == "insert":
        i = data.draw(st.integers(0, len(blob)))
        blob[i:i] = data.draw(st.binary(min_size=1, max_size=16))
    else:
        blob = bytearray(data.draw(st.binary(max_size=200)))
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / "damaged.npz"
        path.write_bytes(bytes(blob))
        try:
            r = fl.load(path)
            event("loaded")
        except ValueError as exc:
            event("refused")
            assert str(path) in str(exc) and "\n" not in str(exc)
            return
    assert r.T > 0 and math.isfinite(r.T)
    assert r.theta.dtype == np.float64 and r.u.shape == (r.n_samples,)
