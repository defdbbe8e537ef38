"""The reproductions' figures: fixed layout, min/max envelope, threads; the original parts."""

from __future__ import annotations

import pickle
import threading

import numpy as np
import pytest

from frictionlab.experiments import canudas1995 as c95
from frictionlab.experiments import paper
from frictionlab.experiments.figures import FigureWriter, save_figure, write_png
from frictionlab.plotting import envelope, report_figure, unicode_log_labels, unicode_tick_label

PNG = b"\x89PNG\r\n\x1a\n"


def test_envelope_keeps_every_run_extreme_and_the_ends():
    rng = np.random.default_rng(1)
    t = np.arange(15000) * 0.004
    y = np.sin(t) + 0.1 * rng.standard_normal(t.size)
    y[1234] = 5.0                                          # one-sample spike
    y[9876] = -5.0
    xe, ye = envelope(t, y, bins=1000)
    assert len(ye) <= 4 * 1000 + 15 and len(ye) < len(y)
    assert np.all(np.diff(xe) > 0)                          # in time order, no repeats
    assert ye.max() == 5.0 and ye.min() == -5.0              # peaks stay
    assert (xe[0], xe[-1]) == (t[0], t[-1])
    k = 15                                                 # ceil(15000 / 1000) samples a run
    for j in range(0, 15000 - k, 977 * k):                 # each run: its min and max kept
        run = y[j:j + k]
        kept = ye[(xe >= t[j]) & (xe <= t[j + k - 1])]
        assert kept.max() == run.max() and kept.min() == run.min()
    short = np.arange(100.0)
    np.testing.assert_array_equal(envelope(short, short, bins=1000)[1], short)


def test_report_figure_has_no_layout_engine_and_no_pyplot(tmp_path):
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    fig, ax = report_figure(3, 1, sharex=True, title_lines=2)
    assert ax.shape == (3, 1) and fig.get_layout_engine() is None
    assert fig.canvas.manager is None and plt.get_fignums() == before
    ax[0, 0].set_ylabel("a label")
    top = [a.get_position().bounds for a in ax[:, 0]]
    save_figure(fig, tmp_path / "f.png")
    assert [a.get_position().bounds for a in ax[:, 0]] == top    # drawing moved nothing
    assert (tmp_path / "f.png").read_bytes()[:8] == PNG
    assert sum(top[0][1::2]) < 1 - 2 * 0.25 / fig.get_figheight()   # room for two title lines


def test_png_matches_savefig_pixels(tmp_path):
    from PIL import Image

    def build():
        fig, ax = report_figure(1, 1, title_lines=1)
        ax[0, 0].plot([0, 1, 2], [0, 1, 0], label="x")
        ax[0, 0].set_title("t")
        ax[0, 0].legend(loc="upper right")
        return fig
    save_figure(build(), tmp_path / "ours.png")
    build().savefig(tmp_path / "mpl.png", dpi=300)
    ours = np.asarray(Image.open(tmp_path / "ours.png").convert("RGB"))
    theirs = np.asarray(Image.open(tmp_path / "mpl.png").convert("RGB"))
    assert ours.shape == theirs.shape
    assert np.array_equal(ours, theirs)


def test_write_png_decodes_to_the_pixels_with_the_resolution(tmp_path):
    from PIL import Image

    rng = np.random.default_rng(3)
    rgb = np.full((37, 53, 3), 255, np.uint8)
    rgb[5:9] = rng.integers(0, 256, (4, 53, 3), dtype=np.uint8)   # rows unlike the one above
    rgb[:, 40] = (0, 0, 0)
    rgb[-1] = rgb[0] - 1                                            # differences modulo 256
    write_png(rgb, tmp_path / "x.png", 300)
    with Image.open(tmp_path / "x.png") as im:                      # an independent decoder
        assert im.mode == "RGB" and im.info["dpi"] == pytest.approx((300, 300), abs=1e-3)
        assert np.array_equal(np.asarray(im), rgb)
    write_png(rgb[:, ::-1], tmp_path / "view.png", 72)              # a strided view
    assert np.array_equal(np.asarray(Image.open(tmp_path / "view.png")), rgb[:, ::-1])
    for bad in (rgb.astype(float), rgb[:, :, :2], rgb[:0]):
        with pytest.raises(ValueError, match="write_png"):
            write_png(bad, tmp_path / "bad.png", 300)


def test_figure_writer_draws_on_its_threads_and_raises_their_errors(tmp_path):
    threads = set()

    def build():
        threads.add(threading.get_ident())
        fig, ax = report_figure()
        ax[0, 0].plot([0, 1], [1, 0])
        return fig
    with FigureWriter(threads=2) as writer:
        for i in range(4):
            writer.save(build, tmp_path / f"{i}.png")
    assert all((tmp_path / f"{i}.png").read_bytes()[:8] == PNG for i in range(4))
    assert threading.get_ident() not in threads
    with pytest.raises(ValueError, match="Format 'nope' is not supported"):
        with FigureWriter(threads=2) as writer:
            writer.save(build, tmp_path / "x.nope")


def _labels(axis, which="major"):
    """{tick position: its label} of a drawn axis, the positions rounded to 12 digits."""
    ticks = axis.get_major_ticks() if which == "major" else axis.get_minor_ticks()
    return {float(f"{tick.get_loc():.12g}"): tick.label1.get_text() for tick in ticks}


def test_log_axes_are_labelled_in_unicode_at_matplotlibs_ticks():
    fig, ax = report_figure(1, 3, figsize=(15.0, 3.0))
    ax[0, 0].semilogx([1e-3, 1e2], [0.0, 1.0])             # every decade labelled
    ax[0, 1].semilogx([2.0, 7.0], [0.0, 1.0])             # under a decade: minor labels too
    ax[0, 2].plot([0.0, 1.0], [-1e3, 1e3])
    ax[0, 2].set_yscale("symlog", linthresh=10.0)
    fig.canvas.draw()
    mathtext = [(_labels(ax[0, 0].xaxis), _labels(ax[0, 1].xaxis, "minor"),
                 _labels(ax[0, 2].yaxis))]
    unicode_log_labels(*ax.ravel())
    fig.canvas.draw()
    decades, minor, symlog = _labels(ax[0, 0].xaxis), _labels(ax[0, 1].xaxis, "minor"), (
        _labels(ax[0, 2].yaxis))
    assert (decades[1e-3], decades[1.0], decades[100.0]) == (
        "10\u207b\u00b3", "10\u2070", "10\u00b2")             # 10⁻³, 10⁰, 10²
    assert minor[2.0] == "2\u00d710\u2070" and minor[5.0] == ""   # 2×10⁰; 5 not labelled
    assert (symlog[-1000.0], symlog[0.0], symlog[10.0]) == ("\u221210\u00b3", "0", "10\u00b9")
    # the same ticks, and the same of them labelled, as matplotlib's mathtext labels
    for before, after in zip(mathtext[0], (decades, minor, symlog)):
        assert before.keys() == after.keys()
        assert [bool(t) for t in before.values()] == [bool(t) for t in after.values()]
    assert not any("$" in t for labels in (decades, minor, symlog) for t in labels.values())
    copy = pickle.loads(pickle.dumps(fig))                  # a figure with them pickles
    copy.canvas.draw()
    assert _labels(copy.axes[0].xaxis) == decades
    assert ax[0, 0].yaxis.get_major_formatter().__class__.__name__ == "ScalarFormatter"
    for other in ("$x^{2}$", r"$\mathdefault{10^{0.30}}$", "3.5", ""):   # not a power: as is
        assert unicode_tick_label(other) == other


def test_figure_writer_keeps_older_objects_out_of_the_collector_and_collects_new_garbage():
    import gc
    import weakref

    class Node:
        pass

    assert gc.get_freeze_count() == 0
    older = Node()
    older.me = older                                   # a cycle made before the block
    with FigureWriter(threads=1):
        assert gc.get_freeze_count() > 0               # the older objects are frozen
        newer = Node()
        newer.me = newer
        gone = weakref.ref(newer)
        del newer
        gc.collect()
        assert gone() is None                          # garbage made inside is collected
        kept = weakref.ref(older)
        del older
        gc.collect()
        assert kept() is not None                      # a frozen cycle is not
    assert gc.get_freeze_count() == 0                  # undone on leaving
    gc.collect()
    assert kept() is None
    gc.freeze()                                        # something else froze objects first:
    try:
        before = gc.get_freeze_count()
        with pytest.raises(RuntimeError):
            with FigureWriter(threads=1):
                raise RuntimeError("inside")
        # left frozen, also on an error: not unfrozen (0) and frozen no further (a frozen
        # object freed meanwhile by its reference count makes the count smaller, not larger)
        assert 0 < gc.get_freeze_count() <= before
    finally:
        gc.unfreeze()


def test_canudas_original_content_is_the_full_run_without_the_convergence(tmp_path,
                                                                            monkeypatch):
    from matplotlib.mathtext import MathTextParser

    parsed = []
    parse = MathTextParser.parse
    monkeypatch.setattr(MathTextParser, "parse",
                        lambda self, s, *args, **kw: parsed.append(s) or parse(self, s, *args,
                                                                               **kw))
    experiments = c95.write_experiments(tmp_path, settings=c95.WITHOUT_CONVERGENCE)
    assert parsed == []                         # no mathtext: every label is plain text
    assert list(experiments) == [f"E{i}" for i in range(1, 9)]
    for name in experiments:
        assert (tmp_path / f"{name}.png").read_bytes()[:8] == PNG
    assert "convergence" not in experiments["E7"].metrics
    assert "convergence" not in experiments["E8"].metrics
    e7 = c95.e7_pid_hunting()                             # the default: with convergence
    assert "convergence" in e7.metrics
    assert {k: v for k, v in e7.metrics.items() if k != "convergence"} == (
        experiments["E7"].metrics)


def test_paper_table_and_figures_on_one_scenario(tmp_path):
    metrics, runs, files = paper.table_and_figures(tmp_path, scenarios=("A",))
    assert list(metrics) == ["A"] and list(metrics["A"]) == list(paper.VARIANTS)
    assert {law: set(r) for law, r in runs.items()} == {
        law: set(names) for law, names in paper.FIGURE_VARIANTS.items()}
    assert len(files) == 9 and all((tmp_path / f).read_bytes()[:8] == PNG for f in files)
    direct = paper.run(("A",), ("SMC",), progress=False)["A"]["SMC"]
    assert metrics["A"]["SMC"] == direct                   # the same table as run()


def test_canudas_experiments_run_at_once_and_come_back_in_order(monkeypatch, tmp_path):
    import time

    started, seen = [], []
    barrier = threading.Barrier(2, timeout=10)

    def fake(name, delay):
        def run():
            started.append(name)
            if name in ("E8", "E7"):             # the first two must be running together
                barrier.wait()
            time.sleep(delay)
            return c95.Experiment(name, name, {"value": name}, {})
        return run
    monkeypatch.setattr(c95, "EXPERIMENTS", {"E1": fake("E1", 0.0), "E7": fake("E7", 0.05),
                                             "E8": fake("E8", 0.1), "E9": fake("E9", 0.0)})
    metrics = c95._run(False, lambda e: seen.append((e.name, threading.get_ident())))
    assert list(metrics) == ["E1", "E7", "E8", "E9"]           # the order of EXPERIMENTS
    assert metrics["E8"] == {"value": "E8"}
    assert started[:2] in (["E8", "E7"], ["E7", "E8"])         # the longest first
    assert {ident for _, ident in seen} == {threading.get_ident()}
    assert [name for name, _ in seen].index("E7") < [name for name, _ in seen].index("E8")
