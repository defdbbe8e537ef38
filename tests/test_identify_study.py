"""The identification study of docs/identification.md (issue 20, item 1): 13 plants.

σ0 ×0.5–×5, Fc and Fs ±40 %, vs ×0.5–×2, J ×0.5–×2 and the encoder's noise ×1–×5 around
Table 1 (corrected), each identified by the quick procedure (tools/identification_study.py
defines the plants and prints the docs' table). Every parameter comes back within 5 % of
the emulated plant or is refused with its reason; the default plant is identified.

About 2 minutes on an idle core (7–15 s per plant), so it is opt-in like the 100-s references
of test_canudas1995.py: ``FRICTIONLAB_SLOW=1``. The quick checks on two of these plants
(σ0 ×2, ×3) run always (tests/test_identify_plants.py).
"""

import os
import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tools"))

import identification_study as study  # noqa: E402

slow = [pytest.mark.slow, pytest.mark.skipif(
    os.environ.get("FRICTIONLAB_SLOW", "0") in ("", "0"),
    reason="13 identifications (~2 min); set FRICTIONLAB_SLOW=1")]

NAMES = ("J", "Fc", "Fs", "vs", "sigma0", "sigma1", "sigma2")


def test_the_study_covers_the_ranges_of_the_issue():
    factors = {}
    for J, friction, noise in study.PLANTS.values():
        for key, value in (("J", J), ("noise", noise), *friction.items()):
            factors.setdefault(key, set()).add(value)
    assert len(study.PLANTS) >= 12
    assert {0.5, 5.0} <= factors["sigma0"] and {0.6, 1.4} <= factors["Fc"] == factors["Fs"]
    assert {0.5, 2.0} <= factors["vs"] and {0.5, 2.0} <= factors["J"]
    assert {1.0, 5.0} <= factors["noise"]


@pytest.mark.parametrize("name", [pytest.param(name, marks=slow) for name in study.PLANTS])
def test_each_parameter_within_5_percent_or_refused(name):
    plant, _ = study.plant_of(name)
    truth = {"J": plant.J, **{k: getattr(plant.friction, k) for k in NAMES[1:]}}
    result = study.run(name, quick=True)
    if "refused" in result:
        assert name != "default", result
        assert result["refused"] and set(result["refused"]) <= set(NAMES)
        assert all(len(why) > 20 for why in result["refused"].values())
        return
    for k in NAMES:
        est = result["estimates"][k]
        assert abs(est - truth[k]) < 0.05 * truth[k], (k, est, truth[k])
        lo, hi = result["ci95"][k]
        assert 0 < lo < est < hi, k
