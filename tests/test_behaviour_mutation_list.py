"""The mutation list of tools/mutate.py applies to the current sources (so it cannot rot).

Every mutation's search text must occur exactly once in its file and its test files must exist;
the tool itself (rebuild + suite per mutation) is a periodic job, see docs/testing.md.
"""

from __future__ import annotations

import importlib.util
import os
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

pytestmark = [pytest.mark.mutation,
              pytest.mark.skipif(bool(os.environ.get("FRICTIONLAB_MUTATION")),
                                 reason="inside a mutated copy the search texts are replaced")]


def _tool():
    spec = importlib.util.spec_from_file_location("mutate", ROOT / "tools" / "mutate.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["mutate"] = module                    # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_every_mutation_applies_exactly_once():
    tool = _tool()
    assert tool.check_sources(ROOT) == []


def test_the_list_covers_every_part_and_twins_with_kernels():
    tool = _tool()
    assert len(tool.MUTATIONS) >= 30
    parts = {m.name.split(".")[0] for m in tool.MUTATIONS}
    assert {"friction", "plant", "sensor", "actuator", "observer", "rfnn", "bound", "smc", "pid",
            "reference", "paper", "canudas"} <= parts
    for m in tool.MUTATIONS:
        files = {path for path, _, _ in m.edits}
        kernels = {p for p in files if p.endswith((".pxd", ".pyx")) and p != tool.BATCH_K}
        # an equation kept twice is mutated twice: a kernel edit comes with a Python twin edit
        # (the batch kernel has none: its rows are held to the single runs, tests/test_batch.py)
        assert not kernels or files - kernels, m.name


def test_every_area_has_ten_mutations_and_the_quick_sample_is_seeded():
    tool = _tool()
    counts = {area: sum(1 for m in tool.MUTATIONS if m.area == area) for area, _ in tool.AREAS}
    assert all(n >= 10 for n in counts.values()), counts
    first, again = tool.sample(tool.MUTATIONS, 2, seed=3), tool.sample(tool.MUTATIONS, 2, seed=3)
    assert first == again
    assert [m.area for m in first].count("batch kernel") == 2
    assert len(first) == 2 * (len(tool.AREAS) + 1)
    assert tool.sample(tool.MUTATIONS, 2, seed=4) != first


def test_applying_a_mutation_changes_exactly_its_files(tmp_path):
    tool = _tool()
    m = tool.MUTATIONS[0]
    for path, _, _ in m.edits:
        dest = tmp_path / path
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_text((ROOT / path).read_text(encoding="utf-8"), encoding="utf-8")
    tool.apply(tmp_path, m)
    for path, search, replacement in m.edits:
        text = (tmp_path / path).read_text(encoding="utf-8")
        assert replacement in text and search not in text
    with pytest.raises(RuntimeError, match="found 0 times"):
        tool.apply(tmp_path, m)              # applied already: the search text is gone
