"""Calls of the student's code with the grader's inputs — run where the student's code lives.

In a notebook these run in the student's own kernel (feedback mode). The grading command
sends this module's source into the submission's kernel and calls the same functions
there; only plain numbers come back (JSON), and the grading process judges them.
This module imports nothing from frictionlab at import time, so its source runs alone.
"""

import inspect
import numbers


def plain(value):
    """A float, or a tuple of plain values (the student's answer as numbers only)."""
    if isinstance(value, (bool, str, bytes)):
        raise TypeError(f"returned {type(value).__name__} {value!r}, not a number")
    if isinstance(value, numbers.Real) or hasattr(value, "__float__"):
        return float(value)
    try:
        items = list(value)
    except TypeError:
        raise TypeError(f"returned {type(value).__name__}, not a number") from None
    if len(items) > 64:
        raise TypeError(f"returned a sequence of {len(items)} values")
    return tuple(plain(v) for v in items)


def _failure(exc, index, out):
    return {"ok": False, "error": type(exc).__name__, "message": str(exc)[:300], "index": index,
            "out": out}


def run_map(func, calls):
    """[func(*args) for args in calls]."""
    out = []
    for i, args in enumerate(calls):
        try:
            out.append(plain(func(*args)))
        except Exception as exc:
            return _failure(exc, i, out)
    return {"ok": True, "out": out}


def run_chain(func, payload):
    """state_{k+1} = func(state_k, *calls[k]) from payload["state"]; all states after the first."""
    state, out = payload["state"], []
    for i, args in enumerate(payload["calls"]):
        try:
            state = plain(func(state, *args))
        except Exception as exc:
            return _failure(exc, i, out)
        out.append(state)
    return {"ok": True, "out": out}


def run_controller(cls, payload):
    """Build cls(**kwargs), then per pass: reset(), u_k = step(t_k, Measurement(row_k))."""
    from frictionlab.controllers import Measurement

    try:
        obj = cls(**payload["kwargs"])
    except Exception as exc:
        return _failure(exc, -1, [])
    if not callable(getattr(obj, "step", None)):
        return {"ok": False, "error": "AttributeError", "message": "an instance has no method "
                "step(t, meas)", "index": -1, "out": []}
    passes = []
    for _ in range(payload["passes"]):
        us = []
        try:
            if callable(getattr(obj, "reset", None)):
                obj.reset()
            for row in payload["rows"]:
                us.append(plain(obj.step(row[0], Measurement(*row[1:]))))
        except Exception as exc:
            return _failure(exc, len(us), passes + [us])
        passes.append(us)
    return {"ok": True, "out": passes}


def describe(obj):
    """What the student's object is: kind, where it was defined, its source if readable."""
    kind = "class" if isinstance(obj, type) else "callable" if callable(obj) else "value"
    modules = [getattr(c, "__module__", "") or "" for c in inspect.getmro(obj)] \
        if isinstance(obj, type) else [getattr(obj, "__module__", "") or ""]
    try:
        source = inspect.getsource(obj)
    except (OSError, TypeError):         # a class defined in a notebook cell: its methods
        source = None
        if isinstance(obj, type):
            parts = []
            for member in vars(obj).values():
                try:
                    parts.append(inspect.getsource(member))
                except (OSError, TypeError):
                    pass
            source = "\n".join(parts) or None
    return {"kind": kind, "repr": repr(obj)[:200], "modules": modules, "source": source}


def values(namespace, names):
    """The notebook variables ``names`` as numbers where they are numbers."""
    out = {}
    for name in names:
        if name not in namespace:
            out[name] = {"kind": "missing"}
        elif namespace[name] is None:
            out[name] = {"kind": "none"}
        elif isinstance(namespace[name], bool):
            out[name] = {"kind": "bool", "value": namespace[name]}
        else:
            try:
                out[name] = {"kind": "number", "value": plain(namespace[name])}
                if not isinstance(out[name]["value"], float):
                    raise TypeError
            except Exception:
                out[name] = {"kind": "other", "repr": repr(namespace[name])[:80]}
    return out


def run_adaptive_loop(law, payload):
    """SMC_OB (paper laws) in closed loop on a paper scenario, its step 11 replaced by ``law``.

    ``law(mu, zhat, zhat_dot, omega, s, T, p, eta, sigma_mu, boxes) -> (μ̂0, μ̂1, μ̂2)`` is
    called once per sample in place of :meth:`frictionlab.observers.ObserverState.adapt`,
    inside the package's Python controller (``SMC_OB(...).stepper(T)``). ``payload``:
    ``scenario``, ``T``, ``eta``, ``sigma_mu``, ``duration``, ``window`` (of the RMS error)
    and ``every`` (samples between the recorded estimates). ``out`` is
    ``[(rms_error,), μ̂ after sample every, after 2·every, …]``.
    """
    import frictionlab as fl
    from frictionlab.experiments import paper

    sc = paper.scenario(payload["scenario"])
    p, T = sc.nominal.friction, payload["T"]
    eta, sigma_mu = tuple(payload["eta"]), payload["sigma_mu"]
    inner = fl.SMC_OB("paper", nominal=p, eta=eta, sigma_mu=sigma_mu, J=sc.nominal.J).bind(
        sc.plant, fl.PAPER_REFERENCE).stepper(T)         # bound as simulate binds it
    obs, estimates = inner.obs, []
    boxes = tuple(tuple(b) for b in obs.boxes)

    def adapt(omega, s):
        mu = plain(law((obs.mu0, obs.mu1, obs.mu2), obs.zhat, obs.zhat_dot, omega, s, T, p,
                       eta, sigma_mu, boxes))
        if not isinstance(mu, tuple) or len(mu) != 3:
            raise TypeError(f"returned {mu!r}, not a triple (μ̂0, μ̂1, μ̂2)")
        obs.mu0, obs.mu1, obs.mu2 = mu
        estimates.append(mu)
    obs.adapt = adapt

    class Loop:
        """The controller protocol around the package's stepper."""

        def reset(self):
            inner.reset()
            estimates.clear()

        def step(self, t, meas):
            return inner.step(t, meas)

    try:
        result = fl.simulate(sc.plant, Loop(), duration=payload["duration"], T=T,
                             disturbance=sc.disturbance)
    except Exception as exc:
        return _failure(exc, len(estimates), [])
    rms = float(result.metrics(tuple(payload["window"]))["rms_error"])
    every = payload["every"]
    return {"ok": True, "out": [(rms,)] + estimates[every - 1::every]}


def _package_observer_helpers():
    """The package's observer step (12) and friction estimate (10), by the lab's names."""
    from frictionlab.observers import LuGreObserver

    def observer_step(zhat, omega, T, p):
        obs = LuGreObserver(law="paper").bind(p).stepper(T)
        obs.zhat = zhat
        obs.observe(omega, 0.0)
        return obs.zhat_next

    def friction_estimate(zhat, zhat_next, omega, T, p):
        obs = LuGreObserver(law="paper").bind(p).stepper(T)
        obs.zhat = zhat
        return obs.observe(omega, 0.0)          # its ẑ_{k+1} is the package's observer_step
    return {"observer_step": observer_step, "friction_estimate": friction_estimate}


def run_controller_alone(cls, payload):
    """:func:`run_controller`, with the student's helper functions replaced by the package's.

    The names ``payload["helpers"]`` (of :func:`_package_observer_helpers`) that the class's
    methods find in their module globals — the notebook's namespace — are swapped for the
    package's versions while the controller runs, and restored after; so a slip in a helper,
    graded by its own check, does not fail the controller's check as well.
    """
    functions = [m for m in vars(cls).values() if inspect.isfunction(m)]
    namespace = functions[0].__globals__ if functions else {}
    package = _package_observer_helpers()
    saved = {name: namespace[name] for name in payload["helpers"] if name in namespace}
    namespace.update({name: package[name] for name in saved})
    try:
        return run_controller(cls, payload)
    finally:
        namespace.update(saved)


def run_closed_loops(cls, payload):
    """RMS errors of closed loops on a paper scenario driven by ``cls(**kwargs)``, as is.

    ``payload``: ``scenario``, ``duration``, ``window`` and ``runs``, a list of
    ``{"kwargs": …, "load": bool}`` (``load`` False: no disturbance). ``out`` is one RMS error
    (rad) per run, measured with the student's class and whatever helpers it calls.
    """
    import frictionlab as fl
    from frictionlab.experiments import paper

    sc = paper.scenario(payload["scenario"])
    out = []
    for i, run in enumerate(payload["runs"]):
        try:
            result = fl.simulate(sc.plant, cls(**run["kwargs"]), duration=payload["duration"],
                                 disturbance=sc.disturbance if run["load"]
                                 else fl.Signal.constant(0.0))
            out.append(float(result.metrics(tuple(payload["window"]))["rms_error"]))
        except Exception as exc:
            return _failure(exc, i, out)
    return {"ok": True, "out": out}
