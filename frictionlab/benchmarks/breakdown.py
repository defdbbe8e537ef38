"""Where the kernel's time goes: ``Loop.run`` alone versus the whole ``simulate`` call.

:func:`kernel_breakdown` rebuilds exactly what ``frictionlab.simulate`` builds
(with its own private helpers, so it follows the core as it changes) and times
each piece separately, interleaved with the C reference and the full public
call. :func:`import_profile` measures whole-process costs in fresh
interpreters: bare start-up, ``import frictionlab``, import + one kernel run,
and ``-X importtime``'s biggest contributors.

These use frictionlab internals and are diagnostic: every entry is wrapped so
a change in the core yields ``{"error": ...}`` rather than a failed benchmark.
"""

from __future__ import annotations

import array
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from . import workload as wl

# subprocesses run outside the source tree, so they import the installed frictionlab
_OUTSIDE = tempfile.gettempdir()

__all__ = ["kernel_breakdown", "import_profile", "fresh_interpreter_times"]


def _median(xs):
    return statistics.median(xs) if xs else None


def kernel_breakdown(c_ref=None, rounds: int = 15, n: int = wl.N) -> dict:
    """Median times (s) of the pieces of one kernel ``simulate`` call."""
    try:
        import frictionlab as fl
        from frictionlab import _backend

        S = sys.modules["frictionlab.simulate"]
        if not _backend.HAVE_EXTENSION:
            return {"error": "compiled kernels not importable"}
        plant = fl.TABLE1_CORRECTED
        ctrl = fl.SMC(k1=wl.GAINS["k1"], alpha=wl.GAINS["alpha"], u_max=wl.GAINS["umax"],
                      observer=fl.LuGreObserver(rate="instantaneous"))
        sensor = fl.SensorParams(ideal=True)
        act = fl.ActuatorParams(gain=1.0, v_max=wl.GAINS["umax"])
        ref = fl.PAPER_REFERENCE
        zero = fl.Signal()
        T = wl.T
        kw = dict(T=T, substeps=wl.M, sensor=sensor, actuator=act, backend="kernel")

        def bind():
            return ctrl.bind(plant, ref)

        def make_kernel(bound):
            k = _backend.kernel_for(bound, T)
            k.reset()
            return k

        def make_loop(kernel, nsub=wl.M):
            return S.kernel_loop(plant, sensor, act, ref, zero, zero, kernel, T, nsub,
                                 (0.0, 0.0, 0.0), None, n)

        def buffers(nch):
            return (array.array("d", bytes(8 * 3 * (n + 1))), array.array("d", bytes(8 * 6 * n)),
                    array.array("d", bytes(8 * nch * n)))

        def buffers_repeat(nch):
            # the proposed allocation: one malloc + memcpy doubling, no bytes temporary
            z = array.array("d", [0.0])
            return z * (3 * (n + 1)), z * (6 * n), z * (nch * n)

        def meta(bound):
            return {"plant": plant.as_dict(), "sensor": sensor.as_dict(),
                    "actuator": act.as_dict(), "controller": repr(bound),
                    "reference": repr(ref), "disturbance": repr(zero), "T": T,
                    "substeps": wl.M, "duration": n * T, "x0": [0.0, 0.0, 0.0],
                    "backend": "kernel"}

        samples = {k: [] for k in ("simulate", "loop_run", "c_reference", "simulate_1_sample",
                                   "check_settings", "bind", "kernel_for_reset",
                                   "loop_init", "buffers", "buffers_repeat", "meta_dict",
                                   "result_init", "loop_run_1_substep", "loop_run_20_substeps")}
        pc = time.perf_counter
        for _ in range(rounds):
            t0 = pc()
            fl.simulate(plant, ctrl, duration=n * T, **kw)
            samples["simulate"].append(pc() - t0)
            if c_ref is not None:
                t0 = pc()
                c_ref.run(n)
                samples["c_reference"].append(pc() - t0)
            bound = bind()
            kernel = make_kernel(bound)
            loop = make_loop(kernel)
            bufs = buffers(len(kernel.channel_names))
            t0 = pc()
            loop.run(0, n, *bufs)
            samples["loop_run"].append(pc() - t0)
            t0 = pc()
            fl.simulate(plant, ctrl, duration=T, **kw)
            samples["simulate_1_sample"].append(pc() - t0)
            t0 = pc()
            S._check_settings(plant, n * T, T, wl.M, (0.0, 0.0, 0.0), ref, zero, sensor, act)
            samples["check_settings"].append(pc() - t0)
            t0 = pc()
            bound = bind()
            samples["bind"].append(pc() - t0)
            t0 = pc()
            kernel = make_kernel(bound)
            samples["kernel_for_reset"].append(pc() - t0)
            t0 = pc()
            make_loop(kernel)
            samples["loop_init"].append(pc() - t0)
            t0 = pc()
            bufs = buffers(len(kernel.channel_names))
            samples["buffers"].append(pc() - t0)
            t0 = pc()
            buffers_repeat(len(kernel.channel_names))
            samples["buffers_repeat"].append(pc() - t0)
            for nsub, key in ((1, "loop_run_1_substep"), (20, "loop_run_20_substeps")):
                lp = make_loop(make_kernel(bound), nsub)
                bb = buffers(len(kernel.channel_names))
                t0 = pc()
                lp.run(0, n, *bb)
                samples[key].append(pc() - t0)
            t0 = pc()
            m = meta(bound)
            samples["meta_dict"].append(pc() - t0)
            t0 = pc()
            fl.Result(T, *bufs, kernel.channel_names, m)
            samples["result_init"].append(pc() - t0)
        med = {k: _median(v) for k, v in samples.items()}
        low = {k: min(v) if v else None for k, v in samples.items()}
        out = {"median_s": med, "min_s": low, "rounds": rounds}
        sim, run = med["simulate"], med["loop_run"]
        out["python_overhead_s"] = sim - run
        out["python_overhead_fraction"] = (sim - run) / sim
        out["loop_run_per_rk4_step_ns"] = run / (n * wl.M) * 1e9
        # cost model from 1 / 10 / 20 sub-steps (minima: least disturbed by other load):
        # per RK4 step, and per sample without its sub-steps
        step = (low["loop_run_20_substeps"] - low["loop_run"]) / (10 * n)
        out["cost_model_from_minima"] = {
            "rk4_step_ns": step * 1e9,
            "rhs_evaluation_ns": step / 4 * 1e9,
            "per_sample_fixed_ns": (low["loop_run_1_substep"] - step * n) / n * 1e9,
            "rk4_fraction_of_loop_run": step * n * wl.M / low["loop_run"]}
        if med["c_reference"]:
            c = med["c_reference"]
            out["c_over_loop_run"] = c / run
            out["c_over_simulate"] = c / sim
            out["c_per_rk4_step_ns"] = c / (n * wl.M) * 1e9
        return out
    except Exception as exc:  # diagnostic only
        return {"error": f"{type(exc).__name__}: {exc}"}


# -- fresh interpreters ---------------------------------------------------------

def _time_process(argv, env=None, repeats=7) -> dict:
    times, last = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        last = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=600,
                              cwd=_OUTSIDE)
        times.append(time.perf_counter() - t0)
        if last.returncode != 0:
            return {"error": last.stderr.strip()[-800:]}
    return {"median_s": statistics.median(times), "min_s": min(times),
            "samples_s": [round(t, 4) for t in times], "stdout": last.stdout.strip()}


RUN_CHECK = ("import sys\n"
             "print('numpy_imported=%s modules=%d' % ('numpy' in sys.modules, len(sys.modules)))\n")


def fresh_interpreter_times(repeats: int = 7, python: str | None = None, env=None,
                            flags=()) -> dict:
    """Whole-process wall times of fresh interpreters (median of ``repeats``)."""
    py = python or sys.executable
    code_run = wl.FRICTIONLAB_CALL_SOURCE.format(backend="kernel") + RUN_CHECK
    out = {}
    out["import_and_run"] = _time_process([py, *flags, "-c", code_run], env, repeats)
    out["import_only"] = _time_process([py, *flags, "-c", "import frictionlab"], env, repeats)
    out["bare_interpreter"] = _time_process([py, *flags, "-c", "pass"], env, repeats)
    return out


def _importtime(python, flags, env, stmt="import frictionlab", top=15) -> dict:
    """Parse ``-X importtime``: the biggest cumulative entries and frictionlab's own modules."""
    proc = subprocess.run([python, *flags, "-X", "importtime", "-c", stmt], capture_output=True,
                          text=True, env=env, timeout=600, cwd=_OUTSIDE)
    rows = []
    for line in proc.stderr.splitlines():
        m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \| (\s*)(\S+)", line)
        if m:
            rows.append((m.group(4), int(m.group(1)) * 1e-6, int(m.group(2)) * 1e-6,
                         len(m.group(3)) // 2))
    if not rows:
        return {"error": proc.stderr.strip()[-500:]}
    total = next((cum for name, _, cum, _ in rows if name == "frictionlab"), None)
    own = {name: {"self_s": round(s, 5), "cumulative_s": round(c, 5)} for name, s, c, _ in rows
           if name.startswith("frictionlab")}
    # direct children of frictionlab's modules that are not frictionlab: the external imports
    external = sorted(((name, c) for name, s, c, depth in rows
                       if not name.startswith("frictionlab") and depth <= 2),
                      key=lambda r: -r[1])[:top]
    return {"import_frictionlab_cumulative_s": total, "frictionlab_modules": own,
            "largest_external_imports": [{"module": n, "cumulative_s": round(c, 5)}
                                         for n, c in external]}


def _stage_installed_layout(tmp: str):
    """Copy frictionlab (and its compiled engine) into ``tmp`` as a wheel would lay it out.

    Only needed for an editable install, whose loader rebuilds on import and adds
    start-up cost no installed user pays. Returns the staged root or None.
    """
    import frictionlab
    from frictionlab import _backend

    if not _backend.HAVE_EXTENSION:
        return None
    pkg = os.path.dirname(frictionlab.__file__)
    so = _backend.engine.__file__
    if os.path.dirname(os.path.abspath(so)) == os.path.join(os.path.abspath(pkg), "_kernels"):
        return None  # already an installed layout
    dst = os.path.join(tmp, "frictionlab")
    shutil.copytree(pkg, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyx", "*.c",
                                                            "*.so", "meson.build"))
    shutil.copy2(so, os.path.join(dst, "_kernels", os.path.basename(so)))
    # compile the byte code once, as pip does at install time
    subprocess.run([sys.executable, "-m", "compileall", "-q", dst], capture_output=True)
    return tmp


def import_profile(repeats: int = 7) -> dict:
    """import_and_run_s and its breakdown (see the module docstring)."""
    out = {}
    try:
        out["this_environment"] = fresh_interpreter_times(repeats)
        out["this_environment"]["importtime"] = _importtime(sys.executable, (), None)
    except Exception as exc:
        out["this_environment"] = {"error": f"{type(exc).__name__}: {exc}"}
    try:
        with tempfile.TemporaryDirectory(prefix="frictionlab-stage-") as tmp:
            root = _stage_installed_layout(tmp)
            if root is not None:
                env = dict(os.environ, PYTHONPATH=root)
                # -S: no site, hence no editable-install loader (.pth); frictionlab's
                # import + run needs nothing from site-packages.
                staged = fresh_interpreter_times(repeats, env=env, flags=("-S",))
                staged["importtime"] = _importtime(sys.executable, ("-S",), env)
                staged["note"] = ("frictionlab copied as a wheel lays it out (with its compiled "
                                  "engine) and run with python -S: no site, so no editable "
                                  "loader; a regular install also pays site's ~10 ms")
                out["installed_layout"] = staged
            else:
                out["installed_layout"] = {"note": "frictionlab is not an editable install: "
                                           "this_environment is the installed layout"}
    except Exception as exc:
        out["installed_layout"] = {"error": f"{type(exc).__name__}: {exc}"}
    return out
