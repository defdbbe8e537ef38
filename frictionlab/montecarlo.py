"""Monte-Carlo studies and parameter sweeps on :func:`frictionlab.simulate_batch`.

Seeded factor distributions per plant parameter (:class:`Uniform`, :class:`Normal`) or
a grid over two parameters give the rows; the controllers keep their nominal models
(the robustness question of the paper: how much friction uncertainty each controller
tolerates). The result is one tidy table (a numpy structured array; ``to_dataframe``
when pandas is installed), with plots of the RMS-error distribution per controller and
a heat map over two parameters. ``frictionlab montecarlo --config FILE.toml --n N
--out DIR`` runs :func:`run_config`.

Examples
--------
>>> import frictionlab as fl
>>> from frictionlab import montecarlo as mc
>>> t = mc.monte_carlo(fl.TABLE1_CORRECTED, {"SMC": fl.SMC()}, {"J": mc.Uniform(0.8, 1.2)},
...                    n=4, duration=0.5)
>>> len(t), float(t["J"][0])          # row 0 is the nominal plant
(4, 1.0)
"""

from __future__ import annotations

import dataclasses
import json
import math

from . import _output
from .batch import simulate_batch
from .params import PlantParams
from ._validate import flag, integer, is_real, real, require, to_float

__all__ = ["Uniform", "Normal", "PlantSampler", "monte_carlo", "sweep", "summary",
           "to_dataframe", "as_dataframe", "to_csv", "plot_rms_distribution", "plot_heatmap",
           "run_config", "PARAMETERS"]

#: the plant parameters a study may vary: J on the plant, the rest on its friction
PARAMETERS = ("J", "sigma0", "sigma1", "sigma2", "Fc", "Fs", "vs")


@dataclasses.dataclass(frozen=True)
class Uniform:
    """A factor uniform in [lo, hi]."""

    lo: float
    hi: float

    def __post_init__(self):
        for name in ("lo", "hi"):
            object.__setattr__(self, name, real("Uniform", name, getattr(self, name)))
        if not 0 < self.lo <= self.hi:
            raise ValueError(f"Uniform({self.lo!r}, {self.hi!r}): need 0 < lo <= hi, finite")

    def draw(self, rng) -> float:
        return float(rng.uniform(self.lo, self.hi))


@dataclasses.dataclass(frozen=True)
class Normal:
    """A factor normal with mean ``mean`` and standard deviation ``std``."""

    mean: float = 1.0
    std: float = 0.1

    def __post_init__(self):
        for name in ("mean", "std"):
            object.__setattr__(self, name, real("Normal", name, getattr(self, name)))
        if not self.std >= 0:
            raise ValueError(f"Normal({self.mean!r}, {self.std!r}): need finite mean, std >= 0")

    def draw(self, rng) -> float:
        return float(rng.normal(self.mean, self.std))


def _apply(base: PlantParams, factors: dict) -> PlantParams:
    """``base`` with parameters multiplied by ``factors`` (ValueError if one is out of range)."""
    friction = {k: v for k, v in factors.items() if k != "J"}
    plant = base.scaled(J=factors["J"]) if "J" in factors else base
    return plant.replace(friction=plant.friction.scaled(**friction)) if friction else plant


@dataclasses.dataclass(frozen=True)
class PlantSampler:
    """Row i → the base plant with seeded random factors (row 0 nominal if asked).

    Each row draws from its own generator ``default_rng([seed, i])``, so a row is the
    same however the batch is split into chunks or machines. Picklable (Dask, processes).
    """

    base: PlantParams
    factors: dict
    seed: int = 0
    nominal_first: bool = True

    def __post_init__(self):
        # one 32-bit word: numpy's SeedSequence splits a larger one, and [2**32, 0] would be
        # the entropy of [0, 1] (row 0 of seed 2**32 = row 1 of seed 0)
        seed = integer("PlantSampler", "seed", self.seed)
        require(0 <= seed < 2**32, "PlantSampler", "seed", "must be an integer in 0 … 2**32 − 1",
                seed)
        for name, dist in self.factors.items():
            if name not in PARAMETERS:
                raise ValueError(f"factor {name!r}: choose from {', '.join(PARAMETERS)}")
            if not isinstance(dist, (Uniform, Normal)):
                raise ValueError(f"factor {name!r}: {dist!r} is not a Uniform or Normal")

    def factors_of(self, i: int) -> dict:
        import numpy as np

        if i == 0 and self.nominal_first:
            return {name: 1.0 for name in self.factors}
        rng = np.random.default_rng([self.seed, i])
        return {name: dist.draw(rng) for name, dist in self.factors.items()}

    def __call__(self, i: int) -> PlantParams:
        return _apply(self.base, self.factors_of(i))


@dataclasses.dataclass(frozen=True)
class _GridPlants:
    base: PlantParams
    points: tuple           # per row: ((name, factor), ...)

    def __call__(self, i: int) -> PlantParams:
        return _apply(self.base, dict(self.points[i]))


def _dtype(columns: list) -> list:
    """The tidy table's columns: the controller, the factors, the batch table's."""
    from .batch import TABLE_DTYPE

    return [("controller", "U32")] + [(c, "f8") for c in columns] + TABLE_DTYPE


def _check_size(caller: str, n: int, columns: list, controllers: dict, csv: bool = False):
    """Refuse, before any row runs, a study whose tables would not fit in half the memory.

    Held at the end: every controller's batch table (:func:`frictionlab.memory_estimate`),
    the factor columns, the tidy table twice (its parts and their concatenation) and, for
    ``run_config``, the CSV text and its bytes (at most the widest row a line).
    """
    import numpy as np

    from .batch import memory_estimate
    from .simulate import require_memory

    tidy = np.dtype(_dtype(columns))
    need = (len(controllers) * (memory_estimate(n) + 2 * n * tidy.itemsize)
            + 8 * n * len(columns))
    if csv:                 # U32 → 32 characters, a float's repr ≤ 24, an int's ≤ 20
        line = sum(32 if f == "controller" else 24 for f in tidy.names) + len(tidy.names)
        need += 2 * len(controllers) * n * line
    require_memory(caller, need, f"n = {n} rows for each of {len(controllers)} controller(s)",
                   "lower n")


def _table(columns: list, rows_by_controller: dict, factors):
    """Stack the batch tables of each controller with the factor columns (an (N, columns)
    array)."""
    import numpy as np

    from .batch import TABLE_DTYPE

    parts = []
    for name, table in rows_by_controller.items():
        t = np.zeros(len(table), dtype=_dtype(columns))
        t["controller"] = name
        for j, c in enumerate(columns):
            t[c] = factors[:, j]
        for field, _ in TABLE_DTYPE:
            t[field] = table[field]
        parts.append(t)
    return np.concatenate(parts)


def _check_controllers(controllers):
    if not isinstance(controllers, dict) or not controllers:
        raise ValueError("controllers must be a non-empty dict name -> controller")


def monte_carlo(base: PlantParams, controllers: dict, factors: dict, n: int, *, seed: int = 0,
                nominal_first: bool = True, **batch_kwargs):
    """Every controller on the same N sampled plants; returns the tidy table.

    Parameters
    ----------
    base : PlantParams
        The nominal plant; controllers keep nominal values from it (or their own).
    controllers : dict
        Name → controller (e.g. ``{"SMC": fl.SMC(), "SMC_OB": fl.SMC_OB()}``).
    factors : dict
        Parameter name (:data:`PARAMETERS`) → :class:`Uniform` or :class:`Normal` factor.
    n : int
        Rows per controller.
    seed : int
        The study's seed, 0 … 2**32 − 1 (row i uses ``default_rng([seed, i])``).
    nominal_first : bool
        Row 0 is the nominal plant.
    **batch_kwargs
        Passed to :func:`frictionlab.simulate_batch` (duration, threads, executor, …).

    Returns
    -------
    numpy structured array
        Columns ``controller``, one factor column per parameter, and the batch table's
        (``rms_error``, ``max_error``, ``theta_end``, ``status``, …).
    """
    import numpy as np

    _check_controllers(controllers)
    n = integer("monte_carlo", "n", n)
    require(n >= 1, "monte_carlo", "n", "must be an integer >= 1", n)
    seed = integer("monte_carlo", "seed", seed)
    require(0 <= seed < 2**32, "monte_carlo", "seed", "must be an integer in 0 … 2**32 − 1",
            seed)
    sampler = PlantSampler(base, dict(factors), seed, flag("monte_carlo", "nominal_first",
                                                           nominal_first))
    columns = list(factors)
    _check_size("monte_carlo", n, columns, controllers)
    values = np.empty((n, len(columns)))          # one row at a time, no per-row lists
    for i in range(n):
        row = sampler.factors_of(i)
        values[i] = [row[c] for c in columns]
    tables = {}
    for name, ctrl in controllers.items():
        ctrl = _keep_nominal(ctrl, base)
        tables[name] = simulate_batch(sampler, ctrl, n=n, **batch_kwargs).table
    return _table(columns, tables, values)


def _keep_nominal(ctrl, base: PlantParams):
    """The controller bound to the *nominal* plant, so sampled rows do not re-fill it."""
    from .signals import PAPER_REFERENCE

    if hasattr(ctrl, "bind"):
        return ctrl.bind(base, PAPER_REFERENCE)
    return ctrl


def sweep(base: PlantParams, controllers: dict, grid: dict, **batch_kwargs):
    """Every controller over the grid of factors (e.g. two parameters); the tidy table.

    ``grid``: parameter name → sequence of factors; all combinations are run.
    """
    import itertools

    import numpy as np

    _check_controllers(controllers)
    names = list(grid)
    axes = {}
    for name in names:
        if name not in PARAMETERS:
            raise ValueError(f"grid parameter {name!r}: choose from {', '.join(PARAMETERS)}")
        axes[name] = [to_float(f"sweep: grid[{name!r}][{j}]", f) if is_real(f) else f
                      for j, f in enumerate(grid[name])]
    _check_size("sweep", math.prod(map(len, axes.values())), names, controllers)
    points = [tuple(zip(names, map(float, combo)))
              for combo in itertools.product(*axes.values())]
    plants = _GridPlants(base, tuple(points))
    tables = {name: simulate_batch(plants, _keep_nominal(c, base), n=len(points),
                                   **batch_kwargs).table for name, c in controllers.items()}
    return _table(names, tables, np.array([[f for _, f in p] for p in points]).reshape(
        len(points), len(names)))


def summary(table) -> dict:
    """Per controller: rows, ok / invalid / diverged / failed counts and RMS-error statistics
    (rad) of the ok rows: median, 95th percentile (linear between order statistics) and
    maximum, None without ok rows."""
    import numpy as np

    out = {}
    for name in dict.fromkeys(table["controller"].tolist()):
        t = table[table["controller"] == name]
        ok = t["rms_error"][t["status"] == "ok"]
        out[name] = {
            "rows": int(len(t)),
            "ok": int((t["status"] == "ok").sum()),
            "invalid": int((t["status"] == "invalid").sum()),
            "diverged": int((t["status"] == "diverged").sum()),
            "failed": int((t["status"] == "failed").sum()),
            "rms_error_median": float(np.median(ok)) if ok.size else None,
            "rms_error_p95": float(np.percentile(ok, 95)) if ok.size else None,
            "rms_error_max": float(ok.max()) if ok.size else None,
        }
    return out


def to_dataframe(table):
    """The table as a pandas DataFrame, one row per table row.

    Raises ImportError naming the extra (``pip install 'frictionlab[tables]'``) when
    pandas is not installed.
    """
    from .results import table_to_dataframe

    return table_to_dataframe(table, "montecarlo.to_dataframe")


def as_dataframe(table):
    """Deprecated alias of :func:`to_dataframe` (DeprecationWarning)."""
    import warnings

    warnings.warn("montecarlo.as_dataframe() is deprecated: use montecarlo.to_dataframe()",
                  DeprecationWarning, stacklevel=2)
    return to_dataframe(table)


def to_csv(table, path) -> None:
    """Write the table as CSV with a header row."""
    with open(path, "w", newline="") as f:
        f.write(_csv_text(table))


def _csv_text(table) -> str:
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(table.dtype.names)
    for row in table.tolist():
        w.writerow(row)
    return buf.getvalue()


def plot_rms_distribution(table, ax=None):
    """Box plot of the RMS tracking error per controller (ok rows), log scale."""
    from .plotting import new_figure

    if ax is None:
        fig, axes = new_figure(1, 1, figsize=(6, 3.2))
        ax = axes[0, 0]
    names = list(dict.fromkeys(table["controller"].tolist()))
    data = [table["rms_error"][(table["controller"] == n) & (table["status"] == "ok")]
            for n in names]
    ax.boxplot(data)
    ax.set_xticks(range(1, len(names) + 1), names)
    ax.set_yscale("log")
    ax.set_ylabel("RMS error θ_d − θ [rad]")
    ax.set_title(f"RMS error over {len(table) // max(len(names), 1)} sampled plants",
                 fontsize=9)
    return ax.figure


def plot_heatmap(table, x: str, y: str, controller: str | None = None, value="rms_error",
                 bins: int | None = None, ax=None):
    """Heat map of ``value`` over two factor columns (one controller).

    Parameters
    ----------
    table : numpy structured array
        A :func:`sweep` or :func:`monte_carlo` table.
    x, y : str
        The two factor columns.
    controller : str or None
        The controller's rows (None: the table holds one controller).
    value : str
        The column shown (default the RMS tracking error).
    bins : int or None
        None: the table is a grid (a :func:`sweep`), one cell per grid point. An integer:
        sampled factors (a :func:`monte_carlo` study); the range of each factor is cut into
        ``bins`` equal intervals and a cell shows the median of its rows' values (rows not
        ``ok`` left out; empty cells blank).
    ax : matplotlib Axes or None
        Where to draw (None: a new figure).

    Returns
    -------
    matplotlib Figure
    """
    import numpy as np

    from .plotting import new_figure

    if controller is not None:
        table = table[table["controller"] == controller]
    if bins is None:
        xs, ys = np.unique(table[x]), np.unique(table[y])
        grid = np.full((len(ys), len(xs)), np.nan)
        for row in table:
            grid[np.searchsorted(ys, row[y]), np.searchsorted(xs, row[x])] = row[value]
        title = controller or ""
    else:
        if not (isinstance(bins, int) and bins >= 1):
            raise ValueError(f"plot_heatmap: bins = {bins!r}: must be an integer >= 1")
        ok = table[table["status"] == "ok"]
        if len(ok) == 0:
            raise ValueError("plot_heatmap: no ok rows to bin")
        grid, x_edges, y_edges = _binned_medians(ok[x], ok[y], ok[value], bins)
        xs, ys = x_edges, y_edges
        title = f"{controller or ''} (cell medians of {len(ok)} ok rows)".strip()
    if ax is None:
        fig, axes = new_figure(1, 1, figsize=(5, 4))
        ax = axes[0, 0]
    mesh = ax.pcolormesh(xs, ys, grid, shading="nearest" if bins is None else "flat",
                         cmap="viridis")
    ax.figure.colorbar(mesh, ax=ax, label=f"{value} [rad]")
    ax.set_xlabel(f"{x} factor")
    ax.set_ylabel(f"{y} factor")
    ax.set_title(title, fontsize=9)
    return ax.figure


def _binned_medians(xv, yv, values, bins: int):
    """(bins × bins medians, x edges, y edges) over the range of the samples.

    Each range is cut into ``bins`` equal intervals, closed on the left (the last on both
    sides); a cell is the median of the values in it, NaN when it holds none.
    """
    import numpy as np
    from scipy.stats import binned_statistic_2d

    def edges(v):
        lo, hi = float(np.min(v)), float(np.max(v))
        return np.linspace(lo, hi if hi > lo else lo + 1e-9, bins + 1)

    x_edges, y_edges = edges(xv), edges(yv)
    medians = binned_statistic_2d(xv, yv, values, statistic="median",
                                  bins=[x_edges, y_edges]).statistic
    return medians.T, x_edges, y_edges              # rows y, columns x, as pcolormesh draws


def _config_controllers(cfg: dict) -> dict:
    from .controllers import variant

    names = cfg.get("controllers", ["SMC", "SMC_OB_paper", "SMC_RFNS_paper"])
    if not isinstance(names, list) or not names:
        raise ValueError("controllers: give a list of variant names, e.g. [\"SMC\"]")
    return {name: variant(name) for name in names}


def _config_factors(cfg: dict) -> dict:
    out = {}
    factors = cfg.get("factors")
    if not isinstance(factors, dict) or not factors:
        raise ValueError("[factors]: give at least one, e.g. J = {uniform = [0.8, 1.2]}")
    for name, spec in factors.items():
        if not isinstance(spec, dict) or len(spec) != 1:
            raise ValueError(f"factors.{name}: give one of uniform = [lo, hi] or "
                             "normal = [mean, std]")
        (kind, args), = spec.items()
        if kind not in ("uniform", "normal") or not (
                isinstance(args, list) and len(args) == 2 and all(map(is_real, args))):
            raise ValueError(f"factors.{name}: give uniform = [lo, hi] or normal = [mean, std] "
                             f"(two numbers; not {kind} = {args!r})")
        try:
            out[name] = (Uniform if kind == "uniform" else Normal)(*args)
        except ValueError as exc:
            raise ValueError(f"factors.{name}: {exc}") from None
    return out


def run_config(path, n: int, out_dir, progress: bool = True) -> dict:
    """The ``frictionlab montecarlo`` command: read the TOML study, run it, write
    ``table.csv``, ``summary.json`` and ``rms_distribution.png`` into ``out_dir``, and
    with two or more factors ``heatmap.png`` (:func:`plot_heatmap` over the first two,
    binned, one panel per controller).

    Config keys: ``plant`` (a preset name), ``seed``, ``duration``, ``threads``,
    ``controllers`` (variant names, :func:`frictionlab.variant`) and a ``[factors]``
    table, e.g. ``J = {uniform = [0.8, 1.2]}``, ``Fc = {normal = [1.0, 0.1]}``.
    """
    import pathlib

    from .config import _toml
    from .params import preset

    path, out_dir = pathlib.Path(path), pathlib.Path(out_dir)
    with open(path, "rb") as f:
        try:
            cfg = _toml().load(f)
        except Exception as exc:
            raise ValueError(f"{path}: not valid TOML: {exc}") from None
    known = {"plant", "seed", "duration", "threads", "controllers", "factors", "title"}
    unknown = set(cfg) - known
    if unknown:
        raise ValueError(f"{path}: unknown key(s) {sorted(unknown)}; known: {sorted(known)}")
    base = preset(cfg.get("plant", "table1_corrected"))
    seed, duration, threads = cfg.get("seed", 0), cfg.get("duration", 20.0), cfg.get("threads", 1)
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed < 2**32:
        raise ValueError(f"seed = {seed!r}: must be an integer in 0 … 2**32 − 1")
    if not (isinstance(threads, int) and not isinstance(threads, bool) and threads >= 1):
        raise ValueError(f"threads = {threads!r}: must be an integer >= 1")
    controllers, factors = _config_controllers(cfg), _config_factors(cfg)
    _check_size("montecarlo", n, list(factors), controllers, csv=True)    # before any row
    table = monte_carlo(base, controllers, factors, n, seed=seed, duration=duration,
                        threads=threads, progress=progress)
    report = {"config_file": str(path), "n": n, "seed": seed, "summary": summary(table),
              "config": cfg}
    report["manifest"] = _output.manifest("frictionlab.montecarlo.run_config",
                                          {"config_file": str(path), "n": n}, {"seed": seed})
    factors = list(cfg["factors"])
    pngs = {"rms_distribution.png": _output.png_bytes(plot_rms_distribution(table), dpi=100)}
    if len(factors) >= 2:
        pngs["heatmap.png"] = _output.png_bytes(_heatmaps(table, *factors[:2], n), dpi=100)
    report["files"] = ["table.csv", "summary.json", *pngs]
    summary_json = json.dumps(_output.jsonable(report), indent=2, allow_nan=False) + "\n"
    _output.publish(out_dir, {"table.csv": _csv_text(table).encode(),      # all or none
                              "summary.json": summary_json.encode(), **pngs})
    return report


def _heatmaps(table, x: str, y: str, n: int):
    """One binned :func:`plot_heatmap` panel per controller (about 5 rows per cell)."""
    from .plotting import new_figure

    names = list(dict.fromkeys(table["controller"].tolist()))
    fig, axes = new_figure(1, len(names), figsize=(4.2 * len(names), 3.6))
    bins = max(1, min(10, math.isqrt(max(n // 5, 1))))
    for ax, name in zip(axes[0], names):
        if (table[table["controller"] == name]["status"] == "ok").any():
            plot_heatmap(table, x, y, controller=name, bins=bins, ax=ax)
        else:
            ax.set_title(f"{name}: no ok rows", fontsize=9)
    return fig
