"""Output sets that are all-or-nothing, each with a manifest of how it was made.

An output set is a folder of files one run writes (``metrics.json`` and figures).
:func:`staged` lets the run write into a fresh temporary sibling folder and moves it
into place only when the run has finished, so an interrupted or failed run leaves
the earlier complete set untouched and no half-written one beside it.
:func:`publish` does the same for a few files written at the end of a run into a
folder that may hold other files (``frictionlab simulate``). Every set's
``metrics.json`` carries a ``"manifest"``: package version, command, parameters,
seeds and date (see docs/errors.md).
"""

from __future__ import annotations

import contextlib
import contextvars
import datetime
import functools
import inspect
import json
import os
import pathlib
import shutil
import sys
import tempfile

__all__ = ["manifest", "invocation", "staged", "output_set", "publish"]

_COMMAND = contextvars.ContextVar("frictionlab_command", default=None)


@contextlib.contextmanager
def invocation(command: str):
    """Record ``command`` (a command line) as the command of the manifests written inside."""
    token = _COMMAND.set(command)
    try:
        yield
    finally:
        _COMMAND.reset(token)


def manifest(command: str, parameters: dict, seeds: dict) -> dict:
    """How an output set was made.

    Parameters
    ----------
    command : str
        The Python call; replaced by the command line when run from the CLI.
    parameters : dict
        The options of the run (plain JSON values).
    seeds : dict
        The seeds of every random draw, by name (empty: the run draws none).
    """
    from . import __version__, _backend

    return {"frictionlab": __version__, "command": _COMMAND.get() or command,
            "parameters": parameters, "seeds": seeds,
            "backend": "kernel" if _backend.HAVE_EXTENSION else "python",
            "python": sys.version.split()[0],
            "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}


def _check_replaceable(out: pathlib.Path, marker: str) -> None:
    """Refuse to replace a folder that is not an earlier output set (or empty)."""
    if not out.exists():
        return
    if not out.is_dir():
        raise ValueError(f"{out}: exists and is not a directory")
    if any(out.iterdir()) and not (out / marker).is_file():
        raise ValueError(f"{out}: a non-empty folder without {marker} is not an output set "
                         "of frictionlab and would be replaced whole; choose a new or empty "
                         "folder")


@contextlib.contextmanager
def staged(out_dir, marker: str = "metrics.json"):
    """Yield a temporary sibling folder of ``out_dir``; move it into place on success.

    On any exception (Ctrl-C included) the temporary folder is removed and ``out_dir``
    is left as it was. On success an earlier ``out_dir`` is replaced whole (it must be
    empty or an earlier output set, i.e. hold the file ``marker``).
    """
    out = pathlib.Path(out_dir).absolute()
    _check_replaceable(out, marker)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    try:
        yield tmp
        _swap_into_place(tmp, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _swap_into_place(tmp: pathlib.Path, out: pathlib.Path) -> None:
    if not out.exists():
        os.rename(tmp, out)
        return
    old = pathlib.Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
    os.rename(out, old / out.name)          # two renames: the only window without a set
    try:
        os.rename(tmp, out)
    except BaseException:
        os.rename(old / out.name, out)
        raise
    finally:
        shutil.rmtree(old, ignore_errors=True)


def _add_manifest(folder: pathlib.Path, metrics, entry: dict) -> None:
    """Put the manifest into ``folder/metrics.json`` (and into the returned ``metrics``)."""
    if isinstance(metrics, dict):
        metrics["manifest"] = entry
    path = folder / "metrics.json"
    data = json.loads(path.read_text()) if path.exists() else {}
    if isinstance(data, dict):
        data["manifest"] = entry
    path.write_text(json.dumps(data, indent=2, default=str) + "\n")


def output_set(seeds: dict | None = None):
    """Decorate ``reproduce(out_dir, **options) -> metrics`` to write a staged output set.

    The function writes into a temporary folder (:func:`staged`); its options (all but
    ``progress``) and ``seeds`` (a dict, or ``seeds(metrics) -> dict`` when the seeds
    depend on the options) make the manifest added to ``metrics.json`` and to the
    returned metrics.
    """
    def wrap(func):
        signature = inspect.signature(func)
        first = next(iter(signature.parameters))

        @functools.wraps(func)
        def run(out_dir, *args, **kwargs):
            bound = signature.bind(out_dir, *args, **kwargs)
            bound.apply_defaults()
            parameters = {k: v for k, v in bound.arguments.items()
                          if k not in (first, "progress")}
            call = ", ".join(f"{k}={v!r}" for k, v in parameters.items())
            with staged(out_dir) as tmp:
                metrics = func(tmp, *args, **kwargs)
                _add_manifest(tmp, metrics, manifest(f"{func.__module__}.{func.__name__}"
                                                     f"(out_dir, {call})", parameters,
                                                     seeds(metrics) if callable(seeds)
                                                     else dict(seeds or {})))
            return metrics
        return run
    return wrap


def publish(out_dir, files: dict) -> None:
    """Write ``{name: bytes}`` into ``out_dir``, every file complete or none replaced.

    All files are written beside their targets first; only then are they renamed into
    place, so an interruption leaves the earlier set whole (the renames are the only
    window). Other files in ``out_dir`` are kept.
    """
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    partials = {name: out / f".{name}.partial" for name in files}
    try:
        for name, data in files.items():
            partials[name].write_bytes(data)
        for name, partial in partials.items():
            os.replace(partial, out / name)
    finally:
        for partial in partials.values():
            partial.unlink(missing_ok=True)
