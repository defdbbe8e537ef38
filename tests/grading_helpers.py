"""What the tests of the lab graders share: strict mode, a rejected answer, the lab's cells.

The graders' messages are read from the GradingError that strict mode raises;
:func:`strict_grading_fixture` makes the autouse fixture of a test module.
"""

from __future__ import annotations

import json

import pytest

from frictionlab import grading
from frictionlab.grading import GradingError


def strict_grading_fixture(reveal: bool):
    """An autouse fixture: strict mode with ``reveal`` for each test, the settings restored."""
    @pytest.fixture(autouse=True)
    def strict_grading():
        saved = grading.settings()
        grading.configure(strict=True, reveal=reveal)
        yield
        grading.configure(strict=saved["strict"], reveal=saved["reveal"])
    return strict_grading


def rejects(check, answer, *words):
    """The message of the GradingError ``check(answer)`` must raise; it holds every word."""
    with pytest.raises(GradingError) as info:
        check(answer)
    msg = str(info.value)
    for w in words:
        assert w in msg, f"{w!r} not in the grader's message: {msg}"
    return msg


def notebook(path) -> dict:
    """The notebook at ``path`` as JSON."""
    return json.loads(path.read_text(encoding="utf-8"))


def with_cell(src_nb, out, code: str):
    """A copy of the notebook ``src_nb`` at ``out`` with one code cell appended; ``out``."""
    nb = notebook(src_nb)
    nb["cells"].append({"cell_type": "code", "metadata": {}, "source": code, "outputs": [],
                        "execution_count": None})
    out.write_text(json.dumps(nb), encoding="utf-8")
    return out


def assert_stubs_paired(cells, lab: str, n_stubs: int) -> None:
    """``n_stubs`` stub cells, each followed by its solution cell and a cell calling
    ``{lab}.check_…``."""
    tags = [c.get("metadata", {}).get("tags", []) for c in cells]
    stubs = [i for i, t in enumerate(tags) if "stub" in t]
    assert len(stubs) == n_stubs
    for i in stubs:
        assert "solution" in tags[i + 1], f"cell {i + 1} should be the solution of stub {i}"
        assert f"{lab}.check_" in "".join(cells[i + 2]["source"]), f"cell {i + 2} should grade"


def assert_summary_after_one(lab, check, answer, name: str, n_checks: int) -> None:
    """After ``lab.reset()`` no check has passed; after ``check(answer)`` just ``name`` has,
    and the summary reads ``1/{n_checks} checks passed``."""
    lab.reset()
    assert lab.summary().passed == ()
    check(answer)
    s = lab.summary()
    assert s.passed == (name,) and f"1/{n_checks} checks passed" in repr(s)
