"""Standard figures (matplotlib, imported only when a figure is made)."""

from __future__ import annotations

__all__ = ["plot_result", "new_figure", "CHANNEL_UNITS", "channel_unit"]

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
