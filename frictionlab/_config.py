"""``show_config()``: which backend is in use, and the versions around it."""

from __future__ import annotations

import sys

__all__ = ["show_config", "config"]


def config() -> dict:
    """The backend and versions as a dict (what :func:`show_config` prints)."""
    import platform
    from importlib import metadata

    from . import _backend
    from ._version import __version__

    info = {"frictionlab": __version__,
            "backend": "compiled Cython kernels" if _backend.HAVE_EXTENSION
            else f"Python twins: {_backend.FALLBACK_REASON}",
            "engine": getattr(_backend.engine, "__file__", None),
            "batch kernel": _batch_kernel(),
            "python": sys.version.split()[0], "platform": platform.platform()}
    for dist in ("numpy", "scipy", "matplotlib", "cython", "control", "tqdm"):
        try:
            info[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            info[dist] = "not installed"
    return info


def _batch_kernel() -> str:
    from . import _backend
    from ._kernels import levels

    b = levels.build_info(_backend.HAVE_EXTENSION)
    if "isa" not in b:
        return b["batch_kernel"]
    return (f"{b['isa']} ({b['reason']}; built: {', '.join(b['built'])}; this CPU runs: "
            f"{', '.join(b['supported'])}), vector exp {'yes' if b['vector_exp'] else 'no'}, "
            f"{b['block_lanes']} lanes per block")


def show_config() -> None:
    """Print which backend is in use and the versions of the dependencies."""
    for key, value in config().items():
        print(f"{key:>12}: {value}")
