"""Saving the reproductions' figures: one format option for all of them."""

from __future__ import annotations

__all__ = ["FORMATS", "PNG_DPI", "check_format", "save_figure"]

#: Figure formats ``reproduce`` writes.
FORMATS = ("png", "svg", "pdf")
#: Resolution of PNG figures, dots per inch (print resolution).
PNG_DPI = 300


def check_format(fmt: str) -> str:
    """``fmt`` if it is one of :data:`FORMATS`, else ValueError."""
    if fmt not in FORMATS:
        raise ValueError(f"figure format {fmt!r}: choose one of {', '.join(FORMATS)}")
    return fmt


def save_figure(fig, path) -> None:
    """Write ``fig`` to ``path`` (format from the suffix; PNG at :data:`PNG_DPI`) and close it."""
    import matplotlib.pyplot as plt

    try:
        fig.savefig(path, dpi=PNG_DPI)
    finally:
        plt.close(fig)
