"""Simulation configs: a TOML file → the validated arguments of :func:`frictionlab.simulate`.

A config has up to seven sections, all optional except ``[controller]``; a
key left out keeps the package's default. Key names are exactly the fields of
the dataclasses they fill, so the API docs are the reference for meanings and
units (``examples/*.toml`` are documented examples)::

    title = "SMC_OB on scenario M1"         # optional, echoed into metrics.json

    [plant]                  # frictionlab.params.PlantParams
    preset = "table1_corrected"             # table1_printed | table1_corrected | canudas1995
    J = 0.000246                            # overrides: J, spring, kind and any LuGre field
    Fc = 0.0088                             #   (sigma0, sigma1, sigma2, Fc, Fs, vs,
                                            #    allow_inverse_stribeck)
    [plant.scale]                           # then multiply J or LuGre values by factors
    Fc = 1.3

    [controller]             # type: smc | smc_ob | smc_rfns | pid | open_loop
    type = "smc_ob"
    k1 = 40.0                               # the gains of SMC, PID (fields of the dataclass)
    nominal = "table1_corrected"            # the controller's model: "plant" or a preset
    [controller.observer]                   # smc_ob, smc_rfns, pid: LuGreObserver fields
    law = "psv"                             #   smc_ob/smc_rfns default to the adaptive laws:
                                            #   eta = [10, 0.1, 10], k = 3 for "psv"
    [controller.rfnn]                       # smc_rfns: frictionlab.RFNN fields
    rules = "diag"                          #   inputs = ["omega_d", "omega_d_dot"], ...
    [controller.bound]                      # smc_rfns: frictionlab.AdaptiveBound fields

    [reference]              # type: sine (amplitude, frequency) | step (amplitude, t0)
    type = "sine"            #       | ramp (slope, t0); default the paper's 0.1 sin(2π·0.2 t)
    [disturbance]            # load torque: frictionlab.Signal fields
    [sensor]                 # frictionlab.SensorParams fields (incl. seed, ideal)
    [actuator]               # frictionlab.ActuatorParams fields
    [simulation]             # duration, T, substeps, x0 = [θ, ω, z], window = [t0, t1]

``[controller] nominal`` says what the controller believes about the plant:
``"plant"`` (the default) gives it the simulated plant's J and friction, an
exact model, as :func:`frictionlab.simulate` does for ``None``; a preset name
gives it that preset's values, so ``[plant]`` overrides and scale factors
become a model mismatch (the scenarios of docs/scenarios.md §f.2). An explicit ``[controller] J``
wins over either. ``open_loop`` takes the :class:`~frictionlab.Signal` fields
and ``sampled`` of :class:`~frictionlab.controllers.OpenLoop` instead of gains.

Every problem raises ``ValueError`` with one line naming the section and key:
an unknown section or key (listing the allowed ones), a wrong type, or a value
the package's own validation rejects, e.g. ``[plant] LuGreParams.sigma0 =
-1.0: bristle stiffness must be > 0``.

Examples
--------
>>> cfg = from_dict({"controller": {"type": "smc", "k1": 30.0},
...                  "simulation": {"duration": 0.4}})
>>> cfg.controller.k1, cfg.duration
(30.0, 0.4)
>>> r = simulate(**cfg.simulate_kwargs())
>>> r.n_samples
100
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import typing

from .controllers import PID, SMC, OpenLoop
from .observers import LuGreObserver
from .rfnn import INPUTS, RFNN
from .robust import AdaptiveBound
from .params import PRESETS, ActuatorParams, LuGreParams, PlantParams, SensorParams
from .signals import PAPER_REFERENCE, Reference, Signal, ramp, sine, step
from ._validate import flag, integer, is_real, to_float
from .simulate import run_length, simulate

__all__ = ["SimulationConfig", "load", "from_dict", "SECTIONS", "CONTROLLER_TYPES",
           "REFERENCE_TYPES"]

#: The sections a config may have.
SECTIONS = ("plant", "controller", "reference", "disturbance", "sensor", "actuator",
            "simulation")
#: ``[controller] type`` → the settings class it builds.
CONTROLLER_TYPES = {"smc": SMC, "smc_ob": SMC, "smc_rfns": SMC, "pid": PID,
                    "open_loop": OpenLoop}
#: ``[controller] type`` → the sub-tables it accepts.
_CONTROLLER_PARTS = {"smc": (), "smc_ob": ("observer",), "smc_rfns": ("observer", "rfnn", "bound"),
                     "pid": ("observer",), "open_loop": ()}
#: ``[reference] type`` → the function that builds it.
REFERENCE_TYPES = {"sine": sine, "step": step, "ramp": ramp}

_DEFAULTS = {name: p.default for name, p in inspect.signature(simulate).parameters.items()}


def _passes(check, value) -> bool:
    """True when a frictionlab._validate checker accepts ``value``."""
    try:
        check("", "", value)
    except ValueError:
        return False
    return True


#: Field type → (what the TOML value must be, its test).
_TYPES = {
    bool: ("a boolean (true or false)", lambda v: _passes(flag, v)),
    int: ("an integer", lambda v: _passes(integer, v)),
    float: ("a number", is_real),
    str: ("a string", lambda v: isinstance(v, str)),
    tuple: ("an array of numbers", lambda v: isinstance(v, list) and all(map(is_real, v))),
}


@dataclasses.dataclass(frozen=True)
class SimulationConfig:
    """A validated simulation config: everything :func:`frictionlab.simulate` needs.

    Attributes
    ----------
    plant : PlantParams
        The simulated (true) plant.
    controller : SMC, PID or OpenLoop
        The controller settings.
    reference : Reference
    disturbance : Signal
        Load torque τ_d(t), N·m.
    sensor : SensorParams
    actuator : ActuatorParams
    duration, T : float
        Simulated time and sample period, s.
    substeps : int
        Integrator sub-steps per sample.
    x0 : tuple of float
        Initial (θ, ω, z).
    window : (float, float) or None
        Metrics window (t_start, t_end), s; ``None`` is the whole run.
    title : str
        Free text from the config.
    source : dict
        The config as parsed from TOML (echoed into ``metrics.json``).
    """

    plant: PlantParams
    controller: object
    reference: Reference
    disturbance: Signal
    sensor: SensorParams
    actuator: ActuatorParams
    duration: float
    T: float
    substeps: int
    x0: tuple
    window: tuple | None
    title: str
    source: dict

    def simulate_kwargs(self) -> dict:
        """Keyword arguments for :func:`frictionlab.simulate` (all but ``progress``)."""
        return {"plant": self.plant, "controller": self.controller,
                "reference": self.reference, "disturbance": self.disturbance,
                "sensor": self.sensor, "actuator": self.actuator, "duration": self.duration,
                "T": self.T, "substeps": self.substeps, "x0": self.x0}


def _toml():
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        try:
            import tomli as tomllib
        except ModuleNotFoundError:
            raise ModuleNotFoundError("reading TOML configs on Python 3.10 needs the 'tomli' "
                                      "package: pip install tomli") from None
    return tomllib


def load(path) -> SimulationConfig:
    """Read and validate a TOML config file.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    SimulationConfig

    Raises
    ------
    OSError
        The file cannot be read.
    ValueError
        Invalid TOML or an invalid config; the message starts with the path.
    """
    toml = _toml()
    with open(path, "rb") as f:
        try:
            data = toml.load(f)
        except toml.TOMLDecodeError as exc:
            raise ValueError(f"{path}: invalid TOML: {exc}") from None
        except UnicodeDecodeError:
            raise ValueError(f"{path}: not a UTF-8 text file") from None
    try:
        return from_dict(data)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


def from_dict(data: dict) -> SimulationConfig:
    """Validate a parsed config (the dict ``tomllib`` returns).

    Parameters
    ----------
    data : dict

    Returns
    -------
    SimulationConfig
    """
    top = _values("", data, {"title": str}, subtables=SECTIONS)
    if "controller" not in data:
        raise ValueError(f"missing section [controller] (type: {_names(CONTROLLER_TYPES)})")
    plant = _plant(data.get("plant", {}))
    sim = _simulation(data.get("simulation", {}))
    return SimulationConfig(
        plant=plant, controller=_controller(data["controller"]),
        reference=_reference(data.get("reference")),
        disturbance=_build("disturbance", Signal, **_values("disturbance", data.get(
            "disturbance", {}), _schema(Signal))),
        sensor=_sensor(data.get("sensor", {})),
        actuator=_build("actuator", ActuatorParams, **_values("actuator", data.get(
            "actuator", {}), _schema(ActuatorParams))),
        title=top.get("title", ""), source=data, **sim)


# -- helpers: structure, types, errors -------------------------------------------------------

def _names(options) -> str:
    return ", ".join(sorted(options))


def _schema(cls, exclude=()) -> dict:
    """Field name → plain type (``X | None`` → X) of a dataclass or function."""
    if dataclasses.is_dataclass(cls):
        names = [f.name for f in dataclasses.fields(cls)]
    else:
        names = list(inspect.signature(cls).parameters)
    hints = typing.get_type_hints(cls)
    schema = {}
    for name in names:
        if name not in exclude:
            args = [a for a in typing.get_args(hints[name]) if a is not type(None)]
            schema[name] = args[0] if args else hints[name]
    return schema


def _at(section: str) -> str:
    """Message prefix naming a section ("" at the top level)."""
    return f"[{section}] " if section else ""


def _table(section: str, value) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"[{section}] must be a table, not {type(value).__name__} {value!r}")
    return value


def _keys(section: str, table: dict, keys, subtables=()) -> dict:
    """Check that ``table`` only has ``keys`` and ``subtables`` (each a table); return the keys."""
    prefix = section + "." if section else ""
    for key, value in table.items():
        if key in subtables:
            _table(prefix + key, value)
        elif key not in keys:
            listing = sorted(keys) + [f"[{prefix}{sub}]" for sub in sorted(subtables)]
            what = "section or key" if not section else "key"
            raise ValueError(f"{_at(section)}unknown {what} {key!r}; allowed: "
                             f"{', '.join(listing)}")
    return {k: v for k, v in table.items() if k in keys}


def _coerce(section: str, key: str, value, kind):
    """Check a TOML value against a field type; numbers become float, arrays tuples.

    A TOML integer beyond the float range (TOML integers are unbounded in ``tomllib``)
    is refused naming the key, as every other bad value."""
    what, ok = _TYPES[kind]
    if not ok(value):
        raise ValueError(f"{_at(section)}{key} = {value!r}: must be {what}")
    if kind is float:
        return to_float(f"{_at(section)}{key}", value)
    if kind is tuple:
        return tuple(to_float(f"{_at(section)}{key}[{i}]", v) for i, v in enumerate(value))
    return value


def _values(section: str, table: dict, schema: dict, extra=(), subtables=()) -> dict:
    """Check keys (``schema`` plus ``extra``) and coerce the schema's values to their types."""
    plain = _keys(section, table, set(schema) | set(extra), subtables)
    return {k: _coerce(section, k, v, schema[k]) if k in schema else v
            for k, v in plain.items()}


def _build(section: str, factory, *args, **kwargs):
    """Call a constructor; prefix its ``ValueError`` with the section, and refuse a call
    that lacks a required key by name (a TypeError of the call would not say which)."""
    params = list(inspect.signature(factory).parameters.values())[len(args):]
    missing = [p.name for p in params if p.default is p.empty and p.name not in kwargs
               and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    if missing:
        raise ValueError(f"[{section}] missing key {missing[0]!r}")
    try:
        return factory(*args, **kwargs)
    except ValueError as exc:
        raise ValueError(f"[{section}] {exc}") from None


def _choice(section: str, key: str, table: dict, options, default: str | None = None) -> str:
    """The string ``table[key]``, one of ``options``; ``default`` if absent (None: required)."""
    if key not in table:
        if default is not None:
            return default
        raise ValueError(f"[{section}] missing key {key!r} (one of: {_names(options)})")
    value = _coerce(section, key, table[key], str)
    if value not in options:
        raise ValueError(f"[{section}] {key} = {value!r}: unknown; choose one of: "
                         f"{_names(options)}")
    return value


# -- sections ---------------------------------------------------------------------------------

_FRICTION = _schema(LuGreParams)
_SCALABLE = {"J": float, **{k: t for k, t in _FRICTION.items() if t is float}}


def _plant(table: dict) -> PlantParams:
    """The simulated plant: a preset, then overrides, then scale factors."""
    plant_fields = _schema(PlantParams, exclude=("friction",))
    values = _values("plant", table, {**plant_fields, **_FRICTION}, extra=("preset",),
                     subtables=("scale",))
    base = PRESETS[_choice("plant", "preset", table, PRESETS, default="table1_corrected")]
    values.pop("preset", None)
    friction = {k: values.pop(k) for k in list(values) if k in _FRICTION}
    plant = _build("plant", base.replace, friction=_build(
        "plant", base.friction.replace, **friction), **values)
    factors = _values("plant.scale", table.get("scale", {}), _SCALABLE)
    if "J" in factors:
        plant = _build("plant.scale", plant.scaled, J=factors.pop("J"))
    return _build("plant.scale", plant.with_friction, **factors)


def _controller(table: dict):
    kind = _choice("controller", "type", table, CONTROLLER_TYPES)
    cls = CONTROLLER_TYPES[kind]
    if cls is OpenLoop:
        values = _values("controller", table, {**_schema(Signal), "sampled": bool},
                         extra=("type",))
        del values["type"]
        sampled = values.pop("sampled", True)
        return _build("controller", OpenLoop, _build("controller", Signal, **values), sampled)
    parts = _CONTROLLER_PARTS[kind]
    values = _values("controller", table, _schema(cls, exclude=("observer", "rfnn", "bound")),
                     extra=("type", "nominal"), subtables=parts)
    del values["type"]
    nominal = PRESETS.get(_choice("controller", "nominal", table, ("plant", *PRESETS),
                                  default="plant"))  # None for "plant": the simulated one
    values.pop("nominal", None)
    if cls is SMC and nominal is not None:
        values.setdefault("J", nominal.J)
    if "observer" in table or kind in ("smc_ob", "smc_rfns"):
        values["observer"] = _observer(table.get("observer", {}), nominal,
                                       adaptive=kind != "pid")
    if kind == "smc_rfns":
        values["rfnn"] = _rfnn(table.get("rfnn", {}))
        values["bound"] = _build("controller.bound", AdaptiveBound, **_values(
            "controller.bound", table.get("bound", {}), _schema(AdaptiveBound)))
    return _build("controller", cls, **values)


def _observer(table: dict, nominal: PlantParams | None, adaptive: bool) -> LuGreObserver:
    """``[controller.observer]``; SMC_OB's adaptive defaults unless ``adaptive`` is False."""
    obs = _values("controller.observer", table, _schema(LuGreObserver, exclude=("nominal",)))
    if adaptive:
        obs.setdefault("eta", (10.0, 0.1, 10.0))
        obs.setdefault("k", 3.0 if obs.get("law", "paper") == "psv" else 0.0)
    return _build("controller.observer", LuGreObserver,
                  nominal=nominal.friction if nominal else None, **obs)


def _rfnn(table: dict) -> RFNN:
    """``[controller.rfnn]``: RFNN fields; ``inputs`` is an array of two strings."""
    table = dict(_table("controller.rfnn", table))
    inputs = table.pop("inputs", None)
    values = _values("controller.rfnn", table, _schema(RFNN, exclude=("inputs",)))
    if inputs is not None:
        if not (isinstance(inputs, list) and tuple(inputs) in INPUTS):
            raise ValueError(f"[controller.rfnn] inputs = {inputs!r}: choose one of "
                             f"{[list(k) for k in INPUTS]}")
        values["inputs"] = tuple(inputs)
    return _build("controller.rfnn", RFNN, **values)


def _reference(table: dict | None) -> Reference:
    if table is None:
        return PAPER_REFERENCE
    kind = _choice("reference", "type", table, REFERENCE_TYPES)
    func = REFERENCE_TYPES[kind]
    values = _values("reference", table, _schema(func), extra=("type",))
    del values["type"]
    return _build("reference", func, **values)


def _sensor(table: dict) -> SensorParams:
    values = _values("sensor", table, _schema(SensorParams))
    if values.get("seed", 0) < 0:
        raise ValueError(f"[sensor] seed = {values['seed']!r}: must be >= 0")
    return _build("sensor", SensorParams, **values)


def _simulation(table: dict) -> dict:
    schema = {"duration": float, "T": float, "substeps": int, "x0": tuple, "window": tuple}
    values = _values("simulation", table, schema)
    sim = {name: values.get(name, _DEFAULTS[name]) for name in ("duration", "T", "substeps")}
    for name in ("duration", "T"):
        if not (math.isfinite(sim[name]) and sim[name] > 0):
            raise ValueError(f"[simulation] {name} = {sim[name]!r}: must be > 0 s")
    if sim["substeps"] < 1:
        raise ValueError(f"[simulation] substeps = {sim['substeps']!r}: must be >= 1")
    try:
        run_length(sim["duration"], sim["T"], sim["substeps"])
    except ValueError as exc:
        raise ValueError(f"[simulation] {exc}") from None
    sim["x0"] = values.get("x0", tuple(_DEFAULTS["x0"]))
    if len(sim["x0"]) != 3 or not all(map(math.isfinite, sim["x0"])):
        raise ValueError(f"[simulation] x0 = {list(sim['x0'])!r}: must be three finite "
                         "numbers [theta, omega, z]")
    window = values.get("window")
    if window is not None and not (len(window) == 2 and 0 <= window[0] <= window[1]
                                   and window[0] <= sim["duration"]):
        raise ValueError(f"[simulation] window = {list(window)!r}: must be [t_start, t_end] "
                         f"with 0 <= t_start <= t_end and t_start <= duration "
                         f"({sim['duration']:g} s)")
    sim["window"] = window
    return sim
