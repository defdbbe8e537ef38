"""The safety layer between any controller and the rig's output.

Every rig (emulated or real) passes each sample through one :class:`SafetyMonitor`:

==================  ============  =============================================  ==============
check               where         rule                                           on violation
==================  ============  =============================================  ==============
command finite      ``write(u)``  u must be a finite number (N·m)                zero, raise
torque limit        ``write(u)``  u clipped to ±``u_max`` N·m (= ±u_max/gain V)  clip
position limit      ``read()``    \\|θ_m\\| ≤ ``theta_max`` rad                    zero, raise
velocity limit      ``run``       \\|ω_m\\| ≤ ``omega_max`` rad/s (estimated)      zero, raise
step watchdog       ``run``       controller step ≤ ``step_budget`` s, at most   zero, raise
                                  ``max_overruns − 1`` overruns in a row
device watchdog     device        a command at least every                       device zeroes
                                  ``device_watchdog`` periods                    its output
soft travel limit   device        no drive further beyond \\|θ\\| = theta_max      device blocks
                                  (retreat allowed)                              that direction
line faults         SerialRig     at most ``line_faults`` bad, lost, repeated    zero, raise
                                  or out-of-order lines and lost device ticks
                                  per run
==================  ============  =============================================  ==============

"zero, raise" means: the rig's output is set to zero first, then a
:class:`~frictionlab.lab.errors.RigSafetyError` is raised whose message names
the limit, its value and the offending value with the sample index and time.
"""

from __future__ import annotations

import dataclasses
import math

from .._validate import integer, real, require, to_float
from ..params import ActuatorParams, _Validated
from .errors import RigSafetyError

__all__ = ["SafetyLimits", "SafetyMonitor"]


@dataclasses.dataclass(frozen=True)
class SafetyLimits(_Validated):
    """Limits the rig enforces on every sample, whatever the controller does.

    Parameters
    ----------
    u_max : float or None
        Torque limit, N·m (> 0): requests are clipped to ±u_max, i.e. the
        voltage to ±u_max/gain V. ``None``: the actuator's own gain·v_max.
    theta_max : float
        Position limit on the measured angle \\|θ_m\\|, rad (> 0; ``inf``: none).
        Default 2π: one revolution either way from where the run started.
    omega_max : float
        Velocity limit on the estimated \\|ω_m\\|, rad/s (> 0; ``inf``: none).
    step_budget : float or None
        Wall-clock time one controller step may take, s (> 0). ``None``: the
        sample period T.
    max_overruns : int
        The run stops when this many consecutive steps exceed the budget (≥ 1).
    device_watchdog : int
        The real device zeroes its output when no command arrives within this
        many sample periods (≥ 1; sent with the ``W`` command, see
        ``docs/rig-protocol.md``).
    line_faults : int
        Budget of a serial rig's line faults per run (≥ 0): bad lines, lost,
        repeated or out-of-order lines, lost device ticks, and host lines the
        device dropped. One more stops the run (``RigProtocolError``, output zeroed).
    """

    u_max: float | None = None
    theta_max: float = 2.0 * math.pi
    omega_max: float = 100.0
    step_budget: float | None = None
    max_overruns: int = 5
    device_watchdog: int = 3
    line_faults: int = 3

    def __post_init__(self):
        owner = "SafetyLimits"
        if self.u_max is not None:
            object.__setattr__(self, "u_max", real(owner, "u_max", self.u_max, allow_inf=True))
            require(self.u_max > 0, owner, "u_max", "torque limit must be > 0 N·m (or None)",
                    self.u_max)
        for name, unit in (("theta_max", "rad"), ("omega_max", "rad/s")):
            value = real(owner, name, getattr(self, name), allow_inf=True)
            require(value > 0, owner, name, f"must be > 0 {unit} (inf: no limit)", value)
            object.__setattr__(self, name, value)
        if self.step_budget is not None:
            object.__setattr__(self, "step_budget", real(owner, "step_budget", self.step_budget))
            require(self.step_budget > 0, owner, "step_budget",
                    "must be > 0 s (or None for the sample period)", self.step_budget)
        for name in ("max_overruns", "device_watchdog"):
            integer(owner, name, getattr(self, name))
            require(getattr(self, name) >= 1, owner, name, "must be an integer >= 1",
                    getattr(self, name))
        integer(owner, "line_faults", self.line_faults)
        require(self.line_faults >= 0, owner, "line_faults", "must be an integer >= 0",
                self.line_faults)
        require(self.device_watchdog <= 1000, owner, "device_watchdog",
                "must be <= 1000 periods (the firmware's limit)", self.device_watchdog)


class SafetyMonitor:
    """The per-run state of the safety layer (consecutive overruns).

    Parameters
    ----------
    limits : SafetyLimits
    actuator : ActuatorParams
        Gives the default torque limit gain·v_max.
    T : float
        Sample period, s (the default step budget).
    """

    def __init__(self, limits: SafetyLimits, actuator: ActuatorParams, T: float):
        self.limits = limits
        self.u_max = actuator.u_max if limits.u_max is None else min(limits.u_max, actuator.u_max)
        self.budget = T if limits.step_budget is None else limits.step_budget
        self.overruns = 0

    def command(self, u, k: int, t: float) -> float:
        """The torque request u (N·m) clipped to ±u_max; a non-finite u raises."""
        try:
            if isinstance(u, (str, bytes, bool)):       # float("0.1") would accept text
                raise TypeError
            u = to_float("u", u)
        except TypeError:
            raise RigSafetyError(f"command refused: u = {u!r} is not a number (sample {k}, "
                                 f"t = {t:.6g} s); output zeroed") from None
        except ValueError as exc:                       # beyond the float range
            raise RigSafetyError(f"command refused: {exc} (sample {k}, t = {t:.6g} s); "
                                 "output zeroed") from None
        if not math.isfinite(u):
            raise RigSafetyError(f"command refused: non-finite torque request u = {u!r} N·m at "
                                 f"sample {k} (t = {t:.6g} s); output zeroed")
        if u > self.u_max:          # only touch u beyond the limit: inside it, bit for bit
            return self.u_max
        if u < -self.u_max:
            return -self.u_max
        return u

    def position(self, theta: float, k: int, t: float) -> None:
        """Raise when \\|θ_m\\| exceeds theta_max (rad)."""
        _limit("position", "theta_max", self.limits.theta_max, "theta_m", theta, "rad", k, t)

    def velocity(self, omega: float, k: int, t: float) -> None:
        """Raise when the estimated \\|ω_m\\| exceeds omega_max (rad/s)."""
        _limit("velocity", "omega_max", self.limits.omega_max, "omega_m", omega, "rad/s", k, t)

    def step_time(self, elapsed: float, k: int, t: float) -> None:
        """Count a controller step of ``elapsed`` s against the budget; raise on too many."""
        if elapsed <= self.budget:
            self.overruns = 0
            return
        self.overruns += 1
        if self.overruns >= self.limits.max_overruns:
            raise RigSafetyError(
                f"watchdog: the controller step took {elapsed * 1e3:.3g} ms > step_budget = "
                f"{self.budget * 1e3:.3g} ms for {self.overruns} samples in a row "
                f"(max_overruns = {self.limits.max_overruns}) at sample {k} (t = {t:.6g} s); "
                "output zeroed")


def _limit(kind: str, name: str, limit: float, channel: str, value: float, unit: str, k: int,
           t: float) -> None:
    """Raise RigSafetyError unless \\|value\\| ≤ limit (a NaN value trips it too)."""
    if not abs(value) <= limit:
        raise RigSafetyError(f"{kind} limit {name} = {limit:g} {unit} exceeded: {channel} = "
                             f"{value:.6g} {unit} at sample {k} (t = {t:.6g} s); output zeroed")
