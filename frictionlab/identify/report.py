"""Saving an identification: ``identified.toml``, ``identification.json`` and figures.

``identified.toml`` is a simulation config (:mod:`frictionlab.config`): the
identified plant in ``[plant]``, the rig's sensor, actuator and T, and SMC_OB
with the identified model as controller, so ``frictionlab simulate --config``
runs it and :func:`frictionlab.identify.load_identified` reads the plant back.
``identification.json`` carries a manifest (version, command, parameters, seeds,
date). The folder is written all-or-nothing (:func:`frictionlab._output.staged`).
"""

from __future__ import annotations

import json
import math
import pathlib

import numpy as np

from .. import _output
from .estimate import stribeck_map
from ._common import NAMES

__all__ = ["write", "FILES"]

#: What :func:`write` puts into the folder.
FILES = ("identified.toml", "identification.json", "static_map.png", "breakaway.png",
         "presliding.png", "refinement.png", "smc_ob_comparison.png")


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    return repr(value) if isinstance(value, int) else json.dumps(value)


def _toml(ident) -> str:
    e = ident.estimates
    lines = ['title = "identified by frictionlab identify"', "", "[plant]"]
    lines += [f"{k} = {_toml_value(float(e[k]))}" for k in NAMES]
    if e["Fs"] < e["Fc"]:
        lines.append("allow_inverse_stribeck = true")
    lines += ["", "[controller]", 'type = "smc_ob"', 'nominal = "plant"', "", "[sensor]"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in ident.rig["sensor"].items() if v is not None]
    lines += ["", "[actuator]"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in ident.rig["actuator"].items()]
    lines += ["", "[simulation]", f"T = {_toml_value(float(ident.rig['T']))}", ""]
    return "\n".join(lines)


def _report(ident, parameters: dict) -> dict:
    comparison = {k: ({m: v for m, v in val.items() if m not in ("t", "error")}
                      if isinstance(val, dict) else val) for k, val in ident.comparison.items()}
    report = {"estimates": ident.estimates, "ci95": ident.ci95, "stages": ident.stages,
              "refinement": {k: ident.refinement[k] for k in ("rms", "evaluations", "status")},
              "smc_ob_comparison": comparison, "timing_s": ident.timing, "rig": ident.rig}
    if ident.truth is not None:
        report["truth"] = ident.truth
        report["rel_error"] = ident.rel_error
    seed = ident.rig.get("sensor", {}).get("seed")
    report["manifest"] = _output.manifest("frictionlab.identify.write(ident, out)", parameters,
                                          {} if seed is None else {"sensor": seed})
    return _output.jsonable(report)


def _figures(ident) -> dict:
    from ..plotting import new_figure          # picks a headless backend only where needed

    e, runs, out = ident.estimates, ident.runs, {}

    fig, ax = new_figure()
    v, u = (np.asarray(ident.stages["static_map"][k]) for k in ("speeds", "torques"))
    used = np.asarray(ident.stages["static_map"]["used"], bool)
    ax[0, 0].plot(v[used], u[used], "o", label="steady points (mean u, mean v)")
    ax[0, 0].plot(v[~used], u[~used], "x", label="left out: dead zone or hunting")
    grid = np.concatenate([-np.geomspace(5, 1e-3, 200), np.geomspace(1e-3, 5, 200)])
    ax[0, 0].plot(grid, stribeck_map(grid, e["Fc"], e["Fs"], e["vs"], e["sigma2"]), "-",
                  label="identified map")
    if ident.truth is not None:
        t = ident.truth
        ax[0, 0].plot(grid, stribeck_map(grid, t["Fc"], t["Fs"], t["vs"], t["sigma2"]), "--",
                      label="true map")
    ax[0, 0].set_xscale("symlog", linthresh=1e-2)
    ax[0, 0].set(xlabel="velocity (rad/s)", ylabel="torque (N·m)", title="static map")
    ax[0, 0].legend(fontsize=8)
    out["static_map.png"] = fig

    fig, ax = new_figure(2, 1, sharex=True)
    b = runs["breakaway"]
    ax[0, 0].plot(b.t, b.u, label="applied torque")
    tau = ident.stages["breakaway"]["torque"]
    if math.isfinite(tau):
        ax[0, 0].axhline(tau, ls=":", color="k", label=f"break-away {tau:.4g} N·m")
    ax[0, 0].set(ylabel="u (N·m)", title="break-away: slow torque ramp")
    ax[0, 0].legend(fontsize=8)
    ax[1, 0].plot(b.t, b.theta_m)
    ax[1, 0].set(xlabel="t (s)", ylabel="θ_m (rad)")
    out["breakaway.png"] = fig

    fig, ax = new_figure()
    p = runs["presliding"]
    ax[0, 0].plot(p.u, p.theta_m * 1e3, ".", ms=2, label="measured")
    ramp = p.t < p.setting["ramp_time"]
    uu = np.linspace(0.0, p.u[ramp].max(), 100)
    ax[0, 0].plot(uu, -1e3 * e["Fs"] / e["sigma0"] * np.log1p(-uu / e["Fs"]), "-",
                  label="quasi-static LuGre, identified σ0")
    ax[0, 0].set(xlabel="torque (N·m)", ylabel="θ_m (mrad)", title="presliding")
    ax[0, 0].legend(fontsize=8)
    out["presliding.png"] = fig

    fig, ax = new_figure(len(ident.refinement["residuals"]), 1)
    for i, (name, r) in enumerate(ident.refinement["residuals"].items()):
        run = next(x for x in (runs["presliding"], runs["breakaway"], runs["inertia"])
                   if x.name == name)
        ax[i, 0].plot(run.t, r * 1e3)
        ax[i, 0].set(ylabel="mrad", title=f"refinement residual θ_sim − θ_m: {name}")
    ax[-1, 0].set(xlabel="t (s)")
    out["refinement.png"] = fig

    if ident.comparison:
        fig, ax = new_figure()
        for name in ("identified", "nominal"):
            c = ident.comparison[name]
            ax[0, 0].plot(c["t"], np.asarray(c["error"]) * 1e3,
                          label=f"{name} model: rms {c['rms_error'] * 1e3:.3g} mrad")
        ax[0, 0].set(xlabel="t (s)", ylabel="θ_d − θ (mrad)", title="SMC_OB tracking error")
        ax[0, 0].legend(fontsize=8)
        out["smc_ob_comparison.png"] = fig

    return {name: _output.png_bytes(fig, dpi=110) for name, fig in out.items()}


def write(ident, out, parameters: dict | None = None) -> pathlib.Path:
    """Write the identification into the folder ``out``, all or nothing.

    Parameters
    ----------
    ident : Identification
    out : str or os.PathLike
        The folder (replaced if it exists; it must be empty or an earlier output set).
    parameters : dict, optional
        The options the identification ran with, for the manifest in
        ``identification.json`` (the CLI passes its ``--rig``, ``--port``, ``--quick``).

    Returns
    -------
    pathlib.Path
        The folder.
    """
    out = pathlib.Path(out)
    files = {"identified.toml": _toml(ident).encode(),
             "identification.json": json.dumps(_report(ident, dict(parameters or {})), indent=2,
                                               allow_nan=False).encode() + b"\n",
             **_figures(ident)}
    with _output.staged(out, "identify") as temp:
        for name, data in files.items():
            (temp / name).write_bytes(data)
    return out
