"""Both sides of every clamp, limit, saturation and flag, negative and positive.

* the actuator's saturation and DAC rails (``frictionlab/plant.py``, ``io.pxd``) through
  :func:`frictionlab.simulate`, on both backends;
* the PID's conditional-integration anti-windup (``controllers.PID``, ``baselines.PIDFeedForward``)
  at the upper and the lower limit, the SMC's output limit u_max and the observer's clip ±z_max;
* the rig's safety layer (``frictionlab/lab/safety.py``): the torque clip and the position and
  velocity limits on ±;
* the firmware's clamp flag and soft travel limits on the emulated device (``firmware/core``).

References are written here: the clip ±limit, the DAC's codes −2^(b−1) … 2^(b−1) − 1 and the
mirror image. The plant (LuGre friction, the encoder's rounding away from ties, the linear
velocity filter) is odd: a run with the reference −A is the negative of the run with +A, so
a limit or flag that treats one sign differently breaks the mirror. Rounding: the mirrored run
uses the same floating-point operations on negated numbers, so it agrees to 1e-12 relative.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

import frictionlab as fl
from frictionlab._backend import HAVE_EXTENSION
from frictionlab.baselines import PIDFeedForward
from frictionlab.controllers import Measurement
from frictionlab.lab import SafetyLimits, SimRig
from frictionlab.lab.errors import RigSafetyError
from frictionlab.lab.safety import SafetyMonitor
from frictionlab.params import ActuatorParams, TABLE1_CORRECTED

# the emulated device and its raw protocol session (tests/test_firmware.py)
from test_firmware import rigemu, session  # noqa: F401  (pytest fixtures)

T = 0.004
BACKENDS = ["python", pytest.param("kernel", marks=pytest.mark.skipif(
    not HAVE_EXTENSION, reason="compiled kernels not built"))]
MIRROR_RTOL = 1e-12


def _mirror(a, b, scale):
    """b is the mirror image −a (to rounding relative to the run's scale)."""
    return np.allclose(np.asarray(b), -np.asarray(a), rtol=0, atol=MIRROR_RTOL * scale)


# --- actuator: saturation and DAC on both rails ---------------------------------------------

def _applied(u, actuator, backend):
    r = fl.simulate(TABLE1_CORRECTED, fl.OpenLoop(fl.Signal(offset=u)), duration=2 * T,
                    actuator=actuator, backend=backend)
    return r.u_applied[0]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("sign", [-1.0, 1.0])
@pytest.mark.parametrize("factor, clipped", [(0.999, False), (1.0, False), (1.001, True),
                                             (3.0, True)])
def test_actuator_saturates_at_plus_and_minus_u_max(sign, factor, clipped, backend):
    act = ActuatorParams()
    u_max = act.gain * act.v_max                       # 5.208 N·m (docs/scenarios.md §f.1)
    u = sign * factor * u_max
    assert _applied(u, act, backend) == (sign * u_max if clipped else u)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("bits", [4, 12])
def test_dac_rails_are_the_lowest_and_highest_codes(bits, backend):
    act = ActuatorParams(dac_bits=bits)
    lsb = 2 * act.v_max / 2 ** bits
    low, high = -(2 ** (bits - 1)), 2 ** (bits - 1) - 1       # two's-complement codes
    for u, code in ((-1e3, low), (-act.u_max, low), (act.u_max, high), (1e3, high)):
        assert _applied(u, act, backend) == pytest.approx(act.gain * code * lsb, rel=1e-12)
    # one LSB inside each rail is a code of its own on both sides
    for code in (low + 1, high - 1):
        assert _applied(act.gain * code * lsb, act, backend) == \
            pytest.approx(act.gain * code * lsb, rel=1e-12)


# --- PID anti-windup: frozen at either limit while e pushes further, free otherwise ---------

@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_pid_integral_freezes_at_either_limit_and_winds_out_of_it(sign):
    T_pid, u_max = 0.5, 0.05
    for ctrl in (fl.PID(kp=1.0, ki=1.0, u_max=u_max).stepper(T_pid),
                 PIDFeedForward(1.0, 1.0, 0.0, TABLE1_CORRECTED.friction, T_pid, u_max=u_max)):
        ctrl.reset()
        # e = sign·1 rad: v = sign·1 N·m, far beyond ±u_max in the direction of e: frozen
        pushing = Measurement(theta=0.0, omega=0.0, theta_d=sign, omega_d=0.0, omega_d_dot=0.0)
        assert ctrl.step(0.0, pushing) == sign * u_max
        assert ctrl.integral == 0.0
        # a large integral of sign, e of the other sign: still saturated, the integral winds out
        ctrl.integral = sign * 10.0
        back = pushing._replace(theta_d=-0.01 * sign)
        assert ctrl.step(T_pid, back) == sign * u_max
        assert ctrl.integral == pytest.approx(sign * 10.0 - 0.01 * sign * T_pid, rel=1e-15)


@pytest.mark.parametrize("backend", BACKENDS)
def test_pid_run_to_minus_a_step_mirrors_the_run_to_plus_a_step(backend):
    # a 0.2-rad step with a 10 mN·m limit saturates on the way out and again on the way back
    pid = fl.PID(kp=1.0, ki=5.0, kd=0.05, u_max=0.01)
    up, down = (fl.simulate(TABLE1_CORRECTED, pid, fl.signals.step(a), duration=3.0,
                            backend=backend) for a in (0.2, -0.2))
    for channel in ("theta_m", "u"):
        assert _mirror(getattr(up, channel), getattr(down, channel), 0.2)
    assert _mirror(up["integral"], down["integral"], 0.2)
    for r, sign in ((up, 1.0), (down, -1.0)):
        u, e, integral = np.asarray(r.u), np.asarray(r["e"]), np.asarray(r["integral"])
        frozen = (np.abs(u[:-1]) == 0.01) & (np.sign(u[:-1]) == np.sign(e[:-1]))
        assert frozen.sum() > 10                       # the limit is reached in both runs
        assert np.all(integral[1:][frozen] == integral[:-1][frozen])
        assert np.any(sign * u[:-1] == 0.01)          # the limit of the step's own sign


# --- SMC: the output limit u_max on both sides ----------------------------------------------

@pytest.mark.parametrize("backend", BACKENDS)
def test_smc_output_limit_on_both_sides_mirrors(backend):
    # a 1-Hz sine of 0.1 rad asks for more than 10 mN·m at both of its turning points
    u_max = 0.01
    smc = fl.SMC(u_max=u_max)
    up, down = (fl.simulate(TABLE1_CORRECTED, smc, fl.signals.sine(a, 1.0), duration=3.0,
                            backend=backend) for a in (0.1, -0.1))
    assert _mirror(up.u, down.u, u_max) and _mirror(up.theta_m, down.theta_m, 0.1)
    for r in (up, down):
        u = np.asarray(r.u)
        assert np.all(np.abs(u) <= u_max)
        assert np.sum(u == u_max) > 0 and np.sum(u == -u_max) > 0     # both limits reached


@pytest.mark.parametrize("backend", BACKENDS)
def test_observer_clip_on_both_sides_mirrors(backend):
    # a PSV observer whose clip (0.02 rad, a fifth of the default) acts on the sine's both
    # halves; ẑ, s, u are odd under the mirror, the adaptation's products ẑ s, ẑ' s, ω s even
    z_max = 0.02
    obs = fl.LuGreObserver(nominal=TABLE1_CORRECTED.friction, law="psv", eta=(10.0, 0.1, 10.0),
                           k=3.0, z_max=z_max)
    plant = TABLE1_CORRECTED.with_friction(sigma0=0.8, Fc=1.3, Fs=1.3)    # off the nominal
    up, down = (fl.simulate(plant, fl.SMC(observer=obs), fl.signals.sine(a, 0.2), duration=6.0,
                            backend=backend) for a in (0.1, -0.1))
    assert _mirror(up.u, down.u, 1e-2) and _mirror(up["zhat"], down["zhat"], z_max)
    for name in ("mu0_hat", "mu1_hat", "mu2_hat"):
        assert np.allclose(up[name], down[name], rtol=MIRROR_RTOL, atol=0)
    for r in (up, down):
        zhat = np.asarray(r["zhat"])
        assert np.all(np.abs(zhat) <= z_max)
        assert np.sum(zhat == z_max) > 10 and np.sum(zhat == -z_max) > 10   # both ends act


# --- the rig's safety layer -----------------------------------------------------------------

def _monitor(**limits):
    return SafetyMonitor(SafetyLimits(**limits), ActuatorParams(), T)


@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_safety_torque_clip_on_both_sides(sign):
    mon = _monitor(u_max=0.5)
    assert mon.command(sign * 0.5, 0, 0.0) == sign * 0.5          # at the limit: unchanged
    assert mon.command(sign * 0.4999, 0, 0.0) == sign * 0.4999
    assert mon.command(sign * 0.5001, 0, 0.0) == sign * 0.5
    assert mon.command(sign * 1e9, 0, 0.0) == sign * 0.5
    # without a torque limit of its own, the actuator's ±gain·v_max
    assert _monitor().command(sign * 1e9, 0, 0.0) == sign * ActuatorParams().u_max


@pytest.mark.parametrize("sign", [-1.0, 1.0])
@pytest.mark.parametrize("check, limit, name", [("position", 1.5, "theta_max"),
                                                ("velocity", 20.0, "omega_max")])
def test_safety_position_and_velocity_limits_trip_on_both_sides(check, limit, name, sign):
    mon = _monitor(**{name: limit})
    trip = getattr(mon, check)
    trip(sign * limit, 7, 0.028)                                  # at the limit: allowed
    trip(sign * limit * (1 - 1e-9), 7, 0.028)
    with pytest.raises(RigSafetyError, match=f"{name} = {limit:g}"):
        trip(sign * limit * (1 + 1e-9), 7, 0.028)


# --- the firmware's clamp flag and soft limits -----------------------------------------------

VMAX_UV = 10_000_000            # the emulated device's ±10 V (docs/rig-protocol.md)
FLAG_LIMIT, FLAG_CLAMP = 1, 2
needs_pty = pytest.mark.skipif(sys.platform == "win32", reason="the emulated device needs a pty")


@needs_pty
@pytest.mark.parametrize("microvolts", [-20_000_000, -10_000_001, -10_000_000, -9_999_999,
                                        9_999_999, 10_000_000, 10_000_001, 20_000_000])
def test_firmware_clamps_and_flags_both_signs(session, microvolts):  # noqa: F811
    wire, dev = session(rig=SimRig(safety=SafetyLimits(theta_max=math.inf,
                                                       omega_max=math.inf)))
    sample = wire.stream_at(microvolts)
    dev.drain()
    outputs = [v for kind, v, _ in dev.events if kind == "V"]
    clamped = abs(microvolts) > VMAX_UV
    assert max(min(microvolts, VMAX_UV), -VMAX_UV) in outputs
    assert max(abs(v) for v in outputs) <= VMAX_UV
    assert bool(sample.args[2] & FLAG_CLAMP) is clamped


@needs_pty
@pytest.mark.parametrize("sign", [-1, 1])
def test_firmware_soft_limit_blocks_further_in_on_either_side(session, sign):  # noqa: F811
    wire, dev = session(rig=SimRig(safety=SafetyLimits(theta_max=math.inf,
                                                       omega_max=math.inf)))
    sample = wire.stream_at(sign * 300_000, limits=(-40, 40))
    assert not sample.args[2] & FLAG_LIMIT
    while sign * sample.args[1] < 40:                          # drive into the limit of sign
        wire.send("U", sign * 300_000)
        sample = wire.until("D")
    assert sample.args[2] & FLAG_LIMIT
    wire.send("U", sign * 300_000)                             # further in: blocked
    dev.drain()
    assert dev.volts == 0.0
    wire.send("U", -sign * 300_000)                            # out again: applied
    dev.drain()
    assert dev.volts == pytest.approx(-sign * 0.3)
