"""The package's version, read from its one source: the ``VERSION`` file beside this module.

``meson.build`` reads the same file (``project(version: files(...))``) and the wheel's
metadata takes it from there, so the version is written once (docs/install.md).
"""

import importlib.resources

__all__ = ["__version__"]

__version__ = (importlib.resources.files(__package__) / "VERSION").read_text(
    encoding="ascii").strip()
