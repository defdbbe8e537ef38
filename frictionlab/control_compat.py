"""Bridge to python-control: the servo plant and every controller as ``NonlinearIOSystem``.

The plant's right-hand side :func:`frictionlab.plant.rhs` already has
python-control's ``f(t, x, u, params)`` form; this module wraps it with named
signals and with the plant's values as python-control *parameters*, so that
``input_output_response``, ``linearize``, ``interconnect`` and the frequency
tools work on the same equations the simulator integrates.

==========  ======  =======  =================================================
signal      kind    unit     meaning
==========  ======  =======  =================================================
``theta``   state   rad      shaft angle θ (also output 0)
``omega``   state   rad/s    angular velocity ω (also output 1)
``z``       state   rad      mean bristle deflection of the LuGre model
``u``       input   N·m      net torque on the shaft, u − τ_d(t) (+ any drive)
==========  ======  =======  =================================================

Parameters (``sys.params``, overridable per call with ``params={...}``):
``J``, ``spring`` and the LuGre values ``sigma0``, ``sigma1``, ``sigma2``,
``Fc``, ``Fs``, ``vs``, in the units of :mod:`frictionlab.params`. Overridden
values are validated like any :class:`~frictionlab.params.PlantParams`.

Open loop versus closed loop
----------------------------
``control.input_output_response`` integrates with an adaptive ``solve_ivp``
and linearly interpolates the input between its time points. That is the
right tool for a smooth open-loop input, and ``tests/test_control_compat.py``
shows it agreeing with :func:`frictionlab.simulate` to about 1e-6 rad on a
4-s sine drive. The closed loop is sampled-data (a 4-ms controller with a
held output), which is why :func:`frictionlab.simulate` uses a fixed-step
runner instead: see the module docstring of :mod:`frictionlab.simulate`.

Controllers and the closed loop
-------------------------------
:func:`controller_to_iosystem` exports every controller — the built-in ``SMC``,
``SMC_OB``, ``SMC_RFNS``, ``PID`` (with or without its observer) and ``OpenLoop``, and
the baselines :class:`~frictionlab.baselines.PIDFeedForward` and
:class:`~frictionlab.baselines.SMCDisturbanceObserver` — as a *discrete-time*
``NonlinearIOSystem`` with ``dt = T``: inputs the measured ``theta``, ``omega`` and the
reference ``theta_d``, ``omega_d``, ``omega_d_dot``; outputs ``u`` and the controller's
channels (``e``, ``s``, ``zhat``, …, as :func:`frictionlab.simulate` records them); states
every number the controller carries from one sample to the next (ẑ and the estimates
μ̂, Ŵ, Ê, an integral, …, named). Its update and output are one step of the controller's
Python twin (``stepper(T)``), so the exported system computes what ``simulate`` computes.

python-control interconnects systems of one timebase only, and the plant is continuous.
The closed loop is therefore built with the plant *discretised* by
:func:`to_discrete_iosystem`: its update integrates the continuous plant over one sample
with the torque held (zero-order hold), by the same hybrid exp-z/RK4 sub-steps as
``simulate`` (docs/integrator.md), so it is exact at the sampling instants to that
integrator's accuracy. Named signals connect themselves (the example of
:func:`controller_to_iosystem`). With the measured θ, ω taken straight from the plant's
outputs the loop has an ideal sensor (``SensorParams(ideal=True)`` in ``simulate``);
``tests/test_control_compat.py`` runs it for every controller and finds it equal to
:func:`frictionlab.simulate` to rounding (≤ 1e-9 rad; the bridge's open-loop bound is
3e-6 rad).

Linearisation
-------------
LuGre is not differentiable at ω = 0 when z ≠ 0 (the ``|ω|`` in
``z' = ω − σ0 |ω| z / S(ω)``). :func:`linearize` therefore uses only the
operating points where it is smooth: a steady slide at ω0 ≠ 0 with the bristle
at its steady deflection, or rest with a relaxed bristle (ω0 = 0, z = 0), where
the model reduces to the *pre-sliding* spring–damper
``J θ'' = u − σ0 z − (σ1 + σ2) ω``, ``z' = ω``.

Examples
--------
>>> import numpy as np, control as ct
>>> from frictionlab import TABLE1_CORRECTED
>>> from frictionlab.control_compat import to_nonlinear_iosystem, linearize
>>> sys = to_nonlinear_iosystem(TABLE1_CORRECTED)
>>> t = np.linspace(0.0, 1.0, 1001)
>>> resp = ct.input_output_response(sys, t, 0.02 * np.sin(np.pi * t))
>>> resp.outputs.shape
(2, 1001)
>>> lin = linearize(TABLE1_CORRECTED)           # pre-sliding at rest
>>> round(float(np.sqrt(-lin.A[1, 2])), 1)      # sqrt(σ0/J), rad/s
30.2
"""

from __future__ import annotations

import math

try:
    import control
except ImportError as exc:  # pragma: no cover - only without the optional dependency
    raise ImportError("frictionlab.control_compat needs python-control: "
                      "pip install 'frictionlab[control]'") from exc

import numpy as np

from ._validate import integer, real, to_float
from .baselines import PIDFeedForward, SMCDisturbanceObserver
from .controllers import PID, SMC, Measurement, prepare
from .friction import lugre_z_steady, steady_state_force
from .params import ActuatorParams, PlantParams
from .plant import Actuator, advance, rhs
from .signals import PAPER_REFERENCE, Reference, Signal

__all__ = ["PARAMETER_NAMES", "REFERENCE_INPUTS", "plant_to_params", "params_to_plant",
           "to_nonlinear_iosystem", "to_discrete_iosystem", "controller_to_iosystem",
           "operating_point", "linearize"]

#: The exported controllers' reference inputs (their measured inputs are theta, omega).
REFERENCE_INPUTS = ("theta_d", "omega_d", "omega_d_dot")
_ZERO = Signal()

_PLANT_FIELDS = ("J", "spring")
_FRICTION_FIELDS = ("sigma0", "sigma1", "sigma2", "Fc", "Fs", "vs")
#: Names of the python-control parameters of the exported plant.
PARAMETER_NAMES = _PLANT_FIELDS + _FRICTION_FIELDS


def plant_to_params(plant: PlantParams) -> dict:
    """The plant's values as a flat python-control parameter dict.

    Parameters
    ----------
    plant : PlantParams

    Returns
    -------
    dict
        ``{name: value}`` for every name in :data:`PARAMETER_NAMES`.
    """
    values = {name: getattr(plant, name) for name in _PLANT_FIELDS}
    values.update({name: getattr(plant.friction, name) for name in _FRICTION_FIELDS})
    return values


def params_to_plant(params: dict, base: PlantParams) -> PlantParams:
    """A :class:`PlantParams` from a parameter dict; names it lacks keep ``base``'s values.

    Parameters
    ----------
    params : dict
        Values by the names of :data:`PARAMETER_NAMES`.
    base : PlantParams
        Supplies missing values, ``kind`` and ``allow_inverse_stribeck``.

    Returns
    -------
    PlantParams
        Validated; a bad value raises ``ValueError`` naming the field.
    """
    unknown = sorted(set(params) - set(PARAMETER_NAMES))
    if unknown:
        raise ValueError(f"unknown plant parameter(s) {unknown}; "
                         f"allowed: {', '.join(PARAMETER_NAMES)}")
    friction = base.friction.replace(
        **{name: params[name] for name in _FRICTION_FIELDS if name in params})
    return base.replace(friction=friction,
                        **{name: params[name] for name in _PLANT_FIELDS if name in params})


def to_nonlinear_iosystem(plant: PlantParams, name: str = "servo") -> "control.NonlinearIOSystem":
    """Export the plant as a python-control ``NonlinearIOSystem``.

    Parameters
    ----------
    plant : PlantParams
        The plant; its values become the system's default parameters.
    name : str
        The system's name in interconnections.

    Returns
    -------
    control.NonlinearIOSystem
        States (theta, omega, z), input u (net torque, N·m), outputs
        (theta, omega); see the module docstring for units and parameters.
    """
    if not isinstance(plant, PlantParams):
        raise ValueError(f"to_nonlinear_iosystem: plant = {plant!r} must be a PlantParams")
    plant_for = _plant_cache(plant)     # python-control passes the merged dict every call

    def update(t, x, u, params):
        return rhs(t, x, u, plant_for(params))

    def output(t, x, u, params):
        return x[:2]

    return control.nlsys(update, output, name=name, states=["theta", "omega", "z"],
                         inputs=["u"], outputs=["theta", "omega"],
                         params=plant_to_params(plant))


def _plant_cache(plant: PlantParams):
    """``plant_for(params)``: the PlantParams of python-control's merged parameter dict,
    built (and validated) only when the values change."""
    cache = {"key": None, "plant": plant}

    def plant_for(params: dict) -> PlantParams:
        key = tuple(sorted(params.items()))
        if key != cache["key"]:
            cache["plant"], cache["key"] = params_to_plant(params, plant), key
        return cache["plant"]

    return plant_for


def to_discrete_iosystem(plant: PlantParams, T: float = 0.004, substeps: int = 10, *,
                         actuator: ActuatorParams | None = None, disturbance: Signal = _ZERO,
                         name: str = "servo") -> "control.NonlinearIOSystem":
    """The plant sampled with a zero-order hold: a discrete-time ``NonlinearIOSystem``, dt = T.

    Its update is :func:`frictionlab.plant.advance`: the continuous plant integrated over
    one sample with the input held, by the hybrid exp-z/RK4 scheme of ``simulate`` with
    ``substeps`` sub-steps (docs/integrator.md), so the state at the sampling instants is
    the continuous plant's to that scheme's accuracy. This is the plant to interconnect
    with :func:`controller_to_iosystem`'s controllers (python-control joins systems of
    one timebase only).

    Parameters
    ----------
    plant : PlantParams
        Its values become the system's parameters (as in :func:`to_nonlinear_iosystem`).
    T : float
        Sample period, s (> 0).
    substeps : int
        Integrator sub-steps per sample (≥ 1).
    actuator : ActuatorParams, optional
        Saturates (and quantises) the torque request as in ``simulate``; None applies the
        input as it is.
    disturbance : Signal
        Load torque τ_d(t), N·m, evaluated at every sub-step stage.
    name : str
        The system's name in interconnections.

    Returns
    -------
    control.NonlinearIOSystem
        dt = T; states (theta, omega, z) at t_k, input u (torque request, N·m, held over
        the sample), outputs (theta, omega).
    """
    if not isinstance(plant, PlantParams):
        raise ValueError(f"to_discrete_iosystem: plant = {plant!r} must be a PlantParams")
    T = real("to_discrete_iosystem", "T", T)
    if not T > 0:
        raise ValueError(f"to_discrete_iosystem: T = {T!r}: sample period must be > 0 s")
    substeps = integer("to_discrete_iosystem", "substeps", substeps)
    if substeps < 1:
        raise ValueError(f"to_discrete_iosystem: substeps = {substeps!r}: must be >= 1")
    if actuator is not None and not isinstance(actuator, ActuatorParams):
        raise ValueError(f"to_discrete_iosystem: actuator = {actuator!r} must be an "
                         "ActuatorParams or None")
    if not isinstance(disturbance, Signal):
        raise ValueError(f"to_discrete_iosystem: disturbance = {disturbance!r} must be a Signal")
    plant_for = _plant_cache(plant)
    apply = Actuator(actuator).apply if actuator is not None else float

    def update(t, x, u, params):
        return advance(plant_for(params), (float(x[0]), float(x[1]), float(x[2])),
                       apply(float(u[0])), float(t), T, substeps, _ZERO, disturbance)

    def output(t, x, u, params):
        return x[:2]

    return control.nlsys(update, output, name=name, states=["theta", "omega", "z"],
                         inputs=["u"], outputs=["theta", "omega"], dt=T,
                         params=plant_to_params(plant))


class _Carried:
    """The numbers a controller's stepper carries from one sample to the next, as one
    vector: ``names``, ``read()`` and ``load(x)`` (an OpenLoop carries none).

    Each slot is (name, owner, attribute, index): ``owner.attribute[index...]``. An
    attribute that starts as None (no previous sample yet) gets a second slot
    ``<name>_set``, 0 until the attribute holds a number.
    """

    def __init__(self, controller, stepper):
        self.slots, self.optional = [], []
        if isinstance(controller, SMC):
            self._observer(stepper.obs)
            if stepper.net:
                self._rfnn(stepper.net)
                if controller.rfnn.inputs[0] == "s":
                    self._optional(stepper, "s_prev", "s_prev")      # the RFNN's s input
            if stepper.bound:
                self._add("E_hat", stepper.bound, "E")
        elif isinstance(controller, PID):
            self._add("integral", stepper, "integral")
            self._observer(stepper.obs)
        elif isinstance(controller, PIDFeedForward):
            self._add("integral", stepper, "integral")
        elif isinstance(controller, SMCDisturbanceObserver):
            self._add("d_hat", stepper, "d_hat")
            self._optional(stepper, "u_prev", "u_prev")
            self._add("omega_prev", stepper, "omega_prev")
        self.names = [slot[0] for slot in self.slots]

    def _add(self, name, owner, attribute, *index):
        self.slots.append((name, owner, attribute, index))

    def _optional(self, owner, name, attribute):
        self._add(name, owner, attribute)
        self._add(f"{name}_set", owner, attribute)
        self.optional.append(len(self.slots) - 2)

    def _observer(self, obs):
        if obs is not None:                   # docs/algorithms.md §c.3: ẑ_k and μ̂_k
            for name, attribute in (("zhat", "zhat"), ("mu0_hat", "mu0"),
                                    ("mu1_hat", "mu1"), ("mu2_hat", "mu2")):
                self._add(name, obs, attribute)

    def _rfnn(self, net):                     # docs/algorithms.md §c.4: O, Ŵ (+ structure)
        settings = net.settings
        for i in range(2):
            self._add(f"O_{i}", net, "O", i)
        for j in range(settings.n_rules):
            self._add(f"W_{j}", net, "W", j)
        if settings.learns_structure:
            for i in range(2):
                self._add(f"r_{i}", net, "r", i)
                for j in range(len(settings.means)):
                    self._add(f"m_{i}_{j}", net, "m", i, j)
                    self._add(f"sigma_{i}_{j}", net, "sig", i, j)

    @staticmethod
    def _get(owner, attribute, index):
        value = getattr(owner, attribute)
        for i in index:
            value = value[i]
        return value

    def read(self) -> list:
        values = [self._get(owner, a, index) for _, owner, a, index in self.slots]
        for i in self.optional:               # value, then its flag
            values[i], values[i + 1] = ((0.0, 0.0) if values[i] is None
                                        else (values[i], 1.0))
        return [float(v) for v in values]

    def load(self, x) -> None:
        flags = {i + 1 for i in self.optional}
        for k, (_, owner, attribute, index) in enumerate(self.slots):
            if k in flags:
                continue
            value = float(x[k])
            if k in self.optional and x[k + 1] == 0.0:
                value = None
            if index:
                container = self._get(owner, attribute, index[:-1])
                container[index[-1]] = value
            else:
                setattr(owner, attribute, value)


def controller_to_iosystem(controller, plant: PlantParams, T: float = 0.004,
                           reference: Reference = PAPER_REFERENCE, *,
                           name: str | None = None) -> "control.NonlinearIOSystem":
    """Export a controller as a discrete-time ``NonlinearIOSystem`` with dt = T.

    Parameters
    ----------
    controller
        A built-in controller (``SMC``, ``SMC_OB(...)``, ``SMC_RFNS(...)``, ``PID``,
        ``OpenLoop``) or a :mod:`frictionlab.baselines` controller (whose own ``T`` must
        equal ``T``).
    plant : PlantParams
        Fills the nominal values a built-in leaves as None, as ``simulate`` does.
    T : float
        Sample period, s: the system's dt.
    reference : Reference
        Sets the RFNN's input scaling, as in ``simulate`` (only SMC_RFNS reads it); the
        reference itself enters through the inputs.
    name : str, optional
        The system's name (default: the controller's class name).

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``theta``, ``omega`` (measured, rad and rad/s) and :data:`REFERENCE_INPUTS`;
        outputs ``u`` (N·m) and the controller's channels (list them among an
        interconnection's outputs, or its ``ignore_outputs``, or python-control warns that
        they are unused); states the numbers it carries between samples (see the module
        docstring), starting from ``reset()``'s values: ``system.initial_state`` holds them
        (the controller's part of the ``X0`` of ``input_output_response``).

    Raises
    ------
    ValueError
        A controller whose state is not known (another controller-protocol object), a
        baseline built for another T, or a bad T.

    Examples
    --------
    The closed loop of SMC_OB with an ideal sensor, 2 s of the paper's reference:

    >>> import numpy as np, control as ct, frictionlab as fl
    >>> P, T = fl.TABLE1_CORRECTED, 0.004
    >>> plant = to_discrete_iosystem(P, T)
    >>> smc = controller_to_iosystem(fl.SMC_OB(), P, T)
    >>> smc.state_labels
    ['zhat', 'mu0_hat', 'mu1_hat', 'mu2_hat']
    >>> loop = ct.interconnect([plant, smc], inputs=list(REFERENCE_INPUTS),
    ...                        outputs=["theta", "u", *smc.output_labels[1:]])
    >>> t = np.arange(501) * T
    >>> reference = np.array([fl.PAPER_REFERENCE(tk) for tk in t]).T
    >>> resp = ct.input_output_response(loop, t, reference, [0, 0, 0, *smc.initial_state])
    >>> r = fl.simulate(P, fl.SMC_OB(), duration=2.0, sensor=fl.SensorParams(ideal=True))
    >>> bool(np.abs(resp.outputs[0] - r.theta).max() <= 1e-9)
    True
    """
    T = real("controller_to_iosystem", "T", T)
    if not T > 0:
        raise ValueError(f"controller_to_iosystem: T = {T!r}: sample period must be > 0 s")
    if not isinstance(plant, PlantParams):
        raise ValueError(f"controller_to_iosystem: plant = {plant!r} must be a PlantParams")
    if isinstance(controller, (PIDFeedForward, SMCDisturbanceObserver)) and controller.T != T:
        raise ValueError(f"controller_to_iosystem: the controller was built for T = "
                         f"{controller.T!r} s, not T = {T!r} s")
    bound, builtin = prepare(controller, plant, reference, caller="controller_to_iosystem")
    if not (builtin or isinstance(bound, (PIDFeedForward, SMCDisturbanceObserver))):
        raise ValueError(f"controller_to_iosystem: controller = {controller!r}: choose a "
                         "built-in controller (SMC, SMC_OB, SMC_RFNS, PID, OpenLoop) or a "
                         "frictionlab.baselines controller; the state of another "
                         "controller-protocol object is not known")
    if builtin:
        stepper = bound.stepper(T)
    else:
        import copy

        stepper = copy.deepcopy(bound)            # the caller's object keeps its own state
    stepper.reset()
    carried = _Carried(bound, stepper)
    channel_names = tuple(getattr(stepper, "channel_names", ()))
    x0 = carried.read()
    last = {"key": None}

    def step(t, x, u):
        # python-control evaluates the output (several times, in its fixed-point search of
        # an interconnection) and the update at the same (t, x, u): one controller step
        key = (float(t), tuple(np.asarray(x, float)), tuple(np.asarray(u, float)))
        if key != last["key"]:
            carried.load(x)
            u_k = stepper.step(float(t), Measurement(*map(float, u)))
            values = stepper.channels() if channel_names else ()
            last.update(key=key, y=np.array([u_k, *values], float), x=np.array(carried.read()))
        return last

    def update(t, x, u, params):
        return step(t, x, u)["x"]

    def output(t, x, u, params):
        return step(t, x, u)["y"]

    system = control.nlsys(update, output, name=name or type(controller).__name__,
                           states=carried.names or 0, inputs=["theta", "omega",
                                                              *REFERENCE_INPUTS],
                           outputs=["u", *channel_names], dt=T)
    system.initial_state = np.array(x0)
    return system


def operating_point(plant: PlantParams, omega0: float = 0.0) -> tuple[list, float]:
    """A steady operating point at velocity ω0 where the plant is differentiable.

    Parameters
    ----------
    plant : PlantParams
    omega0 : float
        Steady velocity, rad/s. ω0 = 0 gives rest with a relaxed bristle.

    Returns
    -------
    x0 : list of float
        ``[0, ω0, z_ss(ω0)]`` (θ = 0; θ only matters through the spring).
    u0 : float
        The net torque that holds ω0: the steady friction ``sgn(ω0) S(ω0) + σ2 ω0``, N·m.
    """
    omega0 = to_float("operating_point: omega0", omega0)
    if not math.isfinite(omega0):
        raise ValueError(f"operating_point: omega0 = {omega0!r}: must be finite")
    return ([0.0, omega0, lugre_z_steady(omega0, plant.friction)],
            steady_state_force(omega0, plant.friction))


def linearize(plant: PlantParams, omega0: float = 0.0, name: str = "servo") -> "control.StateSpace":
    """Linearise the plant about the steady operating point at ω0.

    Uses python-control's numerical linearisation of
    :func:`to_nonlinear_iosystem` at :func:`operating_point`. Its forward
    difference step is kept below |ω0|/2 and far below the Stribeck velocity,
    so it never crosses the kink at ω = 0 and resolves S(ω).

    Parameters
    ----------
    plant : PlantParams
    omega0 : float
        Steady velocity, rad/s. 0 (default) gives the pre-sliding model
        ``J θ'' = u − σ0 z − (σ1 + σ2) ω``, ``z' = ω`` (see the module docstring).
    name : str
        Name of the exported nonlinear system.

    Returns
    -------
    control.StateSpace
        In deviations from the operating point; states (theta, omega, z),
        input u, outputs (theta, omega).
    """
    x0, u0 = operating_point(plant, omega0)
    eps = 1e-4 * plant.friction.vs
    if omega0 != 0.0:
        eps = min(eps, 0.5 * abs(omega0))
    return to_nonlinear_iosystem(plant, name).linearize(x0, u0, eps=eps, copy_names=True)
