"""The notebooks' exercises: an answer cell for each, and checks that speak like the labs'.

The correct answers here come from the closed forms of the notebooks' text (01.01 §3,
01.02 §4–5, 01.03 §2, 06.01 §2) and the LuGre equations (docs/models.md §b.1), written
independently of the package functions the checks use.
"""

from __future__ import annotations

import json
import math
import pathlib
import re

import pytest

import frictionlab as fl
from frictionlab.grading import exercises, make_student_version
from grading_helpers import rejects, strict_grading_fixture

ROOT = pathlib.Path(__file__).resolve().parents[1]
COURSE = sorted((ROOT / "notebooks").glob("*.ipynb"))

strict_grading = strict_grading_fixture(reveal=True)


def _cells(path):
    return json.loads(path.read_text(encoding="utf-8"))["cells"]


def _tags(cell):
    return cell.get("metadata", {}).get("tags", [])


@pytest.mark.parametrize("path", COURSE, ids=lambda p: p.name)
def test_every_exercise_keeps_an_answer_cell_in_the_student_copy(path, tmp_path):
    cells = _cells(path)
    solutions = [i for i, c in enumerate(cells) if "solution" in _tags(c)]
    for i in solutions:
        assert "answer" in _tags(cells[i - 1]) and cells[i - 1]["cell_type"] == "code", \
            f"{path.name}: the solution cell {i} has no answer cell before it"
    out = tmp_path / path.name
    make_student_version(path, out)
    student = _cells(out)
    assert sum("answer" in _tags(c) for c in student) == len(solutions)
    assert not any("solution" in _tags(c) for c in student)


def test_every_check_cell_names_a_check_and_every_check_has_a_cell():
    used = []
    for path in COURSE:
        for c in _cells(path):
            if "check" in _tags(c):
                used += re.findall(r'exercises\.check\("([^"]+)"', "".join(c["source"]))
    assert sorted(used) == sorted(exercises.CHECKS)
    with pytest.raises(ValueError, match="unknown exercise"):
        exercises.check("99.99-1", {})
    with pytest.raises(ValueError, match="unknown exercise"):
        exercises.require("99.99-1")


def test_require_raises_until_the_check_has_passed():
    exercises.LEDGER.reset()
    with pytest.raises(fl.grading.GradingError, match="not passed"):
        exercises.require("04.01-3")
    exercises.check("04.01-3", {"integral_phi": -math.sin(1.0)})
    exercises.require("04.01-3")


def test_an_unattempted_answer_reads_not_attempted():
    rejects(lambda ns: exercises.check("01.02-1", ns), {"sigma2_star": None}, "not attempted",
            "N·s/m")
    rejects(lambda ns: exercises.check("00.01-2", ns), {"PD": None}, "not attempted")


def test_feedback_mode_shows_the_verdict_and_never_raises():
    saved = fl.grading.settings()
    fl.grading.configure(strict=False)
    try:
        fb = exercises.check("01.02-1", {"sigma2_star": 1.0})
    finally:
        fl.grading.configure(strict=saved["strict"])
    assert not fb.passed and "01.02 Exercise 1" in repr(fb) and "N·s/m" in repr(fb)


def test_stribeck_end():
    p = fl.TABLE1_CORRECTED.friction
    check = lambda ns: exercises.check("01.01-1", ns)      # noqa: E731
    assert check({"w_closed": p.vs * math.sqrt(math.log(100.0))}).passed
    rejects(check, {"w_closed": p.vs}, "rad/s", "ω_s itself")


def test_passive_sigma2():
    p = fl.CANUDAS1995.friction
    check = lambda ns: exercises.check("01.02-1", ns)      # noqa: E731
    assert check({"sigma2_star": p.sigma1 * (p.Fs - p.Fc) / p.Fc}).passed
    rejects(check, {"sigma2_star": 2 * p.sigma1 * (p.Fs - p.Fc) / p.Fc}, "already passive")


def test_bristle_mode():
    P = fl.TABLE1_CORRECTED
    f = P.friction
    wn, zeta = math.sqrt(f.sigma0 / P.J), (f.sigma1 + f.sigma2) / (2 * math.sqrt(f.sigma0 * P.J))
    check = lambda ns: exercises.check("01.02-2", ns)      # noqa: E731
    assert check({"wn": wn, "zeta_s": zeta}).passed
    rejects(check, {"wn": wn / (2 * math.pi), "zeta_s": zeta}, "rad/s", "Hz")
    rejects(check, {"wn": wn, "zeta_s": 2 * zeta}, "ζ")


def test_v_fall():
    from scipy.optimize import brentq

    p = fl.CANUDAS1995.friction

    def F_ss(v):                                    # eq. (4) at steady state, v > 0
        return p.Fc + (p.Fs - p.Fc) * math.exp(-(v / p.vs) ** 2) + p.sigma2 * v
    v_fall = brentq(lambda v: (p.sigma1 + p.sigma2) * v - F_ss(v), 1e-6, 1.0, xtol=1e-15)
    check = lambda ns: exercises.check("01.03-1", ns)      # noqa: E731
    assert check({"v_fall": v_fall}).passed
    msg = rejects(check, {"v_fall": 1e3 * v_fall}, "v_fall", "m/s")    # mm/s given for m/s
    assert "mrad" not in msg


def _servo_rhs(t, y, damping=True):
    P = fl.TABLE1_CORRECTED
    f = P.friction
    th, w, z = y
    S = f.Fc + (f.Fs - f.Fc) * math.exp(-(w / f.vs) ** 2)
    zdot = w - f.sigma0 * abs(w) * z / S
    u = 0.02 * math.sin(math.pi * t)
    F = f.sigma0 * z + (f.sigma1 * zdot if damping else 0.0) + f.sigma2 * w
    return [w, (u - F) / P.J, zdot]


def test_servo_rhs():
    check = lambda ns: exercises.check("01.04-3", ns)      # noqa: E731
    assert check({"servo_rhs": _servo_rhs}).passed
    rejects(check, {"servo_rhs": lambda t, y: _servo_rhs(t, y, damping=False)}, "ω'",
            "rad/s²")


def test_barbalat_integral():
    check = lambda ns: exercises.check("04.01-3", ns)      # noqa: E731
    assert check({"integral_phi": -math.sin(1.0)}).passed
    rejects(check, {"integral_phi": math.sin(1.0)}, "lim φ(t) − φ(0)")


def test_counts_per_sample():
    ref = fl.PAPER_REFERENCE
    good = {cpr: ref.peak_velocity * 0.004 * cpr / (2 * math.pi) for cpr in (8000, 16384)}
    check = lambda ns: exercises.check("06.01-1", ns)      # noqa: E731
    assert check({"counts_per_sample": good}).passed
    rejects(check, {"counts_per_sample": {k: v * 2 * math.pi for k, v in good.items()}},
            "8000 counts/rev", "2π/counts_per_rev")
    rejects(check, {"counts_per_sample": {8000: good[8000]}}, "16384")


class PD:
    def __init__(self, kp, kd):
        self.kp, self.kd = kp, kd

    def step(self, t, m):
        return self.kp * (m.theta_d - m.theta) + self.kd * (m.omega_d - m.omega)


class FlippedPD(PD):
    def step(self, t, m):
        return -super().step(t, m)


def test_pd_controller():
    check = lambda ns: exercises.check("00.01-2", ns)      # noqa: E731
    assert check({"PD": PD}).passed
    rejects(check, {"PD": FlippedPD}, "N·m", "θ_d − θ")


def test_orbit_radius_names_the_input_radius():
    fb = None
    saved = fl.grading.settings()
    fl.grading.configure(strict=False, reveal=False)
    try:
        fb = exercises.check("05.01-2", {"radius2": 1.0})        # the input's radius, not O's
    finally:
        fl.grading.configure(strict=saved["strict"], reveal=saved["reveal"])
    assert not fb.passed and "1/(1 − r)" in repr(fb)


def test_simulated_answers_name_mrad_for_rad():
    rejects(lambda ns: exercises.check("04.01-2", ns), {"max_e2": 8.0, "duration": 10.0},
            "largest |e|", "rad")
    saved = fl.grading.settings()
    fl.grading.configure(strict=False)
    try:
        # the notebook's own run, once right and once given in mrad
        import numpy as np

        sc = fl.experiments.paper.scenario("A")
        r = fl.simulate(sc.plant, fl.SMC(J=sc.nominal.J, alpha=0.04), duration=10.0,
                        sensor=fl.SensorParams(ideal=True), disturbance=sc.disturbance)
        max_e2 = float(np.max(np.abs(r.error[r.t[:-1] > 1.0])))
        assert exercises.check("04.01-2", {"max_e2": max_e2, "duration": 10.0}).passed
        fb = exercises.check("04.01-2", {"max_e2": 1e3 * max_e2, "duration": 10.0})
    finally:
        fl.grading.configure(strict=saved["strict"])
    assert not fb.passed and "mrad" in repr(fb)
    rejects(lambda ns: exercises.check("03.01-1", ns), {"floors": None}, "not attempted", "rad")
    rejects(lambda ns: exercises.check("03.01-1", ns), {"floors": {2e-3: 1e-4}},
            "no entry for T = 0.004")
