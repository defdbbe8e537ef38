"""The implementations the suite times, behind one small interface.

Each peer has ``name``, ``label``, ``fixed_step`` (held to the 1e-9 rad rule)
and ``run(n) -> (theta_0..theta_n, u_0..u_{n-1})``. ``prepare()`` does all
one-off work (imports, builds, the python-control interconnect) outside the
timer and returns a dict of what it cost; ``run`` is what is timed.

=================  ============================================================
peer               what is timed
=================  ============================================================
``kernel``         ``frictionlab.simulate(..., backend="kernel")``, the public call
``python``         ``frictionlab.simulate(..., backend="python")`` (the twin)
``python_spec``    the workload's loop (docs/benchmarks.md) in plain Python floats (informational)
``solve_ivp``      one ``scipy.integrate.solve_ivp`` call per sample (ZOH)
``control``        python-control: discrete plant (10 RK4 sub-steps in its
                   update function) interconnected with the discrete SMC +
                   observer, one ``input_output_response`` over the run
``c``              ``reference_loop.c`` (``cc -O2``) called through ctypes
``kernel_rfns``    the kernel with SMC_RFNS (25 rules, paper laws) in place of
                   SMC + fixed observer: the cost of the full controller
                   (issue 3: ≤ 1.5× the workload); not held to the agreement rule
=================  ============================================================
"""

from __future__ import annotations

import time

from . import workload as wl

__all__ = ["Peer", "KernelPeer", "PythonTwinPeer", "SpecPythonPeer", "SolveIvpPeer",
           "ControlPeer", "CPeer", "RFNSKernelPeer", "all_peers"]

#: solve_ivp settings: the fastest standard choice that agrees with the
#: fixed-step runs to well inside the ~1e-6 rad requirement (measured ~4e-10 rad).
SOLVE_IVP_METHOD = "RK45"
SOLVE_IVP_RTOL = 1e-6
SOLVE_IVP_ATOL = 1e-9
#: The agreement solve_ivp is held to (it is not a fixed-step implementation).
SOLVE_IVP_TOLERANCE_RAD = 1e-6
#: The agreement fixed-step implementations are held to.
FIXED_STEP_TOLERANCE_RAD = 1e-9


class Peer:
    name = "?"
    label = "?"
    fixed_step = True
    #: False for a peer that runs another controller (no trajectory agreement).
    same_workload = True
    #: None = available; else the reason it is skipped.
    skipped: str | None = None

    def prepare(self) -> dict:
        return {}

    def run(self, n: int = wl.N):
        raise NotImplementedError

    def describe(self) -> dict:
        return {"label": self.label, "fixed_step": self.fixed_step}


class _FrictionlabPeer(Peer):
    backend = "kernel"

    def prepare(self) -> dict:
        import frictionlab as fl

        self._fl = fl
        self._args = (fl.TABLE1_CORRECTED, self.controller(fl))
        self._kwargs = dict(T=wl.T, substeps=wl.M, sensor=fl.SensorParams(ideal=True),
                            actuator=fl.ActuatorParams(gain=1.0, v_max=wl.GAINS["umax"]),
                            backend=self.backend)
        if self.backend == "kernel" and not fl.HAVE_EXTENSION:
            self.skipped = "frictionlab's compiled kernels are not importable"
        return {}

    def controller(self, fl):
        """The workload's SMC + fixed LuGre observer (instantaneous ẑ')."""
        return fl.SMC(k1=wl.GAINS["k1"], alpha=wl.GAINS["alpha"], u_max=wl.GAINS["umax"],
                      observer=fl.LuGreObserver(rate="instantaneous"))

    def simulate(self, n: int = wl.N):
        return self._fl.simulate(*self._args, duration=n * wl.T, **self._kwargs)

    def run(self, n: int = wl.N):
        r = self.simulate(n)
        states, samples, _ = r._raw
        return states[0::3], samples[4::6]


class KernelPeer(_FrictionlabPeer):
    name = "kernel"
    label = "frictionlab kernel (simulate, backend='kernel')"
    backend = "kernel"


class RFNSKernelPeer(_FrictionlabPeer):
    name = "kernel_rfns"
    label = "frictionlab kernel, SMC_RFNS (25 rules, paper laws), same loop otherwise"
    backend = "kernel"
    same_workload = False

    def controller(self, fl):
        """SMC_RFNS with the workload's gains: adaptive observer, 25-rule RFNN, bound."""
        return fl.SMC_RFNS("paper", k1=wl.GAINS["k1"], alpha=wl.GAINS["alpha"],
                           u_max=wl.GAINS["umax"])


class PythonTwinPeer(_FrictionlabPeer):
    name = "python"
    label = "frictionlab Python twin (simulate, backend='python')"
    backend = "python"


class SpecPythonPeer(Peer):
    name = "python_spec"
    label = "the workload's loop (docs/benchmarks.md) in plain Python (informational)"

    def prepare(self) -> dict:
        self._spec = wl.make_spec()
        return {}

    def run(self, n: int = wl.N):
        return wl.spec_loop(n, self._spec)


class SolveIvpPeer(Peer):
    name = "solve_ivp"
    label = (f"scipy solve_ivp ZOH loop ({SOLVE_IVP_METHOD}, rtol={SOLVE_IVP_RTOL:g}, "
             f"atol={SOLVE_IVP_ATOL:g}), one call per sample")
    fixed_step = False

    def prepare(self) -> dict:
        t0 = time.perf_counter()
        try:
            import numpy as np
            from scipy.integrate import solve_ivp
        except ImportError as exc:
            self.skipped = f"scipy not importable: {exc}"
            return {}
        self._np, self._solve_ivp = np, solve_ivp
        self._spec = wl.make_spec()
        self.nfev = None
        return {"import_scipy_integrate_s": time.perf_counter() - t0}

    def describe(self) -> dict:
        return {**super().describe(), "method": SOLVE_IVP_METHOD, "rtol": SOLVE_IVP_RTOL,
                "atol": SOLVE_IVP_ATOL, "tolerance_rad": SOLVE_IVP_TOLERANCE_RAD,
                "rhs_evaluations_per_run": self.nfev}

    def run(self, n: int = wl.N):
        np, solve_ivp = self._np, self._solve_ivp
        control, rhs = self._spec.control, self._spec.rhs
        Ts = wl.T

        def f(t, x, u):
            om = x[1]
            od, zd = rhs(u, om, x[2])
            return [om, od, zd]

        x = np.zeros(3)
        zh = 0.0
        theta, us = [0.0] * (n + 1), [0.0] * n
        nfev = 0
        for k in range(n):
            t = k * Ts
            th = float(x[0])
            theta[k] = th
            u, zh = control(t, th, float(x[1]), zh)
            us[k] = u
            sol = solve_ivp(f, (t, t + Ts), x, method=SOLVE_IVP_METHOD, rtol=SOLVE_IVP_RTOL,
                            atol=SOLVE_IVP_ATOL, args=(u,))
            x = sol.y[:, -1]
            nfev += sol.nfev
        theta[n] = float(x[0])
        self.nfev = nfev * (wl.N / n) if n else None
        return theta, us


class ControlPeer(Peer):
    name = "control"
    label = ("python-control: discrete plant (10 RK4 sub-steps in updfcn) + discrete "
             "SMC/observer, interconnect, one input_output_response")

    def prepare(self) -> dict:
        info = {}
        t0 = time.perf_counter()
        try:
            import numpy as np
            import control as ct
        except ImportError as exc:
            self.skipped = f"python-control not importable: {exc}"
            return {}
        info["import_control_s"] = time.perf_counter() - t0
        self._np, self._ct = np, ct
        self._spec = wl.make_spec()
        t0 = time.perf_counter()
        self._sys = self.build()
        info["interconnect_build_s"] = time.perf_counter() - t0
        self._timepts = {}
        return info

    def build(self):
        """The closed loop as a python-control InterconnectedSystem (dt = T)."""
        ct = self._ct
        advance, control = self._spec.advance, self._spec.control

        def plant_update(t, x, u, params):
            return advance((float(x[0]), float(x[1]), float(x[2])), float(u[0]))

        def plant_output(t, x, u, params):
            return x[:2]

        def smc_output(t, x, u, params):
            return control(float(t), float(u[0]), float(u[1]), float(x[0]))[0]

        def smc_update(t, x, u, params):
            return control(float(t), float(u[0]), float(u[1]), float(x[0]))[1]

        plant = ct.nlsys(plant_update, plant_output, inputs=["u"], outputs=["theta", "omega"],
                         states=["theta", "omega", "z"], dt=wl.T, name="plant")
        smc = ct.nlsys(smc_update, smc_output, inputs=["theta", "omega"], outputs=["u"],
                       states=["zh"], dt=wl.T, name="smc")
        return ct.interconnect([plant, smc], inputs=[], outputs=["theta", "u"], name="loop")

    def describe(self) -> dict:
        return {**super().describe(), "form": "interconnect of two discrete NonlinearIOSystem "
                "(dt=0.004), one input_output_response call; controller outfcn re-evaluated by "
                "python-control's static-I/O fixed-point iteration"}

    def run(self, n: int = wl.N):
        np, ct = self._np, self._ct
        tp = self._timepts.get(n)
        if tp is None:
            tp = self._timepts[n] = np.arange(n + 1) * wl.T
        resp = ct.input_output_response(self._sys, tp, 0.0, 0.0, return_states=True)
        theta = resp.states[0]
        u = resp.outputs[1][:n]
        return theta, u


class CPeer(Peer):
    name = "c"
    label = "plain C reference (reference_loop.c, cc -O2, ctypes)"

    def prepare(self) -> dict:
        from . import c_reference

        ref, why = c_reference.build()
        if ref is None:
            self.skipped = why
            return {}
        self.ref = ref
        return {"build_s": ref.build_s, "command": ref.command,
                "compiler": ref.compiler_version}

    def run(self, n: int = wl.N):
        return self.ref.run(n)


def all_peers() -> list:
    return [KernelPeer(), CPeer(), PythonTwinPeer(), SpecPythonPeer(), SolveIvpPeer(),
            ControlPeer(), RFNSKernelPeer()]
