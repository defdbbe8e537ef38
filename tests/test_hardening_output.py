"""Issue 6, item 6: outputs are all-or-nothing and carry a manifest; load() validates.

An interrupted ``reproduce`` leaves the earlier complete set as it was (it writes into
a temporary sibling folder moved into place at the end); every ``metrics.json`` has a
manifest; ``load`` of a damaged file is a ValueError naming the file and the fault.
"""

import datetime
import io
import json
import sys
import types
import zipfile

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import cli
from frictionlab._output import MARK, output_set
from frictionlab.experiments import canudas1995, paper


def _old_set(out):
    """An earlier staged set: its files and the mark listing them."""
    out.mkdir()
    (out / "metrics.json").write_text('{"old": true}')
    (out / "fig_a.png").write_bytes(b"old a")
    (out / "fig_b.png").write_bytes(b"old b")
    (out / MARK).write_text(json.dumps({"kind": "reproduce",
                                        "files": ["fig_a.png", "fig_b.png", "metrics.json"]}))


def _listing(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def _leftovers(folder):
    return sorted(p.name for p in folder.parent.iterdir() if p.name.startswith("."))


@pytest.mark.parametrize("module", [paper, canudas1995])
def test_an_interrupted_reproduce_leaves_the_old_set_untouched(module, tmp_path, monkeypatch):
    out = tmp_path / "runs"
    _old_set(out)
    before = _listing(out)
    from frictionlab.experiments import figures

    def save_figure(fig, path):                # the first figure is written, then Ctrl-C
        __import__("pathlib").Path(path).write_bytes(b"new figure")
        raise KeyboardInterrupt

    monkeypatch.setattr(figures, "save_figure", save_figure)
    monkeypatch.setattr(figures, "DRAW_THREADS", 1)      # drawn in the calling thread
    if module is paper:
        # a table of scenario A at one offset: enough to choose the figures' offsets
        one = {"rms_error": 1.0, "max_error": 1.0, "rms_du": 1.0, "rms_du_applied": 1.0}
        table = {"A": {name: paper.summarise({0.0: one}) for name in paper.VARIANTS}}
        monkeypatch.setattr(paper, "run", lambda *a, **k: table)
        monkeypatch.setattr(paper, "convergence_check", lambda *a, **k: {})
        monkeypatch.setattr(paper, "printed_bound_check", lambda *a, **k: {})
    with pytest.raises(KeyboardInterrupt):
        module.reproduce(out, progress=False)
    assert _listing(out) == before
    assert _leftovers(out) == []


def test_ctrl_c_while_figures_are_drawn_on_threads_leaves_the_old_set(tmp_path, monkeypatch):
    # Ctrl-C reaches the main thread during E5 while E1–E4 are drawn on the writer's threads:
    # the drawing stops, nothing of the new set stays behind
    out = tmp_path / "runs"
    _old_set(out)
    before = _listing(out)

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setitem(canudas1995.EXPERIMENTS, "E5", interrupted)
    with pytest.raises(KeyboardInterrupt):
        canudas1995.reproduce(out, progress=False)
    assert _listing(out) == before
    assert _leftovers(out) == []


def test_a_failed_reproduce_through_the_cli_keeps_the_old_set(tmp_path, capsys, monkeypatch):
    @output_set()
    def reproduce(out_dir, progress=True):
        (out_dir / "fig_a.png").write_bytes(b"new a")
        raise ValueError("scenario B: diverged")

    monkeypatch.setitem(sys.modules, "fake_target", types.SimpleNamespace(reproduce=reproduce))
    monkeypatch.setitem(cli.REPRODUCE_TARGETS, "fake", ("fake_target", "a test target"))
    out = tmp_path / "runs"
    _old_set(out)
    before = _listing(out)
    assert cli.main(["reproduce", "fake", "--out", str(out)]) == 2
    assert capsys.readouterr().err == "frictionlab: error: scenario B: diverged\n"
    assert _listing(out) == before and _leftovers(out) == []


def test_a_complete_reproduce_replaces_the_set_whole_with_a_manifest(tmp_path, capsys,
                                                                     monkeypatch):
    @output_set(seeds={"noise": 7})
    def reproduce(out_dir, quick=False, progress=True):
        (out_dir / "fig_a.png").write_bytes(b"new a")
        metrics = {"A": {"rms_error": 1e-4}}
        (out_dir / "metrics.json").write_text(json.dumps(metrics))
        return metrics

    monkeypatch.setitem(sys.modules, "fake_target", types.SimpleNamespace(reproduce=reproduce))
    monkeypatch.setitem(cli.REPRODUCE_TARGETS, "fake", ("fake_target", "a test target"))
    out = tmp_path / "runs"
    _old_set(out)
    assert cli.main(["reproduce", "fake", "--quick", "--out", str(out), "--no-progress"]) == 0
    assert sorted(_listing(out)) == [MARK, "fig_a.png", "metrics.json"]     # fig_b was old
    assert json.loads((out / MARK).read_text()) == {"kind": "reproduce",
                                                    "files": ["fig_a.png", "metrics.json"]}
    metrics = json.loads((out / "metrics.json").read_text())
    m = metrics.pop("manifest")
    assert metrics == {"A": {"rms_error": 1e-4}}
    assert m["frictionlab"] == fl.__version__
    assert m["command"] == f"frictionlab reproduce fake --quick --out {out} --no-progress"
    assert m["parameters"] == {"quick": True} and m["seeds"] == {"noise": 7}
    age = datetime.datetime.now(datetime.timezone.utc) - datetime.datetime.fromisoformat(
        m["date"])
    assert datetime.timedelta(0) <= age < datetime.timedelta(minutes=5)
    assert _leftovers(out) == []


def test_the_python_call_is_the_command_outside_the_cli(tmp_path):
    @output_set()
    def reproduce(out_dir, quick=False, progress=True):
        return {}

    metrics = reproduce(tmp_path / "o", quick=True)
    assert metrics["manifest"]["command"].endswith("reproduce(out_dir, quick=True)")
    assert json.loads((tmp_path / "o" / "metrics.json").read_text()) == metrics


def test_the_real_targets_write_staged_sets():
    for module in (paper, canudas1995):
        assert module.reproduce.__wrapped__.__name__ == "reproduce"


def test_a_folder_that_is_not_an_output_set_is_not_replaced(tmp_path):
    @output_set()
    def reproduce(out_dir, progress=True):
        return {}

    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("mine")
    with pytest.raises(ValueError, match=r"home: not an earlier reproduce output set of "
                                         r"frictionlab \(it holds thesis.tex\)"):
        reproduce(home)
    assert (home / "thesis.tex").read_text() == "mine"


def test_cli_simulate_metrics_carry_a_manifest(tmp_path):
    config = tmp_path / "run.toml"
    config.write_text('[controller]\ntype = "smc"\n[sensor]\nnoise_std = 1e-4\nseed = 5\n'
                      '[simulation]\nduration = 0.2\n')
    out = tmp_path / "out"
    assert cli.main(["simulate", "--config", str(config), "--out", str(out),
                     "--no-progress"]) == 0
    m = json.loads((out / "metrics.json").read_text())["manifest"]
    assert m["command"] == f"frictionlab simulate --config {config} --out {out} --no-progress"
    assert m["seeds"] == {"sensor": 5} and m["parameters"]["config"]["sensor"]["seed"] == 5
    assert m["frictionlab"] == fl.__version__


# -- load() -----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def saved():
    r = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(), duration=0.2)
    buffer = io.BytesIO()
    r.save(buffer)
    return r, buffer.getvalue()


def _members(data: bytes) -> dict:
    with np.load(io.BytesIO(data), allow_pickle=False) as f:
        return {name: f[name] for name in f.files}


def _npz(path, **members):
    np.savez(path, **members)
    return path


@pytest.mark.parametrize("damage, fault", [
    (lambda d: d[: len(d) // 2], "not a frictionlab result file"),
    (lambda d: d[:40], "not a frictionlab result file"),
    (lambda d: b"", "not a frictionlab result file"),
    (lambda d: b"hello, world", "not a frictionlab result file"),
    (lambda d: d[:-30] + bytes(30), "not a frictionlab result file"),
])
def test_loading_a_damaged_file_is_a_value_error_naming_it(damage, fault, saved, tmp_path):
    path = tmp_path / "run.npz"
    path.write_bytes(damage(saved[1]))
    with pytest.raises(ValueError, match=fault) as info:
        fl.load(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("change, fault", [
    (dict(T=np.float64("nan")), r"T = nan must be finite and > 0"),
    (dict(T=np.float64(-0.004)), r"T = -0.004 must be finite and > 0"),
    (dict(T=np.float64(0.0)), r"T = 0.0 must be finite and > 0"),
    (dict(T=np.array([0.004, 0.004])), r"T must be a scalar of float64"),
    (dict(states=np.zeros(10)), r"states has 10 values, not 3\(N\+1\)"),
    (dict(states=np.zeros(153, dtype=np.int64)), r"states must be a 1-D array of float64"),
    (dict(samples=np.zeros(5)), r"50 samples need 300 sample values"),
    (dict(channels=np.zeros(3)), r"50 samples need 300 sample values and 450 channel values"),
    (dict(channel_names=np.array([1, 2])), r"channel_names must be a 1-D array of str"),
    (dict(meta=np.array("not json")), r"meta must be a JSON object"),
    (dict(meta=np.array("[1, 2]")), r"meta must be a JSON object"),
])
def test_loaded_contents_are_validated(change, fault, saved, tmp_path):
    members = {**_members(saved[1]), **change}
    path = _npz(tmp_path / "bad.npz", **members)
    with pytest.raises(ValueError, match=fault) as info:
        fl.load(path)
    assert str(path) in str(info.value)


def test_a_missing_member_or_a_plain_array_is_named(saved, tmp_path):
    members = _members(saved[1])
    del members["meta"]
    with pytest.raises(ValueError, match=r"member 'meta' is missing"):
        fl.load(_npz(tmp_path / "nometa.npz", **members))
    np.save(tmp_path / "plain.npy", np.zeros(3))
    with pytest.raises(ValueError, match=r"plain.npy: not a frictionlab result file: a single "
                                         r"array"):
        fl.load(tmp_path / "plain.npy")


def test_a_pickled_member_is_refused(saved, tmp_path):
    members = {**_members(saved[1]), "states": np.array([object()], dtype=object)}
    np.savez(tmp_path / "pickle.npz", **members)
    with pytest.raises(ValueError, match=r"pickle.npz: not a frictionlab result file: a member "
                                         r"is damaged"):
        fl.load(tmp_path / "pickle.npz")


def test_a_missing_file_stays_an_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        fl.load(tmp_path / "nope.npz")


def test_save_is_whole_or_absent_and_round_trips(saved, tmp_path):
    r = saved[0]
    r.save(tmp_path / "run")                       # .npz appended, as numpy does
    back = fl.load(tmp_path / "run.npz")
    np.testing.assert_array_equal(back.theta, r.theta)
    assert back.channel_names == r.channel_names
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.npz"]
    assert zipfile.is_zipfile(tmp_path / "run.npz")
