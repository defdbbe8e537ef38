"""The benchmark suite behind ``frictionlab bench``: :func:`run`.

Times the bench-workload (set 1, ``workload.py``) in one process across the
implementations of ``peers.py``, in interleaved rounds (every round runs every
implementation, in a shuffled order, and the two compiled ones alternate
several times within a round), and reports medians, ratios to the kernel,
trajectory agreement, whole-process import + run time, and a breakdown of the
kernel's time (``breakdown.py``).
"""

from __future__ import annotations

import gc
import json
import math
import os
import platform
import random
import statistics
import sys
import time

from . import batch_bench, breakdown, png_bench, reproductions_bench, widgets_bench
from . import peers as P
from . import workload as wl

__all__ = ["run", "TARGETS", "DEFAULT_ROUNDS", "QUICK_ROUNDS"]

DEFAULT_ROUNDS = 15
QUICK_ROUNDS = 2
#: kernel/C calls per round (alternating), full and quick
INNER_FAST = 5
INNER_FAST_QUICK = 3

#: name -> (ratio key or metric, comparison, bound)
TARGETS = {
    "c_over_kernel": (">=", 1.0),
    "python_over_kernel": (">=", 12.0),
    "solve_ivp_over_kernel": (">=", 50.0),
    "control_over_kernel": (">=", 150.0),
    "import_and_run_s": ("<=", 0.15),
    "kernel_rfns_over_kernel": ("<=", 1.5),
}

#: samples each peer is timed over: (full, quick); None = the full N
HORIZONS = {
    "kernel": (None, None),
    "c": (None, None),
    "python": (None, 1000),
    "python_spec": (None, 1000),
    "solve_ivp": (None, 250),
    "control": (None, 250),
    "kernel_rfns": (None, None),
}


def _timed(fn, *args):
    gc_was = gc.isenabled()
    gc.disable()
    try:
        t0 = time.perf_counter()
        out = fn(*args)
        dt = time.perf_counter() - t0
    finally:
        if gc_was:
            gc.enable()
    return dt, out


def _max_abs_diff(a, b) -> float:
    n = min(len(a), len(b))
    worst = 0.0
    for i in range(n):
        d = abs(float(a[i]) - float(b[i]))
        if not d <= worst:          # also catches NaN
            worst = d if d == d else math.inf
    return worst


def _versions() -> dict:
    from importlib import metadata

    out = {"python": sys.version.split()[0], "implementation": platform.python_implementation()}
    for dist in ("frictionlab", "numpy", "scipy", "control", "cython", "tqdm", "meson-python"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    try:
        import frictionlab

        out["frictionlab_module"] = frictionlab.__version__
        out["frictionlab_backend"] = ("compiled" if frictionlab.HAVE_EXTENSION
                                      else "python twins only")
    except Exception:  # pragma: no cover
        pass
    return out


def _machine() -> dict:
    info = {"platform": platform.platform(), "machine": platform.machine(),
            "cpu_count": os.cpu_count()}
    try:
        info["cpus_available"] = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        pass
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    info["cpu_model"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        info["cpu_model"] = platform.processor()
    try:
        info["load_average_start"] = [round(x, 2) for x in os.getloadavg()]
    except (AttributeError, OSError):
        pass
    return info


def _progress(total: int, enabled: bool):
    if enabled:
        try:
            from tqdm.auto import tqdm

            return tqdm(total=total, desc="frictionlab bench", unit="run", file=sys.stderr,
                        leave=False)
        except ImportError:
            pass

    class _Null:
        def update(self, n=1):
            pass

        def set_postfix_str(self, s):
            pass

        def close(self):
            pass

    return _Null()


def _check(value, op, bound):
    if value is None:
        return None
    return bool(value >= bound) if op == ">=" else bool(value <= bound)


def run(json_path=None, rounds: int | None = None, quick: bool = False,
        progress: bool = True) -> dict:
    """Run the benchmark suite; print a table; return (and optionally write) the results.

    Parameters
    ----------
    json_path : str or path-like, optional
        Write the result dict there as JSON.
    rounds : int, optional
        Interleaved rounds (default 15; quick: 2). Each round runs every
        implementation once (the kernel and the C reference several times,
        alternating).
    quick : bool
        A smoke run of a few seconds: slow peers are timed on a shorter horizon
        and scaled to 20 s (recorded under ``scaled``). Not for reporting.
    progress : bool
        Show a tqdm progress bar on stderr.

    Returns
    -------
    dict
        JSON-ready: ``ratios`` (``c_over_kernel``, ``python_over_kernel``,
        ``solve_ivp_over_kernel``, ``control_over_kernel``, …: median time of
        the implementation / the kernel's), ``agreement_rad`` (max_k |θ_k − θ_k
        of the Python twin| per implementation), ``import_and_run_s``,
        ``medians_s``, ``rounds``, ``targets`` / ``targets_met``, ``machine``,
        ``versions``, ``peers`` (settings, build costs, skips), ``profile``
        (kernel breakdown, import profile), ``scaled`` and ``notes``.
    """
    rounds = rounds if rounds is not None else (QUICK_ROUNDS if quick else DEFAULT_ROUNDS)
    if rounds < 1:
        raise ValueError(f"rounds = {rounds!r}: must be >= 1")
    inner = INNER_FAST_QUICK if quick else INNER_FAST
    import_repeats = 2 if quick else 7
    breakdown_rounds = 3 if quick else 15
    started = time.time()
    machine = _machine()
    notes = []

    peers = P.all_peers()
    horizon = {p.name: (HORIZONS[p.name][1 if quick else 0] or wl.N) for p in peers}
    slow = [p for p in peers if p.name not in ("kernel", "c")]
    fast = [p for p in peers if p.name in ("kernel", "c")]
    total = 2 * len(peers) + rounds * (len(slow) + inner * len(fast)) + 6
    bar = _progress(total, progress)

    # -- prepare (outside every timer) and one warm-up run each, which also gives
    #    the trajectories for the agreement figures
    prep, outputs = {}, {}
    for p in peers:
        bar.set_postfix_str(f"prepare {p.name}")
        try:
            prep[p.name] = p.prepare()
        except Exception as exc:
            p.skipped = f"prepare failed: {type(exc).__name__}: {exc}"
        bar.update()
        if p.skipped is None:
            try:
                outputs[p.name] = p.run(horizon[p.name])
            except Exception as exc:
                p.skipped = f"run failed: {type(exc).__name__}: {exc}"
        bar.update()
    active = [p for p in peers if p.skipped is None]

    # -- interleaved rounds
    times = {p.name: [] for p in peers}
    pair_ratios = []
    rng = random.Random(20260509)
    kernel = next((p for p in active if p.name == "kernel"), None)
    cpeer = next((p for p in active if p.name == "c"), None)
    for r in range(rounds):
        block = ["fast"] + [p for p in active if p in slow]
        rng.shuffle(block)
        for item in block:
            if item == "fast":
                for i in range(inner):
                    pair = [x for x in (kernel, cpeer) if x is not None]
                    if i % 2:
                        pair.reverse()
                    got = {}
                    for p in pair:
                        bar.set_postfix_str(f"round {r + 1}/{rounds} {p.name}")
                        dt, _ = _timed(p.run, horizon[p.name])
                        times[p.name].append(dt)
                        got[p.name] = dt
                        bar.update()
                    if len(got) == 2:
                        pair_ratios.append(got["c"] / got["kernel"])
                missing = inner * (len(fast) - len([x for x in (kernel, cpeer) if x]))
                bar.update(missing)
            else:
                bar.set_postfix_str(f"round {r + 1}/{rounds} {item.name}")
                dt, _ = _timed(item.run, horizon[item.name])
                times[item.name].append(dt)
                bar.update()
        if len(fast) and not (kernel or cpeer):
            bar.update(inner * len(fast))

    # -- medians, scaled to the 20-s run where a shorter horizon was timed
    medians, scaled = {}, {}
    for p in peers:
        if not times[p.name]:
            medians[p.name] = None
            continue
        m = statistics.median(times[p.name])
        if horizon[p.name] != wl.N:
            factor = wl.N / horizon[p.name]
            scaled[p.name] = {"timed_samples": horizon[p.name], "scale_factor": factor,
                              "timed_median_s": m}
            m *= factor
        medians[p.name] = m
    if scaled:
        notes.append("quick mode: " + ", ".join(sorted(scaled)) + " timed on a shorter horizon "
                     "and scaled linearly to the 20-s run (see 'scaled')")

    def ratio(name):
        k, x = medians.get("kernel"), medians.get(name)
        return x / k if (k and x) else None

    ratios = {f"{name}_over_kernel": ratio(name)
              for name in ("c", "python", "solve_ivp", "control", "python_spec", "kernel_rfns")}
    ratios["c_over_kernel_paired"] = statistics.median(pair_ratios) if pair_ratios else None
    # c_over_kernel from the fastest calls: on a shared machine the minima are the least
    # disturbed by other load. A cross-check for the kernel/C pair only (same number of
    # calls each); the slow peers have fewer calls, so their minima are not comparable.
    minima = {p.name: min(times[p.name]) * (wl.N / horizon[p.name])
              for p in peers if times[p.name]}
    ratios_min = {"c_over_kernel": (minima["c"] / minima["kernel"]
                                    if "c" in minima and "kernel" in minima else None)}

    # -- agreement with the Python twin (theta_k) and of u_k
    agreement, agreement_u = {}, {}
    ref = outputs.get("python")
    for p in peers:
        if p.name in outputs and ref is not None and p.same_workload:
            agreement[p.name] = _max_abs_diff(outputs[p.name][0], ref[0])
            agreement_u[p.name] = _max_abs_diff(outputs[p.name][1], ref[1])
        else:
            agreement[p.name] = agreement_u[p.name] = None
    if ref is None:
        notes.append("the Python twin did not run: no agreement figures")
    tol = {p.name: (P.FIXED_STEP_TOLERANCE_RAD if p.fixed_step else P.SOLVE_IVP_TOLERANCE_RAD)
           for p in peers}
    agreement_ok = {name: (None if agreement[name] is None else agreement[name] <= tol[name])
                    for name in agreement}
    agreement_samples = {p.name: min(horizon[p.name], horizon["python"]) for p in peers}

    # -- whole-process: a fresh interpreter importing frictionlab and running once
    bar.set_postfix_str("fresh interpreters")
    imports = breakdown.import_profile(repeats=import_repeats)
    bar.update()
    env_times = imports.get("this_environment", {})
    import_and_run = env_times.get("import_and_run", {}).get("median_s")

    # -- where the kernel's time goes
    bar.set_postfix_str("kernel breakdown")
    kb = breakdown.kernel_breakdown(cpeer.ref if cpeer else None, rounds=breakdown_rounds,
                                    n=wl.N)
    bar.update()
    bar.set_postfix_str("batch")
    batch = _section(lambda: batch_bench.run(quick=quick))
    bar.update()
    bar.set_postfix_str("widgets")
    widgets = _section(lambda: widgets_bench.run(quick=quick))
    bar.update()
    bar.set_postfix_str("reproductions")
    reproductions = _section(lambda: reproductions_bench.run(quick=quick))
    bar.update()
    bar.set_postfix_str("png")
    png = _section(lambda: png_bench.run(quick=quick))
    bar.update()
    bar.close()

    targets = {}
    for name, (op, bound) in TARGETS.items():
        value = import_and_run if name == "import_and_run_s" else ratios.get(name)
        targets[name] = {"target": f"{op} {bound:g}", "value": value,
                         "met": _check(value, op, bound)}

    try:
        machine["load_average_end"] = [round(x, 2) for x in os.getloadavg()]
    except (AttributeError, OSError):
        pass
    result = {
        "benchmark": "frictionlab bench: bench-workload set 1 (SMC + fixed LuGre observer, "
                     "Table 1 corrected, ideal sensor, T = 4 ms, 10 RK4 sub-steps, 20 s)",
        "quick": quick,
        "workload": {"samples": wl.N, "T_s": wl.T, "substeps": wl.M, "duration_s": wl.DURATION,
                     "params": wl.SET1, "gains": wl.GAINS, **wl.check_presets()},
        "ratios": ratios,
        "agreement_rad": agreement,
        "agreement_u_Nm": agreement_u,
        "agreement_tolerance_rad": tol,
        "agreement_within_tolerance": agreement_ok,
        "agreement_samples": agreement_samples,
        "import_and_run_s": import_and_run,
        "medians_s": medians,
        "minima_s": minima,
        "ratios_from_minima": ratios_min,
        "rounds": {"rounds": rounds, "kernel_and_c_calls_per_round": inner,
                   "timed_calls": {k: len(v) for k, v in times.items()}},
        "scaled": scaled,
        "targets": targets,
        "targets_met": {k: v["met"] for k, v in targets.items()},
        "all_targets_met": all(v["met"] for v in targets.values()),
        "peers": {p.name: {**p.describe(), "skipped": p.skipped, "prepare": prep.get(p.name, {})}
                  for p in peers},
        "profile": {"kernel_breakdown": kb, "import": imports},
        "batch": batch,
        "widgets": widgets,
        "reproductions": reproductions,
        "png": png,
        "machine": machine,
        "versions": _versions(),
        "timing": {"clock": "time.perf_counter", "gc": "disabled during each timed call",
                   "statistic": "median over all timed calls of an implementation",
                   "order": "every round runs every implementation in a shuffled order; "
                            "kernel and C alternate within their block"},
        "notes": notes,
        "wall_time_s": time.time() - started,
    }
    if cpeer is not None:
        result["versions"]["c_compiler"] = getattr(cpeer.ref, "compiler_version", None)
    _print_table(result)
    if json_path is not None:
        with open(json_path, "w") as f:
            json.dump(result, f, indent=2, default=str)
            f.write("\n")
    return result


def _section(fn) -> dict:
    """One bench section; a failure is recorded as ``{"error": ...}`` (the quick-mode test
    fails on it), so the other sections still report."""
    try:
        return fn()
    except Exception as exc:
        return {"error": f"{type(exc).__name__}: {exc}"}


def _fmt(x, spec):
    return format(x, spec) if isinstance(x, (int, float)) and x is not None else "—"


def _shown(r: dict, key: str) -> dict | None:
    """The results' section ``key``; None when it is absent, empty or failed (the failure
    printed as ``key: failed: ...``)."""
    section = r.get(key, {})
    if "error" in section:
        print(f"{key}: failed: {section['error']}")
        return None
    return section or None


def _print_table(r: dict) -> None:
    med, ratios, agr = r["medians_s"], r["ratios"], r["agreement_rad"]
    tgt = r["targets"]
    print(f"\n{r['benchmark']}")
    print(f"rounds: {r['rounds']['rounds']} (kernel/C {r['rounds']['kernel_and_c_calls_per_round']}"
          f"x per round)" + ("   QUICK (scaled, not for reporting)" if r["quick"] else ""))
    head = f"{'implementation':<14}{'median s':>11}{'/ kernel':>10}{'target':>10}{'met':>6}" \
           f"{'agreement rad':>15}"
    print(head)
    print("-" * len(head))
    for name in ("kernel", "c", "python", "python_spec", "solve_ivp", "control", "kernel_rfns"):
        key = f"{name}_over_kernel"
        t = tgt.get(key, {})
        met = {True: "yes", False: "NO", None: "—"}[t.get("met")] if t else ""
        skipped = r["peers"].get(name, {}).get("skipped")
        if skipped:
            print(f"{name:<14}  skipped: {skipped}")
            continue
        rat = "1" if name == "kernel" else _fmt(ratios.get(key), ".3g")
        print(f"{name:<14}{_fmt(med.get(name), '.4g'):>11}{rat:>10}{t.get('target', ''):>10}"
              f"{met:>6}{_fmt(agr.get(name), '.2e'):>15}")
    t = tgt["import_and_run_s"]
    met = {True: "yes", False: "NO", None: "—"}[t["met"]]
    print(f"{'import+run':<14}{_fmt(t['value'], '.4g'):>11}{'':>10}{t['target']:>10}{met:>6}"
          "   (fresh interpreter, s)")
    if ratios.get("c_over_kernel_paired") is not None:
        print(f"c_over_kernel from paired calls: {ratios['c_over_kernel_paired']:.3f}; "
              f"from minima: {_fmt(r['ratios_from_minima'].get('c_over_kernel'), '.3f')}")
    kb = r["profile"]["kernel_breakdown"]
    if "median_s" in kb:
        m = kb["median_s"]
        line = (f"kernel breakdown: simulate {m['simulate'] * 1e3:.2f} ms = Loop.run "
                f"{m['loop_run'] * 1e3:.2f} ms + Python {kb['python_overhead_s'] * 1e3:.2f} ms "
                f"({kb['python_overhead_fraction'] * 100:.1f} %)")
        if m.get("c_reference"):
            line += f"; C reference {m['c_reference'] * 1e3:.2f} ms"
        print(line)
    if b := _shown(r, "batch"):
        ra = b["ratios"]
        print(f"batch ({b['build'].get('isa', 'not compiled')}): "
              f"{b['sims_per_s_per_core']:.0f} sims/s per core, "
              f"{b['sims_per_s_2_threads']:.0f} on 2 threads; simulate loop "
              f"{b['simulate_loop_sims_per_s']:.0f} (batch / loop "
              f"{ra['kernel_over_simulate_loop']:.2f}); NumPy batch "
              f"{b['numpy_batch_sims_per_s']:.0f} (kernel / NumPy {ra['kernel_over_numpy']:.2f}); "
              f"C batch {_fmt(b['c_batch_sims_per_s'], '.0f')} (kernel time / C "
              f"{_fmt(ra['kernel_over_c_time'], '.2f')}); SMC_RFNS / SMC+observer time "
              f"{ra['rfns_over_smc_ob_time']:.2f}")
        if b.get("levels"):
            print("batch per built level (1 thread): " + "; ".join(
                f"{level} {v['sims_per_s']:.0f} sims/s ({v['over_generic']:.2f}x generic)"
                for level, v in b["levels"].items()))
    if wd := _shown(r, "widgets"):
        print("widgets: " + "; ".join(
            f"{k} {v['ms_per_update']:.0f} ms per update ({v['ratio_to_reference']:.1f} "
            f"single runs)" for k, v in wd.items() if isinstance(v, dict))
            + " (target <= 100 ms)")
    if rp := _shown(r, "reproductions"):
        ratio = rp["ratios_to_reference"]
        print("reproductions: " + "; ".join(
            f"{k[:-2]} {rp[k]:.2f} s ({ratio[k]:.0f}x the single run"
            + (f", target <= {rp['targets'][k]['target_s']:g} s" if k in rp["targets"] else "")
            + ")" for k in ("paper_original_s", "canudas1995_original_s", "paper_full_s",
                            "canudas1995_full_s") if rp[k] is not None)
            + f"; single run {rp['reference_s'] * 1e3:.2f} ms"
            + ("; QUICK: paper on scenario A only, not for reporting" if rp["quick"] else ""))
    if pn := _shown(r, "png"):
        print("png: " + "; ".join(
            f"{k} package {v['ms_per_encode']['package']:.1f} ms per encode, Pillow "
            f"{v['ratios']['pillow_over_package']:.1f}x, matplotlib "
            f"{v['ratios']['matplotlib_over_package']:.1f}x"
            for k, v in pn.items() if isinstance(v, dict)))
    for note in r["notes"]:
        print("note:", note)
    print()
