"""Long loops in chunks, with an optional tqdm progress bar (imported only when shown)."""

from __future__ import annotations

__all__ = ["chunks"]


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
