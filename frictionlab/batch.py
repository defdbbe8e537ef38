"""Many closed-loop simulations at once: ``simulate_batch``.

N simulations that differ in plant parameters, controller gains and nominal model,
sensor seeds and load disturbances run in the compiled batch kernel
(``frictionlab._kernels._batch``), which advances blocks of simulations in SIMD
lanes free of the GIL; chunks of rows go to threads or to any
``concurrent.futures``-style executor (a Dask cluster: ``Client.get_executor()``).
Each row computes what :func:`frictionlab.simulate` computes for it (docs/batch.md
states the agreement). Rows the kernel does not cover (a user-defined controller,
a tabulated reference, open loop) are run through ``simulate`` one by one.

Examples
--------
>>> import frictionlab as fl
>>> plants = [fl.TABLE1_CORRECTED.scaled(J=f) for f in (0.9, 1.0, 1.1)]
>>> b = fl.simulate_batch(plants, fl.SMC_OB(), duration=1.0)
>>> b.table["status"].tolist()
['ok', 'ok', 'ok']
"""

from __future__ import annotations

import array
import dataclasses
import math
from collections.abc import Sequence

from . import _backend
from ._kernels import levels as _levels
from ._validate import integer, require
from .controllers import prepare
from .simulate import SimulationDiverged, require_memory
from .params import TABLE1_CORRECTED, ActuatorParams, PlantParams, SensorParams
from .signals import PAPER_REFERENCE, Reference, Signal
from .simulate import _check_parts, _check_settings, _noise, simulate

__all__ = ["simulate_batch", "BatchResult", "memory_estimate", "TABLE_DTYPE", "build_info"]

# the build of the batch kernel for the widest x86-64 level this CPU runs (None: none is
# installed, and rows run through simulate one by one)
_kernel = _levels.load() if _backend.HAVE_EXTENSION else None

#: one row of the table: θ(end), max |e_k|, rms e_k (rad), rms of the increments of the
#: requested and of the applied torque (N·m), and what became of the row
TABLE_DTYPE = [("row", "i8"), ("theta_end", "f8"), ("max_error", "f8"), ("rms_error", "f8"),
               ("rms_du", "f8"), ("rms_du_applied", "f8"),
               ("finite", "?"), ("status", "U8"), ("fail_sample", "i8")]
_STATUS = {0: "ok", 1: "diverged"}


def build_info() -> dict:
    """The batch kernel in use and the builds installed (``frictionlab info``): see
    :func:`frictionlab._kernels.levels.build_info`."""
    return _levels.build_info(_kernel is not None)


def _kernel_of(level: str | None):
    """The batch kernel module that runs a batch: ``level``'s build, or the chosen one."""
    return _kernel if level is None else _levels.load(level)


@dataclasses.dataclass(frozen=True)
class _Spec:
    """Everything a chunk of rows needs; picklable when its row sources are."""

    n: int
    plants: object
    controllers: object
    sensors: object
    disturbances: object
    reference: Reference
    actuators: object
    duration: float
    T: float
    substeps: int
    x0: tuple
    record: str
    window: tuple | None
    n_samples: int
    k_window: tuple     # the window's first and last sample
    isa: str | None     # the batch kernel's level (None: the one chosen at import)

    def row(self, i: int):
        return tuple(_pick(src, i) for src in (self.plants, self.controllers, self.sensors,
                                               self.disturbances, self.actuators))


def _pick(source, i):
    if callable(source) and not isinstance(source, (PlantParams, SensorParams, Signal,
                                                    ActuatorParams)) and (
            not hasattr(source, "bind")):
        return source(i)
    if isinstance(source, Sequence) and not isinstance(source, str):
        return source[i]
    return source


def _length(name, source):
    if isinstance(source, Sequence) and not isinstance(source, str):
        if len(source) == 0:
            raise ValueError(f"simulate_batch: {name} is an empty sequence")
        return len(source)
    return None


@dataclasses.dataclass
class BatchResult:
    """The outcome of :func:`simulate_batch`.

    Attributes
    ----------
    table : numpy structured array (``TABLE_DTYPE``)
        One row per simulation: ``theta_end``, ``max_error``, ``rms_error`` (rad, over all
        samples of the true error θ_d − θ), ``finite``, ``status`` and ``fail_sample``.
        ``status`` is "ok"; "diverged" (a state, or a Python controller's output, stopped
        being finite at sample ``fail_sample``); "invalid" (the row's settings, or what its
        Python controller returned, were refused with a ``ValueError``); or "failed" (its
        Python controller raised). The metrics of a row that is not "ok" are NaN.
    messages : dict
        Row → why it is "invalid", "failed" or (for a Python controller's row) "diverged".
    theta : numpy array (N, n_samples + 1) or None
        θ_k of every row when run with ``record="theta"``.
    """

    table: object
    messages: dict
    theta: object = None

    def to_dataframe(self):
        """The table as a pandas DataFrame, one row per simulation.

        Raises ImportError naming the extra (``pip install 'frictionlab[tables]'``) when
        pandas is not installed.
        """
        from .results import table_to_dataframe

        return table_to_dataframe(self.table, "BatchResult.to_dataframe")

    def dataframe(self):
        """Deprecated alias of :meth:`to_dataframe` (DeprecationWarning)."""
        import warnings

        warnings.warn("BatchResult.dataframe() is deprecated: use BatchResult.to_dataframe()",
                      DeprecationWarning, stacklevel=2)
        return self.to_dataframe()


def memory_estimate(n: int, record: str = "metrics", n_samples: int = 5000,
                    workers: int = 1, chunk_size: int = 256) -> int:
    """Bytes ``simulate_batch`` holds for ``n`` rows (the table, θ records, chunk buffers).

    With ``record="metrics"`` this grows by twice a table row (the table and the
    bookkeeping around it, ~150 bytes) per simulation and does not depend on the run
    length: N = 10⁶ needs under 200 MB.
    """
    import numpy as np

    row = np.dtype(TABLE_DTYPE).itemsize
    per_chunk = chunk_size * (row + 8 * 5) + 2 * 16 * 4096     # chunk table + blocks (lanes)
    theta = 8 * n * (n_samples + 1) if record == "theta" else 0
    if record == "theta":                   # a chunk's θ records and its block's, per worker
        per_chunk += 2 * 8 * chunk_size * (n_samples + 1)
    return 2 * n * row + theta + workers * per_chunk


def simulate_batch(plants, controllers, reference: Reference = PAPER_REFERENCE, *,
                   n: int | None = None, duration: float = 20.0, T: float = 0.004,
                   substeps: int = 10, sensors=None, disturbances=None,
                   actuators=None, x0=(0.0, 0.0, 0.0),
                   record: str = "metrics", window: tuple | None = None,
                   threads: int = 1, executor=None,
                   chunk_size: int = 256, progress=False,
                   isa: str | None = None) -> BatchResult:
    """Run N closed-loop simulations; each row as :func:`frictionlab.simulate` would.

    Parameters
    ----------
    plants, controllers, sensors, disturbances, actuators
        Each either one value for every row, a sequence with one value per row, or a
        function ``i -> value`` (then give ``n``). A row whose function raises
        ``ValueError`` (e.g. a sampled parameter out of range) is reported "invalid"
        in the table and the others complete; so is a row whose Python controller
        raises ("failed") or returns NaN ("diverged"). Defaults: ``SensorParams()``, no
        load, ``ActuatorParams()``.
    reference : Reference
        θ_d(t), the same for every row.
    n : int, optional
        Number of rows (default: the length of the sequences given).
    duration, T, substeps, x0
        As for :func:`frictionlab.simulate`.
    record : {"metrics", "theta"}
        ``metrics``: the table only, memory bounded for N = 10⁶ (:func:`memory_estimate`);
        ``theta``: also θ_k of every row.
    window : (t_start, t_end), s, optional
        The samples the metrics are taken over, as :meth:`Result.metrics`'s window
        (default the whole run).
    threads : int
        Worker threads when no ``executor`` is given (the kernel releases the GIL).
    executor : concurrent.futures.Executor, optional
        Where chunks run (a ``ThreadPoolExecutor``, a ``ProcessPoolExecutor`` when the row
        sources pickle, or Dask: ``distributed.Client(...).get_executor()``).
    chunk_size : int
        Rows per task.
    progress : bool or callable
        True: a tqdm progress bar over rows. A callable: called in the calling thread with
        the number of rows of each chunk as it completes (a bar of the caller's, e.g. one
        over several batches).
    isa : str, optional
        The build of the batch kernel to run: one of ``build_info()["built"]`` that this
        CPU supports (``"generic"``, ``"x86-64-v3"``, ``"x86-64-v4"``). Default: the one
        chosen at import, the widest this CPU supports (docs/install.md, "CPU dispatch").
        Every level computes the same rows (docs/batch.md states the agreement).

    Returns
    -------
    BatchResult

    Notes
    -----
    Ctrl-C cancels the chunks not yet started and raises ``KeyboardInterrupt``.
    """
    import concurrent.futures as cf     # here, not at import: `import frictionlab` stays lean
    import threading

    import numpy as np

    sensors = SensorParams() if sensors is None else sensors
    disturbances = Signal() if disturbances is None else disturbances
    actuators = ActuatorParams() if actuators is None else actuators
    lengths = {name: _length(name, src) for name, src in (
        ("plants", plants), ("controllers", controllers), ("sensors", sensors),
        ("disturbances", disturbances), ("actuators", actuators))}
    given = {v for v in lengths.values() if v is not None}
    if n is None:
        if len(given) != 1:
            raise ValueError("simulate_batch: give n, or sequences of one common length "
                             f"(lengths {lengths})")
        n = given.pop()
    n = integer("simulate_batch", "n", n)
    require(n >= 1, "simulate_batch", "n", "must be an integer >= 1", n)
    for name, length in lengths.items():
        if length is not None and length != n:
            raise ValueError(f"simulate_batch: {name} has {length} rows, not n = {n}")
    if record not in ("metrics", "theta"):
        raise ValueError(f"simulate_batch: record = {record!r}: choose 'metrics' or 'theta'")
    for name, value in (("threads", threads), ("chunk_size", chunk_size)):
        require(integer("simulate_batch", name, value) >= 1, "simulate_batch", name,
                "must be an integer >= 1", value)
    if isa is not None:
        if _kernel is None:
            raise ValueError(f"simulate_batch: isa = {isa!r}: this installation has no "
                             "compiled batch kernel")
        try:
            _levels.load(isa)
        except ValueError as exc:
            raise ValueError(f"simulate_batch: isa = {isa!r}: {exc}") from None
    duration, T, substeps, x0, n_samples = _check_settings(
        TABLE1_CORRECTED, duration, T, substeps, x0, reference, Signal(), SensorParams(),
        ActuatorParams())
    chunk = min(chunk_size, n)
    workers = min(threads if executor is None else 1, -(-n // chunk))   # buffers held here
    require_memory("simulate_batch", memory_estimate(n, record, n_samples, workers, chunk),
                   f"n = {n} rows" + (f" with record = 'theta' ({n_samples + 1} values a row)"
                                      if record == "theta" else ""),
                   "run fewer rows per call" + (" or record='metrics'"
                                                if record == "theta" else ""))
    spec = _Spec(n, plants, controllers, sensors, disturbances, reference, actuators,
                 duration, T, substeps, x0, record, window, n_samples,
                 _window_samples(window, T, n_samples), isa)

    table = np.zeros(n, dtype=TABLE_DTYPE)
    theta = np.zeros((n, n_samples + 1)) if record == "theta" else None
    messages: dict = {}
    bounds = [(i0, min(n, i0 + chunk_size)) for i0 in range(0, n, chunk_size)]
    stop = threading.Event()

    def store(i0, out):
        part, msgs, th = out
        table[i0:i0 + len(part)] = part
        messages.update(msgs)
        if theta is not None:
            theta[i0:i0 + len(part)] = th

    own = executor is None and threads > 1
    bar = pool = None
    advance = progress if callable(progress) else None
    try:        # the bar and the pool made inside: a Ctrl-C or SIGTERM at once still closes them
        if progress and advance is None:
            from tqdm.auto import tqdm

            bar = tqdm(total=n, unit="sim", desc="simulate_batch")
            advance = bar.update
        pool = cf.ThreadPoolExecutor(threads) if own else executor
        if pool is None:
            for i0, i1 in bounds:
                store(i0, _run_chunk(spec, i0, i1))
                if advance is not None:
                    advance(i1 - i0)
        else:
            with _InterruptFlag(stop) as interrupted:
                futures = {pool.submit(_run_chunk, spec, i0, i1, stop if own else None):
                           (i0, i1) for i0, i1 in bounds}
                try:
                    pending = set(futures)
                    while pending and not interrupted.is_set():
                        done, pending = cf.wait(pending, timeout=0.2,
                                                return_when=cf.FIRST_COMPLETED)
                        for fut in done:
                            i0, i1 = futures[fut]
                            store(i0, fut.result())
                            if advance is not None:
                                advance(i1 - i0)
                    if interrupted.is_set():
                        interrupted.reraise()
                except BaseException:
                    stop.set()
                    for fut in futures:
                        fut.cancel()
                    raise
    finally:
        if own and pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
        if bar is not None:
            bar.close()
    return BatchResult(table, messages, theta)


class _InterruptFlag:
    """While waiting on workers, Ctrl-C (and SIGTERM, where a handler turns it into an
    exception, as the command line's does) sets ``stop`` and a flag instead of raising inside
    the wait: an exception raised within ``concurrent.futures``' locking can leave a lock
    held and hang the shutdown that follows. :meth:`reraise` then raises what the signal's
    own handler raises. Main thread only; otherwise nothing changes."""

    def __init__(self, stop):
        import threading

        self.stop = stop
        self.flag = threading.Event()
        self.previous = {}
        self.signum = None

    def __enter__(self):
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                handler = signal.getsignal(signum)
                if handler is signal.default_int_handler or (
                        signum == signal.SIGTERM and callable(handler)):
                    self.previous[signum] = signal.signal(signum, self._handler)
        return self

    def _handler(self, signum, frame):
        self.signum = signum
        self.flag.set()
        self.stop.set()

    def is_set(self) -> bool:
        return self.flag.is_set()

    def reraise(self):
        """Raise what the handler of the signal that arrived raises (KeyboardInterrupt)."""
        self.previous[self.signum](self.signum, None)
        raise KeyboardInterrupt

    def __exit__(self, *exc):
        import signal

        for signum, handler in self.previous.items():
            signal.signal(signum, handler)
        return False


def _window_samples(window, T: float, n_samples: int) -> tuple:
    """The first and last sample of ``window``, selected as :meth:`Result.metrics` selects."""
    import numpy as np

    from .results import window_mask

    try:
        k = np.flatnonzero(window_mask(np.arange(n_samples) * T, window, T))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"simulate_batch: window = {window!r}: {exc}") from None
    return (int(k[0]), int(k[-1]))


def _controller_args(spec: _Spec, plant, controller):
    """The controller's ``kernel_config`` as Block.set_lane takes it (kind, gains, observer,
    rfnn, bound), or None outside the batch kernel."""
    c, builtin = prepare(controller, plant, spec.reference, caller="simulate_batch")
    if not builtin or not hasattr(c, "kernel_config"):
        return None
    config = c.kernel_config(spec.T)
    return config if config[0] in ("smc", "pid") else None


class _ControllerCache:
    """Controller arguments per controller object, reused across rows when binding does not
    depend on the plant (all nominal values given): then binding to the row's plant and
    to a plant differing in every parameter give the same result."""

    def __init__(self, spec: _Spec):
        self.spec, self.known = spec, {}

    def __call__(self, plant, controller):
        hit = self.known.get(id(controller))
        if hit is not None and hit[0] is controller:
            shared, args = hit[1], hit[2]
            return args if shared else _controller_args(self.spec, plant, controller)
        args = _controller_args(self.spec, plant, controller)
        if args is not None:
            other = plant.scaled(J=1.1).replace(friction=plant.friction.scaled(
                sigma0=1.1, sigma1=1.1, sigma2=1.1, Fc=1.1, Fs=1.1, vs=1.1))
            shared = _controller_args(self.spec, other, controller) == args
            self.known[id(controller)] = (controller, shared, args)
        return args


def _kernel_row(spec: _Spec, plant, controller, sensor, load, actuator, controller_args):
    """The Block.set_lane arguments of one row, or None when the kernel does not cover it."""
    if _kernel_of(spec.isa) is None or spec.reference.kind == "callable":
        return None
    args = controller_args(plant, controller)
    if args is None:
        return None
    noise = _noise(sensor, spec.n_samples)
    T = spec.T
    return (plant.kernel_config(), sensor.kernel_config(T), actuator.kernel_config(T),
            spec.reference.kernel_config(spec.n_samples, T), load.kernel_config(), *args,
            spec.x0, T, array.array("d", noise) if noise is not None else None)


def _run_chunk(spec: _Spec, i0: int, i1: int, stop=None):
    """Rows i0..i1−1: (table part, messages, θ records or None). Runs in a worker;
    ``stop`` (a threading.Event) ends it early between rows."""
    import numpy as np

    part = np.zeros(i1 - i0, dtype=TABLE_DTYPE)
    part["row"] = np.arange(i0, i1)
    part["fail_sample"] = -1
    n_samples = spec.n_samples
    theta = np.zeros((i1 - i0, n_samples + 1)) if spec.record == "theta" else None
    messages = {}
    block, lanes = None, []
    controllers = _ControllerCache(spec)
    kernel = _kernel_of(spec.isa)

    def flush():
        nonlocal block, lanes
        if not lanes:
            return
        th = np.zeros((len(lanes), n_samples + 1)) if theta is not None else np.zeros((0, 1))
        metrics = np.zeros((len(lanes), 5))
        status = np.zeros((len(lanes), 2), dtype=np.int_)
        block.run(n_samples, spec.T, spec.substeps, th, metrics, status, *spec.k_window)
        for j, i in enumerate(lanes):
            _put(part, i - i0, metrics[j], _STATUS[int(status[j, 0])], int(status[j, 1]))
            if theta is not None:
                theta[i - i0] = th[j]
        block, lanes = None, []

    for i in range(i0, i1):
        if stop is not None and stop.is_set():
            break
        try:
            plant, controller, sensor, load, actuator = spec.row(i)
            _check_parts(f"simulate_batch row {i}", plant, load, sensor, actuator)
            args = _kernel_row(spec, plant, controller, sensor, load, actuator, controllers)
        except ValueError as exc:
            _fail(part, i - i0, "invalid", -1)
            messages[i] = str(exc)
            continue
        if args is None:                    # not in the kernel: the single-run path
            try:
                r = simulate(plant, controller, spec.reference, duration=spec.duration,
                             T=spec.T, substeps=spec.substeps, sensor=sensor,
                             actuator=actuator, disturbance=load, x0=spec.x0)
            except SimulationDiverged as exc:   # as a kernel row: that row alone
                _fail(part, i - i0, "diverged", exc.k)
                messages[i] = (f"simulate_batch row {i}: diverged at t = {exc.t:g} s (sample "
                               f"k = {exc.k}): {exc.quantity} = {exc.value!r} is not finite")
                if theta is not None:
                    th = np.asarray(exc.result.theta)
                    theta[i - i0, :th.size], theta[i - i0, th.size:] = th, np.nan
                continue
            except ValueError as exc:           # e.g. step() returned a non-number
                _fail(part, i - i0, "invalid", -1)
                messages[i] = str(exc)
                continue
            except Exception as exc:            # noqa: BLE001 - the controller raised
                _fail(part, i - i0, "failed", -1)
                messages[i] = (f"simulate_batch row {i}: the controller raised "
                               f"{type(exc).__name__}: {exc}")
                continue
            m = r.metrics(spec.window)
            th = np.asarray(r.theta)
            _put(part, i - i0, (th[-1], m["max_error"], m["rms_error"], m["rms_du"],
                                m["rms_du_applied"]), "ok", -1)
            if theta is not None:
                theta[i - i0] = th
            continue
        if block is None:
            block = kernel.Block()
        block.set_lane(*args)
        lanes.append(i)
        if len(lanes) == kernel.SIMD["block_lanes"]:
            flush()
    flush()
    return part, messages, theta


def _fail(part, j, status, fail_sample):
    """Row j did not complete: its metrics are NaN (never a number it did not reach)."""
    _put(part, j, (math.nan,) * 5, status, fail_sample)


def _put(part, j, metrics, status, fail_sample):
    (part[j]["theta_end"], part[j]["max_error"], part[j]["rms_error"], part[j]["rms_du"],
     part[j]["rms_du_applied"]) = metrics
    part[j]["status"] = status
    part[j]["finite"] = status == "ok"
    part[j]["fail_sample"] = fail_sample

