"""Long loops in chunks, with an optional tqdm progress bar (imported only when shown)."""

from __future__ import annotations

__all__ = ["chunks"]


def chunks(n: int, progress: bool, desc: str):
    """Yield ``(k0, k1)`` ranges covering ``0..n``: one range, or ~100 behind a progress bar."""
    if not progress:
        yield 0, n
        return
    from tqdm.auto import tqdm

    size = max(1, n // 100)
    with tqdm(total=n, unit="sample", desc=desc) as bar:
        for k0 in range(0, n, size):
            k1 = min(n, k0 + size)
            yield k0, k1
            bar.update(k1 - k0)
