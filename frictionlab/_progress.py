"""Progress bars (tqdm, imported only when shown): long loops in chunks, and one labelled bar
over the runs of a stage that may span several batches."""

from __future__ import annotations

import contextlib

__all__ = ["chunks", "Stage", "stage_of"]


def chunks(n: int, progress: bool, desc: str):
    """Yield ``(k0, k1)`` ranges covering ``0..n``: one range, or ~100 behind a progress bar.

    Close the generator when leaving early (``contextlib.closing``) so the bar is cleared
    at once rather than when the generator is collected.
    """
    if not progress:
        yield 0, n
        return
    from tqdm.auto import tqdm

    size = max(1, n // 100)
    with tqdm(total=n, unit="sample", desc=desc) as bar:
        try:
            for k0 in range(0, n, size):
                k1 = min(n, k0 + size)
                yield k0, k1
                bar.update(k1 - k0)
        except BaseException:   # closed early (an error, Ctrl-C): the bar clears its line,
            bar.leave = False   # so an error message below it stands alone
            raise


class Stage:
    """One labelled bar over the runs of a stage (``enabled=False``: no bar, the calls do
    nothing), fed by any number of batches, from any thread.

    A batch announces its runs (:meth:`expect`, which grows the bar's total) and reports
    them as they finish (:meth:`advance`, the ``progress`` callable of
    :func:`frictionlab.simulate_batch`). :meth:`close` (or leaving the ``with`` block)
    ends the bar.
    """

    def __init__(self, desc: str, enabled: bool = True):
        self.desc = desc
        self._bar = None
        if enabled:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=0, unit="run", desc=desc)

    @property
    def enabled(self) -> bool:
        return self._bar is not None

    def expect(self, n: int) -> None:
        """n more runs to come."""
        if self._bar is not None:
            self._bar.total += n
            self._bar.refresh()

    def advance(self, n: int) -> None:
        """n runs done."""
        if self._bar is not None:
            self._bar.update(n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def stage_of(progress, desc: str):
    """``progress`` itself when it is a :class:`Stage` (left open: its owner closes it), else
    a new Stage labelled ``desc``, shown when ``progress`` is true (closed by the ``with``)."""
    if isinstance(progress, Stage):
        return contextlib.nullcontext(progress)
    return Stage(desc, bool(progress))
