"""Issue 17, item 7: a number beyond the float range is refused by name, never an OverflowError.

An ``int`` or a ``fractions.Fraction`` may exceed the largest double (about 1.8e308);
``float()`` of it raises ``OverflowError``, which is no ``ValueError``. Wherever such a
number enters the package (a Python controller's return and channels, a callable
reference, any config field, the Monte-Carlo factor bounds, the rig's settings), it is a
``ValueError`` naming the field on both backends, a ``RigError`` from a rig's ``run``, and
exit status 2 from the command line.
"""

import subprocess
import sys
from fractions import Fraction

import pytest

import frictionlab as fl
from frictionlab import HAVE_EXTENSION, config
from frictionlab import montecarlo as mc
from frictionlab.lab import RigError, SimRig

BACKENDS = ["kernel", "python"] if HAVE_EXTENSION else ["python"]
HUGE = {"int": 10**400, "Fraction": Fraction(10**400, 3), "negative int": -(10**309)}
OUT_OF_RANGE = "out of the float range"


class Returns:
    """A controller whose step() returns ``u`` and whose one channel is ``channel``."""

    channel_names = ("c",)

    def __init__(self, u=0.0, channel=0.0):
        self.u, self.channel = u, channel

    def step(self, t, m):
        return self.u

    def channels(self):
        return (self.channel,)


def _reference(value):
    return fl.signals.from_callable(lambda t: value, lambda t: 0.0, lambda t: 0.0)


def _loop_cases(big):
    """(what, controller, reference, the text the message must hold)."""
    return [("step", Returns(u=big), fl.PAPER_REFERENCE, "Returns.step() at sample k = 0"),
            ("channels", Returns(channel=big), fl.PAPER_REFERENCE,
             "Returns.channels() at sample k = 0 (t = 0 s): channel 'c'"),
            ("reference", fl.SMC(), _reference(big), "Reference.func(0.0)")]


@pytest.mark.parametrize("kind", HUGE)
@pytest.mark.parametrize("backend", BACKENDS)
def test_huge_returns_of_controllers_and_references_are_value_errors(backend, kind):
    for what, ctrl, ref, where in _loop_cases(HUGE[kind]):
        with pytest.raises(ValueError) as info:
            fl.simulate(fl.TABLE1_CORRECTED, ctrl, ref, duration=0.02, backend=backend)
        assert where in str(info.value) and OUT_OF_RANGE in str(info.value), what
        assert len(str(info.value)) < 300, "a 400-digit number is shortened"


@pytest.mark.parametrize("kind", HUGE)
def test_huge_returns_on_the_rig_are_rig_errors(kind):
    for what, ctrl, ref, where in _loop_cases(HUGE[kind]):
        rig = SimRig()
        with pytest.raises(RigError) as info:
            rig.run(ctrl, ref, duration=0.02)
        assert where in str(info.value) and OUT_OF_RANGE in str(info.value), what
        assert rig.output == 0.0 and not rig.enabled
    rig = SimRig()
    rig.reset()
    rig.read()
    with pytest.raises(RigError, match=f"command refused: u = .*{OUT_OF_RANGE}"):
        rig.write(HUGE[kind])
    assert rig.output == 0.0


@pytest.mark.parametrize("kind", HUGE)
def test_huge_settings_are_value_errors_naming_the_field(kind):
    big = HUGE[kind]
    cases = [
        (lambda: fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(), duration=0.02, x0=(0, big, 0)),
         "simulate.x0"),
        (lambda: fl.SMC(k1=big), "SMC.k1"),
        (lambda: fl.TABLE1_CORRECTED.replace(J=big), "PlantParams.J"),
        (lambda: fl.Signal(times=(0, big), values=(0, 1)), "Signal.times"),
        (lambda: fl.Signal.from_callable(lambda t: big, duration=0.01, T=0.004, substeps=1),
         "Signal.values"),
        (lambda: mc.Uniform(0.5, big), "Uniform.hi"),
        (lambda: mc.Normal(big, 0.1), "Normal.mean"),
        (lambda: mc.sweep(fl.TABLE1_CORRECTED, {"S": fl.SMC()}, {"J": [1.0, big]}),
         "sweep: grid['J'][1]"),
        (lambda: SimRig(T=big), "SimRig.T"),
        (lambda: SimRig().run(fl.SMC(), duration=big), "rig.run.duration"),
    ]
    for build, field in cases:
        with pytest.raises(ValueError) as info:
            build()
        assert str(info.value).startswith(field) and OUT_OF_RANGE in str(info.value), field


BIG_TOML = "1" + "0" * 400          # a TOML integer: tomllib reads it as a Python int

CONFIG_FIELDS = [
    ("simulation", f"x0 = [0, {BIG_TOML}, 0]", "[simulation] x0[1]"),
    ("simulation", f"window = [0, {BIG_TOML}]", "[simulation] window[1]"),
    ("simulation", f"duration = {BIG_TOML}", "[simulation] duration"),
    ("controller", f"k1 = {BIG_TOML}", "[controller] k1"),
    ("plant", f"J = {BIG_TOML}", "[plant] J"),
    ("disturbance", f"times = [0, {BIG_TOML}]\nvalues = [0, 1]", "[disturbance] times[1]"),
]


@pytest.mark.parametrize("section, line, field", CONFIG_FIELDS,
                         ids=[f for _, _, f in CONFIG_FIELDS])
def test_huge_config_fields_exit_2_naming_the_key(tmp_path, section, line, field):
    path = tmp_path / "c.toml"
    tables = {"controller": 'type = "smc"'}
    tables[section] = (tables.get(section, "") + "\n" + line).strip()
    path.write_text("".join(f"[{name}]\n{body}\n" for name, body in tables.items()))
    with pytest.raises(ValueError) as info:
        config.load(path)
    assert f"c.toml: {field} = " in str(info.value) and OUT_OF_RANGE in str(info.value)
    proc = subprocess.run([sys.executable, "-m", "frictionlab", "simulate", "--config",
                           str(path), "--out", str(tmp_path / "out")], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)     # not the source tree
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and field in proc.stderr and "Traceback" not in proc.stderr


def test_huge_factor_bound_in_a_study_exits_2(tmp_path):
    study = tmp_path / "s.toml"
    study.write_text(f'controllers = ["SMC"]\n[factors]\nJ = {{uniform = [1, {BIG_TOML}]}}\n')
    proc = subprocess.run([sys.executable, "-m", "frictionlab", "montecarlo", "--config",
                           str(study), "--n", "3", "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "factors.J: Uniform.hi = " in proc.stderr and OUT_OF_RANGE in proc.stderr


def test_huge_windows_counts_and_substeps_are_value_errors():
    big = HUGE["int"]
    r = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(), duration=0.02)
    with pytest.raises(ValueError, match=f"^metrics window t_end = .*{OUT_OF_RANGE}"):
        r.metrics((0.0, big))
    with pytest.raises(ValueError, match=f"^simulate_batch: window = .*{OUT_OF_RANGE}"):
        fl.simulate_batch(fl.TABLE1_CORRECTED, fl.SMC(), n=1, duration=0.02, window=(0, big))
    with pytest.raises(ValueError, match="^simulate_batch: n = 1000.* GiB of memory"):
        fl.simulate_batch(fl.TABLE1_CORRECTED, fl.SMC(), n=big)
    with pytest.raises(ValueError, match=r"^SimRig.substeps = 1000.*<= 2\*\*31 - 1"):
        SimRig(substeps=big)


def test_the_plant_rhs_and_the_operating_point_refuse_a_huge_number_by_name():
    from frictionlab import plant

    huge = 10 ** 400
    with pytest.raises(ValueError, match=r"rhs u = .*out of the float range"):
        plant.rhs(0.0, [0.0, 0.0, 0.0], huge, fl.TABLE1_CORRECTED)
    with pytest.raises(ValueError, match=r"rhs x\[1\] = .*out of the float range"):
        plant.rhs(0.0, [0.0, Fraction(huge), 0.0], [0.1], fl.TABLE1_CORRECTED)
    control_compat = pytest.importorskip("frictionlab.control_compat")
    with pytest.raises(ValueError, match=r"operating_point: omega0 = .*out of the float range"):
        control_compat.operating_point(fl.TABLE1_CORRECTED, -huge)
