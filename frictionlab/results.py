"""Result of a simulation: arrays, metrics, plot, save/load.

The arrays are filled by the loop in flat ``array.array`` buffers and turned
into numpy arrays on first access, so a run costs no numpy import until its
data are looked at.

==================  ======  ========  ==========================================
attribute           shape   unit      meaning
==================  ======  ========  ==========================================
``t``               N+1     s         sample instants t_k = kT
``theta``           N+1     rad       true position θ(t_k)
``omega``           N+1     rad/s     true velocity
``z``               N+1     rad       true bristle state
``theta_m``         N       rad       measured position (encoder)
``omega_m``         N       rad/s     measured (filtered) velocity
``theta_d``         N       rad       reference
``omega_d``         N       rad/s     reference velocity
``u``               N       N·m       torque requested by the controller
``u_applied``       N       N·m       torque after saturation / DAC
``error``           N       rad       true tracking error θ_d − θ at t_k
``channels[name]``  N       varies    controller internals (e, s, ẑ, τ̂_f, ...)
==================  ======  ========  ==========================================

:meth:`Result.to_dataframe` gives the N samples as one pandas table and
:meth:`Result.to_xarray` the whole run as an xarray Dataset with units; both need
the ``tables`` extra (``pip install 'frictionlab[tables]'``), as do the batch and
Monte-Carlo tables' ``to_dataframe`` (:func:`table_to_dataframe`).
"""

from __future__ import annotations

import importlib
import math

from ._validate import to_float

__all__ = ["Result", "load", "table_to_dataframe"]

_SAMPLE_FIELDS = ("theta_m", "omega_m", "theta_d", "omega_d", "u", "u_applied")
#: (unit, meaning) of every field, for the xarray export (the module docstring's table)
_FIELDS = {"theta": ("rad", "true position θ"), "omega": ("rad/s", "true velocity ω"),
           "z": ("rad", "true bristle state z"), "theta_m": ("rad", "measured position θ_m"),
           "omega_m": ("rad/s", "measured (filtered) velocity ω_m"),
           "theta_d": ("rad", "reference θ_d"), "omega_d": ("rad/s", "reference velocity ω_d"),
           "u": ("N·m", "torque requested by the controller"),
           "u_applied": ("N·m", "torque after saturation / DAC"),
           "error": ("rad", "true tracking error θ_d − θ")}
_TABLES_EXTRA = "pip install 'frictionlab[tables]'"


def _optional(module: str, caller: str):
    """Import an optional table library, or ImportError naming the extra that brings it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(f"{caller} needs {module}: {_TABLES_EXTRA}") from exc


def table_to_dataframe(table, caller: str = "to_dataframe"):
    """A numpy structured table (a batch or Monte-Carlo table) as a pandas DataFrame.

    One column per field, one row per table row. ``caller`` names the method in the
    ImportError raised when pandas is missing (it names the ``tables`` extra).
    """
    return _optional("pandas", caller).DataFrame(table)


def window_mask(t, window: tuple[float, float] | None, T: float):
    """The samples t_k with t_start ≤ t_k ≤ t_end (to 1e-9 T) of ``window``, as a boolean
    array over ``t``; all of them for None. ValueError for a reversed or empty window."""
    lo, hi = window if window is not None else (0.0, math.inf)
    lo, hi = (to_float(f"metrics window {name}", v) for name, v in (("t_start", lo),
                                                                      ("t_end", hi)))
    if lo > hi:
        raise ValueError(f"metrics window {window!r}: start after end")
    eps = 1e-9 * T
    mask = (t >= lo - eps) & (t <= hi + eps)
    if not mask.any():
        raise ValueError(f"metrics window {window!r} holds no sample of this run "
                         f"(0 to {t[-1]:g} s)")
    return mask


class Result:
    """Arrays and metadata of one run (see the module docstring for the fields)."""

    def __init__(self, T: float, states, samples, channels, channel_names, meta: dict):
        self.T = float(T)
        self.channel_names = tuple(channel_names)
        self._meta = meta
        self._raw = (states, samples, channels)
        self._arrays = None
        self._extra = {}

    @property
    def meta(self) -> dict:
        """Run settings (parameters as dicts, reprs); built on first access."""
        if callable(self._meta):
            self._meta = self._meta()
        return self._meta

    # -- arrays ---------------------------------------------------------------
    def _materialise(self):
        if self._arrays is None:
            import numpy as np

            states, samples, channels = self._raw
            s = np.frombuffer(states, dtype=float).reshape(-1, 3)
            n = s.shape[0] - 1
            m = np.frombuffer(samples, dtype=float)[: 6 * n].reshape(n, 6)
            nch = len(self.channel_names) - len(self._extra)
            c = np.frombuffer(channels, dtype=float)[: nch * n].reshape(n, nch)
            a = {"t": np.arange(n + 1) * self.T, "theta": s[:, 0], "omega": s[:, 1], "z": s[:, 2]}
            a.update({name: m[:, i] for i, name in enumerate(_SAMPLE_FIELDS)})
            a["channels"] = {name: c[:, i] for i, name in enumerate(self.channel_names[:nch])}
            self._arrays = a
        return self._arrays

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        arrays = self._materialise()
        if name in arrays:
            return arrays[name]
        raise AttributeError(f"Result has no field {name!r}; channels: {self.channel_names}")

    def __getitem__(self, name: str):
        """A field or a controller channel by name, e.g. ``r["zhat"]``."""
        a = self._materialise()
        if name in a["channels"]:
            return a["channels"][name]
        if name in a and name != "channels":
            return a[name]
        raise KeyError(f"{name!r} is neither a field nor a channel ({self.channel_names})")

    def add_channel(self, name: str, values) -> None:
        """Attach a derived channel (N values), e.g. a Lyapunov function computed after the run."""
        import numpy as np

        values = np.asarray(values, dtype=float)
        if values.shape != (self.n_samples,):
            raise ValueError(f"add_channel: {name!r} has shape {values.shape}, expected "
                             f"({self.n_samples},)")
        if name in self.channel_names:
            raise ValueError(f"add_channel: a channel {name!r} exists already")
        self._materialise()["channels"][name] = values
        self._extra[name] = values
        self.channel_names += (name,)

    @property
    def n_samples(self) -> int:
        """Number of control samples N."""
        return len(self._raw[0]) // 3 - 1

    @property
    def error(self):
        """True tracking error θ_d − θ at the sample instants (before u_k acts), rad."""
        a = self._materialise()
        return a["theta_d"] - a["theta"][:-1]

    # -- metrics --------------------------------------------------------------
    def metrics(self, window: tuple[float, float] | None = None) -> dict:
        """RMS and max tracking error and RMS of u_k − u_{k−1} over a window.

        The increment u_k − u_{k−1} counts at the samples k ≥ 1 inside the window.

        Parameters
        ----------
        window : (t_start, t_end), s, optional
            Samples with t_start ≤ t_k ≤ t_end; default the whole run.

        Returns
        -------
        dict
            ``rms_error`` and ``max_error`` (rad); ``rms_du`` and ``rms_du_applied``
            (N·m), of the requested and of the applied (saturated, quantised) torque.
        """
        import numpy as np

        mask = window_mask(self.t[:-1], window, self.T)
        e = self.error[mask]

        def rms_increment(u):
            du = np.diff(u)[mask[1:]]
            return float(np.sqrt(np.mean(du * du))) if du.size else 0.0

        return {"rms_error": float(np.sqrt(np.mean(e * e))),
                "max_error": float(np.max(np.abs(e))),
                "rms_du": rms_increment(self.u),
                "rms_du_applied": rms_increment(self.u_applied)}

    # -- presentation -----------------------------------------------------------
    def plot(self, channels: tuple[str, ...] = (), ax=None):
        """Position tracking, error and control input (and chosen channels).

        Returns the matplotlib Figure.
        """
        from .plotting import plot_result

        return plot_result(self, channels=channels, axes=ax)

    def _columns(self, caller: str) -> dict:
        """The N-sample columns: the states at t_k (k < N), the samples, the error and the
        channels; ValueError when a channel has a field's name."""
        a = self._materialise()
        n = self.n_samples
        columns = {name: a[name][:n] for name in ("theta", "omega", "z")}
        columns.update({name: a[name] for name in _SAMPLE_FIELDS})
        columns["error"] = self.error
        for name, values in a["channels"].items():
            if name in columns:
                raise ValueError(f"{caller}: the channel {name!r} has the name of a field; "
                                 "read it as result[name] instead")
            columns[name] = values
        return columns

    def to_dataframe(self):
        """The N samples as a pandas DataFrame, indexed by the sample time t_k (s).

        Columns: ``theta``, ``omega``, ``z`` at t_k, the measured and reference values,
        ``u``, ``u_applied``, ``error`` and the controller's channels (units: the module
        docstring). The state after the last sample, at t_N, is not a sample: it is
        ``result.theta[-1]`` (and :meth:`to_xarray` keeps it).

        Raises
        ------
        ImportError
            pandas is not installed (``pip install 'frictionlab[tables]'``).
        ValueError
            A channel has the name of a field.
        """
        pd = _optional("pandas", "Result.to_dataframe")
        columns = self._columns("Result.to_dataframe")
        return pd.DataFrame(columns, index=pd.Index(self.t[:self.n_samples], name="t"))

    def to_xarray(self):
        """The run as an xarray Dataset with units.

        Two dimensions: ``t``, the N+1 instants t_0 … t_N of the states ``theta``,
        ``omega``, ``z``; and ``t_sample``, the N sample instants t_0 … t_{N−1} of the
        measured and reference values, ``u``, ``u_applied``, ``error`` and the channels.
        Each field carries ``units`` and ``long_name`` attributes; the Dataset carries
        ``T`` (s) and ``meta`` (the run's settings as JSON text).

        Raises
        ------
        ImportError
            xarray is not installed (``pip install 'frictionlab[tables]'``).
        ValueError
            A channel has the name of a field.
        """
        import json

        xr = _optional("xarray", "Result.to_xarray")
        a = self._materialise()
        n = self.n_samples
        columns = self._columns("Result.to_xarray")
        variables = {}
        for name, values in columns.items():
            unit, meaning = _FIELDS.get(name, ("", f"controller channel {name}"))
            if name in ("theta", "omega", "z"):
                variables[name] = ("t", a[name], {"units": unit, "long_name": meaning})
            else:
                attrs = {"units": unit, "long_name": meaning} if unit else {"long_name": meaning}
                variables[name] = ("t_sample", values, attrs)
        coords = {"t": ("t", a["t"], {"units": "s", "long_name": "state instants t_k"}),
                  "t_sample": ("t_sample", a["t"][:n],
                               {"units": "s", "long_name": "sample instants t_k"})}
        return xr.Dataset(variables, coords=coords,
                          attrs={"T": self.T, "meta": json.dumps(self.meta, default=str)})

    def to_timeresponse(self):
        """Convert to python-control's ``TimeResponseData`` (needs ``control``).

        Outputs are the true and the measured position, states (θ, ω, z), and the
        input is the applied torque ``u_applied`` at the samples (any load τ_d(t)
        or continuous drive is not included; see ``meta``).
        """
        import control
        import numpy as np

        a = self._materialise()
        n = self.n_samples
        return control.TimeResponseData(
            a["t"][:n], np.vstack([a["theta"][:n], a["theta_m"]]),
            np.vstack([a["theta"][:n], a["omega"][:n], a["z"][:n]]), a["u_applied"],
            output_labels=["theta", "theta_m"], state_labels=["theta", "omega", "z"],
            input_labels=["u_applied"], title="frictionlab simulation")

    def __repr__(self):
        names = ", ".join(self.channel_names) or "none"
        return (f"<Result {self.n_samples} samples at T = {self.T * 1e3:g} ms "
                f"({self.n_samples * self.T:g} s), channels: {names}>")

    # -- persistence ------------------------------------------------------------
    def save(self, path) -> None:
        """Write a ``.npz`` with the arrays and the parameters as JSON metadata.

        ``path`` is a file name (``.npz`` is appended when missing, as numpy does; the
        file is written beside and renamed into place, so it is whole or absent) or a
        binary file object.
        """
        import json
        import os

        import numpy as np

        states, samples = (np.frombuffer(b, dtype=float) for b in self._raw[:2])
        ch = self._materialise()["channels"]
        channels = (np.column_stack([ch[name] for name in self.channel_names]).ravel()
                    if self.channel_names else np.zeros(0))
        arrays = dict(states=states, samples=samples, channels=channels, T=self.T,
                      channel_names=np.array(self.channel_names, dtype=str),
                      meta=json.dumps(self.meta, default=str))
        if not isinstance(path, (str, os.PathLike)):
            np.savez_compressed(path, **arrays)
            return
        path = os.fspath(path)
        path = path if path.endswith(".npz") else path + ".npz"
        partial = f"{path}.partial"
        try:
            with open(partial, "wb") as f:
                np.savez_compressed(f, **arrays)
            os.replace(partial, path)
        finally:
            if os.path.exists(partial):
                os.unlink(partial)


def load(path) -> Result:
    """Read a Result written by :meth:`Result.save`.

    Raises
    ------
    OSError
        The file cannot be opened (missing, a directory, no permission).
    ValueError
        The file is not a whole frictionlab result (truncated, not an ``.npz``, a
        member missing or of the wrong type or shape, T not finite and > 0); the
        message names the file and the fault.
    """
    import json

    import numpy as np

    def fault(text):
        return ValueError(f"{path}: not a frictionlab result file: {text}")

    try:
        f = np.load(path, allow_pickle=False)
    except (FileNotFoundError, IsADirectoryError, PermissionError):
        raise
    except Exception as exc:  # noqa: BLE001 - any parse failure is a malformed file
        raise fault(f"{type(exc).__name__}: {exc}") from None
    if not isinstance(f, np.lib.npyio.NpzFile):
        raise fault("a single array, not an .npz archive")
    with f:
        names = ("states", "samples", "channels", "T", "channel_names", "meta")
        missing = [name for name in names if name not in f.files]
        if missing:
            raise fault(f"member {missing[0]!r} is missing")
        try:
            data = {name: f[name] for name in names}
        except Exception as exc:  # noqa: BLE001 - zlib.error, BadZipFile, EOFError, ...
            raise fault(f"a member is damaged ({type(exc).__name__}: {exc})") from None
    for name in ("states", "samples", "channels", "T"):
        a = data[name]
        if a.dtype != np.float64 or a.ndim != (0 if name == "T" else 1):
            raise fault(f"{name} must be a {'scalar' if name == 'T' else '1-D array'} of "
                        f"float64, not {a.ndim}-D {a.dtype}")
    T = float(data["T"])
    if not (math.isfinite(T) and T > 0):
        raise fault(f"T = {T!r} must be finite and > 0")
    names = data["channel_names"]
    if names.ndim != 1 or names.dtype.kind != "U":
        raise fault(f"channel_names must be a 1-D array of str, not {names.dtype}")
    names = [str(c) for c in names]
    if len(set(names)) != len(names):
        raise fault(f"channel_names {names} has duplicates")
    states, samples, channels = data["states"], data["samples"], data["channels"]
    n = states.size // 3 - 1
    if states.size % 3 or n < 0:
        raise fault(f"states has {states.size} values, not 3(N+1)")
    if samples.size != 6 * n or channels.size != len(names) * n:
        raise fault(f"{n} samples need {6 * n} sample values and {len(names) * n} channel "
                    f"values, not {samples.size} and {channels.size}")
    meta = data["meta"]
    try:
        meta = json.loads(str(meta)) if meta.ndim == 0 and meta.dtype.kind == "U" else None
    except json.JSONDecodeError:
        meta = None
    except RecursionError:          # nested deeper than the parser's stack: no result's meta
        raise fault("meta is nested too deeply to be read") from None
    if not isinstance(meta, dict):
        raise fault("meta must be a JSON object")
    return Result(T, states.copy(), samples.copy(), channels.copy(), names, meta)
