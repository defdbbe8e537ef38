"""The identification study of docs/identification.md: ``identify`` on plants around Table 1.

Each plant is the emulator's default (TABLE1_CORRECTED, docs/models.md §b.2) with one factor
changed: σ0 ×0.5–×5, Fc and Fs together ±40 %, vs ×0.5–×2, J ×0.5–×2, or the encoder's
position noise ×1–×5 (of 2·10⁻⁴ rad). Every run either returns all seven parameters or
refuses with :class:`frictionlab.identify.IdentificationError`; the table gives, per plant,
each parameter's error (estimate − truth)/truth, or the refusal and its reason.

    python tools/identification_study.py [--quick] [--markdown]

``--markdown`` prints the table that docs/identification.md carries (full procedure).
tests/test_identify_study.py runs the same plants through :func:`run`.
"""

from __future__ import annotations

import argparse

import frictionlab as fl
from frictionlab import identify
from frictionlab.lab import SimRig

#: Position noise of the study's encoder at ×1, rad (the CLI's emulator).
NOISE = 2e-4

#: name → (factor on J, factors on the LuGre fields, factor on the noise).
PLANTS = {
    "default": (1.0, {}, 1.0),
    "sigma0 x0.5": (1.0, {"sigma0": 0.5}, 1.0),
    "sigma0 x2": (1.0, {"sigma0": 2.0}, 1.0),
    "sigma0 x3": (1.0, {"sigma0": 3.0}, 1.0),
    "sigma0 x5": (1.0, {"sigma0": 5.0}, 1.0),
    "friction -40%": (1.0, {"Fc": 0.6, "Fs": 0.6}, 1.0),
    "friction +40%": (1.0, {"Fc": 1.4, "Fs": 1.4}, 1.0),
    "vs x0.5": (1.0, {"vs": 0.5}, 1.0),
    "vs x2": (1.0, {"vs": 2.0}, 1.0),
    "J x0.5": (0.5, {}, 1.0),
    "J x2": (2.0, {}, 1.0),
    "noise x2": (1.0, {}, 2.0),
    "noise x5": (1.0, {}, 5.0),
}


def plant_of(name: str) -> tuple:
    """The study's plant and sensor called ``name`` (a key of :data:`PLANTS`)."""
    J, friction, noise = PLANTS[name]
    base = fl.TABLE1_CORRECTED
    plant = base.replace(J=base.J * J, friction=base.friction.replace(
        **{k: getattr(base.friction, k) * f for k, f in friction.items()}))
    return plant, fl.SensorParams(noise_std=NOISE * noise, seed=1)


def run(name: str, quick: bool = False, seed: int = 1) -> dict:
    """Identify the plant ``name``; returns ``{"errors": {...}}`` or ``{"refused": {...}}``."""
    plant, sensor = plant_of(name)
    rig = SimRig(plant=plant, sensor=sensor.replace(seed=seed))
    try:
        ident = identify.identify(rig, quick=quick, compare=False)
    except identify.IdentificationError as exc:
        return {"refused": exc.parameters, "stage": exc.stage}
    return {"errors": ident.rel_error, "ci95": ident.ci95, "estimates": ident.estimates}


def markdown(results: dict) -> str:
    """The study table: one row per plant, one column per parameter."""
    lines = ["| plant | " + " | ".join(identify.NAMES) + " |",
             "|---|" + "---|" * len(identify.NAMES)]
    for name, res in results.items():
        if "errors" in res:
            cells = [f"{100 * res['errors'][k]:+.2f} %" for k in identify.NAMES]
        else:
            cells = ["refused" if k in res["refused"] else "—" for k in identify.NAMES]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    reasons = [f"* **{name}** ({res['stage']}): " + "; ".join(
        f"{k}: {why}" for k, why in res["refused"].items())
        for name, res in results.items() if "refused" in res]
    return "\n".join(lines + ([""] + reasons if reasons else []))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the quick procedure")
    parser.add_argument("--markdown", action="store_true", help="print the docs' table")
    args = parser.parse_args()
    results = {}
    for name in PLANTS:
        results[name] = run(name, quick=args.quick)
        if not args.markdown:
            res = results[name]
            print(name, {k: f"{v:+.2%}" for k, v in res["errors"].items()} if "errors" in res
                  else f"refused at {res['stage']}: {res['refused']}", flush=True)
    if args.markdown:
        print(markdown(results))


if __name__ == "__main__":
    main()
