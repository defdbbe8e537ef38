"""The graders of labs/L01: accept a correct answer, reject wrong ones in physical units.

The correct answers here are written independently of the lab notebook (from
docs/algorithms.md §c.3), so a change to the package's observer that the graders compare with
shows up as a failure here.
"""

from __future__ import annotations

import json
import math
import pathlib
import subprocess
import sys

import pytest

import frictionlab as fl
from frictionlab import grading
from frictionlab.experiments import paper
from frictionlab.grading import GradingError, l01
from grading_helpers import (assert_stubs_paired, assert_summary_after_one, notebook, rejects,
                             strict_grading_fixture)

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAB = ROOT / "labs" / "L01-friction-observer.ipynb"

strict_grading = strict_grading_fixture(reveal=True)



# -- independent reference answers (docs/algorithms.md §c.3 steps 7-9, §c.1) --------------

def _phi1(x):
    return 1.0 if x == 0 else (1.0 - math.exp(-x)) / x if x > 1e-8 else 1.0 - x / 2 + x * x / 6


def _lam(omega, p):
    return p.sigma0 * abs(omega) / (p.Fc + (p.Fs - p.Fc) * math.exp(-(omega / p.vs) ** 2))


def good_step(zhat, omega, T, p):
    x = _lam(omega, p) * T
    return math.exp(-x) * zhat + omega * T * _phi1(x)


def good_estimate(zhat, zhat_next, omega, T, p):
    return p.sigma0 * zhat + p.sigma1 * (zhat_next - zhat) / T + p.sigma2 * omega


def good_psv_step(zhat, omega, s, T, p, kz):
    x = _lam(omega, p) * T
    return math.exp(-x) * zhat + (omega + kz * s) * T * _phi1(x)


class GoodController:
    def __init__(self, J, k1, alpha, friction, T):
        self.J, self.k1, self.alpha, self.p, self.T = J, k1, alpha, friction, T
        self.reset()

    def reset(self):
        self.zhat = 0.0

    def step(self, t, m):
        e, ed = m.theta_d - m.theta, m.omega_d - m.omega
        s = ed + self.k1 * e
        zn = good_step(self.zhat, m.omega, self.T, self.p)
        tau = self.estimate(self.zhat, zn, m.omega)
        self.zhat = zn
        return self.J * (m.omega_d_dot + self.k1 * ed) + self.alpha * s + tau

    def estimate(self, zhat, zhat_next, omega):
        return good_estimate(zhat, zhat_next, omega, self.T, self.p)


# -- exercise 1 ----------------------------------------------------------------------------

def test_observer_step_accepts_the_exact_step():
    fb = l01.check_observer_step(good_step)
    assert fb.passed and "rad" in repr(fb) and "m" in repr(fb)


def test_observer_step_rejects_explicit_euler_with_units_and_a_hint():
    def euler(zhat, omega, T, p):
        return zhat + T * (omega - _lam(omega, p) * zhat)
    msg = rejects(l01.check_observer_step, euler, "ẑ after", "rad", "expected", "tolerance",
                   "explicit Euler")
    assert "Table 1" in msg


def test_observer_step_rejects_moving_at_rest():
    def leaky(zhat, omega, T, p):
        return 0.9 * good_step(zhat, omega, T, p)
    rejects(l01.check_observer_step, leaky, "ω = 0 rad/s", "rad")


def test_observer_step_rejects_a_blow_up_on_the_stiff_set():
    def table1_only(zhat, omega, T, p):     # Euler where it is unstable (λT > 2), exact elsewhere
        x = _lam(omega, p) * T
        return zhat + T * (omega - _lam(omega, p) * zhat) if x > 2 else good_step(zhat, omega, T, p)
    rejects(l01.check_observer_step, table1_only, "CANUDAS1995", "m")


def test_stubs_and_crashes_are_reported_not_raised_raw():
    def stub(*args):
        raise NotImplementedError("Exercise 1")

    def crash(zhat, omega, T, p):
        return zhat / omega
    rejects(l01.check_observer_step, stub, "not attempted")
    rejects(l01.check_observer_step, crash, "ZeroDivisionError")
    rejects(l01.check_observer_step, 3.0, "expected a function")


# -- exercise 2 ----------------------------------------------------------------------------

def test_friction_estimate_accepts_andrejects():
    assert l01.check_friction_estimate(good_estimate).passed

    def instantaneous(zhat, zhat_next, omega, T, p):
        return (p.sigma0 * zhat + p.sigma1 * (omega - _lam(omega, p) * zhat) + p.sigma2 * omega)

    def no_viscous(zhat, zhat_next, omega, T, p):
        return good_estimate(zhat, zhat_next, omega, T, p) - p.sigma2 * omega
    def per_sample(zhat, zhat_next, omega, T, p):       # the classic slip: no /T
        return p.sigma0 * zhat + p.sigma1 * (zhat_next - zhat) + p.sigma2 * omega
    rejects(l01.check_friction_estimate, instantaneous, "τ̂_f", "N·m", "instantaneous")
    rejects(l01.check_friction_estimate, per_sample, "τ̂_f", "N·m", "/T is missing",
             "divide by T")
    rejects(l01.check_friction_estimate, no_viscous, "τ̂_f at t =", "N·m", "tolerance")


# -- exercise 3 ----------------------------------------------------------------------------

def test_controller_accepts_the_reference():
    fb = l01.check_controller(GoodController)
    assert fb.passed and "rad" in repr(fb)


def test_controller_rejects_plain_smc_naming_torque():
    class NoObserver(GoodController):
        def step(self, t, m):
            e, ed = m.theta_d - m.theta, m.omega_d - m.omega
            return self.J * (m.omega_d_dot + self.k1 * ed) + self.alpha * (ed + self.k1 * e)
    rejects(l01.check_controller, NoObserver, "torque u", "N·m", "without friction compensation")


def test_controller_rejects_wrong_sign_and_missing_reset():
    class WrongSign(GoodController):
        def step(self, t, m):
            e, ed = m.theta_d - m.theta, m.omega_d - m.omega
            zn = good_step(self.zhat, m.omega, self.T, self.p)
            tau = good_estimate(self.zhat, zn, m.omega, self.T, self.p)
            self.zhat = zn
            return self.J * (m.omega_d_dot + self.k1 * ed) + self.alpha * (ed + self.k1 * e) - tau

    class NoReset(GoodController):
        def __init__(self, **kw):
            super().__init__(**kw)
            self.zhat = 0.0

        def reset(self):
            pass
    rejects(l01.check_controller, WrongSign, "torque u", "N·m")
    rejects(l01.check_controller, NoReset, "reset()")
    rejects(l01.check_controller, GoodController(0.1, 1, 1, None, 0.004), "the class itself")


def faulty_estimate(zhat, zhat_next, omega, T, p):
    """The /T slip of exercise 2, as a student's notebook would hold it."""
    return p.sigma0 * zhat + p.sigma1 * (zhat_next - zhat) + p.sigma2 * omega


class ControllerOnFaultyHelpers(GoodController):
    """A right controller that calls the notebook's (here: this module's) faulty helper."""

    def estimate(self, zhat, zhat_next, omega):
        return friction_estimate(zhat, zhat_next, omega, self.T, self.p)


friction_estimate = faulty_estimate


def test_a_slip_in_friction_estimate_is_counted_once():
    l01.reset()
    rejects(l01.check_friction_estimate, friction_estimate, "/T is missing")
    fb = l01.check_controller(ControllerOnFaultyHelpers)
    assert fb.passed and "in place of yours" in repr(fb)
    assert friction_estimate is faulty_estimate        # the notebook's function is put back
    l01.reset()


def test_improvement_measured_with_a_slipped_helper_is_credited_once(monkeypatch):
    def no_stiffness(zhat, zhat_next, omega, T, p):     # a slip large enough to show in Ex. 4
        return p.sigma1 * (zhat_next - zhat) / T + p.sigma2 * omega
    monkeypatch.setitem(globals(), "friction_estimate", no_stiffness)
    l01.reset()
    rejects(l01.check_friction_estimate, no_stiffness, "τ̂_f")
    assert l01.check_controller(ControllerOnFaultyHelpers).passed
    ns = _improvement_namespace(ControllerOnFaultyHelpers)
    right = _improvement_namespace(GoodController)
    assert not math.isclose(ns["rms_ob"], right["rms_ob"], rel_tol=0.05)   # the slip shows
    fb = l01.check_improvement({**ns, "SMCObserver": ControllerOnFaultyHelpers})
    assert fb.passed and "counted in its own check" in repr(fb)
    # once both helpers have passed, the runs must be those of the right model
    assert l01.check_friction_estimate(good_estimate).passed
    assert l01.check_observer_step(good_step).passed
    rejects(l01.check_improvement, {**ns, "SMCObserver": ControllerOnFaultyHelpers}, "rms_ob")
    l01.reset()


# -- exercises 4 and 5 ---------------------------------------------------------------------

def _improvement_namespace(controller=None):
    controller = controller or GoodController
    sc = paper.scenario("A")
    cfg = l01.IMPROVEMENT_SETUP

    def rms(ctrl, disturbance=sc.disturbance):
        return fl.simulate(sc.plant, ctrl, duration=cfg["duration"], disturbance=disturbance
                           ).metrics(cfg["window"])["rms_error"]

    def mine(friction):
        return controller(J=sc.nominal.J, k1=40.0, alpha=0.02, friction=friction, T=0.004)
    ns = {"rms_smc": rms(fl.SMC()), "rms_ob": rms(mine(sc.nominal.friction)),
          "rms_ob_exact": rms(mine(sc.plant.friction)),
          "rms_ob_noload": rms(mine(sc.nominal.friction), fl.Signal.constant(0.0))}
    return {**ns, "improvement": ns["rms_smc"] / ns["rms_ob"],
            "model_share": 1.0 - ns["rms_ob_exact"] / ns["rms_ob"]}


@pytest.fixture
def controller_passed():
    l01.reset()
    assert l01.check_controller(GoodController).passed
    yield
    l01.reset()


def test_improvement_accepts_andrejects(controller_passed):
    ns = _improvement_namespace()
    # the physics of the exercise: the exact model and the missing load each lower the error
    assert ns["rms_ob_noload"] < ns["rms_ob"] and ns["rms_ob_exact"] < ns["rms_ob"] < \
        ns["rms_smc"]
    assert l01.check_improvement(ns).passed
    rejects(l01.check_improvement, {**ns, "rms_ob": ns["rms_ob"] * 1.5}, "rms_ob", "rad", "5 %")
    rejects(l01.check_improvement, {**ns, "rms_ob_exact": ns["rms_ob"]}, "rms_ob_exact",
             "true friction")
    rejects(l01.check_improvement, {**ns, "rms_smc": None}, "not attempted", "rms_smc", "rad")
    rejects(l01.check_improvement, {k: v for k, v in ns.items() if k != "improvement"},
             "improvement")
    rejects(l01.check_improvement, {**ns, "improvement": 1.0}, "rms_smc/rms_ob")
    rejects(l01.check_improvement, {**ns, "model_share": 1.0 - ns["model_share"]},
             "model_share", "rms_ob_exact/rms_ob")


def test_improvement_gives_no_credit_for_a_run_with_a_failing_controller():
    ns = _improvement_namespace()
    l01.reset()
    with pytest.raises(GradingError):
        l01.check_controller(GoodController(0.1, 1, 1, None, 0.004))   # not the class: fails
    rejects(l01.check_improvement, ns, "SMCObserver has not passed", "no credit")
    l01.reset()


def test_hint_mrad_given_for_rad(controller_passed):
    ns = _improvement_namespace()
    rejects(l01.check_improvement, {**ns, "rms_ob": 1e3 * ns["rms_ob"]}, "rms_ob", "mrad",
             "in rad")
    rejects(l01.check_improvement, {**ns, "rms_ob": 2e3 * ns["rms_ob"]}, "rms_ob")
    with pytest.raises(GradingError) as info:
        l01.check_improvement({**ns, "rms_ob": 2e3 * ns["rms_ob"]})
    assert "mrad" not in str(info.value)          # only the ×1000 slip gets the mrad hint


def test_psv_step_accepts_andrejects():
    assert l01.check_observer_step_psv(good_psv_step).passed

    def wrong_sign(zhat, omega, s, T, p, kz):
        return good_psv_step(zhat, omega, -s, T, p, kz)

    def injection_forgotten(zhat, omega, s, T, p, kz):
        return good_step(zhat, omega, T, p)
    rejects(l01.check_observer_step_psv, wrong_sign, "rad")
    rejects(l01.check_observer_step_psv, injection_forgotten, "kz·s", "rad")


def test_integral_action_accepts_andrejects():
    cfg = l01.INTEGRAL_SETUP
    kw = dict(duration=cfg["duration"], sensor=fl.SensorParams(ideal=True),
              disturbance=fl.Signal.constant(cfg["load"]))
    ref = fl.signals.step(cfg["setpoint"])
    fixed = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(eta=(0, 0, 0)), ref, **kw).error[-1]
    psv = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB("psv", eta=(0, 0, 0)), ref, **kw).error[-1]
    ns = {"e_pred_fixed": cfg["load"] / (0.02 * 40.0), "e_final_fixed": fixed, "e_final_psv": psv}
    assert abs(psv) < 1e-9 < abs(fixed)            # the physics the exercise is about
    assert l01.check_integral_action(ns).passed
    rejects(l01.check_integral_action, {**ns, "e_pred_fixed": cfg["load"] / 0.02},
             "e_pred_fixed", "rad", "N·m")
    rejects(l01.check_integral_action, {**ns, "e_final_psv": fixed}, "e_final_psv", "rad")


def test_summary_lists_the_checks():
    assert_summary_after_one(l01, l01.check_friction_estimate, good_estimate, "friction_estimate",
                             6)


# -- formatting and the student version -------------------------------------------------------

def test_messages_show_enough_digits_to_see_the_difference():
    a, b = grading.fmt_pair(1.00049e-4, 1.00037e-4, "rad")
    assert a != b and a.endswith(" rad")
    msg = grading.mismatch("ẑ after 0.1 s", 3.2e-3, 3.9e-3, "rad", "1e-09 rad")
    assert msg == "your ẑ after 0.1 s is 3.20e-03 rad, expected 3.90e-03 rad (tolerance 1e-09 rad)"
    assert grading.fmt(float("nan"), "N·m") == "nan N·m"


def test_committed_lab_pairs_every_stub_with_a_solution_and_a_grader():
    assert_stubs_paired(notebook(LAB)["cells"], "l01", 6)


def test_make_student_version_strips_solutions_and_outputs(tmp_path):
    out = tmp_path / "student" / "L01.ipynb"
    removed = grading.make_student_version(LAB, out)
    nb = notebook(out)
    original = notebook(LAB)["cells"]
    assert removed == sum("solution" in c.get("metadata", {}).get("tags", []) for c in original)
    assert removed == 6 and len(nb["cells"]) == len(original) - removed
    assert not any("solution" in c.get("metadata", {}).get("tags", []) for c in nb["cells"])
    assert all(c.get("outputs", []) == [] and c.get("execution_count") is None
               for c in nb["cells"] if c["cell_type"] == "code")
    # the stubs stay, and the graders report "not attempted" on them
    ns = {"math": math}
    for c in nb["cells"]:
        if "stub" in c.get("metadata", {}).get("tags", []) and "def " in "".join(c["source"]):
            exec("".join(c["source"]), ns)
    with pytest.raises(GradingError, match="not attempted"):
        l01.check_observer_step(ns["observer_step"])


def test_make_student_version_on_a_small_notebook_and_the_cli(tmp_path):
    src = tmp_path / "in.ipynb"
    nb = {"nbformat": 4, "nbformat_minor": 5, "metadata": {}, "cells": [
        {"cell_type": "markdown", "metadata": {}, "source": "# t"},
        {"cell_type": "code", "metadata": {"tags": ["solution"]}, "source": "x = 1",
         "outputs": [], "execution_count": 3},
        {"cell_type": "code", "metadata": {}, "source": "print(2)", "execution_count": 4,
         "outputs": [{"output_type": "stream", "name": "stdout", "text": "2\n"}]}]}
    src.write_text(json.dumps(nb))
    from frictionlab.grading.__main__ import main

    assert main(["strip", str(src), str(tmp_path / "out.ipynb")]) == 0
    got = json.loads((tmp_path / "out.ipynb").read_text())
    assert [c["source"] for c in got["cells"]] == ["# t", "print(2)"]
    assert got["cells"][1]["outputs"] == [] and got["cells"][1]["execution_count"] is None
    (tmp_path / "bad.json").write_text("[]")
    with pytest.raises(ValueError, match="not a Jupyter notebook"):
        grading.make_student_version(tmp_path / "bad.json", tmp_path / "x.ipynb")


# -- the notebook helpers ----------------------------------------------------------------------

def test_quick_flag_and_lazy_ipywidgets(tmp_path):
    code = ("import sys, frictionlab, frictionlab.widgets, frictionlab.grading.l01\n"
            "from frictionlab.notebook import QUICK, quick\n"
            "print(QUICK, quick(120, 30), 'ipywidgets' in sys.modules)")
    env_on = {**_env(), "FRICTIONLAB_QUICK": "1"}
    env_off = {k: v for k, v in _env().items() if k != "FRICTIONLAB_QUICK"}
    on = subprocess.run([sys.executable, "-c", code], env=env_on, cwd=tmp_path,
                        capture_output=True, text=True, check=True).stdout.split()
    off = subprocess.run([sys.executable, "-c", code], env=env_off, cwd=tmp_path,
                         capture_output=True, text=True, check=True).stdout.split()
    assert on == ["True", "30", "False"] and off == ["False", "120", "False"]


def _env():
    import os

    return dict(os.environ)
