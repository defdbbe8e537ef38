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
    """What the student's object is: kind, repr, and what it is made of (:func:`reach`)."""
    kind = "class" if isinstance(obj, type) else "callable" if callable(obj) else "value"
    return {"kind": kind, "repr": repr(obj)[:200], **reach(obj)}


def fingerprint(code):
    """A code object as plain data: name, first line, bytecode, names and constants.

    The grading process compiles the cell a function says it comes from and compares
    this with its own compilation, so code swapped in at run time (``f.__code__ = ...``)
    does not pass for the cell's.
    """
    consts = []
    for c in code.co_consts:
        if inspect.iscode(c):
            consts.append(fingerprint(c))
        elif isinstance(c, frozenset):             # its order follows the string hashes
            consts.append(sorted(repr(v) for v in c))
        else:
            consts.append(repr(c)[:200])
    return [code.co_name, code.co_firstlineno, code.co_code.hex(), list(code.co_names),
            consts]


def code_objects(code):
    """``code`` and every code object nested in it (functions, lambdas, comprehensions)."""
    yield code
    for c in code.co_consts:
        if inspect.iscode(c):
            yield from code_objects(c)


def _origin(obj):
    """The module an object comes from (its class's for an instance)."""
    module = getattr(obj, "__module__", None)
    if not isinstance(module, str):
        module = getattr(type(obj), "__module__", "") or ""
    return module


def reach(obj, limit: int = 300):
    """What ``obj`` is made of and what its code reaches, as plain data.

    Walks from ``obj`` through every class's bases and body (methods, static and class
    methods, properties), every function's code (nested code included), the globals that
    code names (and, for a module among them, the module's attributes it names), its
    closure cells, defaults and ``__wrapped__``. Code from ``frictionlab`` and from other
    installed modules is listed but not entered.

    Returns
    -------
    dict
        ``items``: one dict per function (``file``, ``line``, ``code``:
        :func:`fingerprint`), class (``bases``) or other callable or object reached,
        each with ``kind``, ``role`` (``"answer"``, ``"member"``, ``"base"`` or
        ``"reached"``), ``name`` (qualified), ``module`` and ``via`` (how it was reached);
        ``files``: the source text of every file an entered function comes from (a
        notebook cell's text for the grading command); ``truncated``: the walk stopped
        at ``limit`` items.
    """
    import linecache
    import os
    import sys
    import types

    items, files, seen, todo = [], {}, set(), [(obj, "answer", getattr(obj, "__name__", "?"))]
    # the Python installation: its prefixes, and every package folder on the path (a venv
    # may see another environment's packages through a path file)
    installed = tuple({p for p in (sys.prefix, sys.base_prefix) if p}
                      | {p for p in sys.path if os.path.basename(os.path.normpath(p))
                         in ("site-packages", "dist-packages")})

    def own(module, filename=None):
        """Code to enter: the notebook's (``__main__``) or a module outside the package and
        the Python installation (a test's, in a notebook-less check)."""
        if module == "__main__":
            return not (filename or "").startswith(installed)
        if module.split(".")[0] == "frictionlab":
            return False
        path = filename or getattr(sys.modules.get(module), "__file__", None)
        return path is not None and not path.startswith(installed)

    def push(value, role, via):
        if id(value) not in seen and len(todo) + len(items) < 4 * limit:
            todo.append((value, role, via))

    while todo and len(items) < limit:
        value, role, via = todo.pop(0)
        if id(value) in seen:
            continue
        seen.add(id(value))
        if isinstance(value, types.MethodType):
            push(value.__func__, role, via)
            continue
        if isinstance(value, (staticmethod, classmethod)):
            push(value.__func__, role, via)
            continue
        if isinstance(value, property):
            for f in (value.fget, value.fset, value.fdel):
                if f is not None:
                    push(f, role, via)
            continue
        module = _origin(value)
        name = getattr(value, "__qualname__", None) or type(value).__qualname__
        if isinstance(value, types.FunctionType):
            code = value.__code__
            item = {"kind": "function", "role": role, "name": name, "module": module,
                    "via": via, "file": code.co_filename, "line": code.co_firstlineno,
                    "code": fingerprint(code)}
            items.append(item)
            if not own(module, code.co_filename):
                continue
            if code.co_filename not in files:
                files[code.co_filename] = "".join(linecache.getlines(code.co_filename)) or None
            names = set()
            for c in code_objects(code):
                names.update(c.co_names)
            scope = value.__globals__
            for n in sorted(names):
                if n in scope:
                    target = scope[n]
                    if isinstance(target, types.ModuleType):
                        for attr in sorted(names):
                            if attr in vars(target):
                                push(vars(target)[attr], "reached", f"{via} → {n}.{attr}")
                    else:
                        push(target, "reached", f"{via} → {n}")
            for cell in value.__closure__ or ():
                try:
                    push(cell.cell_contents, "reached", f"{via} → (closure)")
                except ValueError:                    # an empty cell
                    pass
            for d in (value.__defaults__ or ()) + tuple((value.__kwdefaults__ or {}).values()):
                push(d, "reached", f"{via} → (default)")
            if hasattr(value, "__wrapped__"):
                push(value.__wrapped__, "reached", f"{via} → __wrapped__")
        elif isinstance(value, type):
            bases = [c for c in inspect.getmro(value)[1:] if c is not object]
            items.append({"kind": "class", "role": role, "name": name, "module": module,
                          "via": via, "bases": [f"{_origin(c)}.{c.__qualname__}"
                                                for c in bases]})
            if not own(module):
                continue
            for base in bases:
                push(base, "base", f"{via} (base {base.__qualname__})")
            for key, member in vars(value).items():
                if callable(member) or isinstance(member, (staticmethod, classmethod,
                                                           property)):
                    push(member, "member", f"{name}.{key}")
        elif callable(value) or _origin(value).startswith("frictionlab"):
            if isinstance(value, (types.ModuleType, int, float, complex, str, bytes, bool)):
                continue
            cls = type(value)
            items.append({"kind": "object", "role": role, "name": cls.__qualname__,
                          "module": _origin(value), "via": via, "repr": repr(value)[:120],
                          "bases": [f"{_origin(c)}.{c.__qualname__}"
                                    for c in inspect.getmro(cls) if c is not object]})
            if own(_origin(cls)):
                push(cls, "reached", f"{via} (type)")
            for attr in ("func", "__func__", "__wrapped__"):   # functools.partial, wrappers
                inner = getattr(value, attr, None)
                if callable(inner):
                    push(inner, "reached", f"{via}.{attr}")
    return {"items": items, "files": files, "truncated": bool(todo)}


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
    from frictionlab.experiments import scenarios

    sc = scenarios.scenario(payload["scenario"])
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
    from frictionlab.experiments import scenarios

    sc = scenarios.scenario(payload["scenario"])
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
