"""Which folders an output set may replace, the shared output-folder check, strict JSON.

A staged set (``reproduce``, ``identify``, ``course``) holds a mark naming its kind and
its files; only an empty folder or an earlier set of the same kind, holding nothing
else, is replaced whole. ``simulate`` writes into a folder and keeps what is there, so
it must never make that folder look replaceable (the data loss of review finding 3).
"""

import datetime
import json
import math
import os
import selectors
import signal
import subprocess
import sys

import numpy as np
import pytest

import frictionlab as fl
from frictionlab import _output, cli, identify
from frictionlab._output import MARK, staged
from frictionlab.experiments import figures
from frictionlab.grading import grade
from frictionlab.grading.notebooks import NotebookError

SIMULATE = '[controller]\ntype = "smc"\n[simulation]\nduration = 0.05\n'


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("frictionlab: error: "), err
    assert "Traceback" not in err
    return err


def test_reproduce_keeps_a_folder_that_simulate_wrote_into(tmp_path, capsys, monkeypatch):
    # the reviewer's scenario: notes.txt, then simulate --out d, then reproduce --out d
    d = tmp_path / "d"
    d.mkdir()
    (d / "notes.txt").write_text("my notes")
    config = tmp_path / "run.toml"
    config.write_text(SIMULATE)
    assert cli.main(["simulate", "--config", str(config), "--out", str(d),
                     "--no-progress"]) == 0
    assert (d / "metrics.json").is_file()
    from frictionlab.experiments import canudas1995

    def never(*args, **kwargs):
        raise AssertionError("reproduce ran although its --out is refused")

    monkeypatch.setattr(canudas1995, "reproduce", never)
    capsys.readouterr()
    assert cli.main(["reproduce", "canudas1995", "--out", str(d), "--no-progress"]) == 2
    err = _one_error_line(capsys)
    assert f"--out {d}: not an earlier reproduce output set" in err
    assert (d / "notes.txt").read_text() == "my notes"
    assert {"notes.txt", "metrics.json", "result.npz", "result.png"} <= {
        p.name for p in d.iterdir()}
    with pytest.raises(ValueError, match="not an earlier reproduce output set"):
        with staged(d, "reproduce"):                                # the Python call too
            pass
    assert (d / "notes.txt").read_text() == "my notes"


def test_a_set_that_simulate_added_files_to_is_not_replaced(tmp_path):
    out = tmp_path / "set"
    with staged(out, "reproduce") as tmp:
        (tmp / "metrics.json").write_text("{}")
    _output.publish(out, {"result.npz": b"a run the user wants"})
    with pytest.raises(ValueError, match=r"not an earlier reproduce output set of frictionlab "
                                         r"\(it holds result.npz\)"):
        with staged(out, "reproduce") as tmp:
            (tmp / "metrics.json").write_text('{"new": 1}')
    assert (out / "result.npz").read_bytes() == b"a run the user wants"
    assert (out / "metrics.json").read_text() == "{}"


def test_a_set_is_replaced_whole_by_its_own_kind_only(tmp_path):
    out = tmp_path / "set"
    with staged(out, "identify") as tmp:
        (tmp / "sub").mkdir()
        (tmp / "sub" / "a.png").write_bytes(b"a")
        (tmp / "b.json").write_text("{}")
    assert json.loads((out / MARK).read_text()) == {"kind": "identify",
                                                    "files": ["b.json", "sub/a.png"]}
    with pytest.raises(ValueError, match="not an earlier reproduce output set"):
        with staged(out, "reproduce"):
            pass
    with staged(out, "identify") as tmp:
        (tmp / "c.json").write_text("{}")
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == [MARK, "c.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["set"]          # no temporaries


def test_a_damaged_mark_does_not_make_a_folder_replaceable(tmp_path):
    out = tmp_path / "set"
    out.mkdir()
    (out / "thesis.tex").write_text("mine")
    (out / MARK).write_text("not json")
    with pytest.raises(ValueError, match="not an earlier reproduce output set"):
        with staged(out, "reproduce"):
            pass
    assert (out / "thesis.tex").read_text() == "mine"


def test_an_empty_folder_is_filled_in_place(tmp_path):
    # an empty folder (perhaps a shell's working directory) is kept, not swapped away
    out = tmp_path / "empty"
    out.mkdir()
    inode = out.stat().st_ino
    with staged(out, "course") as tmp:
        (tmp / "a.txt").write_text("a")
    assert out.stat().st_ino == inode
    assert sorted(p.name for p in out.iterdir()) == [MARK, "a.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty"]


# -- one check of an output folder, before the run (review finding 4) -----------------------

def test_identify_refuses_a_non_empty_out_before_the_runs(tmp_path, capsys, monkeypatch):
    def never(*args, **kwargs):
        raise AssertionError("the identification ran although its --out is refused")

    monkeypatch.setattr(identify, "identify", never)
    out = tmp_path / "notes"
    out.mkdir()
    (out / "thesis.tex").write_text("months of work")
    assert cli.main(["identify", "--rig", "sim", "--out", str(out), "--quick"]) == 2
    err = _one_error_line(capsys)
    assert f"--out {out}: not an earlier identify output set" in err and "thesis.tex" in err
    assert (out / "thesis.tex").read_text() == "months of work"


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux /proc")
def test_the_unwritable_folder_error_names_no_probe_file(capsys, monkeypatch):
    def never(*args, **kwargs):
        raise AssertionError("the identification ran although its --out is refused")

    monkeypatch.setattr(identify, "identify", never)
    assert cli.main(["identify", "--rig", "sim", "--out", "/proc/frictionlab-out"]) == 2
    err = _one_error_line(capsys)
    assert err.startswith("frictionlab: error: --out /proc/frictionlab-out: cannot write in "
                          "/proc (")
    assert "probe" not in err and ".identify" not in err


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux /proc")
def test_grading_checks_its_folder_with_the_same_helper(tmp_path):
    with pytest.raises(NotebookError) as info:
        grade.prepare_out("/proc/frictionlab-scores")
    assert str(info.value) == ("cannot write the scores: /proc/frictionlab-scores: cannot "
                               "write in /proc (No such file or directory)")
    (tmp_path / "file").write_text("x")
    with pytest.raises(NotebookError, match="file/scores: .*file is not a directory"):
        grade.prepare_out(tmp_path / "file" / "scores")
    grade.prepare_out(tmp_path / "new" / "scores")                 # fine, and creates nothing
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_write_scores_publishes_both_files_through_the_shared_writer(tmp_path, monkeypatch):
    calls = []
    real = _output.publish
    monkeypatch.setattr(_output, "publish", lambda out, files: (calls.append(sorted(files)),
                                                                 real(out, files)))
    report = {"students": [{"student": "ada", "score": 1.5, "max_score": 2, "reason": "",
                            "checks": [{"check": "c1", "points": 1.5, "max_points": 2,
                                        "passed": False, "message": "x = 1, not 2"}]}]}
    paths = grade.write_scores(report, tmp_path / "scores")
    assert calls == [["scores.csv", "scores.json"]]
    assert paths == [str(tmp_path / "scores" / n) for n in ("scores.csv", "scores.json")]
    assert (tmp_path / "scores" / "scores.csv").read_text().splitlines() == [
        "student,check,points,max_points,passed,message", "ada,c1,1.5,2,0,"
        '"x = 1, not 2"', "ada,TOTAL,1.5,2,,"]
    assert json.loads((tmp_path / "scores" / "scores.json").read_text()) == report
    assert sorted(p.name for p in (tmp_path / "scores").iterdir()) == ["scores.csv",
                                                                         "scores.json"]


# -- strict JSON, identification manifest, figure formats (review findings 10, 11) ----------

def test_jsonable_makes_numpy_and_non_finite_values_strict_json():
    data = {"a": np.float64(1.5), "b": np.float32("nan"), "c": float("inf"), 3: (np.int64(2),),
            "d": np.array([1.0, -np.inf]), "e": np.bool_(True), "f": [float("-inf"), "x", None]}
    clean = _output.jsonable(data)
    text = json.dumps(clean, allow_nan=False)                     # strict: raises on NaN/inf
    assert json.loads(text) == {"a": 1.5, "b": "nan", "c": "inf", "3": [2],
                                "d": [1.0, "-inf"], "e": True, "f": ["-inf", "x", None]}
    assert type(clean["a"]) is float and type(clean["3"][0]) is int


def test_identification_json_carries_a_manifest(tmp_path, monkeypatch):
    from frictionlab.identify import report

    monkeypatch.setattr(report, "_figures", lambda ident: {})
    truth = {"J": 0.03, "Fc": 0.008, "Fs": 0.011, "vs": 0.1, "sigma0": 50.0, "sigma1": 0.5,
             "sigma2": 0.01}
    ident = identify.Identification(
        estimates=truth, ci95={k: [0.9 * v, 1.1 * v] for k, v in truth.items()},
        stages={}, truth=None, comparison={}, timing={"total": np.float64(math.nan)},
        runs={}, refinement={"rms": {}, "evaluations": 1, "status": "ok"},
        rig={"type": "SimRig", "T": 0.004,
             "sensor": fl.SensorParams(noise_std=2e-4, seed=9).as_dict(),
             "actuator": fl.ActuatorParams().as_dict()})
    with _output.invocation("frictionlab identify --rig sim --out x --quick"):
        report.write(ident, tmp_path / "x", parameters={"rig": "sim", "quick": True})
    data = json.loads((tmp_path / "x" / "identification.json").read_text())
    m = data["manifest"]
    assert m["frictionlab"] == fl.__version__
    assert m["command"] == "frictionlab identify --rig sim --out x --quick"
    assert m["parameters"] == {"rig": "sim", "quick": True} and m["seeds"] == {"sensor": 9}
    age = datetime.datetime.now(datetime.timezone.utc) - datetime.datetime.fromisoformat(
        m["date"])
    assert datetime.timedelta(0) <= age < datetime.timedelta(minutes=5)
    assert data["timing_s"] == {"total": "nan"}                    # numpy NaN: strict JSON
    assert json.loads((tmp_path / "x" / MARK).read_text())["kind"] == "identify"


def test_the_format_option_offers_the_experiments_formats(capsys):
    assert cli.FORMATS is figures.FORMATS
    assert cli.main(["reproduce", "paper", "--out", "x", "--format", "bmp"]) == 2
    err = _one_error_line(capsys)
    assert all(repr(f) in err for f in figures.FORMATS)



# -- issue 17, item 10: a killed swap is recoverable (real kills at named points) --------------
_WRITER = """
import pathlib, sys
from frictionlab import _output
out, tag, exchange = pathlib.Path(sys.argv[1]), sys.argv[2], sys.argv[3] == "exchange"
if not exchange:                    # a system without an atomic exchange: the two renames
    _output._exchange = lambda a, b: False
with _output.staged(out, "reproduce") as tmp:
    for name in ("a.txt", "b.txt", "c.txt"):
        (tmp / name).write_text(tag)
"""
SET = ["a.txt", "b.txt", "c.txt"]


def _start(args, point, **popen):
    """A process paused at ``point`` (FRICTIONLAB_PAUSE_AT): it has said so on stderr."""
    env = {**os.environ, "FRICTIONLAB_PAUSE_AT": point}
    proc = subprocess.Popen([sys.executable, *args], env=env, stderr=subprocess.PIPE,
                            text=True, **popen)
    with selectors.DefaultSelector() as sel:     # a guard against a hang, not a deadline
        sel.register(proc.stderr, selectors.EVENT_READ)
        ready = sel.select(timeout=120)
    line = proc.stderr.readline() if ready else ""
    if line.strip() != f"frictionlab: paused at {point}":
        proc.kill()
        pytest.fail(f"the process did not pause at {point}: {line!r}{proc.communicate()[1]}")
    return proc


def _kill_writer(tmp_path, out, point, sig, exchange=True):
    proc = _start(["-c", _WRITER, str(out), "new", "exchange" if exchange else "rename"],
                  point, cwd=tmp_path)
    proc.send_signal(getattr(signal, sig))
    proc.wait(timeout=120)


def _holds_a_whole_set(out, tag):
    assert sorted(p.name for p in out.iterdir() if p.name != MARK) == SET
    assert {(out / name).read_text() for name in SET} == {tag}
    mark = json.loads((out / MARK).read_text())
    assert mark == {"kind": "reproduce", "files": SET}          # complete: no "complete": false


def _leftovers(parent):
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


def _write(out, tag):
    with staged(out, "reproduce") as tmp:
        for name in SET:
            (tmp / name).write_text(tag)


@pytest.mark.parametrize("point", ["staged:written", "staged:exchanged"])
def test_a_kill_during_a_replacement_always_leaves_a_whole_set(tmp_path, point):
    out = tmp_path / "out"
    _write(out, "old")
    _kill_writer(tmp_path, out, point, "SIGKILL")
    # the folder was never missing: the old set before the exchange, the new one after it
    _holds_a_whole_set(out, "old" if point == "staged:written" else "new")
    _write(out, "next")                     # the next run cleans the killed one's folder
    _holds_a_whole_set(out, "next")
    assert _leftovers(tmp_path) == []


def test_a_kill_between_the_two_renames_is_undone_by_the_next_run(tmp_path):
    out = tmp_path / "out"
    _write(out, "old")
    _kill_writer(tmp_path, out, "staged:between-renames", "SIGKILL", exchange=False)
    assert not out.exists()                 # the window of a system without the exchange ...
    _output._recover(out)                   # ... which the next run closes first
    _holds_a_whole_set(out, "old")
    assert _leftovers(tmp_path) == []


def test_a_kill_while_filling_an_empty_folder_leaves_a_set_the_next_run_replaces(tmp_path):
    out = tmp_path / "out"
    out.mkdir()                              # e.g. the shell's working directory
    _kill_writer(tmp_path, out, "staged:filling", "SIGKILL")
    assert (out / "a.txt").exists() and not (out / "b.txt").exists()
    assert json.loads((out / MARK).read_text())["complete"] is False
    _output.check_out(out, replace="reproduce")              # not refused: it is ours
    _write(out, "next")
    _holds_a_whole_set(out, "next")
    assert _leftovers(tmp_path) == []


def test_sigterm_is_handled_like_ctrl_c(tmp_path):
    out = tmp_path / "course"
    proc = _start(["-m", "frictionlab", "course", str(out)], "staged:written", cwd=tmp_path)
    proc.send_signal(signal.SIGTERM)
    err = proc.communicate(timeout=120)[1]
    assert proc.returncode == 143
    assert err.strip() == "frictionlab: error: terminated; nothing was written"
    assert not out.exists() and _leftovers(tmp_path) == []  # no .course.partial-* left


def test_load_of_deeply_nested_metadata_is_a_value_error(tmp_path):
    r = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC(), duration=0.02)
    r.save(tmp_path / "r.npz")
    members = dict(np.load(tmp_path / "r.npz"))
    for meta in ("[" * 100_000 + "]" * 100_000, '{"a": ' * 100_000 + "1" + "}" * 100_000):
        members["meta"] = np.array(meta)
        np.savez(tmp_path / "deep.npz", **members)
        with pytest.raises(ValueError, match="deep.npz: not a frictionlab result file: meta "
                                             "is nested too deeply"):
            fl.load(tmp_path / "deep.npz")
