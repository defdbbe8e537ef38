"""SimRig: the emulated rig — the package's plant, sensor and actuator behind the rig interface.

Each ``read`` advances the plant over one period with the last written torque
held (ZOH) by :func:`frictionlab.plant.advance` (the hybrid exp-z/RK4
integrator of docs/integrator.md §e.1, the readable twin of the kernel's), then latches the
encoder through :class:`frictionlab.plant.Sensor` (quantisation, phase offset,
seeded noise). The actuator's lag (``ActuatorParams.lag``) is the device's own: the torque
the host writes goes through :class:`frictionlab.plant.ActuatorLag` here. Driven by
:meth:`Rig.run` it is the loop of :func:`frictionlab.simulate`, sample by sample, to rounding.

======================  ==========  =====================================
state (``true_state``)  unit        meaning
======================  ==========  =====================================
θ                       rad         shaft angle, + forward
ω                       rad/s       angular velocity
z                       rad         LuGre bristle deflection
======================  ==========  =====================================
"""

from __future__ import annotations

import time

from ..params import TABLE1_CORRECTED, ActuatorParams, PlantParams, SensorParams
from ..plant import ActuatorLag, Sensor, advance
from ..signals import Signal
from .base import Rig
from .safety import SafetyLimits

__all__ = ["SimRig"]

_NO_LOAD = Signal()


class SimRig(Rig):
    """The rig emulator: same interface as :class:`~frictionlab.lab.SerialRig`.

    Parameters
    ----------
    plant : PlantParams
        The emulated (true) plant; built-in controllers are bound to it, as in
        :func:`frictionlab.simulate`.
    sensor : SensorParams
        Encoder counts, phase offset, position noise (std, rad), velocity cut-off.
    actuator : ActuatorParams
        Torque per volt, ±v_max saturation, DAC bits.
    disturbance : Signal
        Load torque τ_d(t), N·m (positive decelerates), evaluated at every
        integrator stage.
    T : float
        Sample period, s.
    substeps : int
        Integrator sub-steps per sample (≥ 1).
    seed : int or None
        Seed of the encoder-noise RNG at the first ``reset`` (None: ``sensor.seed``);
        afterwards only ``reset(seed=...)`` re-seeds it.
    safety : SafetyLimits or None
        The safety layer's limits.
    realtime : bool
        Sleep so that sample k is returned at wall time k·T after ``reset``
        (for demonstrations); False runs as fast as the CPU allows.

    Examples
    --------
    >>> import frictionlab as fl
    >>> from frictionlab.lab import setup
    >>> with setup() as rig:
    ...     r = rig.run(fl.SMC_OB(), duration=0.2)
    >>> r.n_samples
    50
    """

    def __init__(self, plant: PlantParams = TABLE1_CORRECTED, sensor: SensorParams | None = None,
                 actuator: ActuatorParams | None = None, disturbance: Signal = _NO_LOAD,
                 T: float = 0.004, substeps: int = 10, seed: int | None = None,
                 safety: SafetyLimits | None = None, realtime: bool = False):
        sensor = SensorParams() if sensor is None else sensor
        actuator = ActuatorParams() if actuator is None else actuator
        super().__init__(T, sensor, actuator, plant, safety)
        if not isinstance(disturbance, Signal):
            raise ValueError(f"SimRig.disturbance = {disturbance!r}: must be a Signal")
        if isinstance(substeps, bool) or not isinstance(substeps, int) or not (
                1 <= substeps <= 2**31 - 1):
            raise ValueError(f"SimRig.substeps = {substeps!r}: must be an integer >= 1 and "
                             "<= 2**31 - 1 (as simulate's)")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise ValueError(f"SimRig.seed = {seed!r}: must be an integer >= 0 or None")
        self.disturbance, self.substeps, self.realtime = disturbance, substeps, bool(realtime)
        self._seed = sensor.seed if seed is None else seed
        self._encoder = Sensor(sensor, self.T)
        self._lag = ActuatorLag(actuator, self.T)      # the motor's: the host only clips
        self._rng = None
        self._x, self._u, self._wall0 = (0.0, 0.0, 0.0), 0.0, 0.0

    def _reset(self, seed):
        # Gymnasium's rule: the RNG is seeded here only — at the first reset, or when asked
        if seed is not None or self._rng is None:
            import numpy as np

            self._rng = np.random.default_rng(self._seed if seed is None else seed)
        self._x, self._u = (0.0, 0.0, 0.0), 0.0
        self._lag.reset()
        self._wall0 = time.perf_counter()

    def _read(self):
        k = self._k + 1
        if k > 0:                               # the period just ended, u held (ZOH)
            self._x = advance(self.plant, self._x, self._u, (k - 1) * self.T, self.T,
                              self.substeps, load=self.disturbance)
        if self.realtime:
            delay = self._wall0 + k * self.T - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
        std = self.sensor.noise_std
        noise = self._rng.normal(0.0, std) if std else 0.0
        return k * self.T, self._encoder.quantise(self._x[0] + noise)

    def _apply(self, u_applied):
        self._u = self._lag.apply(u_applied)           # held over the coming period
        return self._u

    def _zero(self):
        self._u = 0.0
        self._lag.reset()

    def true_state(self):
        """The emulated plant's (θ, ω, z) at the last sample (rad, rad/s, rad)."""
        return self._x

    def _meta(self):
        return {"disturbance": repr(self.disturbance), "substeps": self.substeps,
                "x0": [0.0, 0.0, 0.0], "seed": self._seed, "realtime": self.realtime}
