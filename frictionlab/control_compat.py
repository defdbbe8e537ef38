"""Bridge to python-control: the servo plant as a ``control.NonlinearIOSystem``.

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

from ._validate import to_float
from .friction import lugre_z_steady, steady_state_force
from .params import PlantParams
from .plant import rhs

__all__ = ["PARAMETER_NAMES", "plant_to_params", "params_to_plant", "to_nonlinear_iosystem",
           "operating_point", "linearize"]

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
    cache = {"key": None, "plant": plant}

    def plant_for(params: dict) -> PlantParams:
        # python-control passes the merged parameter dict on every call; build
        # (and validate) a PlantParams only when the values change.
        key = tuple(sorted(params.items()))
        if key != cache["key"]:
            cache["plant"], cache["key"] = params_to_plant(params, plant), key
        return cache["plant"]

    def update(t, x, u, params):
        return rhs(t, x, u, plant_for(params))

    def output(t, x, u, params):
        return x[:2]

    return control.nlsys(update, output, name=name, states=["theta", "omega", "z"],
                         inputs=["u"], outputs=["theta", "omega"],
                         params=plant_to_params(plant))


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
