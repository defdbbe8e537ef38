"""Interactive explorers for the course notebooks — the only place ipywidgets are built.

``ipywidgets`` is imported inside the ``explore_*`` functions only, so
``import frictionlab`` (and this module) never needs it. Each explorer is a thin
shell around a plain plotting function that works anywhere, headless included:

================================  ===============================================
explorer (sliders)                plain function it drives
================================  ===============================================
:func:`explore_lugre`             :func:`plot_lugre`: Stribeck curve and
                                  frictional-lag (hysteresis) loop
:func:`explore_smc`               :func:`plot_smc`: tracking error of SMC /
                                  SMC_OB / SMC_RFNS on a paper scenario
================================  ===============================================

Under ``nbmake`` (or any kernel without a front end) the widgets are built and
the plot function runs once, so the cell is tested; the sliders just render
nothing. Without ipywidgets the explorers draw the static figure and say why.
"""

from __future__ import annotations

import math

__all__ = ["plot_lugre", "lugre_loop", "plot_smc", "smc_run", "explore_lugre", "explore_smc",
           "LuGreView", "SMCView", "loop_warning", "log_grid", "linear_grid"]


# -- LuGre --------------------------------------------------------------------------------

def _lugre(sigma0, sigma1, sigma2, Fc, Fs, vs):
    from .params import LuGreParams

    return LuGreParams(sigma0=sigma0, sigma1=sigma1, sigma2=sigma2, Fc=Fc, Fs=Fs, vs=vs,
                       allow_inverse_stribeck=True)


def lugre_loop(p, omega: float, v_mean: float | None = None, v_amp: float | None = None,
               periods: int = 3, steps_per_period: int = 2000):
    """Friction along a velocity input ``v(t) = v_mean + v_amp cos(ω t)`` (experiment E3).

    The bristle state is advanced with the exact exponential step
    (:func:`frictionlab.friction.z_exact_step`), v held per step, in the compiled engine
    (:func:`frictionlab.experiments.velocity_path.velocity_path`); the first
    ``periods − 1`` periods are discarded so the loop has settled.

    Parameters
    ----------
    p : LuGreParams
    omega : float
        Input frequency, rad/s.
    v_mean, v_amp : float, optional
        Default 1.5 vs and vs (the classic 1e-3 (cos ωt + 1.5) for vs = 1e-3).

    Returns
    -------
    (v, F) : numpy arrays over the last period (velocity, friction force).
    """
    import numpy as np

    from .experiments.velocity_path import velocity_path

    v_mean = 1.5 * p.vs if v_mean is None else v_mean
    v_amp = p.vs if v_amp is None else v_amp
    n = periods * steps_per_period
    h = 2.0 * math.pi / omega / steps_per_period
    v = v_mean + v_amp * np.cos(omega * np.arange(n + 1) * h)    # at the grid points t_i
    _, F = velocity_path(p, v[:-1], h, 0.0, v)
    last = slice(n - steps_per_period, n)
    return v[last], F[last]


#: σ1 = √σ0 of the CANUDAS1995 set, N·s/m (the default of :func:`plot_lugre`).
_CANUDAS1995_SIGMA1 = math.sqrt(1e5)


def plot_lugre(sigma0=1e5, sigma1=_CANUDAS1995_SIGMA1, sigma2=0.4, Fc=1.0, Fs=1.5, vs=1e-3,
               omegas=(1.0, 10.0, 25.0), kind="translational", axes=None):
    """Steady-state Stribeck curve and frictional-lag loops for one LuGre parameter set.

    Defaults: the CANUDAS1995 set (N, m, s). ``kind="rotary"`` labels the axes in
    N·m and rad/s (e.g. for Table 1). Returns the matplotlib Figure.
    """
    import numpy as np

    from .friction import passivity_index, steady_state_force
    from .plotting import new_figure

    p = _lugre(sigma0, sigma1, sigma2, Fc, Fs, vs)
    force, vel, scale = ("N·m", "rad/s", 1.0) if kind == "rotary" else ("N", "mm/s", 1e3)
    if axes is None:
        fig, ax = new_figure(1, 2, figsize=(9, 3.2))
        ax = ax[0]
    else:
        ax = list(axes)
        fig = ax[0].figure
    # float(): the scalar reference functions take Python floats
    v = np.linspace(-6 * vs, 6 * vs, 801)
    ax[0].plot(v * scale, [steady_state_force(float(x), p) for x in v], lw=1.5)
    ax[0].axhline(Fc, color="k", lw=0.5, ls=":")
    ax[0].axhline(-Fc, color="k", lw=0.5, ls=":")
    ax[0].set_xlabel(f"velocity v [{vel}]")
    ax[0].set_ylabel(f"steady-state friction F_ss [{force}]")
    ax[0].set_title("Stribeck curve" + (" (inverse: Fs < Fc)" if Fs < Fc else ""), fontsize=9)
    vss = np.linspace(0.4 * vs, 2.6 * vs, 200)
    ax[1].plot(vss * scale, [steady_state_force(float(x), p) for x in vss], "k--", lw=1,
               label="steady state")
    for w in omegas:
        vl, Fl = lugre_loop(p, w)
        ax[1].plot(vl * scale, Fl, lw=1.2, label=f"ω = {w:g} rad/s")
    ax[1].set_xlabel(f"velocity v [{vel}]")
    ax[1].set_ylabel(f"friction F [{force}]")
    ax[1].legend(loc="best")
    rho = passivity_index(p)
    ax[1].set_title(f"frictional lag, v = vs(1.5 + cos ωt); ρ = {rho:.3g} "
                    f"{force}·s/{'rad' if kind == 'rotary' else 'm'}", fontsize=9)
    return fig


# -- SMC ------------------------------------------------------------------------------------

def smc_run(k1=40.0, alpha=0.02, observer=True, law="paper", rfnn=False, scenario="A",
            duration=20.0):
    """One closed-loop run on a paper scenario (encoder phase offset 0); a Result.

    ``observer`` adds the adaptive LuGre observer (SMC_OB), ``rfnn`` the RFNN and the
    adaptive bound as well (SMC_RFNS); ``law`` picks the law set ("paper" or "psv").
    """
    import dataclasses

    from .controllers import SMC, SMC_OB, SMC_RFNS
    from .experiments import scenarios

    sc = scenarios.scenario(scenario)
    nominal = sc.nominal.friction
    if rfnn:
        ctrl = SMC_RFNS(law, nominal=nominal, k1=k1, alpha=alpha)
    elif observer:
        ctrl = SMC_OB(law, nominal=nominal, k1=k1, alpha=alpha)
    else:
        ctrl = SMC(k1=k1, alpha=alpha)
    ctrl = dataclasses.replace(ctrl, J=sc.nominal.J)
    return scenarios.run_case(sc, duration=duration, ctrl=ctrl)


def plot_smc(k1=40.0, alpha=0.02, observer=True, law="paper", rfnn=False, scenario="A",
             duration=20.0, axes=None):
    """Tracking error and control increments of :func:`smc_run`, with the metrics in the title."""
    from .plotting import new_figure

    r = smc_run(k1, alpha, observer, law, rfnn, scenario, duration)
    m = r.metrics((duration / 2, duration))
    if axes is None:
        fig, ax = new_figure(2, 1, sharex=True, figsize=(8, 4))
        ax = ax[:, 0]
    else:
        ax = list(axes)
        fig = ax[0].figure
    t = r.t[:-1]
    name = "SMC_RFNS" if rfnn else ("SMC_OB" if observer else "SMC")
    ax[0].plot(t, r.error * 1e3, lw=0.8)
    ax[0].set_ylabel("error θ_d − θ [mrad]")
    ax[0].set_title(f"{name} ({law if observer or rfnn else 'no observer'}), scenario "
                    f"{scenario}: RMS error {m['rms_error']:.2e} rad, rms du "
                    f"{m['rms_du']:.2e} N·m over the last half", fontsize=9)
    ax[1].plot(t[1:], (r.u[1:] - r.u[:-1]) * 1e3, lw=0.5)
    ax[1].set_ylabel("u_k − u_k−1 [mN·m]")
    ax[1].set_xlabel("time [s]")
    return fig


# -- live views: one figure, artists updated in place ------------------------------------

class _LiveFigure:
    """A figure built once (no pyplot, fixed layout); ``png()`` renders it after an update.

    A slider move costs the computation, ``set_data`` on the existing artists and, while
    the axes limits stay, a blit: the static background (axes, ticks, labels, legend)
    drawn once is restored and only the changed artists are drawn before the PNG encode.
    ``frictionlab bench`` (section ``widgets``) times it. ``caption`` is a line of text
    shown above the image by the explorer (text the browser sets costs the kernel nothing).
    """

    caption = ""

    def _figure(self, nrows, figsize, **adjust):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.fig = Figure(figsize=figsize, dpi=72, layout="none")   # the layout is fixed below
        FigureCanvasAgg(self.fig)
        self.axes = self.fig.subplots(nrows[0], nrows[1], squeeze=False).ravel()
        self.fig.subplots_adjust(**adjust)
        self._background = None
        self._moving = []           # the artists an update changes

    def _rescale(self):
        # new limits (and so a full redraw) only when the data leave the view or fill
        # less than a quarter of it
        for ax in self.axes:
            before = (ax.get_xlim(), ax.get_ylim())
            lo, hi = ax.get_ylim()
            ax.relim()
            d0, d1 = ax.dataLim.intervaly
            keep_y = lo <= d0 and d1 <= hi and (d1 - d0) >= 0.25 * (hi - lo)
            ax.autoscale_view(scaley=not keep_y)
            if (ax.get_xlim(), ax.get_ylim()) != before:
                self._background = None

    def png(self) -> bytes:
        import numpy as np

        from . import _png

        canvas = self.fig.canvas
        if self._background is None:
            for a in self._moving:
                a.set_visible(False)
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.fig.bbox)
            for a in self._moving:
                a.set_visible(True)
        else:
            canvas.restore_region(self._background)
        for a in self._moving:
            self.fig.draw_artist(a)
        return _png.encode(np.asarray(canvas.buffer_rgba()), caller=f"{type(self).__name__}.png")


class LuGreView(_LiveFigure):
    """The figure of :func:`plot_lugre`, updated in place by :meth:`update`."""

    def __init__(self, omegas=(1.0, 10.0, 25.0), kind="translational",
                 steps_per_period: int = 600):
        # 600 exact-z steps per period (plot_lugre: 2000) draw the same loop to the eye
        self.omegas, self.kind, self.steps_per_period = omegas, kind, steps_per_period
        self.force, vel, self.scale = (("N·m", "rad/s", 1.0) if kind == "rotary"
                                       else ("N", "mm/s", 1e3))
        self._figure((1, 2), (9, 3.2), left=0.08, right=0.98, bottom=0.16, top=0.88,
                     wspace=0.28)
        a0, a1 = self.axes
        self.curve, = a0.plot([], [], lw=1.5)
        self.fc_lines = (a0.axhline(0, color="k", lw=0.5, ls=":"),
                         a0.axhline(0, color="k", lw=0.5, ls=":"))
        a0.set_xlabel(f"velocity v [{vel}]")
        a0.set_ylabel(f"steady-state friction F_ss [{self.force}]")
        self.steady, = a1.plot([], [], "k--", lw=1, label="steady state")
        self.loops = [a1.plot([], [], lw=1.2, label=f"ω = {w:g} rad/s")[0] for w in omegas]
        a1.set_xlabel(f"velocity v [{vel}]")
        a1.set_ylabel(f"friction F [{self.force}]")
        a1.legend(loc="upper right", fontsize=8)           # fixed place: no "best" search
        self.titles = (a0.set_title(" ", fontsize=9, y=1.0),
                       a1.set_title(" ", fontsize=9, y=1.0))
        self._moving = [self.curve, *self.fc_lines, self.steady, *self.loops, *self.titles]

    def update(self, sigma0, sigma1, sigma2, Fc, Fs, vs):
        """New parameters: recompute the curves, set them on the artists."""
        import numpy as np

        from .friction import passivity_index, steady_state_force

        p = _lugre(sigma0, sigma1, sigma2, Fc, Fs, vs)
        a0, a1 = self.axes
        v = np.linspace(-6 * vs, 6 * vs, 401)
        self.curve.set_data(v * self.scale, [steady_state_force(float(x), p) for x in v])
        self.fc_lines[0].set_ydata([Fc, Fc])
        self.fc_lines[1].set_ydata([-Fc, -Fc])
        self.titles[0].set_text("Stribeck curve" + (" (inverse: Fs < Fc)" if Fs < Fc else ""))
        vss = np.linspace(0.4 * vs, 2.6 * vs, 100)
        self.steady.set_data(vss * self.scale, [steady_state_force(float(x), p) for x in vss])
        for line, w in zip(self.loops, self.omegas):
            vl, Fl = lugre_loop(p, w, steps_per_period=self.steps_per_period)
            line.set_data(vl * self.scale, Fl)
        self.titles[1].set_text(f"frictional lag, v = vs(1.5 + cos ωt); ρ = "
                                f"{passivity_index(p):.3g} {self.force}·s/"
                                f"{'rad' if self.kind == 'rotary' else 'm'}")
        self._rescale()
        return None


def loop_warning(result, u_max: float, window=(10.0, 20.0)) -> str | None:
    """A warning when a run's loop is unstable: the control sits at its limits and jumps.

    Over the window, |u_k| ≥ 0.98 u_max on at least 10 % of the samples and the RMS of
    u_k − u_k−1 above 0.1 u_max (the paper's k1 = 316 at T = 4 ms: 70 % and 0.76 u_max;
    the stable k1 = 40: none and 0.0003 u_max). Returns the message, or None.
    """
    import numpy as np

    t = result.t[:-1]
    u = np.asarray(result.u)[(t >= window[0]) & (t <= window[1])]
    if u.size < 2:
        return None
    saturated = float(np.mean(np.abs(u) >= 0.98 * u_max))
    rms_du = float(np.sqrt(np.mean(np.diff(u) ** 2)))
    if saturated >= 0.1 and rms_du > 0.1 * u_max:
        return (f"unstable loop at this setting: u sits at its ±{u_max:.3g} N·m limits on "
                f"{saturated:.0%} of the samples and jumps by {rms_du:.3g} N·m RMS per sample "
                "(the sampled-data loop cannot follow this gain at T = 4 ms)")
    return None


class SMCView(_LiveFigure):
    """The figure of :func:`plot_smc`, updated in place; ``update`` returns a warning
    (:func:`loop_warning`) when the setting makes the loop unstable."""

    def __init__(self, duration: float = 20.0):
        self.duration = duration
        self._figure((2, 1), (8, 4), left=0.1, right=0.98, bottom=0.12, top=0.97, hspace=0.12)
        a0, a1 = self.axes
        a0.sharex(a1)
        self.err, = a0.plot([], [], lw=0.8)
        self.du, = a1.plot([], [], lw=0.5)
        a0.set_ylabel("error θ_d − θ [mrad]")
        a1.set_ylabel("u_k − u_k−1 [mN·m]")
        a1.set_xlabel("time [s]")
        a0.tick_params(labelbottom=False)
        self._moving = [self.err, self.du]

    def update(self, k1=40.0, alpha=0.02, observer=True, law="paper", rfnn=False,
               scenario="A"):
        """Re-simulate and set the new curves; returns the warning text or None."""
        from .controllers import SMC
        from .plotting import envelope

        r = smc_run(k1, alpha, observer, law, rfnn, scenario, self.duration)
        d = self.duration
        m = r.metrics((d / 2, d))
        t = r.t[:-1]
        width = int(self.axes[0].bbox.width)           # pixels: the envelope draws the same
        self.err.set_data(*envelope(t, r.error * 1e3, bins=width))
        self.du.set_data(*envelope(t[1:], (r.u[1:] - r.u[:-1]) * 1e3, bins=width))
        name = "SMC_RFNS" if rfnn else ("SMC_OB" if observer else "SMC")
        self.caption = (f"{name} ({law if observer or rfnn else 'no observer'}), scenario "
                        f"{scenario}: RMS error {m['rms_error']:.2e} rad, rms du "
                        f"{m['rms_du']:.2e} N·m over the last half")
        self._rescale()
        return loop_warning(r, SMC().u_max, (d / 2, d))


# -- explorers ------------------------------------------------------------------------------

def _widgets():
    try:
        import ipywidgets
    except ImportError:  # pragma: no cover - depends on the environment
        return None
    return ipywidgets


def _show(fig_func):
    def run(**kwargs):
        import matplotlib.pyplot as plt

        fig = fig_func(**kwargs)
        plt.show()
        plt.close(fig)
    return run


def _fit_labels(w) -> dict:
    """Keyword arguments giving a control its whole label (no ellipsis) and room for its track.

    ``description_width="initial"`` sizes the label to its text; the wider row keeps a
    usable slider track beside a long label with units.
    """
    return {"style": {"description_width": "initial"}, "layout": w.Layout(width="370px")}


def log_grid(value: float, below: float, above: float, step: float = 0.05) -> tuple:
    """(min, max) exponents of a log slider whose grid ``min + k·step`` holds ``value``.

    The range spans about ``below`` decades under ``value`` and ``above`` over it, each
    rounded to whole steps, so the slider can always return to its default.
    """
    e = math.log10(value)
    return e - round(below / step) * step, e + round(above / step) * step


def linear_grid(value: float, positive: bool = False, steps: int = 25) -> tuple:
    """(min, max, step) of a linear slider from 0 (or one step, when ``positive``) to three
    times ``value``, whose grid holds ``value`` (``steps`` steps from 0 to it)."""
    if not value:
        return 0.0, 1.0, 0.01
    step = value / steps
    return (step if positive else 0.0), 3 * value, step


def _live(w, view, controls):
    """An Image widget showing ``view``'s PNG under its caption, redrawn in place on every
    control change, and an HTML line for the view's warning. Returns ``(box, warning)``.

    Setting the Image widget's value sends the PNG as one binary message that the browser
    swaps in; an Output widget would need a clear and a base64 display message per move.
    """
    image = w.Image(format="png")
    caption = w.HTML("")
    warning = w.HTML("")

    def redraw(_change=None):
        text = view.update(**{name: c.value for name, c in controls.items()})
        image.value = view.png()               # the image first: the text lines follow it
        warning.value = (f"<b style='color:#b00'>⚠ {text}</b>" if text else "")
        caption.value = f"<span style='font-size:90%'>{view.caption}</span>"

    for c in controls.values():
        c.observe(redraw, names="value")
    redraw()
    return w.VBox([caption, image]), warning


def _display(widget):
    try:
        from IPython.display import display
    except ImportError:  # pragma: no cover
        return
    display(widget)


def explore_lugre(preset: str = "canudas1995"):
    """Sliders for σ0, σ1, σ2, Fc, Fs, vs driving :func:`plot_lugre`.

    Parameters
    ----------
    preset : str
        Starting values: a name of :func:`frictionlab.preset`.

    Returns
    -------
    ipywidgets.VBox or None
        The widget (already displayed), or None without ipywidgets (then the
        static figure of the preset is drawn instead).
    """
    from .params import preset as get_preset

    p = get_preset(preset).friction
    w = _widgets()
    if w is None:
        print("ipywidgets is not installed: showing the static figure "
              "(pip install 'frictionlab[notebook]' for the sliders)")
        return _show(plot_lugre)(sigma0=p.sigma0, sigma1=p.sigma1, sigma2=p.sigma2, Fc=p.Fc,
                                 Fs=p.Fs, vs=p.vs, kind=get_preset(preset).kind)

    def log_slider(value, name, unit, decades):
        lo, hi = log_grid(value, decades, decades)
        return w.FloatLogSlider(value=value, base=10, min=lo, max=hi, step=0.05,
                                description=f"{name} [{unit}]", readout_format=".3g",
                                continuous_update=False, **_fit_labels(w))

    def lin_slider(value, name, unit, positive=False):
        lo, hi, step = linear_grid(value, positive)
        return w.FloatSlider(value=value, min=lo, max=hi, step=step,
                             description=f"{name} [{unit}]", readout_format=".3g",
                             continuous_update=False, **_fit_labels(w))

    rot = get_preset(preset).kind == "rotary"
    force, length = ("N·m", "rad") if rot else ("N", "m")
    controls = {
        "sigma0": log_slider(p.sigma0, "σ0 (μ0)", f"{force}/{length}", 2.0),
        "sigma1": lin_slider(p.sigma1, "σ1 (μ1)", f"{force}·s/{length}"),
        "sigma2": lin_slider(p.sigma2, "σ2 (μ2)", f"{force}·s/{length}"),
        "Fc": lin_slider(p.Fc, "Fc (τc)", force, positive=True),   # Fc, Fs > 0 (validated)
        "Fs": lin_slider(p.Fs, "Fs (τs)", force, positive=True),
        "vs": log_slider(p.vs, "vs (ωs)", f"{length}/s", 1.0),
    }
    out, _ = _live(w, LuGreView(kind=get_preset(preset).kind), controls)
    box = w.VBox([w.HBox([w.VBox(list(controls.values())[:3]),
                          w.VBox(list(controls.values())[3:])]), out])
    _display(box)
    return box


def _log_bounds(value, lo_exponent, hi_exponent):
    """``min``/``max`` keywords of a log slider near 10^lo … 10^hi through ``value``."""
    e = math.log10(value)
    lo, hi = log_grid(value, e - lo_exponent, hi_exponent - e)
    return {"min": lo, "max": hi}


def explore_smc(scenario: str = "A", duration: float = 20.0):
    """k1, α, observer on/off, RFNN on/off and the law set driving :func:`plot_smc`.

    Returns the displayed ``ipywidgets.VBox`` (None without ipywidgets: then the
    default run is plotted).
    """
    w = _widgets()
    if w is None:
        print("ipywidgets is not installed: showing the default run "
              "(pip install 'frictionlab[notebook]' for the sliders)")
        return _show(plot_smc)(scenario=scenario, duration=duration)
    controls = {
        # 10^0.5 … 10^2.5 1/s and 10^−3 … 10^−0.5 N·m·s/rad, on grids through the defaults
        "k1": w.FloatLogSlider(value=40.0, base=10, **_log_bounds(40.0, 0.5, 2.5), step=0.05,
                               description="k1 [1/s]", continuous_update=False,
                               **_fit_labels(w)),
        "alpha": w.FloatLogSlider(value=0.02, base=10, **_log_bounds(0.02, -3.0, -0.5),
                                  step=0.05, description="α [N·m·s/rad]", readout_format=".3g",
                                  continuous_update=False, **_fit_labels(w)),
        "observer": w.Checkbox(value=True, description="LuGre observer", indent=False),
        "rfnn": w.Checkbox(value=False, description="RFNN + bound", indent=False),
        "law": w.ToggleButtons(options=["paper", "psv"], value="paper", description="law set",
                               style={"description_width": "initial", "button_width": "80px"}),
        "scenario": w.Dropdown(options=list("ABCDEFGH"), value=scenario,
                               description="scenario", **_fit_labels(w)),
    }
    out, warning = _live(w, SMCView(duration), controls)
    shown = list(controls.values())
    box = w.VBox([w.HBox([w.VBox(shown[:3]), w.VBox(shown[3:])]), warning, out])
    _display(box)
    return box
