#!/usr/bin/env python3
"""Mutation check: does the test suite catch a deliberate error made in both twin and kernel?

frictionlab keeps every equation twice, a readable Python twin (``frictionlab/*.py``) and a
compiled kernel (``frictionlab/_kernels/*.pxd``), and tests hold the two together. Equality of
the two cannot catch an error made in both, so this tool makes such errors on purpose: each
mutation in :data:`MUTATIONS` edits the same equation in the twin and in the kernel. For each one
the tool

1. restores a temporary copy of the repository (the files ``git ls-files`` lists, with the
   working-tree contents) and applies the mutation's text edits there — a search string that is
   not found exactly once is an error, never a silent skip;
2. rebuilds the compiled kernels in that copy (one editable meson build directory is reused,
   so only the extension recompiles, and only after a kernel file changed);
3. runs the tests with ``-x`` (stop at the first failure) under ``FRICTIONLAB_QUICK=1``: the
   mutation's own test files, and if they all pass, the whole of ``tests/`` (``--full``: also
   the notebooks and labs);
4. reports the mutation *caught* (a test failed: the first one is named) or *survived*.

The exit status is 0 only if every mutation was caught. See ``docs/testing.md``.

Usage::

    python tools/mutate.py                 # every mutation, tests/ after the mutation's own files
    python tools/mutate.py --narrow        # only each mutation's own test files (fast)
    python tools/mutate.py --full          # the whole suite, notebooks and labs too (nbmake)
    python tools/mutate.py --only plant.sigma2_sign sensor.zeroing
    python tools/mutate.py --quick         # a seeded sample: 2 mutations of each area
    python tools/mutate.py --quick 3 --seed 7
    python tools/mutate.py --list          # the mutations, their areas and test files
    python tools/mutate.py --check         # only check that every edit applies (no build)

Each mutation belongs to the area of the code it edits (:data:`AREAS`, by file); the summary
counts the caught ones per area.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import pathlib
import random
import re
import shutil
import signal
import subprocess
import sys
import sysconfig
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]

# kernel sources: a change to one of these needs the extension rebuilt
_KERNEL_SUFFIXES = (".pyx", ".pxd")
# tests left out of every run: the browser test measures a wall-clock goal (the explorer's
# median latency from a slider move to its image), which a loaded machine misses whatever the
# code; the wheel test packages the copy's git HEAD (without the mutation) for minutes. No
# mutation of the list touches what they check (the widgets' front end, the packaging).
_TIMED = ("tests/test_browser.py", "tests/test_wheels.py")


@dataclasses.dataclass(frozen=True)
class Mutation:
    """A deliberate error: text edits (file, search, replacement) and the tests meant to catch it.

    Each search string must occur exactly once in its file. ``tests`` are run first (and alone
    with ``--narrow``).
    """

    name: str
    description: str
    edits: tuple
    tests: tuple

    @property
    def touches_kernel(self) -> bool:
        return any(path.endswith(_KERNEL_SUFFIXES) for path, _, _ in self.edits)

    @property
    def area(self) -> str:
        """The area of the first edited file that has one (:data:`AREAS`)."""
        for path, _, _ in self.edits:
            for area, prefixes in AREAS:
                if path.startswith(prefixes):
                    return area
        return MODELS


#: The areas of the code, by the files a mutation edits; any other file: :data:`MODELS` (the
#: equations kept as twin and kernel).
AREAS = (
    ("batch kernel", ("frictionlab/_kernels/_batch.pyx",)),
    ("Monte-Carlo", ("frictionlab/montecarlo.py",)),
    ("identification", ("frictionlab/identify/",)),
    ("grading", ("frictionlab/grading/",)),
    ("statistics", ("frictionlab/experiments/statistics.py",)),
    ("report verdicts", ("frictionlab/experiments/paper_report.py",
                         "frictionlab/experiments/canudas1995_report.py",
                         "frictionlab/experiments/sensitivity.py")),
    ("baselines", ("frictionlab/baselines.py", "frictionlab/experiments/baselines.py")),
    ("firmware core", ("firmware/core/",)),
)
MODELS = "models and controllers"


def _m(name, description, tests, *edits):
    return Mutation(name, description, tuple(edits), tuple(tests))


LUGRE, FRICTION = "frictionlab/_kernels/lugre.pxd", "frictionlab/friction.py"
PLANT_K, PLANT = "frictionlab/_kernels/plant.pxd", "frictionlab/plant.py"
IO_K, SIGNALS = "frictionlab/_kernels/io.pxd", "frictionlab/signals.py"
OBS_K, OBS = "frictionlab/_kernels/observer.pxd", "frictionlab/observers.py"
RFNN_K, RFNN = "frictionlab/_kernels/rfnn.pxd", "frictionlab/rfnn.py"
BOUND_K, BOUND = "frictionlab/_kernels/robust.pxd", "frictionlab/robust.py"
ENGINE, CTRL = "frictionlab/_kernels/_engine.pyx", "frictionlab/controllers.py"
CONTROL_K = "frictionlab/_kernels/control.pxd"
PAPER, C95 = "frictionlab/experiments/scenarios.py", "frictionlab/experiments/canudas1995.py"

T_FRICTION = "tests/test_friction.py"
T_INTEGRATOR = "tests/test_behaviour_integrator.py"
T_IO = "tests/test_behaviour_io.py"
T_OBSERVER = "tests/test_behaviour_observer.py"
T_RFNN = "tests/test_behaviour_rfnn.py"
T_CONTROL = "tests/test_behaviour_control.py"
T_EXPERIMENTS = "tests/test_behaviour_experiments.py"
T_C95 = "tests/test_canudas1995.py"
T_DESIGNS, T_VERDICTS = "tests/test_pinned_designs.py", "tests/test_pinned_verdicts.py"
T_SYMMETRY = "tests/test_pinned_symmetry.py"
BASELINES, BASELINES_X = "frictionlab/baselines.py", "frictionlab/experiments/baseline_tuning.py"
IDENTIFY_X = "frictionlab/identify/experiments.py"
REPORT, SENS = "frictionlab/experiments/paper_report.py", "frictionlab/experiments/sensitivity.py"
C95R = "frictionlab/experiments/canudas1995_report.py"
SAFETY, RIG_CORE = "frictionlab/lab/safety.py", "firmware/core/rig_core.c"
L01, L02, L03 = ("frictionlab/grading/l01.py", "frictionlab/grading/l02.py",
                 "frictionlab/grading/l03.py")
T_TOLERANCES = "tests/test_pinned_tolerances.py"
BATCH_K, MC = "frictionlab/_kernels/_batch.pyx", "frictionlab/montecarlo.py"
ESTIMATE = "frictionlab/identify/estimate.py"
STATS = "frictionlab/experiments/statistics.py"
RIG_PROTO = "firmware/core/rig_proto.c"
T_BATCH, T_PINNED_BATCH = "tests/test_batch.py", "tests/test_pinned_batch.py"
T_MC, T_MC_PROMISES = "tests/test_montecarlo.py", "tests/test_montecarlo_promises.py"
T_IDENTIFY, T_PINNED_IDENTIFY = "tests/test_identify.py", "tests/test_pinned_identify.py"
T_IDENTIFY_PLANTS = "tests/test_identify_plants.py"
T_STATS = "tests/test_pinned_statistics.py"
T_BASELINES = "tests/test_pinned_baselines.py"
T_FIRMWARE, T_WATCHDOG = "tests/test_firmware.py", "tests/test_watchdog_count.py"
T_GRADING_L03 = "tests/test_grading.py"

#: The mutation list. Every entry edits the twin and the kernel alike where the equation has both.
MUTATIONS = (
    # --- friction (paper eqs. (2)-(5)) -----------------------------------------------------
    _m("friction.stribeck_width", "Stribeck curve exp(-(v/vs)^2) -> exp(-2(v/vs)^2)",
       [T_FRICTION, T_INTEGRATOR],
       (LUGRE, "return p.Fc + (p.Fs - p.Fc) * exp(-r * r)",
        "return p.Fc + (p.Fs - p.Fc) * exp(-2.0 * r * r)"),
       (FRICTION, "return p.Fc + (p.Fs - p.Fc) * math.exp(-r * r)",
        "return p.Fc + (p.Fs - p.Fc) * math.exp(-2.0 * r * r)")),
    _m("friction.levels_swapped", "Stribeck level starts at Fs and decays to Fc swapped",
       [T_FRICTION, T_INTEGRATOR],
       (LUGRE, "return p.Fc + (p.Fs - p.Fc) * exp(-r * r)",
        "return p.Fs + (p.Fc - p.Fs) * exp(-r * r)"),
       (FRICTION, "return p.Fc + (p.Fs - p.Fc) * math.exp(-r * r)",
        "return p.Fs + (p.Fc - p.Fs) * math.exp(-r * r)")),
    _m("friction.z_dot_abs", "bristle dynamics with v instead of |v| in σ0|v|z/S(v)",
       [T_FRICTION, T_INTEGRATOR],
       (LUGRE, "return v - p.sigma0 * fabs(v) * z / stribeck_level(p, v)",
        "return v - p.sigma0 * v * z / stribeck_level(p, v)"),
       (FRICTION, "return v - p.sigma0 * abs(v) * z / stribeck_level(v, p)",
        "return v - p.sigma0 * v * z / stribeck_level(v, p)")),
    _m("friction.force_damping", "F = σ0 z + σ1 v + σ2 v (σ1 on v instead of z')",
       [T_FRICTION, T_C95],
       (LUGRE, "return p.sigma0 * z + p.sigma1 * z_dot(p, v, z) + p.sigma2 * v",
        "return p.sigma0 * z + p.sigma1 * v + p.sigma2 * v"),
       (FRICTION, "return p.sigma0 * z + p.sigma1 * lugre_z_dot(v, z, p) + p.sigma2 * v",
        "return p.sigma0 * z + p.sigma1 * v + p.sigma2 * v")),
    _m("friction.exact_step_phi1", "exact z step without φ1: z <- e^{-λh} z + v h",
       [T_FRICTION, T_INTEGRATOR],
       (LUGRE, "return exp(-x) * z + v * h * phi1(x)", "return exp(-x) * z + v * h"),
       (FRICTION, "return math.exp(-x) * z + v * h * phi1(x)", "return math.exp(-x) * z + v * h")),
    _m("friction.rate_coulomb", "bristle rate σ0|v|/Fc instead of σ0|v|/S(v)",
       [T_FRICTION, T_INTEGRATOR],
       (LUGRE, "return p.sigma0 * fabs(v) / stribeck_level(p, v)",
        "return p.sigma0 * fabs(v) / p.Fc"),
       (FRICTION, "return p.sigma0 * abs(v) / stribeck_level(v, p)",
        "return p.sigma0 * abs(v) / p.Fc")),
    # --- plant and integrator (paper eq. (1), docs/integrator.md §e.1) ----------------------
    _m("plant.sigma2_sign", "viscous term with the wrong sign in J ω'",
       [T_INTEGRATOR],
       (PLANT_K, "cdef double net = w - P.fr.sigma0 * z - P.fr.sigma2 * omega",
        "cdef double net = w - P.fr.sigma0 * z + P.fr.sigma2 * omega"),
       (PLANT, "net = w - fr.sigma0 * z - fr.sigma2 * omega",
        "net = w - fr.sigma0 * z + fr.sigma2 * omega")),
    _m("plant.sigma1_on_omega", "J ω' uses σ1 ω instead of σ1 z'",
       [T_INTEGRATOR],
       (PLANT_K, "return (net - P.fr.sigma1 * zd) * P.inv_J",
        "return (net - P.fr.sigma1 * omega) * P.inv_J"),
       (PLANT, "return (net - fr.sigma1 * zd) * (1.0 / P.J)",
        "return (net - fr.sigma1 * omega) * (1.0 / P.J)")),
    _m("plant.spring_sign", "the spring pushes away from θ = 0",
       [T_INTEGRATOR, T_C95],
       (PLANT_K, "net = net - P.spring * theta", "net = net + P.spring * theta"),
       (PLANT, "net = net - P.spring * theta", "net = net + P.spring * theta")),
    _m("plant.switch_threshold", "RK4 allowed up to λh < 5 instead of 0.5",
       [T_INTEGRATOR],
       (PLANT_K, "if fabs(omega) * P.rate_bound * h < 0.5:",
        "if fabs(omega) * P.rate_bound * h < 5.0:"),
       (PLANT_K, "return bristle_rate(&P.fr, omega) * h < 0.5",
        "return bristle_rate(&P.fr, omega) * h < 5.0"),
       (PLANT, "if abs(omega) * _rate_bound(P) * h < 0.5:",
        "if abs(omega) * _rate_bound(P) * h < 5.0:"),
       (PLANT, "return bristle_rate(omega, P.friction) * h < 0.5",
        "return bristle_rate(omega, P.friction) * h < 5.0")),
    _m("plant.switch_after_step", "the RK4 trial is accepted without checking λ(ω⁺)h",
       [T_INTEGRATOR],
       (PLANT_K, "if rk4_allowed(P, trial[1], h):", "if True:"),
       (PLANT, "if _rk4_allowed(P, trial[1], h):", "if True:")),
    _m("plant.strang_old_omega", "Strang's second z half-step uses the old ω",
       [T_INTEGRATOR],
       (PLANT_K, "x[2] = z_exact_step(&P.fr, z, x[1], hh)",
        "x[2] = z_exact_step(&P.fr, z, om, hh)"),
       (PLANT, "z_exact_step(z, om_new, hh, P.friction)", "z_exact_step(z, om, hh, P.friction)")),
    _m("plant.strang_full_step", "Strang's first z step over h instead of h/2",
       [T_INTEGRATOR],
       (PLANT_K, "cdef double z = z_exact_step(&P.fr, x[2], om, hh)",
        "cdef double z = z_exact_step(&P.fr, x[2], om, h)"),
       (PLANT, "z = z_exact_step(z0, om, hh, P.friction)",
        "z = z_exact_step(z0, om, h, P.friction)")),
    _m("plant.rk4_stage_time", "RK4's third stage reads the input at t + h, not t + h/2",
       [T_INTEGRATOR],
       (PLANT_K, "rk4_stage(P, 2, x, k, wm, h)", "rk4_stage(P, 2, x, k, w1, h)"),
       (PLANT, "omega_dot(P, t3, o3, z3, wm)", "omega_dot(P, t3, o3, z3, w1)")),
    # --- exogenous signals and references --------------------------------------------------
    _m("signal.load_sign", "the load τ_d accelerates instead of decelerating",
       [T_INTEGRATOR],
       (PLANT_K, "u -= signal_eval(load, t)", "u += signal_eval(load, t)"),
       (PLANT, "u -= load(t)", "u += load(t)")),
    _m("signal.sine_phase", "Signal's sine part shifted by a quarter period (a cosine)",
       [T_INTEGRATOR],
       (PLANT_K, "y += s.amplitude * sin(s.omega * t + s.phase)",
        "y += s.amplitude * sin(s.omega * t + s.phase + 1.5707963267948966)"),
       (SIGNALS, "y += self.amplitude * math.sin(2.0 * math.pi * self.frequency * t + self.phase)",
        "y += self.amplitude * math.sin(2.0 * math.pi * self.frequency * t + self.phase"
        " + 1.5707963267948966)")),
    _m("signal.piecewise_hold", "piecewise-linear signals held at the left breakpoint",
       [T_INTEGRATOR, T_C95],
       (PLANT_K, "y += s.values[i] + (t - s.times[i]) / (s.times[i + 1] - s.times[i]) * (",
        "y += s.values[i] + 0.0 * (t - s.times[i]) / (s.times[i + 1] - s.times[i]) * ("),
       (SIGNALS, "return values[i] + w * (values[i + 1] - values[i])", "return values[i]")),
    _m("reference.acceleration_sign", "the sine reference's ω̇_d with the wrong sign",
       [T_CONTROL],
       (PLANT_K, "y[2] = -r.a * r.w * r.w * sin(wt)", "y[2] = r.a * r.w * r.w * sin(wt)"),
       (SIGNALS, "-self.amplitude * w * w * sin_wt)", "self.amplitude * w * w * sin_wt)")),
    _m("reference.callable_derivative", "from_callable's default ω_d by a one-sided difference",
       [T_CONTROL],
       (SIGNALS, "return (f(t + h) - f(t - h)) / (2 * h)", "return (f(t + h) - f(t)) / h")),
    # --- sensor and actuator (docs/models.md §b.4, docs/scenarios.md §f.2a) ----------------
    _m("sensor.zeroing", "encoder zeroed at floor(δ) instead of round(δ) (wrong for δ ≥ 0.5)",
       [T_IO],
       (IO_K, "return S.q * (floor(theta / S.q + S.delta + 0.5) - S.zero_count)",
        "return S.q * (floor(theta / S.q + S.delta + 0.5) - floor(S.delta))"),
       (PLANT, "- self.zero_count)", "- math.floor(self.params.phase_offset))")),
    _m("sensor.truncation", "encoder truncates instead of rounding half up",
       [T_IO],
       (IO_K, "return S.q * (floor(theta / S.q + S.delta + 0.5) - S.zero_count)",
        "return S.q * (floor(theta / S.q + S.delta) - S.zero_count)"),
       (PLANT, "x = theta / self.q + self.params.phase_offset + 0.5",
        "x = theta / self.q + self.params.phase_offset")),
    _m("sensor.filter_weights", "velocity low-pass with a and 1 − a swapped",
       [T_IO],
       (IO_K, "S.omega_f = S.a * S.omega_f + (1.0 - S.a) * ((th - S.theta_prev) / S.T)",
        "S.omega_f = (1.0 - S.a) * S.omega_f + S.a * ((th - S.theta_prev) / S.T)"),
       (PLANT, "self.omega_f = self.a * self.omega_f + (1.0 - self.a) * (",
        "self.omega_f = (1.0 - self.a) * self.omega_f + self.a * (")),
    _m("sensor.filter_start", "velocity filter starts from θ_−1 = 0 instead of θ_0",
       [T_IO],
       (IO_K, "        S.theta_prev = th\n        S.started = True",
        "        S.theta_prev = 0.0\n        S.started = True"),
       (PLANT, "            self.theta_prev = theta_m\n", "            self.theta_prev = 0.0\n")),
    _m("actuator.saturation", "saturation at twice the voltage limit",
       [T_IO],
       (IO_K, "return clip(u, -A.u_max, A.u_max)", "return clip(u, -2.0 * A.u_max, 2.0 * A.u_max)"),
       (PLANT, "return min(max(u, -p.u_max), p.u_max)",
        "return min(max(u, -2.0 * p.u_max), 2.0 * p.u_max)")),
    _m("actuator.dac_truncation", "the DAC truncates the code instead of rounding",
       [T_IO],
       (IO_K, "A.v_max, A.v_max) / A.dac_step + 0.5)", "A.v_max, A.v_max) / A.dac_step)"),
       (PLANT, "p.v_max), p.v_max) / p.dac_step + 0.5)", "p.v_max), p.v_max) / p.dac_step)")),
    # --- observer (docs/algorithms.md §c.3) -------------------------------------------------
    _m("observer.rate_law", "PSV and paper observer rates swapped (μ̂0 f vs σ0n f)",
       [T_OBSERVER],
       (OBS_K, "cdef double rate0 = O.nom.sigma0 if O.psv else O.mu0",
        "cdef double rate0 = O.mu0 if O.psv else O.nom.sigma0"),
       (OBS, "rate0 = n.sigma0 if s.law == \"psv\" else self.mu0",
        "rate0 = self.mu0 if s.law == \"psv\" else n.sigma0")),
    _m("observer.model_phi1", "observer model part without φ1: ẑ^m = e^{-λT} ẑ + ω T",
       [T_OBSERVER],
       (OBS_K, "cdef double zm = exp(-x) * O.zhat + omega * O.T * p",
        "cdef double zm = exp(-x) * O.zhat + omega * O.T"),
       (OBS, "zm = math.exp(-x) * self.zhat + omega * T * p",
        "zm = math.exp(-x) * self.zhat + omega * T")),
    _m("observer.injection_sign", "output injection k·err with the wrong sign",
       [T_OBSERVER, T_C95],
       (OBS_K, "cdef double inj = O.k * err * O.T * p", "cdef double inj = -O.k * err * O.T * p"),
       (OBS, "inj = s.k * err * T * p", "inj = -s.k * err * T * p")),
    _m("observer.rate_instantaneous", "interval-mean ẑ' replaced by the instantaneous ω − λẑ",
       [T_OBSERVER],
       (OBS_K, "O.zhat_dot = (zm - O.zhat) / O.T", "O.zhat_dot = omega - lam * O.zhat"),
       (OBS, "self.zhat_dot = (zm - self.zhat) / T", "self.zhat_dot = omega - lam * self.zhat")),
    _m("observer.tau_f_regressor", "τ̂_f = μ̂0 ẑ + μ̂1 ω + μ̂2 ω (ẑ' dropped)",
       [T_OBSERVER],
       (OBS_K, "O.tau_f = O.mu0 * O.zhat + O.mu1 * O.zhat_dot + O.mu2 * omega",
        "O.tau_f = O.mu0 * O.zhat + O.mu1 * omega + O.mu2 * omega"),
       (OBS, "self.tau_f = self.mu0 * self.zhat + self.mu1 * self.zhat_dot + self.mu2 * omega",
        "self.tau_f = self.mu0 * self.zhat + self.mu1 * omega + self.mu2 * omega")),
    _m("observer.e_modification", "e-modification leaks like σ-modification (|s| dropped)",
       [T_OBSERVER],
       (OBS_K, "leak = O.sigma_mu * fabs(s) if O.e_modification else O.sigma_mu",
        "leak = O.sigma_mu if O.e_modification else O.sigma_mu"),
       (OBS, "sm = st.sigma_mu * abs(s) if st.leakage == \"e\" else st.sigma_mu",
        "sm = st.sigma_mu if st.leakage == \"e\" else st.sigma_mu")),
    _m("observer.leak_target", "μ̂0 leaks toward 0 instead of toward the nominal σ0n",
       [T_OBSERVER],
       (OBS_K, "leak * (O.mu0 - O.nom.sigma0)", "leak * O.mu0"),
       (OBS, "sm * (self.mu0 - n.sigma0)", "sm * self.mu0")),
    _m("observer.mu1_regressor", "μ̂1 adapted with regressor ω instead of ẑ'",
       [T_OBSERVER],
       (OBS_K, "O.eta1 * O.zhat_dot * s", "O.eta1 * omega * s"),
       (OBS, "eta1 * self.zhat_dot * s", "eta1 * omega * s")),
    _m("observer.z_clip", "ẑ clipped at 10 z_max",
       [T_OBSERVER],
       (OBS_K, "O.zhat = clip(O.zhat_next, -O.z_max, O.z_max)",
        "O.zhat = clip(O.zhat_next, -10.0 * O.z_max, 10.0 * O.z_max)"),
       (OBS, "self.zhat = _clip(self.zhat_next, -zmax, zmax)",
        "self.zhat = _clip(self.zhat_next, -10.0 * zmax, 10.0 * zmax)")),
    # --- RFNN (docs/algorithms.md §c.4, paper (27)-(38)) ------------------------------------
    _m("rfnn.recurrent_sign", "recurrent node O = x − r O_prev",
       [T_RFNN],
       (RFNN_K, "R.O[i] = x[i] + R.r[i] * R.O[i]", "R.O[i] = x[i] - R.r[i] * R.O[i]"),
       (RFNN, "self.O[i] = x + self.r[i] * self.O[i]", "self.O[i] = x - self.r[i] * self.O[i]")),
    _m("rfnn.membership_width", "Gaussian exp(−d²/2) (σ read as a standard deviation)",
       [T_RFNN],
       (RFNN_K, "mu[at + j] = -d * d", "mu[at + j] = -0.5 * d * d"),
       (RFNN, "self.mu[i][j] = math.exp(-d * d)", "self.mu[i][j] = math.exp(-0.5 * d * d)")),
    _m("rfnn.rule_pairing", "full rule layer U_(j,l) = μ1j μ2j (second index ignored)",
       [T_RFNN],
       (RFNN_K, "* mu[(MAX_MF + b) * lanes + j])", "* mu[(MAX_MF + a) * lanes + j])"),
       (RFNN, "self.U = [mu1[j] * mu2[k] for j in range(n) for k in range(n)]",
        "self.U = [mu1[j] * mu2[j] for j in range(n) for k in range(n)]")),
    _m("rfnn.sigma_modification", "σ-modification of Ŵ with the wrong sign",
       [T_RFNN],
       (RFNN_K, "- sigma_w[j] * W[l * lanes + j])", "+ sigma_w[j] * W[l * lanes + j])"),
       (RFNN, "self.W = [w + T * (st.eta_w * u * s - st.sigma_w * w)",
        "self.W = [w + T * (st.eta_w * u * s + st.sigma_w * w)")),
    _m("rfnn.projection", "norm projection scales by W_max/‖Ŵ‖² instead of W_max/‖Ŵ‖",
       [T_RFNN],
       (RFNN_K, "scale[j] = W_max[j] / sqrt(scale[j])", "scale[j] = W_max[j] / scale[j]"),
       (RFNN, "scale = st.W_max / math.sqrt(norm2)", "scale = st.W_max / norm2")),
    _m("rfnn.backprop_mean", "∂y/∂m with 1/σ instead of 1/σ²",
       [T_RFNN],
       (RFNN_K, "R.m[idx] += R.eta_m * delta * dy_dmu * mu * 2.0 * diff / s2",
        "R.m[idx] += R.eta_m * delta * dy_dmu * mu * 2.0 * diff / R.sig[idx]"),
       (RFNN, "self.m[i][j] += st.learn_means * delta * dy_dmu * mu * 2.0 * diff / s2",
        "self.m[i][j] += st.learn_means * delta * dy_dmu * mu * 2.0 * diff / self.sig[i][j]")),
    _m("rfnn.backprop_width", "∂y/∂σ with 1/σ² instead of 1/σ³",
       [T_RFNN],
       (RFNN_K, "2.0 * diff * diff / (s2 * R.sig[idx])", "2.0 * diff * diff / s2"),
       (RFNN, "/ (s2 * self.sig[i][j]))", "/ s2)")),
    _m("rfnn.backprop_second_input", "∂y/∂μ2j summed over the wrong rule index",
       [T_RFNN],
       (RFNN_K, "dy_dmu += R.W[l * n + j] * R.mu[l]", "dy_dmu += R.W[j * n + l] * R.mu[l]"),
       (RFNN, "dy_dmu += self.W[k * n + j] * self.mu[0][k]",
        "dy_dmu += self.W[j * n + k] * self.mu[0][k]")),
    _m("rfnn.backprop_recurrent", "∂O/∂r taken as O(N) instead of O(N−1)",
       [T_RFNN],
       (RFNN_K, "g_r += dy_dmu * mu * (-2.0 * diff / s2) * R.O_prev[i]",
        "g_r += dy_dmu * mu * (-2.0 * diff / s2) * R.O[i]"),
       (RFNN, "g_r += dy_dmu * mu * (-2.0 * diff / s2) * self.O_prev[i]",
        "g_r += dy_dmu * mu * (-2.0 * diff / s2) * self.O[i]")),
    _m("rfnn.input_scaling", "ω̇_d normalised by AΩ instead of AΩ²",
       [T_RFNN],
       (RFNN, "scale = (abs(reference.amplitude) * w, abs(reference.amplitude) * w * w)",
        "scale = (abs(reference.amplitude) * w, abs(reference.amplitude) * w)")),
    # --- adaptive bound (docs/algorithms.md §c.4 step 19, docs/lyapunov.md §d.6) -----------
    _m("bound.dead_zone", "Ê integrates |s| with no dead-zone",
       [T_CONTROL],
       (BOUND_K, "(a - B.dead_zone if a > B.dead_zone else 0.0)", "a"),
       (BOUND, "max(a - st.dead_zone, 0.0)", "a")),
    _m("bound.layer_width", "robust term Ê sat(2s/φ): half the boundary layer",
       [T_CONTROL],
       (BOUND_K, "return B.E * clip(s / B.phi, -1.0, 1.0)",
        "return B.E * clip(2.0 * s / B.phi, -1.0, 1.0)"),
       (BOUND, "x = s / self.phi", "x = 2.0 * s / self.phi")),
    _m("bound.leak_sign", "σ_E leakage pushes Ê away from Ê0",
       [T_CONTROL],
       (BOUND_K, "- B.sigma * (B.E - B.E0)), 0.0, B.E_max)",
        "+ B.sigma * (B.E - B.E0)), 0.0, B.E_max)"),
       (BOUND, "- st.sigma * (self.E - st.E0))", "+ st.sigma * (self.E - st.E0))")),
    # --- controllers (docs/algorithms.md §c.1-c.2, PID) -------------------------------------
    _m("smc.boundary_layer", "K_sw sat(s) instead of K_sw sat(s/φ)",
       [T_CONTROL],
       (CONTROL_K, "v += C.K_sw * clip(s / C.phi, -1.0, 1.0)", "v += C.K_sw * clip(s, -1.0, 1.0)"),
       (CTRL, "v += c.K_sw * _clip(s / c.phi, 1.0)", "v += c.K_sw * _clip(s, 1.0)")),
    _m("smc.feedforward", "u_fb = J(ω̇_d + k1 e) + α s (e for ė)",
       [T_CONTROL],
       (CONTROL_K, "cdef double v = C.J * (y[Y_WDD] + C.k1 * ed) + C.alpha * s",
        "cdef double v = C.J * (y[Y_WDD] + C.k1 * e) + C.alpha * s"),
       (CTRL, "v = c.J * (m.omega_d_dot + c.k1 * ed) + c.alpha * s",
        "v = c.J * (m.omega_d_dot + c.k1 * e) + c.alpha * s")),
    _m("pid.anti_windup", "PID integrates through saturation (no anti-windup)",
       [T_CONTROL],
       (CONTROL_K, "if not ((v > C.u_max and e > 0.0) or (v < -C.u_max and e < 0.0)):",
        "if True:"),
       (CTRL, "if not ((v > c.u_max and e > 0.0) or (v < -c.u_max and e < 0.0)):", "if True:")),
    # --- experiments ------------------------------------------------------------------------
    _m("paper.offsets", "metrics averaged over δ = 0.5 instead of 0.6",
       [T_EXPERIMENTS],
       (PAPER, "OFFSETS = (0.0, 0.2, 0.4, 0.6, 0.8)", "OFFSETS = (0.0, 0.2, 0.4, 0.5, 0.8)")),
    _m("paper.average", "run() divides the sum over offsets by n + 1",
       [T_EXPERIMENTS],
       (PAPER, "for m in per_offset.values()) / len(per_offset) for k in keys}",
        "for m in per_offset.values()) / (len(per_offset) + 1) for k in keys}")),
    _m("paper.scenario_m1", "scenario M1 with τs ×1.2 instead of ×1.3",
       [T_EXPERIMENTS],
       (PAPER, "_M1 = dict(Fc=1.3, Fs=1.3,", "_M1 = dict(Fc=1.3, Fs=1.2,")),
    _m("paper.scenario_e_inertia", "scenario E with J_true = 1.1 J",
       [T_EXPERIMENTS],
       (PAPER, "_m1().scaled(J=1.2)", "_m1().scaled(J=1.1)")),
    _m("paper.scenario_b_load", "scenario B with the M1 load (+0.002 N·m)",
       [T_EXPERIMENTS],
       (PAPER, "TABLE1_CORRECTED, paper_disturbance(-0.002)",
        "TABLE1_CORRECTED, paper_disturbance(0.002)")),
    _m("canudas.e7_period", "E7's cycle period over the crossings count, not its intervals",
       [T_C95],
       (C95, "\"cycle_period\": float((ups[-1] - ups[0]) / (len(ups) - 1))}",
        "\"cycle_period\": float((ups[-1] - ups[0]) / len(ups))}")),
    # --- designs pinned to their rule (tests/test_pinned_designs.py) ------------------------
    _m("design.pid_kp_rule", "baselines' kp = Jω_c² instead of 3Jω_c² (no triple pole)",
       [T_DESIGNS],
       (BASELINES_X, "\"kp\": 3 * J * g * g", "\"kp\": J * g * g")),
    _m("design.pid_kd_rule", "baselines' kd = Jω_c instead of 3Jω_c",
       [T_DESIGNS],
       (BASELINES_X, "\"kd\": 3 * J * g}", "\"kd\": J * g}")),
    _m("design.true_inertia", "baselines designed on the true plant's J, not the nominal one",
       [T_DESIGNS],
       (BASELINES_X, "J, nominal = sc.nominal.J, sc.nominal.friction",
        "J, nominal = sc.plant.J, sc.nominal.friction")),
    _m("design.dob_cutoff", "SMC_DOB's Q-filter a = exp(−f_q T): the cut-off read as rad/s",
       [T_DESIGNS],
       (BASELINES, "self.a = math.exp(-2.0 * math.pi * self.f_q * self.T)",
        "self.a = math.exp(-self.f_q * self.T)")),
    _m("design.dob_wiring", "build() hands SMC_DOB the SMC's k1 and α swapped",
       [T_DESIGNS],
       (BASELINES_X, "SMCDisturbanceObserver(J, smc.k1, smc.alpha, g,",
        "SMCDisturbanceObserver(J, smc.alpha, smc.k1, g,")),
    _m("design.identify_kd", "the identification PID's kd = J·pole (no triple pole)",
       [T_DESIGNS],
       (IDENTIFY_X, "kd=3.0 * J * pole)", "kd=J * pole)")),
    _m("design.smc_alpha", "SMC default α = 0.05 (αT/J = 0.81 > 0.5)",
       [T_DESIGNS],
       (CTRL, "alpha: float = 0.02", "alpha: float = 0.05")),
    _m("design.smc_k1_hz", "SMC default k1 = 6.4 (the e-pole's Hz read as rad/s)",
       [T_DESIGNS],
       (CTRL, "k1: float = 40.0", "k1: float = 6.4")),
    _m("design.psv_kz", "PSV default kz = 1 (ω_n = 30 rad/s, not 52.4)",
       [T_DESIGNS],
       (CTRL, "sigma_mu: float = 0.05, kz: float = 3.0,",
        "sigma_mu: float = 0.05, kz: float = 1.0,")),
    _m("design.observer_z_max", "the observer's clip z_max = max(Fc, Fs)/σ0 (the factor 2 lost)",
       [T_DESIGNS],
       (OBS, "else 2.0 * nominal.F_max / nominal.sigma0", "else nominal.F_max / nominal.sigma0")),
    _m("design.observer_mu0_box", "μ̂0's box from 0 (not 0.2 μ0n): the observer rate may vanish",
       [T_DESIGNS],
       (OBS, "mu0_box: tuple = (0.2, 5.0)", "mu0_box: tuple = (0.0, 5.0)")),
    # --- report verdicts on both sides (tests/test_pinned_verdicts.py) ---------------------
    _m("verdict.ordering_boundary", "the ordering holds at a ratio equal to its threshold (>=)",
       [T_VERDICTS],
       (REPORT, "r[p][key] > th for p",
        "r[p][key] >= th for p")),
    _m("verdict.trend_low_boundary", "trend DECREASING at q = 0.8 (<= for <)",
       [T_VERDICTS],
       (REPORT, "(Trend.DECREASING if q < 0.8 else",
        "(Trend.DECREASING if q <= 0.8 else")),
    _m("verdict.trend_high", "trend GROWING above 1.5 instead of 1.05",
       [T_VERDICTS],
       (REPORT, "else Trend.GROWING if q > 1.05 else",
        "else Trend.GROWING if q > 1.5 else")),
    _m("verdict.order_band_upper", "the O(T) floor's order band without its upper end 1.2",
       [T_VERDICTS],
       (REPORT, "o_t = all(0.8 < o < 1.2 for o in orders)",
        "o_t = all(0.8 < o for o in orders)")),
    _m("verdict.leak_one_sided", "the leak's 20 % band without abs(): one-sided",
       [T_VERDICTS],
       (REPORT, "if abs(nl[\"rms_error_last_half\"] / floors[0] - 1) < 0.2",
        "if (nl[\"rms_error_last_half\"] / floors[0] - 1) < 0.2")),
    _m("verdict.estimate_one_sided", "an estimate within 10 % without abs(): one-sided",
       [T_VERDICTS],
       (REPORT, "close = {k: abs(est[k][0] / _M1[f\"sigma{k[-1]}\"] - 1) < 0.1",
        "close = {k: (est[k][0] / _M1[f\"sigma{k[-1]}\"] - 1) < 0.1")),
    _m("verdict.bound_drift_boundary", "the bound drifts to its cap at Ê = 0.9 E_max (>=)",
       [T_VERDICTS],
       (REPORT, "> 0.9 * p[\"E_max\"]",
        ">= 0.9 * p[\"E_max\"]")),
    _m("verdict.factor_worse_band", "an error ratio above 1 is worse (the 10 % band dropped)",
       [T_VERDICTS],
       (REPORT, 'if q > 1.0 + SAME_WITHIN:\n        return f"{q:.1f}× worse"',
        'if q > 1.0:\n        return f"{q:.1f}× worse"')),
    _m("verdict.factor_better_band", "better below 1 − 0.1 instead of 1/(1 + 0.1)",
       [T_VERDICTS],
       (REPORT, 'if q < 1.0 / (1.0 + SAME_WITHIN):\n        return f"{1.0 / q:.1f}× better"',
        'if q < 1.0 - SAME_WITHIN:\n        return f"{1.0 / q:.1f}× better"')),
    _m("verdict.recurrence_band", "the recurrence helps when any r > 0 is smaller at all",
       [T_VERDICTS],
       (REPORT, "helps = rms_by_r[best] < rms_by_r[0.0] / (1.0 + SAME_WITHIN)",
        "helps = rms_by_r[best] < rms_by_r[0.0]")),
    _m("verdict.share_boundary", "the adaptation adds almost nothing at a share of 0.9 (>=)",
       [T_VERDICTS],
       (REPORT, "if share > 0.9 else",
        "if share >= 0.9 else")),
    _m("verdict.psv_one_sided", "the PSV matches SMC_RFNS without abs(): one-sided",
       [T_VERDICTS],
       (REPORT, "if abs(psv_vs - 1) < 0.15",
        "if psv_vs - 1 < 0.15")),
    _m("verdict.switching_boundary", "the switching SMC beats SMC_OB at an equal error (<=)",
       [T_VERDICTS],
       (REPORT, "if sw[\"rms_error\"] < ob[\"rms_error\"]",
        "if sw[\"rms_error\"] <= ob[\"rms_error\"]")),
    _m("verdict.rfnn_c_one_sided", "the RFNN adds nothing on C, without abs(): one-sided",
       [T_VERDICTS],
       (REPORT, "if abs(q - 1) < 0.1 else",
        "if q - 1 < 0.1 else")),
    _m("verdict.significance_ends", "significance read from the wrong ends of the interval",
       [T_VERDICTS],
       (REPORT, "verdict = (\"a worse\" if lo > 0 else \"a better\" if hi < 0",
        "verdict = (\"a worse\" if hi > 0 else \"a better\" if lo < 0")),
    _m("verdict.significance_boundary", "an interval touching 0 called significant (>= 0)",
       [T_VERDICTS],
       (REPORT, "verdict = (\"a worse\" if lo > 0 else \"a better\" if hi < 0",
        "verdict = (\"a worse\" if lo >= 0 else \"a better\" if hi <= 0")),
    _m("verdict.sensitivity_boundary", "the sensitivity's factor 3 held with its interval "
       "touching 3 (>=)",
       [T_VERDICTS],
       (SENS, "verdict = \"holds\" if lo > at else",
        "verdict = \"holds\" if lo >= at else")),
    _m("verdict.sensitivity_tie", "a best variant ranked with a paired interval touching 0",
       [T_VERDICTS],
       (SENS, "if not lo > 0.0:",
        "if not lo >= 0.0:")),
    _m("verdict.sensitivity_guideline", "a point at αT/J = 0.5 marked past the guideline (>=)",
       [T_VERDICTS],
       (SENS, "return [q > ALPHA_T_OVER_J_MAX for q",
        "return [q >= ALPHA_T_OVER_J_MAX for q")),
    _m("verdict.c95_e2_boundary", "E2: F(0+) equal to the settled value called below (<=)",
       [T_VERDICTS],
       (C95R, "_holds(m[\"F0\"] < m[\"F_final\"]",
        "_holds(m[\"F0\"] <= m[\"F_final\"]")),
    _m("verdict.c95_e3_any_gap", "E3: larger when any gap (not every gap) is positive",
       [T_VERDICTS],
       (C95R, "all(g > 0 for g in gaps)",
        "any(g > 0 for g in gaps)")),
    _m("verdict.c95_monotone_weak", "E3/E5 monotone with equal neighbours allowed (>= 0)",
       [T_VERDICTS],
       (C95R, "return bool(np.all(sign * d > 0))",
        "return bool(np.all(sign * d >= 0))")),
    _m("verdict.c95_e6_spread_boundary", "E6: periodic at a spread of exactly 1e-6 (<=)",
       [T_VERDICTS],
       (C95R, "len(onsets) > 1 and spread < 1e-6",
        "len(onsets) > 1 and spread <= 1e-6")),
    _m("verdict.c95_e7_amplitude_boundary", "E7: hunting at an amplitude of exactly 1 mm (>=)",
       [T_VERDICTS],
       (C95R, "_holds(amplitude > 1e-3",
        "_holds(amplitude >= 1e-3")),
    _m("verdict.c95_e7_order_band_upper", "E7: the O(T) band without its upper end 1.2",
       [T_VERDICTS],
       (C95R, "all(0.8 < q < 1.2 for q in conv[\"order_overshoot\"])",
        "all(0.8 < q for q in conv[\"order_overshoot\"])")),
    _m("verdict.c95_e8_clip", "E8: the clip flag read from the reported run, not the 1 ms loop",
       [T_VERDICTS],
       (C95R, "_holds(dig[\"zhat_clipped\"], \"sits on the clip\"",
        "_holds(m[\"zhat_clipped\"], \"sits on the clip\"")),
    # --- both sides of limits, clamps and flags (tests/test_pinned_symmetry.py) ------------
    _m("symmetry.pid_anti_windup_lower", "PID anti-windup at −u_max freezes for e > 0 (wrong sign)",
       [T_SYMMETRY],
       (CONTROL_K, "if not ((v > C.u_max and e > 0.0) or (v < -C.u_max and e < 0.0)):",
        "if not ((v > C.u_max and e > 0.0) or (v < -C.u_max and e > 0.0)):"),
       (CTRL, "if not ((v > c.u_max and e > 0.0) or (v < -c.u_max and e < 0.0)):",
        "if not ((v > c.u_max and e > 0.0) or (v < -c.u_max and e > 0.0)):")),
    _m("symmetry.pid_ff_anti_windup_lower", "PID_FF integrates while saturated unless e < 0",
       [T_SYMMETRY],
       (BASELINES, "if clipped == u or (u > 0) != (e > 0):", "if clipped == u or e < 0:")),
    _m("symmetry.smc_limit_lower", "the SMC's output limit at −2u_max below, +u_max above",
       [T_SYMMETRY],
       (CONTROL_K, "return clip(v, -C.u_max, C.u_max)", "return clip(v, -2.0 * C.u_max, C.u_max)"),
       (CTRL, "return _clip(v, c.u_max)", "return min(max(v, -2.0 * c.u_max), c.u_max)")),
    _m("symmetry.actuator_saturation_lower", "actuator saturation at −2u_max below, +u_max above",
       [T_SYMMETRY],
       (IO_K, "return clip(u, -A.u_max, A.u_max)", "return clip(u, -2.0 * A.u_max, A.u_max)"),
       (PLANT, "return min(max(u, -p.u_max), p.u_max)",
        "return min(max(u, -2.0 * p.u_max), p.u_max)")),
    _m("symmetry.dac_code_min", "DAC codes symmetric ±(2^(b−1) − 1): the lowest code lost",
       [T_SYMMETRY],
       (ENGINE, "A.code_min = -(2.0 ** (bits - 1)) if bits else 0.0",
        "A.code_min = -(2.0 ** (bits - 1)) + 1.0 if bits else 0.0"),
       (PLANT, "self.code_min = -(2.0 ** (bits - 1)) if bits else 0.0",
        "self.code_min = -(2.0 ** (bits - 1)) + 1.0 if bits else 0.0")),
    _m("symmetry.observer_clip_lower", "the observer's ẑ clipped at −10 z_max below, +z_max above",
       [T_SYMMETRY],
       (OBS_K, "O.zhat = clip(O.zhat_next, -O.z_max, O.z_max)",
        "O.zhat = clip(O.zhat_next, -10.0 * O.z_max, O.z_max)"),
       (OBS, "self.zhat = _clip(self.zhat_next, -zmax, zmax)",
        "self.zhat = _clip(self.zhat_next, -10.0 * zmax, zmax)")),
    _m("symmetry.safety_clip_lower", "the rig's torque clip at −2u_max below",
       [T_SYMMETRY],
       (SAFETY, "if u < -self.u_max:", "if u < -2.0 * self.u_max:")),
    _m("symmetry.safety_limit_one_sided", "position/velocity limits on the value, not |value|",
       [T_SYMMETRY],
       (SAFETY, "if not abs(value) <= limit:", "if not value <= limit:")),
    _m("symmetry.firmware_clamp_flag_lower", "the device's clamp flag for positive over-range only",
       [T_SYMMETRY],
       (RIG_CORE, "c->clamped = a[0] > c->vmax_uv || a[0] < -c->vmax_uv;",
        "c->clamped = a[0] > c->vmax_uv;")),
    _m("symmetry.firmware_clamp_boundary", "the clamp flag set at exactly ±v_max (>= for >)",
       [T_SYMMETRY],
       (RIG_CORE, "c->clamped = a[0] > c->vmax_uv || a[0] < -c->vmax_uv;",
        "c->clamped = a[0] >= c->vmax_uv || a[0] <= -c->vmax_uv;")),
    _m("symmetry.firmware_clamp_lower", "the device clamps positive over-range commands only",
       [T_SYMMETRY],
       (RIG_CORE, "a[0] < -c->vmax_uv ? -c->vmax_uv : a[0];", "a[0];")),
    _m("symmetry.firmware_soft_limit_lower", "the lower soft limit blocks retreat, not drive",
       [T_SYMMETRY],
       (RIG_CORE, "(counts <= c->limit_lo && uv < 0)", "(counts <= c->limit_lo && uv > 0)")),
    # --- grader tolerances from outside (tests/test_pinned_tolerances.py) ------------------
    _m("tolerance.l03_fit_fc", "L03 steady-state fit: Fc accepted within 2 % (not 1 %)",
       [T_TOLERANCES],
       (L03, "\"Fc\": 0.01, \"Fs\": 0.01", "\"Fc\": 0.02, \"Fs\": 0.01")),
    _m("tolerance.l03_fit_vs", "L03 steady-state fit: vs accepted within 5 % (not 3 %)",
       [T_TOLERANCES],
       (L03, "\"vs\": 0.03, \"sigma2\": 0.25}", "\"vs\": 0.05, \"sigma2\": 0.25}")),
    _m("tolerance.l03_fit_sigma2", "L03 steady-state fit: σ2 accepted within 30 % (not 25 %)",
       [T_TOLERANCES],
       (L03, "\"vs\": 0.03, \"sigma2\": 0.25}", "\"vs\": 0.03, \"sigma2\": 0.3}")),
    _m("tolerance.l03_presliding", "L03 presliding fit: σ0 accepted within 6 % (not 5 %)",
       [T_TOLERANCES],
       (L03, "if not close(got, p.sigma0, 0.0, 0.05):", "if not close(got, p.sigma0, 0.0, 0.06):")),
    _m("tolerance.l03_identified_fs", "L03 identified Fs accepted within 5 % (not 3 %)",
       [T_TOLERANCES],
       (L03, "TOLERANCES = {\"Fc\": 0.03, \"Fs\": 0.03,",
        "TOLERANCES = {\"Fc\": 0.03, \"Fs\": 0.05,")),
    _m("tolerance.l03_identified_vs", "L03 identified vs accepted within 20 % (not 10 %)",
       [T_TOLERANCES],
       (L03, "\"vs\": 0.10, \"sigma2\": 0.25", "\"vs\": 0.20, \"sigma2\": 0.25")),
    _m("tolerance.l03_identified_sigma0", "L03 identified σ0 accepted within 20 % (not 15 %)",
       [T_TOLERANCES],
       (L03, "\"sigma2\": 0.25, \"sigma0\": 0.15}", "\"sigma2\": 0.25, \"sigma0\": 0.2}")),
    _m("tolerance.l02_lyapunov", "L02 fractions of increasing V within four samples (not three)",
       [T_TOLERANCES],
       (L02, "tol = 3.0 / max(n - 1, 1)", "tol = 4.0 / max(n - 1, 1)")),
    _m("tolerance.l01_improvement_observer", "L01 observer RMS errors within 10 % (not 5 %)",
       [T_TOLERANCES],
       (L01, "rtol = 1e-6 if name == \"rms_smc\" else 0.05",
        "rtol = 1e-6 if name == \"rms_smc\" else 0.1")),
    _m("tolerance.l01_improvement_smc", "L01 plain-SMC RMS error within 1e-4 (not 1e-6)",
       [T_TOLERANCES],
       (L01, "rtol = 1e-6 if name == \"rms_smc\" else 0.05",
        "rtol = 1e-4 if name == \"rms_smc\" else 0.05")),
    # --- the batch kernel: every row equals its single run (tests/test_batch.py) -----------
    _m("batch.rms_divisor", "the window's RMS error divided by all samples, not the window's",
       [T_BATCH],
       (BATCH_K, "metrics[j, 2] = sqrt(L.sum_e2 / n_e)",
        "metrics[j, 2] = sqrt(L.sum_e2 / n_samples)")),
    _m("batch.du_count", "Δu's RMS counts k = 0, which has no increment",
       [T_BATCH],
       (BATCH_K, "n_du = k_hi - (k_lo if k_lo > 0 else 1) + 1", "n_du = k_hi - k_lo + 1")),
    _m("batch.du_first_sample", "the first increment taken from u_−1 = 0 (k ≥ 1 dropped)",
       [T_BATCH],
       (BATCH_K, "if k >= 1 and k_lo <= k <= k_hi:", "if k_lo <= k <= k_hi:")),
    _m("batch.du_applied", "rms_du_applied from the requested torque, not the applied one",
       [T_BATCH],
       (BATCH_K, "L.sum_dua2 += (ua - L.ua_prev) * (ua - L.ua_prev)",
        "L.sum_dua2 += (u - L.u_prev) * (u - L.u_prev)")),
    _m("batch.max_error_last", "max |e_k| holds the last |e_k|, not the largest",
       [T_BATCH],
       (BATCH_K, "L.max_e = fabs(e) if fabs(e) > L.max_e else L.max_e", "L.max_e = fabs(e)")),
    _m("batch.load_midpoint", "RK4's midpoint load τ_d(t + h), not τ_d(t + h/2)",
       [T_BATCH, T_PINNED_BATCH],
       (BATCH_K, "dm[d] = signal_eval(&loads[d], t + 0.5 * h)",
        "dm[d] = signal_eval(&loads[d], t + h)")),
    _m("batch.load_sign", "the load τ_d added to u at the sub-step's start",
       [T_BATCH, T_PINNED_BATCH],
       (BATCH_K, "w0[j] = ua[j] - d0[d]", "w0[j] = ua[j] + d0[d]")),
    _m("batch.rk4_third_stage", "RK4's third stage on every lane reads τ_d at t + h",
       [T_BATCH, T_PINNED_BATCH],
       (BATCH_K, "_stage_lanes(S, 2, x, k, wm, h)", "_stage_lanes(S, 2, x, k, w1, h)")),
    _m("batch.substep_time", "every sub-step reads the load at the sample's start t_k",
       [T_BATCH, T_PINNED_BATCH],
       (BATCH_K, "t = t0 + i * h", "t = t0")),
    _m("batch.hybrid_after_step", "a lane keeps the RK4 trial without checking λ(ω⁺)h",
       [T_BATCH],
       (BATCH_K, "and rk4_allowed(&P[j], trial[LANES + j], h):", ":")),
    _m("batch.noise_index", "every sample reads the lane's first noise value",
       [T_BATCH],
       (BATCH_K, "nz = L.noise[k] if L.noise != NULL else 0.0",
        "nz = L.noise[0] if L.noise != NULL else 0.0")),
    _m("batch.theta_end", "θ(end) reported from the velocity plane",
       [T_BATCH],
       (BATCH_K, "metrics[j, 0] = self.x[j]", "metrics[j, 0] = self.x[LANES + j]")),
    # --- Monte-Carlo studies (tests/test_montecarlo_promises.py, docs/batch.md) ------------
    _m("montecarlo.seed_plus_row", "row i drawn from default_rng(seed + i): row i+1 of seed − 1",
       [T_MC_PROMISES],
       (MC, "rng = np.random.default_rng([self.seed, i])",
        "rng = np.random.default_rng(self.seed + i)")),
    _m("montecarlo.seed_row_swapped", "row i drawn from default_rng([i, seed])",
       [T_MC_PROMISES],
       (MC, "rng = np.random.default_rng([self.seed, i])",
        "rng = np.random.default_rng([i, self.seed])")),
    _m("montecarlo.seed_word", "seeds of 2**32 and more accepted (SeedSequence splits them)",
       [T_MC_PROMISES],
       (MC, "require(0 <= seed < 2**32, \"PlantSampler\"", "require(0 <= seed, \"PlantSampler\"")),
    _m("montecarlo.nominal_first_ignored", "row 0 nominal even with nominal_first=False",
       [T_MC_PROMISES],
       (MC, "if i == 0 and self.nominal_first:", "if i == 0:")),
    _m("montecarlo.uniform_scale", "Uniform draws over [lo, (lo + hi)/2]",
       [T_MC_PROMISES],
       (MC, "return float(rng.uniform(self.lo, self.hi))",
        "return float(rng.uniform(self.lo, 0.5 * (self.lo + self.hi)))")),
    _m("montecarlo.normal_variance", "Normal's std read as a variance",
       [T_MC_PROMISES],
       (MC, "return float(rng.normal(self.mean, self.std))",
        "return float(rng.normal(self.mean, self.std ** 2))")),
    _m("montecarlo.j_on_friction", "the J factor applied to the friction as well",
       [T_MC_PROMISES],
       (MC, "friction = {k: v for k, v in factors.items() if k != \"J\"}",
        "friction = dict(factors)")),
    _m("montecarlo.median_mean", "summary's median is the mean",
       [T_MC_PROMISES],
       (MC, "\"rms_error_median\": float(np.median(ok))",
        "\"rms_error_median\": float(np.mean(ok))")),
    _m("montecarlo.p95_level", "summary's p95 is the 90th percentile",
       [T_MC_PROMISES],
       (MC, "float(np.percentile(ok, 95))", "float(np.percentile(ok, 90))")),
    _m("montecarlo.p95_nearest", "summary's p95 a sample (nearest rank), not interpolated",
       [T_MC_PROMISES],
       (MC, "float(np.percentile(ok, 95))", "float(np.percentile(ok, 95, method=\"nearest\"))")),
    _m("montecarlo.stats_all_rows", "the statistics over every row, not the ok ones",
       [T_MC_PROMISES],
       (MC, "ok = t[\"rms_error\"][t[\"status\"] == \"ok\"]",
        "ok = t[\"rms_error\"][t[\"status\"] != \"failed\"]")),
    _m("montecarlo.diverged_count", "summary counts every row not ok as diverged",
       [T_MC_PROMISES],
       (MC, "\"diverged\": int((t[\"status\"] == \"diverged\").sum())",
        "\"diverged\": int((t[\"status\"] != \"ok\").sum())")),
    _m("montecarlo.controller_unbound", "controllers re-filled from each sampled plant",
       [T_MC_PROMISES],
       (MC, "return ctrl.bind(base, PAPER_REFERENCE)", "return ctrl")),
    # --- identification's first estimates (docs/identification.md steps 1-5) --------------
    _m("identify.stribeck_exponent", "the map's dip exp(−|v|/vs) instead of exp(−(v/vs)²)",
       [T_PINNED_IDENTIFY, T_IDENTIFY],
       (ESTIMATE, "return np.sign(v) * (Fc + (Fs - Fc) * np.exp(-(v / vs) ** 2)) + sigma2 * v",
        "return np.sign(v) * (Fc + (Fs - Fc) * np.exp(-np.abs(v / vs))) + sigma2 * v")),
    _m("identify.fit_unfolded", "both directions not folded: u against |v| without sgn(v)",
       [T_PINNED_IDENTIFY, T_IDENTIFY],
       (ESTIMATE, "speed, torque = np.abs(v[used]), np.sign(v[used]) * u[used]",
        "speed, torque = np.abs(v[used]), u[used]")),
    _m("identify.dead_zone_one_sided", "the dead zone applied to v, not |v|: v < 0 all dropped",
       [T_PINNED_IDENTIFY, T_IDENTIFY],
       (ESTIMATE, "used = np.abs(v) >= dead_zone", "used = v >= dead_zone")),
    _m("identify.dip_points", "a point is on the Stribeck dip 10⁻³ of the level above the "
       "sliding line, not 10⁻⁶", [T_IDENTIFY_PLANTS],
       (ESTIMATE, "max(3.0 * spread, 1e-6 * abs(coef[0]))",
        "max(3.0 * spread, 1e-3 * abs(coef[0]))")),
    _m("identify.sigma0_linear", "presliding read as a linear spring θ = u/σ0",
       [T_PINNED_IDENTIFY, T_IDENTIFY],
       (ESTIMATE, "x = -Fs * np.log1p(-np.clip(u / Fs, 0.0, 0.99))", "x = u")),
    _m("identify.inertia_u_mean", "the inertia fit uses u_k, not the mean of u_{k−1} and u_k",
       [T_PINNED_IDENTIFY],
       (ESTIMATE, "net = 0.5 * (run.u[1:-1] + run.u[:-2])",
        "net = 0.5 * (run.u[1:-1] + run.u[1:-1])")),
    _m("identify.inertia_friction_sign", "the inertia fit adds the friction to u",
       [T_PINNED_IDENTIFY],
       (ESTIMATE, "+ run.u[:-2]) - stribeck_map(vel,", "+ run.u[:-2]) + stribeck_map(vel,")),
    _m("identify.inertia_acc_scale", "θ̈ as the second difference over T, not T²",
       [T_PINNED_IDENTIFY],
       (ESTIMATE, "acc = (th[2:] - 2.0 * th[1:-1] + th[:-2]) / T**2",
        "acc = (th[2:] - 2.0 * th[1:-1] + th[:-2]) / T")),
    _m("identify.critical_damping", "σ1 = √(σ0 J) − σ2: ζ = 1/2, not critical",
       [T_PINNED_IDENTIFY, T_IDENTIFY],
       (ESTIMATE, "return max(0.0, 2.0 * math.sqrt(sigma0 * J) - sigma2)",
        "return max(0.0, math.sqrt(sigma0 * J) - sigma2)")),
    _m("identify.breakaway_sample", "break-away torque read at the first sliding sample",
       [T_PINNED_IDENTIFY],
       (ESTIMATE, "return float(run.u[max(k - 1, 0)]), float(run.t[k])",
        "return float(run.u[k]), float(run.t[k])")),
    _m("identify.steady_resolution", "the steadiness test without the encoder's two counts",
       [T_PINNED_IDENTIFY, T_IDENTIFY],
       (ESTIMATE, "allowed = max_spread * abs(speed) + 2.0 * resolution / (dt / 10.0)",
        "allowed = max_spread * abs(speed)")),
    _m("identify.tracking_pid_ki", "the identification PID's ki = Jω_c² (no triple pole)",
       [T_DESIGNS],
       (IDENTIFY_X, "ki=J * pole**3,", "ki=J * pole**2,")),
    # --- statistics over noise seeds (tests/test_pinned_statistics.py) ---------------------
    _m("statistics.t_level", "the t quantile at level, not 0.5 + level/2 (one-sided)",
       [T_STATS],
       (STATS, "_st.t.ppf(0.5 + level / 2, x.size - 1)", "_st.t.ppf(level, x.size - 1)")),
    _m("statistics.t_dof", "the t quantile with n degrees of freedom, not n − 1",
       [T_STATS],
       (STATS, "_st.t.ppf(0.5 + level / 2, x.size - 1)", "_st.t.ppf(0.5 + level / 2, x.size)")),
    _m("statistics.std_ddof", "the sample std with ddof = 0",
       [T_STATS],
       (STATS, "* x.std(ddof=1) / math.sqrt(x.size)", "* x.std() / math.sqrt(x.size)")),
    _m("statistics.sqrt_n", "the standard error std/n, not std/√n",
       [T_STATS],
       (STATS, "* x.std(ddof=1) / math.sqrt(x.size)", "* x.std(ddof=1) / x.size")),
    _m("statistics.min_values", "an interval of one value accepted (NaN half-width)",
       [T_STATS],
       (STATS, "if x.size < 2:", "if x.size < 1:")),
    _m("statistics.paired_sign", "the paired difference RMS(b) − RMS(a)",
       [T_STATS],
       (STATS, "d = rms[index[a]] - rms[index[b]]", "d = rms[index[b]] - rms[index[a]]")),
    _m("statistics.unpaired_test", "Welch's unpaired t-test for the paired seeds",
       [T_STATS],
       (STATS, "_st.ttest_rel(rms[index[a]], rms[index[b]])",
        "_st.ttest_ind(rms[index[a]], rms[index[b]], equal_var=False)")),
    _m("statistics.worse_fraction_ties", "ties counted as a worse a",
       [T_STATS],
       (STATS, "\"a_worse_fraction\": float(np.mean(d > 0))",
        "\"a_worse_fraction\": float(np.mean(d >= 0))")),
    _m("statistics.mean_ratio", "the mean of the per-seed ratios, not the ratio of the means",
       [T_STATS],
       (STATS, "\"mean_ratio\": float(rms[index[a]].mean() / rms[index[b]].mean())",
        "\"mean_ratio\": float(np.mean(rms[index[a]] / rms[index[b]]))")),
    _m("statistics.no_spread", "no_spread read from a's errors, not the differences",
       [T_STATS],
       (STATS, "no_spread = bool(np.ptp(d) == 0.0)",
        "no_spread = bool(np.ptp(rms[index[a]]) == 0.0)")),
    _m("statistics.seed_reused", "every task runs noise seed 0",
       [T_STATS],
       (STATS, "sc.sensor.replace(noise_std=noise_std, seed=seed)",
        "sc.sensor.replace(noise_std=noise_std, seed=0)")),
    _m("statistics.noise_std", "the noise std half the encoder's quantum, not a quarter",
       [T_STATS],
       (STATS, "NOISE_STD = 0.25 * 2.0 * math.pi / 8000",
        "NOISE_STD = 0.5 * 2.0 * math.pi / 8000")),
    _m("statistics.reshape_order", "the per-task results read seed-major, not variant-major",
       [T_STATS],
       (STATS, ").reshape(len(variants), seeds)", ").reshape(seeds, len(variants)).T")),
    # --- the baselines: PID_FF and SMC_DOB, one sample by hand (test_pinned_baselines.py) --
    _m("baselines.pid_ff_error_sign", "PID_FF's error θ − θ_d",
       [T_BASELINES],
       (BASELINES, "e = theta_d - theta\n", "e = theta - theta_d\n")),
    _m("baselines.pid_ff_derivative", "PID_FF's D term on −ω only (ω_d dropped)",
       [T_BASELINES],
       (BASELINES, "self.kd * (omega_d - omega)", "self.kd * (0.0 - omega)")),
    _m("baselines.pid_ff_feedforward_velocity", "PID_FF's feed-forward at the measured ω",
       [T_BASELINES],
       (BASELINES, "+ steady_state_force(omega_d, self.nominal))",
        "+ steady_state_force(omega, self.nominal))")),
    _m("baselines.pid_ff_integral_step", "PID_FF integrates e, not T e",
       [T_BASELINES],
       (BASELINES, "self.integral += self.T * e", "self.integral += e")),
    _m("baselines.pid_ff_integral_order", "PID_FF uses the integral after this sample's update",
       [T_BASELINES],
       (BASELINES, "u = (self.kp * e + self.ki * self.integral",
        "u = (self.kp * e + self.ki * (self.integral + self.T * e)")),
    _m("baselines.dob_raw_sign", "SMC_DOB's raw disturbance u + J Δω/T",
       [T_BASELINES],
       (BASELINES, "raw = self.u_prev - J * (omega - self.omega_prev) / T",
        "raw = self.u_prev + J * (omega - self.omega_prev) / T")),
    _m("baselines.dob_filter_weights", "SMC_DOB's Q-filter weights a and 1 − a swapped",
       [T_BASELINES],
       (BASELINES, "self.d_hat = self.a * self.d_hat + (1.0 - self.a) * raw",
        "self.d_hat = (1.0 - self.a) * self.d_hat + self.a * raw")),
    _m("baselines.dob_compensation_sign", "SMC_DOB subtracts d̂ instead of adding it",
       [T_BASELINES],
       (BASELINES, "+ self.alpha * s + self.d_hat, self.u_max)",
        "+ self.alpha * s - self.d_hat, self.u_max)")),
    _m("baselines.dob_surface_sign", "SMC_DOB's surface s = ė − k1 e",
       [T_BASELINES],
       (BASELINES, "s = ed + k1 * (theta_d - theta)", "s = ed + k1 * (theta - theta_d)")),
    _m("baselines.dob_clip", "the baselines' clip at ±2 u_max",
       [T_BASELINES, T_SYMMETRY],
       (BASELINES, "return max(-limit, min(limit, x))",
        "return max(-2.0 * limit, min(2.0 * limit, x))")),
    # --- the firmware core: watchdog and wire duties (test_watchdog_count.py, test_firmware.py)
    _m("firmware.watchdog_late", "the watchdog trips one period late (> for >=)",
       [T_WATCHDOG],
       (RIG_CORE, "if (c->since_command >= c->watchdog) {",
        "if (c->since_command > c->watchdog) {")),
    _m("firmware.watchdog_not_rearmed", "a U does not restart the watchdog's count",
       [T_WATCHDOG],
       (RIG_CORE, "        c->since_command = 0;\n        c->commanded = 1;",
        "        c->commanded = 1;")),
    _m("firmware.watchdog_catch_up", "a catch-up tick counts one period, not those it covers",
       [T_WATCHDOG],
       (RIG_CORE, "(elapsed > 1000u ? 1000u : elapsed)", "1u")),
    _m("firmware.watchdog_not_safe", "the trip reports but leaves the output on",
       [T_WATCHDOG],
       (RIG_CORE, "        safe(c);\n        c->watchdog_trips++;",
        "        c->watchdog_trips++;")),
    _m("firmware.watchdog_trips_uncounted", "the trip counter (Q) not incremented",
       [T_WATCHDOG],
       (RIG_CORE, "        c->watchdog_trips++;\n", "")),
    _m("firmware.watchdog_zero_allowed", "W 0 accepted (the watchdog off)",
       [T_WATCHDOG],
       (RIG_CORE, "if (a[0] < 1 || a[0] > RIG_WATCHDOG_MAX) {",
        "if (a[0] < 0 || a[0] > RIG_WATCHDOG_MAX) {")),
    _m("firmware.watchdog_max_boundary", "W 1000 refused (>= for >)",
       [T_WATCHDOG],
       (RIG_CORE, "if (a[0] < 1 || a[0] > RIG_WATCHDOG_MAX) {",
        "if (a[0] < 1 || a[0] >= RIG_WATCHDOG_MAX) {")),
    _m("firmware.lost_lines", "the lost-line count includes the line that arrived",
       [T_FIRMWARE],
       (RIG_CORE, "c->lost_lines += (uint32_t)(gap - 1u);", "c->lost_lines += (uint32_t)gap;")),
    _m("firmware.repeat_accepted", "a repeated sequence number accepted",
       [T_FIRMWARE],
       (RIG_CORE, "if (!c->rx_synced || gap == 0 || gap >= 32768u) {",
        "if (!c->rx_synced || gap >= 32768u) {")),
)


# ---------------------------------------------------------------------------------------------

def check_sources(root: pathlib.Path = ROOT, mutations=MUTATIONS) -> list:
    """Problems with the list against the sources under ``root`` (empty: every edit applies).

    Each search string must occur exactly once in its file, and a mutation's edits of one file
    must not overlap.
    """
    problems = []
    names = [m.name for m in mutations]
    for name in sorted({n for n in names if names.count(n) > 1}):
        problems.append(f"{name}: duplicate mutation name")
    for m in mutations:
        for path, search, replacement in m.edits:
            file = root / path
            if not file.is_file():
                problems.append(f"{m.name}: {path} does not exist")
                continue
            count = file.read_text(encoding="utf-8").count(search)
            if count != 1:
                problems.append(f"{m.name}: {path}: search text found {count} times "
                                f"(must be exactly once): {search!r}")
            if search == replacement:
                problems.append(f"{m.name}: {path}: the replacement equals the search text")
        for test in m.tests:
            if not (root / test).is_file():
                problems.append(f"{m.name}: test file {test} does not exist")
    return problems


def apply(root: pathlib.Path, mutation: Mutation) -> None:
    """Apply a mutation's edits to the tree at ``root`` (raises if a search text is missing)."""
    for path, search, replacement in mutation.edits:
        file = root / path
        text = file.read_text(encoding="utf-8")
        if text.count(search) != 1:
            raise RuntimeError(f"{mutation.name}: {path}: search text found "
                               f"{text.count(search)} times: {search!r}")
        file.write_text(text.replace(search, replacement), encoding="utf-8")


def _tracked_files(root: pathlib.Path) -> list:
    out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
                         cwd=root, check=True, capture_output=True, text=True).stdout
    return [p for p in out.split("\0") if p and (root / p).is_file()]


class Sandbox:
    """A copy of the repository with its own venv and an editable build, reused per mutation."""

    def __init__(self, root: pathlib.Path, workdir: pathlib.Path, log):
        self.root, self.dir, self.log = root, workdir / "repo", log
        self.files = _tracked_files(root)
        for rel in self.files:
            dest = self.dir / rel
            dest.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(root / rel, dest)
        self.originals = {rel: (root / rel).read_bytes() for rel in self.files}
        # a repository of its own, its index the copied files: tests that ask git which files
        # the project has (test_docs.py) see the same list in the copy
        for git in (["git", "init", "-q"], ["git", "add", "-A"]):
            subprocess.run(git, cwd=self.dir, check=True, capture_output=True)
        self.venv = workdir / "venv"
        self.python = self.venv / "bin" / "python"
        self._dirty: set = set()

    def install(self) -> None:
        """A venv seeing this interpreter's packages, with the copy installed editable."""
        subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(self.venv)],
                       check=True)
        if sys.prefix != sys.base_prefix:
            # run from a venv: --system-site-packages sees the base interpreter's packages,
            # not this venv's; a path file adds them after the copy's own (their .pth files,
            # an editable install of the checkout among them, are not run)
            own = subprocess.run([str(self.python), "-c",
                                  "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                 check=True, capture_output=True, text=True).stdout.strip()
            paths = sysconfig.get_paths()
            pathlib.Path(own, "_mutate_parent_env.pth").write_text(
                "\n".join(dict.fromkeys((paths["purelib"], paths["platlib"]))) + "\n")
        self.log("building the kernels in the copy (editable meson install) ...")
        subprocess.run([str(self.python), "-m", "pip", "install", "--quiet", "--no-deps",
                        "--no-build-isolation", "-e", str(self.dir)], check=True,
                       cwd=self.dir)
        where = subprocess.run([str(self.python), "-c",
                                "import frictionlab, frictionlab._backend as b; "
                                "print(frictionlab.__file__, b.HAVE_EXTENSION)"],
                               check=True, capture_output=True, text=True, cwd="/").stdout.split()
        if not where or not where[0].startswith(str(self.dir)) or where[-1] != "True":
            raise RuntimeError(f"the copy's venv imports {where}, not the compiled copy in "
                               f"{self.dir}: another editable install shadows it")

    def restore(self) -> None:
        """Undo the previous mutation's edits."""
        for rel in self._dirty:
            (self.dir / rel).write_bytes(self.originals[rel])
            if rel.endswith(_KERNEL_SUFFIXES):
                self._touch_engine()
        self._dirty = set()

    def _touch_engine(self) -> None:
        # the .pxd files are inlined into _engine.pyx: make sure ninja recompiles it
        os.utime(self.dir / ENGINE)

    def mutate(self, mutation: Mutation) -> None:
        apply(self.dir, mutation)
        self._dirty = {path for path, _, _ in mutation.edits}
        if mutation.touches_kernel:
            self._touch_engine()

    def rebuild(self) -> None:
        """Recompile what changed (ninja in the editable build directory); raise on failure."""
        build = next((self.dir / "build").glob("cp*"))
        proc = subprocess.run(["ninja", "-C", str(build)], capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"build failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-2000:]}")

    def pytest(self, args: list, timeout: float) -> tuple:
        env = dict(os.environ, FRICTIONLAB_QUICK="1", MPLBACKEND="Agg",
                   FRICTIONLAB_REQUIRE_EXTENSION="1", FRICTIONLAB_MUTATION="1",
                   MESONPY_EDITABLE_VERBOSE="")
        env.pop("VIRTUAL_ENV", None)
        env["PATH"] = f"{self.venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
        cmd = [str(self.python), "-m", "pytest", "-x", "-q", "-rf", "-p", "no:cacheprovider",
               "--ignore=tests/test_behaviour_mutation_list.py"] + [
                   f"--ignore={path}" for path in _TIMED] + args
        try:
            proc = subprocess.run(cmd, cwd=self.dir, env=env, capture_output=True, text=True,
                                  timeout=timeout)
        except subprocess.TimeoutExpired:
            return "timeout", ""
        failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, flags=re.M)
        if proc.returncode == 0:
            return "passed", ""
        self.last_output = proc.stdout[-4000:] + proc.stderr[-2000:]
        if proc.returncode == 1 and failed:
            return "failed", failed[0]
        return f"error (pytest exit {proc.returncode})", proc.stdout[-2000:] + proc.stderr[-2000:]


def sample(mutations, per_area: int, seed: int) -> tuple:
    """``per_area`` mutations of each area (all of a smaller one), drawn with ``seed``."""
    rng = random.Random(seed)
    picked = set()
    for area in [a for a, _ in AREAS] + [MODELS]:
        names = sorted(m.name for m in mutations if m.area == area)
        picked.update(rng.sample(names, min(per_area, len(names))))
    return tuple(m for m in mutations if m.name in picked)


def _selection(mutation: Mutation | None, mode: str) -> list:
    own = list(mutation.tests) if mutation else []
    if mode == "narrow":
        return own
    if mode == "full":
        return own + ["tests", "notebooks", "labs"]
    return own + ["tests"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--narrow", action="store_true",
                       help="run only each mutation's own test files")
    group.add_argument("--full", action="store_true",
                       help="run the whole suite including the notebooks and labs (nbmake)")
    parser.add_argument("--only", nargs="+", metavar="NAME", help="mutations to run (by name)")
    parser.add_argument("--quick", nargs="?", type=int, const=2, metavar="N",
                        help="a seeded sample: N mutations of each area (default 2)")
    parser.add_argument("--seed", type=int, default=0, help="the --quick sample's seed (0)")
    parser.add_argument("--list", action="store_true", help="list the mutations and exit")
    parser.add_argument("--check", action="store_true",
                        help="check that every edit applies to the sources and exit")
    parser.add_argument("--timeout", type=float, default=1800.0,
                        help="seconds allowed per mutation's test run (default 1800)")
    parser.add_argument("--keep", action="store_true", help="keep the temporary copy")
    args = parser.parse_args(argv)
    log = lambda msg: print(msg, flush=True)   # noqa: E731

    if args.list:
        for m in MUTATIONS:
            files = sorted({p for p, _, _ in m.edits})
            log(f"{m.name:32s} {m.description}\n{'':32s} [{m.area}] edits {', '.join(files)}; "
                f"tests {', '.join(m.tests)}")
        for area in [a for a, _ in AREAS] + [MODELS]:
            log(f"{area}: {sum(1 for m in MUTATIONS if m.area == area)} mutations")
        return 0
    problems = check_sources()
    if problems:
        for p in problems:
            log(f"mutate.py: {p}")
        return 2
    if args.check:
        log(f"mutate.py: all {len(MUTATIONS)} mutations apply cleanly")
        return 0
    selected = MUTATIONS
    if args.only:
        unknown = set(args.only) - {m.name for m in MUTATIONS}
        if unknown:
            log(f"mutate.py: unknown mutation(s) {sorted(unknown)}; see --list")
            return 2
        selected = tuple(m for m in MUTATIONS if m.name in args.only)
    if args.quick is not None:
        if args.quick < 1:
            log(f"mutate.py: --quick {args.quick}: must be >= 1")
            return 2
        selected = sample(selected, args.quick, args.seed)
        log(f"quick: {len(selected)} of {len(MUTATIONS)} mutations (seed {args.seed}): "
            f"{' '.join(m.name for m in selected)}")
    # cheapest rebuild first: Python-only mutations (after a kernel mutation even the restore
    # needs a rebuild), then those of the batch kernel alone (its levels recompile), then the
    # .pxd ones (inlined into _engine and every batch level: everything recompiles)
    selected = tuple(sorted(selected, key=lambda m: (
        m.touches_kernel, any(p.endswith(_KERNEL_SUFFIXES) and p != BATCH_K
                              for p, _, _ in m.edits))))
    mode = "narrow" if args.narrow else ("full" if args.full else "default")

    start = time.perf_counter()
    # a terminated run still removes its copy (the finally clause below)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))
    workdir = pathlib.Path(tempfile.mkdtemp(prefix="frictionlab-mutate-"))
    # readable by all, as a clone is: the sealed-grading tests read the copy as another user
    workdir.chmod(0o755)
    rows = []
    try:
        box = Sandbox(ROOT, workdir, log)
        box.install()
        box.rebuild()
        baseline = sorted({t for m in selected for t in m.tests}) if mode == "narrow" else \
            _selection(None, mode)
        log(f"baseline: the unmutated copy on {' '.join(baseline)} ...")
        status, detail = box.pytest(baseline, args.timeout)
        if status != "passed":
            log(f"mutate.py: the unmutated copy does not pass ({status}) {detail}\n"
                f"{box.last_output}")
            return 2
        for i, m in enumerate(selected, 1):
            t0 = time.perf_counter()
            box.restore()
            box.mutate(m)
            try:
                box.rebuild()
            except RuntimeError as exc:
                rows.append((m, "build error", str(exc)[:200], time.perf_counter() - t0))
                log(f"[{i}/{len(selected)}] {m.name}: BUILD ERROR\n{exc}")
                continue
            # the mutation's own files alone first: most mutations fail there, and collecting
            # the whole suite is then not paid for
            status, detail = box.pytest(list(m.tests), args.timeout)
            if status == "passed" and mode != "narrow":
                status, detail = box.pytest(_selection(m, mode), args.timeout)
            verdict = {"failed": "caught", "passed": "SURVIVED"}.get(status, status)
            rows.append((m, verdict, detail, time.perf_counter() - t0))
            log(f"[{i}/{len(selected)}] {m.name}: {verdict} {detail if verdict == 'caught' else ''}"
                f" ({time.perf_counter() - t0:.0f} s)")
            if verdict not in ("caught", "SURVIVED"):
                log(detail)
    finally:
        if args.keep:
            log(f"kept {workdir}")
        else:
            shutil.rmtree(workdir, ignore_errors=True)
    caught = sum(1 for _, v, _, _ in rows if v == "caught")
    log(f"\n{caught} of {len(rows)} mutations caught, "
        f"{sum(1 for _, v, _, _ in rows if v == 'SURVIVED')} survived, "
        f"{len(rows) - caught - sum(1 for _, v, _, _ in rows if v == 'SURVIVED')} errors; "
        f"{time.perf_counter() - start:.0f} s ({mode} selection)")
    for m, verdict, _, _ in rows:
        if verdict != "caught":
            log(f"  {verdict}: {m.name} — {m.description}")
    log("\n| area | caught | of |\n|---|---|---|")
    for area in [a for a, _ in AREAS] + [MODELS]:
        mine = [v for m, v, _, _ in rows if m.area == area]
        if mine:
            log(f"| {area} | {mine.count('caught')} | {len(mine)} |")
    log("\n| mutation | area | deliberate error | caught by |\n|---|---|---|---|")
    for m, verdict, detail, _ in rows:
        log(f"| `{m.name}` | {m.area} | {m.description} | "
            f"{f'`{detail}`' if verdict == 'caught' else '**' + verdict + '**'} |")
    return 0 if caught == len(rows) == len(selected) else 1


if __name__ == "__main__":
    sys.exit(main())
