"""Issue 6, item 1: every value that crosses from Python into the kernels is checked.

Nothing is bounds-checked in the compiled loop, so a value Python hands it of the
wrong length or type would be read past its end (a crash, or stale heap values
recorded silently). Cases that could crash run in a subprocess, so a crash fails the
test instead of killing pytest.
"""

import subprocess
import sys
import tempfile
import textwrap

import pytest

import frictionlab as fl
from frictionlab import HAVE_EXTENSION

needs_kernel = pytest.mark.skipif(not HAVE_EXTENSION, reason="compiled kernels not built")
BACKENDS = ["kernel", "python"] if HAVE_EXTENSION else ["python"]


def run_isolated(code: str) -> list[str]:
    """Run ``code`` in a fresh interpreter; its stdout lines (a crash fails the test)."""
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, cwd=tempfile.gettempdir(), timeout=120)
    assert proc.returncode == 0, f"interpreter died ({proc.returncode}): {proc.stderr[-2000:]}"
    return proc.stdout.splitlines()


# -- a Python controller's return values ----------------------------------------------------

_CONTROLLERS = '''
import math, frictionlab as fl

class Recorder:
    channel_names = ("a", "b", "c")
    def __init__(self, values, u=0.0):
        self.values, self.u = values, u
    def step(self, t, m):
        return self.u
    def channels(self):
        return self.values

CASES = {
    "too few channels": Recorder((1.0,)),
    "too many channels": Recorder((1.0, 2.0, 3.0, 4.0)),
    "channels not a sequence": Recorder(7.0),
    "a channel is a string": Recorder((1.0, "x", 3.0)),
    "a channel is None": Recorder((1.0, None, 3.0)),
    "step returns a string": Recorder((1.0, 2.0, 3.0), u="0.1"),
    "step returns None": Recorder((1.0, 2.0, 3.0), u=None),
    "step returns a tuple": Recorder((1.0, 2.0, 3.0), u=(0.1, 0.2)),
}
'''


@pytest.mark.parametrize("backend", BACKENDS)
def test_bad_python_controller_returns_are_value_errors_naming_controller_method_sample(
        backend):
    lines = run_isolated(_CONTROLLERS + f'''
for name, ctrl in CASES.items():
    try:
        fl.simulate(fl.TABLE1_CORRECTED, ctrl, duration=0.04, backend={backend!r})
        print(name, "| no error")
    except Exception as exc:
        print(name, "|", type(exc).__name__, "|", exc)
''')
    assert len(lines) == 8, lines
    for line in lines:
        name, kind, message = line.split(" | ")
        assert kind == "ValueError", line
        method = "step()" if name.startswith("step") else "channels()"
        assert f"controller Recorder.{method} at sample k = 0 (t = 0 s)" in message, line


@pytest.mark.parametrize("backend", BACKENDS)
def test_short_channels_at_a_later_sample_name_that_sample(backend):
    lines = run_isolated(f'''
import frictionlab as fl

class LateShort:
    channel_names = ("a", "b")
    def reset(self):
        self.k = -1
    def step(self, t, m):
        self.k += 1
        return 0.0
    def channels(self):
        return (1.0, 2.0) if self.k < 5 else (1.0,)

try:
    fl.simulate(fl.TABLE1_CORRECTED, LateShort(), duration=0.1, backend={backend!r})
    print("no error")
except ValueError as exc:
    print(exc)
''')
    assert lines == ["controller LateShort.channels() at sample k = 5 (t = 0.02 s): returned 1 "
                     "values for 2 channel_names ('a', 'b')"]


@pytest.mark.parametrize("backend", BACKENDS)
def test_bad_channel_names_are_refused_before_the_run(backend):
    lines = run_isolated(f'''
import frictionlab as fl

for names in [("a", 3), "ab", ("a", "a"), tuple(f"c{{i}}" for i in range(65)), None]:
    class Named:
        channel_names = names
        def step(self, t, m):
            return 0.0
        def channels(self):
            return ()
    try:
        fl.simulate(fl.TABLE1_CORRECTED, Named(), duration=0.04, backend={backend!r})
        print("no error")
    except ValueError as exc:
        print(str(exc)[:31])
''')
    assert lines == ["controller Named.channel_names "] * 5


@pytest.mark.parametrize("backend", BACKENDS)
def test_numpy_scalars_from_a_controller_are_accepted(backend):
    import numpy as np

    class NumpyPD:
        channel_names = ("e",)

        def step(self, t, m):
            self.e = np.float64(m.theta_d - m.theta)
            return np.float32(0.5) * self.e

        def channels(self):
            return np.array([self.e])

    r = fl.simulate(fl.TABLE1_CORRECTED, NumpyPD(), duration=0.2, backend=backend)
    np.testing.assert_array_equal(r["e"], r.theta_d - r.theta_m)


# -- the compiled engine called directly ------------------------------------------------------

_ENGINE_CASES = '''
import array, frictionlab as fl
from frictionlab import _backend
E = _backend.engine
A = lambda *v: array.array("d", v)
FR = (0.225, 0.0055, 0.00023, 0.0088, 0.011, 0.025)
ZERO = (0.0, 0.0, 0.0, 0.0, 0.0, None, None)
OBS = dict(nominal=FR, k=0.0, z_max=0.1, instantaneous=False, rate_injected=False, psv=False,
           eta=(0.0, 0.0, 0.0), sigma_mu=0.0, leakage="sigma", boxes=((0, 1), (0, 1), (0, 1)))
NET = dict(means=(-1.0, 0.0, 1.0), width=0.5, recurrent=0.1, full=True, product=False, T=0.004,
           eta_w=0.3, sigma_w=0.01, W_max=0.05, learn=(0.0, 0.0, 0.0), inputs=0, scale=(1., 1.))
BOUND = (0.0, 1.0, 0.0, 0.0, 1.0, 0.1, 0.004, False, False)

def smc(**kw):
    args = dict(J=2.46e-4, k1=40.0, alpha=0.02, K_sw=0.0, phi=0.1, u_max=5.0, T=0.004)
    args.update(kw)
    return E.SMCKernel(**args)

def loop(**kw):
    args = dict(plant=(2.46e-4, 0.0, FR), sensor=(False, 7.85e-4, 0.0, 0.6),
                actuator=(0.52, 10.0, 0.0, 0, 0.0, 0.0), reference=("sine", 0.1, 0.2, 0.0, None),
                drive=ZERO, load=ZERO, ctrl=smc(), T=0.004, nsub=10, x0=(0.0, 0.0, 0.0),
                noise=None)
    args.update(kw)
    return E.Loop(*args.values())

def run(lp, k0=0, k1=10, nch=2):
    lp.run(k0, k1, A(*[0.0] * 3 * (k1 + 1)), A(*[0.0] * 6 * k1), A(*[0.0] * nch * k1))

CASES = {
    "rfnn with 10 means (MAX_MF is 9)": lambda: smc(rfnn=dict(NET, means=tuple(range(10)))),
    "rfnn without means": lambda: smc(rfnn=dict(NET, means=())),
    "rfnn width 0": lambda: smc(rfnn=dict(NET, width=0.0)),
    "rfnn inputs 7": lambda: smc(rfnn=dict(NET, inputs=7)),
    "rfnn scale of 1 value": lambda: smc(rfnn=dict(NET, scale=(1.0,))),
    "observer missing k": lambda: smc(observer={k: v for k, v in OBS.items() if k != "k"}),
    "observer friction of 5 values": lambda: smc(observer=dict(OBS, nominal=FR[:5])),
    "observer vs = 0": lambda: smc(observer=dict(OBS, nominal=FR[:5] + (0.0,))),
    "observer eta NaN": lambda: smc(observer=dict(OBS, eta=(float("nan"), 0, 0))),
    "observer boxes of 2": lambda: smc(observer=dict(OBS, boxes=((0, 1), (0, 1)))),
    "bound of 8 values": lambda: smc(bound=BOUND[:8]),
    "bound phi 0": lambda: smc(bound=BOUND[:5] + (0.0,) + BOUND[6:]),
    "SMC phi NaN": lambda: smc(phi=float("nan")),
    "SMC J a string": lambda: smc(J="1"),
    "PID T 0": lambda: E.PIDKernel(1.0, 0.0, 0.0, 1.0, 0.0),
    "open loop times longer than values": lambda: E.OpenLoopKernel(
        (0, 0, 0, 0, 0, A(0.0, 1.0, 2.0, 3.0), A(1.0))),
    "open loop values without times": lambda: E.OpenLoopKernel((0, 0, 0, 0, 0, None, A(1.0))),
    "open loop times not increasing": lambda: E.OpenLoopKernel(
        (0, 0, 0, 0, 0, A(0.0, 2.0, 1.0), A(1.0, 2.0, 3.0))),
    "open loop NaN breakpoint": lambda: E.OpenLoopKernel(
        (0, 0, 0, 0, 0, A(0.0, float("nan")), A(1.0, 2.0))),
    "open loop signal of 5": lambda: E.OpenLoopKernel((0, 0, 0, 0, 0)),
    "load times longer than values": lambda: loop(load=(0, 0, 0, 0, 0, A(0.0, 1.0), A(1.0))),
    "load breakpoints not numbers": lambda: loop(load=(0, 0, 0, 0, 0, ["a", "b"], [1, 2])),
    "x0 of 2": lambda: loop(x0=(0.0, 0.0)),
    "x0 inf": lambda: loop(x0=(float("inf"), 0.0, 0.0)),
    "nsub 0": lambda: loop(nsub=0),
    "nsub 2**31": lambda: loop(nsub=2**31),
    "T negative": lambda: loop(T=-0.004),
    "plant J 0": lambda: loop(plant=(0.0, 0.0, FR)),
    "plant friction Fc 0": lambda: loop(plant=(2.46e-4, 0.0, (0.225, 0.0055, 0.00023, 0.0, 0.011,
                                                                0.025))),
    "plant S(v) rounds to 0": lambda: loop(plant=(1.0, 0.0, (1.0, 0.0, 0.0, 1.0, 1e-20, 1.0))),
    "sensor of 3": lambda: loop(sensor=(False, 7.85e-4, 0.0)),
    "sensor pole 2": lambda: loop(sensor=(False, 7.85e-4, 0.0, 2.0)),
    "actuator bits 40": lambda: loop(actuator=(0.52, 10.0, 1e-3, 40, 0.0, 0.0)),
    "actuator dac step without bits": lambda: loop(actuator=(0.52, 10.0, 1e-3, 0, 0.0, 0.0)),
    "reference kind unknown": lambda: loop(reference=("square", 0.1, 0.2, 0.0, None)),
    "reference table missing": lambda: loop(reference=("table", 0.0, 0.0, 0.0, None)),
    "reference table too short": lambda: run(loop(reference=("table", 0, 0, 0, A(0.0, 0.0, 0.0)))),
    "noise too short": lambda: run(loop(noise=A(0.0))),
    "run k0 negative": lambda: run(loop(), k0=-5),
    "run k0 after k1": lambda: run(loop(), k0=5, k1=3),
    "run records too small": lambda: loop().run(0, 10, A(0.0), A(0.0), A(0.0)),
    "advance_plant x of 2": lambda: E.advance_plant((2.46e-4, 0.0, FR), (0.0, 0.0), 0.0, 0.0,
                                                    0.004, 10, ZERO, ZERO),
    "advance_plant nsub 0": lambda: E.advance_plant((2.46e-4, 0.0, FR), (0.0, 0.0, 0.0), 0.0,
                                                    0.0, 0.004, 0, ZERO, ZERO),
    "advance_plant load times longer": lambda: E.advance_plant(
        (2.46e-4, 0.0, FR), (0.0, 0.0, 0.0), 0.0, 0.0, 0.004, 10, ZERO,
        (0, 0, 0, 0, 0, A(0.0, 1.0, 2.0), A(1.0))),
    "lugre_eval vs 0": lambda: E.lugre_eval(FR[:5] + (0.0,), 0.1, 0.0, 1e-3),
    "lugre_eval of 4": lambda: E.lugre_eval(FR[:4], 0.1, 0.0, 1e-3),
}
for name, case in CASES.items():
    try:
        case()
        print(name, "| no error")
    except Exception as exc:
        print(name, "|", type(exc).__name__, "|", exc)
'''


@needs_kernel
def test_every_bad_value_handed_to_the_engine_is_a_value_error():
    lines = run_isolated(_ENGINE_CASES)
    assert len(lines) == 46, lines
    wrong = [line for line in lines if line.split(" | ")[1] != "ValueError"]
    assert not wrong, wrong


@needs_kernel
def test_breakpoint_arrays_are_copied_so_the_caller_cannot_free_them():
    lines = run_isolated('''
import array
from frictionlab import _backend

times, values = array.array("d", [0.0, 1.0]), array.array("d", [0.0, 2.0])
kernel = _backend.engine.OpenLoopKernel((0.0, 0.0, 0.0, 0.0, 0.0, times, values))
times.extend(range(100000))         # moves the buffer a kernel pointing into it would read
values[1] = 1e9
print(kernel.py_step(0.5, 0, 0, 0, 0, 0)[0])
''')
    assert lines == ["1.0"]
