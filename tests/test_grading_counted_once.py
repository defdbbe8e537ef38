"""The grading command counts one slip once (issue: L01's SMCObserver reused a faulty helper).

A submission of L01 whose only mistake is in ``friction_estimate`` (the stiffness term left
out) loses that check's point and no other: SMCObserver is graded with the package's helpers
in place of the notebook's, and exercise 4's runs, made with the student's own controller, are
judged against that controller as it is (``frictionlab.grading.l01.check_improvement``).
"""

from __future__ import annotations

import json
import pathlib

import pytest

pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

from frictionlab.grading.grade import grade_notebook  # noqa: E402

LAB = pathlib.Path(__file__).resolve().parents[1] / "labs" / "L01-friction-observer.ipynb"
RIGHT = "return p.sigma0 * zhat + p.sigma1 * (zhat_next - zhat) / T + p.sigma2 * omega"
SLIP = "return p.sigma1 * (zhat_next - zhat) / T + p.sigma2 * omega"


def test_a_friction_estimate_slip_costs_its_own_point_only(tmp_path, monkeypatch):
    monkeypatch.setenv("FRICTIONLAB_QUICK", "1")
    nb = json.loads(LAB.read_text(encoding="utf-8"))
    cell = next(c for c in nb["cells"] if c.get("id") == "cL01-10")
    source = "".join(cell["source"])
    assert RIGHT in source
    cell["source"] = source.replace(RIGHT, SLIP)
    submission = tmp_path / "slip.ipynb"
    submission.write_text(json.dumps(nb), encoding="utf-8")
    report = grade_notebook(submission, "L01")
    checks = {c["check"]: c for c in report["checks"]}
    assert not checks["friction_estimate"]["passed"]
    assert checks["SMCObserver"]["passed"], checks["SMCObserver"]["message"]
    assert checks["improvement"]["passed"], checks["improvement"]["message"]
    assert "counted in its own check" in checks["improvement"]["message"]
    assert report["score"] == report["max_score"] - checks["friction_estimate"]["max_points"]
