"""Standard figures (matplotlib, imported only when a figure is made)."""

from __future__ import annotations

import functools
import re

__all__ = ["plot_result", "new_figure", "report_figure", "envelope", "unicode_log_labels",
           "unicode_tick_label", "CHANNEL_UNITS", "channel_unit"]

#: Units of the channels the built-in controllers record (``frictionlab.controllers``), for a
#: rotary plant; on a translational one, N·m reads N and rad reads m (``docs/models.md``).
CHANNEL_UNITS = {
    "e": "rad", "s": "rad/s", "integral": "rad·s",                   # tracking, sliding, PID
    "zhat": "rad", "zhat_dot": "rad/s", "tau_f_hat": "N·m",          # the LuGre observer
    "mu0_hat": "N·m/rad", "mu1_hat": "N·m·s/rad", "mu2_hat": "N·m·s/rad",
    "tau_d_hat": "N·m", "W_norm": "N·m",                             # the RFNN
    "tau_us_hat": "N·m", "E_hat": "N·m",                             # the adaptive bound
    "V": "J",                                                        # the PSV's Lyapunov function
}


def new_figure(nrows: int = 1, ncols: int = 1, **kwargs):
    """A figure and axes with the package's style (works headless)."""
    import matplotlib

    if matplotlib.get_backend().lower() in ("", "agg") or not _has_display():
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    kwargs.setdefault("figsize", (7.5, 2.4 * nrows + 0.6))
    kwargs.setdefault("constrained_layout", True)
    return plt.subplots(nrows, ncols, squeeze=False, **kwargs)


#: Fixed margins of :func:`report_figure`, inches: room for tick labels and axis labels.
_LEFT, _RIGHT, _BOTTOM, _TOP = 1.0, 0.2, 0.55, 0.15
#: One line of a (sup)title or a one-row legend above the axes, inches.
_LINE = 0.25


def report_figure(nrows: int = 1, ncols: int = 1, *, figsize=None, sharex: bool = False,
                  title_lines: int = 0, above: int = 0, right: float = _RIGHT,
                  bottom: float = _BOTTOM, col_gap: float = 0.9):
    """A figure for the reproductions' files: a fixed layout and no pyplot state.

    A ``matplotlib.figure.Figure`` with its own Agg canvas (never registered with pyplot,
    so it can be drawn in a worker thread or process) and the axes placed once, by fixed
    margins in inches: no layout engine is solved when it is drawn. Axes titles sit at a
    fixed place, just above the axes (matplotlib otherwise measures every title's axes
    again at each draw, to lift it over tick labels on top, which these axes do not have).

    Parameters
    ----------
    nrows, ncols : int
    figsize : (float, float), optional
        Inches; default 7.5 wide, 2.4 per row + 0.6.
    sharex : bool
        Share x between rows; only the bottom row shows its tick labels.
    title_lines : int
        Lines of text above the top row: the suptitle's, and a title or a legend placed
        just above the top row's axes.
    above : int
        Lines above the axes of each further row (their titles or legends above them).
    right, bottom : float
        Right margin (wider for a twin y axis) and bottom margin (wider for a legend below
        the axes), inches.
    col_gap : float
        Space between columns, inches (room for the right column's y labels).

    Returns
    -------
    (Figure, ndarray of Axes) with shape (nrows, ncols).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figsize = figsize or (7.5, 2.4 * nrows + 0.6)
    fig = Figure(figsize=figsize, layout="none")
    FigureCanvasAgg(fig)
    width, height = figsize
    top = _TOP + _LINE * title_lines
    row_gap = _LINE * above + (0.2 if sharex else 0.6)
    axes_h = (height - top - bottom - (nrows - 1) * row_gap) / nrows
    axes_w = (width - _LEFT - right - (ncols - 1) * col_gap) / ncols
    ax = fig.subplots(nrows, ncols, squeeze=False, sharex=sharex, gridspec_kw=dict(
        left=_LEFT / width, right=1.0 - right / width, bottom=bottom / height,
        top=1.0 - top / height, hspace=row_gap / axes_h, wspace=col_gap / axes_w))
    for a in ax.ravel():
        a.set_title("", y=1.0)            # an explicit y: the place is not searched for
    if sharex:
        for a in ax[:-1].ravel():
            a.tick_params(labelbottom=False)
    return fig, ax


#: A log axis's tick label as matplotlib's ``LogFormatterSciNotation`` writes it in mathtext:
#: ``$\mathdefault{<sign><coefficient>\times<base>^{<exponent>}}$``, coefficient and power
#: each optional.
_MATHTEXT_POWER = re.compile(r"\$\\mathdefault\{(-?)(?:([0-9.]+)\\times)?([0-9.]+)"
                             r"(?:\^\{(-?[0-9]+)\})?\}\$")
_SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")


def unicode_tick_label(label: str) -> str:
    """A log axis's mathtext tick label as plain Unicode text; any other label unchanged.

    ``$\\mathdefault{10^{-3}}$`` reads "10⁻³", ``$\\mathdefault{2\\times10^{1}}$`` "2×10¹",
    ``$\\mathdefault{-10^{2}}$`` "−10²" (superscript digits, U+207B and U+2212 minus signs,
    all in DejaVu Sans). The text then takes the plain-text route of the renderer, not the
    mathtext parser (docs/benchmarks.md, section ``reproductions``).

    Parameters
    ----------
    label : str
        A tick label as matplotlib's ``LogFormatterSciNotation`` gives it.

    Returns
    -------
    str
        The same number in plain text; ``label`` itself when it is not a (signed) power of
        the base with an optional coefficient.
    """
    match = _MATHTEXT_POWER.fullmatch(label)
    if match is None:
        return label
    sign, coefficient, base, exponent = match.groups()
    return ("−" if sign else "") + (f"{coefficient}×" if coefficient else "") + base + (
        exponent.translate(_SUPERSCRIPT) if exponent else "")


@functools.cache
def _unicode_log_formatter():
    from matplotlib.ticker import LogFormatterSciNotation

    class UnicodeLogFormatter(LogFormatterSciNotation):
        """matplotlib's log-axis labels (same ticks labelled), as plain Unicode text."""

        def __call__(self, x, pos=None):
            return unicode_tick_label(super().__call__(x, pos))

    UnicodeLogFormatter.__qualname__ = "UnicodeLogFormatter"   # pickled by this name
    return UnicodeLogFormatter


def __getattr__(name):
    # UnicodeLogFormatter subclasses a matplotlib class, so it is made on first use
    # (importing this module does not import matplotlib); found here by name, a figure that
    # uses it pickles
    if name == "UnicodeLogFormatter":
        return _unicode_log_formatter()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def unicode_log_labels(*axes) -> None:
    """Label the log and symlog axes of ``axes`` (Axes) in plain Unicode: "10⁻³", not mathtext.

    Call it after the scale is set (setting a scale restores matplotlib's formatters). The
    ticks and which of them are labelled stay matplotlib's; only the text's route changes
    (:func:`unicode_tick_label`), which spares a figure the mathtext parser.
    :func:`frictionlab.experiments.figures.save_figure` applies it to every figure it saves.

    Parameters
    ----------
    *axes : matplotlib.axes.Axes
        Their x and y axes on a log or symlog scale with matplotlib's own formatters get a
        ``UnicodeLogFormatter`` (same base, same labelled ticks); other axes and formatters
        set by hand are left alone.
    """
    from matplotlib.ticker import LogFormatterSciNotation

    formatter = _unicode_log_formatter()
    for a in axes:
        for axis in (a.xaxis, a.yaxis):
            if axis.get_scale() not in ("log", "symlog"):
                continue
            base = axis.get_transform().base
            for old, install in ((axis.get_major_formatter(), axis.set_major_formatter),
                                 (axis.get_minor_formatter(), axis.set_minor_formatter)):
                if type(old) is LogFormatterSciNotation:      # the scale's own
                    install(formatter(base, labelOnlyBase=old.labelOnlyBase,
                                      minor_thresholds=old.minor_thresholds))


def envelope(x, y, bins: int = 2000):
    """``(x, y)`` reduced, for drawing, to the first, lowest, highest and last sample of
    each of ``bins`` runs of consecutive samples, in their order.

    For a line over a monotonic x drawn ``bins`` or fewer pixels wide this covers the
    same pixels as the whole line: every peak and trough stays. A series of at most
    ``4 bins`` samples is returned as it is.
    """
    import numpy as np

    x, y = np.asarray(x), np.asarray(y)
    n = len(y)
    if n <= 4 * bins:
        return x, y
    k = -(-n // bins)                       # samples per run
    m = n // k
    runs = y[:m * k].reshape(m, k)
    start = k * np.arange(m)
    keep = np.concatenate([start, start + k - 1, start + np.argmin(runs, axis=1),
                           start + np.argmax(runs, axis=1), np.arange(m * k, n)])
    keep = np.unique(keep)
    return x[keep], y[keep]


def _has_display() -> bool:
    import os
    import sys

    return bool(os.environ.get("DISPLAY")) or sys.platform in ("darwin", "win32") or (
        "ipykernel" in sys.modules)


def channel_unit(name: str, kind: str = "rotary", law: str = "psv") -> str | None:
    """The unit of a recorded channel, or None for a channel the package does not know.

    ``V`` with ``law="paper"`` is the paper's V1, which adds terms of different units
    (``docs/errata.md``, erratum 8): its unit reads "mixed units".
    """
    if name == "V" and law == "paper":
        return "mixed units"
    unit = CHANNEL_UNITS.get(name)
    if unit is not None and kind == "translational":
        unit = unit.replace("N·m", "N").replace("rad", "m")
    return unit


def plot_result(result, channels=(), axes=None):
    """Tracking (θ_d and θ), error θ_d − θ and torque u; one more axis per channel.

    Each channel's axis is labelled with its unit (:func:`channel_unit`).
    Returns the Figure.
    """
    n = result.n_samples
    t = result.t[:n]
    rows = 3 + len(channels)
    if axes is None:
        fig, ax = new_figure(rows, 1, sharex=True)
        ax = ax[:, 0]
    else:
        ax = list(axes)
        fig = ax[0].figure
    kind = result.meta.get("plant", {}).get("kind", "rotary")
    unit = "m" if kind == "translational" else "rad"
    law = "paper" if "law='paper'" in str(result.meta.get("controller", "")) else "psv"
    ax[0].plot(t, result.theta_d, "k--", lw=1, label="reference")
    ax[0].plot(t, result.theta[:n], lw=1.2, label="position")
    ax[0].set_ylabel(f"position [{unit}]")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[1].plot(t, result.error, lw=1)
    ax[1].set_ylabel(f"error [{unit}]")
    ax[2].plot(t, result.u, lw=0.8, label="requested")
    ax[2].plot(t, result.u_applied, lw=0.8, alpha=0.7, label="applied")
    ax[2].set_ylabel("torque [N·m]" if unit == "rad" else "force [N]")
    ax[2].legend(loc="upper right", fontsize=8)
    for a, name in zip(ax[3:], channels):
        a.plot(t, result[name], lw=1)
        channel = channel_unit(name, kind, law)
        a.set_ylabel(name if channel is None else f"{name} [{channel}]")
    ax[-1].set_xlabel("time [s]")
    return fig
