"""Output sets that are all-or-nothing, each with a manifest of how it was made.

An output set is a folder of files one run writes (``metrics.json`` and figures).
:func:`staged` lets the run write into a fresh temporary sibling folder and moves it
into place only when the run has finished, so an interrupted or failed run leaves
the earlier complete set untouched and no half-written one beside it. Each staged
set holds a mark, :data:`MARK`, naming its kind and every file it was written with;
only an empty folder or one holding nothing but the files of an earlier set of the same
kind is replaced, so files a user keeps there (or that ``frictionlab simulate`` added)
are never deleted, and a course is never replaced by a reproduction.
:func:`publish` does the same for a few files written at the end of a run into a
folder that may hold other files (``frictionlab simulate``). Every set's
``metrics.json`` carries a ``"manifest"``: package version, command, parameters,
seeds and date (see docs/errors.md).
"""

from __future__ import annotations

import contextlib
import contextvars
import ctypes
import datetime
import errno
import functools
import glob
import inspect
import json
import math
import os
import pathlib
import shutil
import sys
import tempfile
import time

__all__ = ["manifest", "invocation", "staged", "output_set", "publish", "png_bytes",
           "check_out", "jsonable", "MARK"]

#: The file every staged output set holds: JSON ``{"kind": ..., "files": [...]}``.
MARK = ".frictionlab-output-set"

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
    from . import _backend
    from ._version import __version__

    return {"frictionlab": __version__, "command": _COMMAND.get() or command,
            "parameters": parameters, "seeds": seeds,
            "backend": "kernel" if _backend.HAVE_EXTENSION else "python",
            "python": sys.version.split()[0],
            "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}


def _files(folder: pathlib.Path) -> list:
    """Every file below ``folder`` but the mark (and a mark being written), as sorted
    relative POSIX paths."""
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*")
                  if not p.is_dir()
                  and p.relative_to(folder).as_posix() not in (MARK, f"{MARK}.partial"))


def _check_replaceable(out: pathlib.Path, kind: str) -> None:
    """Refuse to replace a folder that is not empty or a marked ``kind`` set (:data:`MARK`)."""
    if not out.exists():
        return
    if not out.is_dir():
        raise ValueError(f"{out}: exists and is not a directory")
    present = _files(out)
    if not present and not (out / MARK).exists():
        return
    try:
        mark = json.loads((out / MARK).read_text())
        recorded = set(mark["files"]) if mark["kind"] == kind else None
    except (OSError, ValueError, KeyError, TypeError):
        recorded = None
    foreign = [name for name in present if recorded is None or name not in recorded]
    if recorded is None or foreign:
        shown = f" (it holds {foreign[0]})" if foreign else ""
        raise ValueError(f"{out}: not an earlier {kind} output set of frictionlab{shown} and "
                         "would be replaced whole; choose a new or empty folder")


def check_out(out_dir, *, replace: str | None = None, option: str = "") -> pathlib.Path:
    """Fail before a run if ``out_dir`` cannot be written (or replaced whole by a set).

    Parameters
    ----------
    out_dir : str or os.PathLike
        The output folder (it need not exist).
    replace : str, optional
        The kind of a staged set (:func:`staged`) that will replace the folder: it must
        be empty or an earlier set of that kind, and its parent writable. None: files are
        written into the folder (:func:`publish`).
    option : str
        The option that named the folder, put before it in the message (``"--out"``).

    Returns
    -------
    pathlib.Path
        The absolute folder.

    Raises
    ------
    ValueError
        Naming the folder and why it cannot be written.
    """
    out = pathlib.Path(out_dir).absolute()
    label = f"{option} {out}" if option else str(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{label}: exists and is not a directory")
    if replace is not None:
        try:
            _check_replaceable(out, replace)
        except ValueError as exc:
            raise ValueError(f"{option} {exc}" if option else str(exc)) from None
    start = out.parent if replace is not None else out
    existing = next(p for p in (start, *start.parents) if p.exists())
    if not existing.is_dir():
        raise ValueError(f"{label}: {existing} is not a directory")
    try:                                  # a real probe: access() ignores e.g. /proc's rules
        os.rmdir(tempfile.mkdtemp(prefix=".frictionlab-probe-", dir=existing))
    except OSError as exc:
        raise ValueError(f"{label}: cannot write in {existing} "
                         f"({exc.strerror or exc})") from None
    return out


def jsonable(value):
    """Nested data as strict JSON values (one sanitiser for every JSON file written).

    Floats and numpy floats become ``float``, non-finite ones the strings ``"inf"``,
    ``"-inf"``, ``"nan"``; numpy integers and booleans become ``int`` and ``bool``,
    arrays lists, tuples lists, dict keys strings.
    """
    import numpy as np

    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else str(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    return value


@contextlib.contextmanager
def staged(out_dir, kind: str):
    """Yield a temporary sibling folder of ``out_dir``; move it into place on success.

    On any exception (Ctrl-C included) the temporary folder is removed and ``out_dir``
    is left as it was. On success the set gets its mark (:data:`MARK`: ``kind`` and
    the files written) and replaces an earlier ``out_dir`` whole; that folder must be
    empty or hold nothing but the files of an earlier set of the same ``kind`` (else
    ValueError, before anything is written).

    A run killed outright (``kill -9``, a power cut) cannot clean up; the layout is such
    that every moment leaves a state the next run recovers (:func:`_recover`): the
    earlier set is replaced by one atomic exchange of the two folders where the system
    has one (Linux ``renameat2``), so ``out_dir`` always exists; a set being moved into an
    existing empty folder carries its mark first, flagged unfinished, so the next run
    recognises the half set as its own and replaces it.
    """
    out = pathlib.Path(out_dir).absolute()
    _recover(out)
    _check_replaceable(out, kind)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-{os.getpid()}-",
                                        dir=out.parent))
    try:
        yield tmp
        _write_mark(tmp, kind, _files(tmp), complete=True)
        _pause("staged:written")
        _swap_into_place(tmp, out, kind)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _write_mark(folder: pathlib.Path, kind: str, files: list, complete: bool) -> None:
    """Write (or atomically replace) the folder's :data:`MARK`."""
    mark = {"kind": kind, "files": files, **({} if complete else {"complete": False})}
    partial = folder / f"{MARK}.partial"
    partial.write_text(json.dumps(mark, indent=1) + "\n")
    os.replace(partial, folder / MARK)


def _swap_into_place(tmp: pathlib.Path, out: pathlib.Path, kind: str) -> None:
    if not out.exists():
        os.rename(tmp, out)
        return
    if not any(out.iterdir()):            # keep an empty folder itself (a shell's cwd)
        files = json.loads((tmp / MARK).read_text())["files"]
        _write_mark(out, kind, files, complete=False)      # first: the half set is ours
        for name in sorted(p.name for p in tmp.iterdir() if p.name != MARK):
            os.rename(tmp / name, out / name)
            _pause("staged:filling")
        os.replace(tmp / MARK, out / MARK)                # last: the set is complete
        return
    if _exchange(tmp, out):               # one atomic step: `out` is never missing
        _pause("staged:exchanged")
        return                            # the earlier set is in tmp, removed by staged()
    # no atomic exchange here: two renames; a kill between them leaves both sets under
    # their temporary names, and the next run puts the earlier one back (_recover)
    old = out.parent / f".{out.name}.old-{os.getpid()}-{tmp.name.rsplit('-', 1)[-1]}"
    os.rename(out, old)
    _pause("staged:between-renames")
    try:
        os.rename(tmp, out)
    except BaseException:
        os.rename(old, out)
        raise
    shutil.rmtree(old, ignore_errors=True)


def _exchange(a: pathlib.Path, b: pathlib.Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False where the
    system or the file system has no such call (then nothing has changed)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EXDEV):
        return False
    raise OSError(code, os.strerror(code), str(b))


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:               # another user's process
        return True
    return True


def _recover(out: pathlib.Path) -> None:
    """Finish what a killed run of :func:`staged` left for ``out``.

    Its temporary siblings are named ``.NAME.partial-PID-*`` (the new set) and
    ``.NAME.old-PID-*`` (the earlier set, only between the two renames where no atomic
    exchange exists); those of a process that is no longer running are leftovers. If
    ``out`` is missing, a leftover earlier set is put back; then the leftovers are removed.
    """
    if not out.parent.is_dir():
        return
    stale = []
    for path in out.parent.glob(f".{glob.escape(out.name)}.*-*"):
        what, _, rest = path.name[len(out.name) + 2:].partition("-")
        pid = rest.split("-", 1)[0]
        if what in ("partial", "old") and pid.isdigit() and not _alive(int(pid)):
            stale.append((what, path))
    for what, path in stale:
        if what == "old" and not out.exists():
            os.rename(path, out)
        else:
            shutil.rmtree(path, ignore_errors=True)


def _pause(point: str) -> None:
    """A test hook: with ``FRICTIONLAB_PAUSE_AT=point`` set, say so on stderr and wait to be
    killed there (tests/test_output_sets.py kills the process at each point of the swap)."""
    if os.environ.get("FRICTIONLAB_PAUSE_AT") == point:
        print(f"frictionlab: paused at {point}", file=sys.stderr, flush=True)
        while True:
            time.sleep(3600)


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
            with staged(out_dir, "reproduce") as tmp:
                metrics = func(tmp, *args, **kwargs)
                _add_manifest(tmp, metrics, manifest(f"{func.__module__}.{func.__name__}"
                                                     f"(out_dir, {call})", parameters,
                                                     seeds(metrics) if callable(seeds)
                                                     else dict(seeds or {})))
            return metrics
        return run
    return wrap


def png_bytes(fig, dpi: float) -> bytes:
    """``fig`` (a pyplot figure) rendered as PNG bytes at ``dpi``, for :func:`publish`; the
    figure is closed. The package's one PNG encoder writes them
    (:func:`frictionlab._png.figure_png`: the same pixels as ``savefig``)."""
    import matplotlib.pyplot as plt

    from . import _png

    try:
        return _png.figure_png(fig, dpi)
    finally:
        plt.close(fig)


def publish(out_dir, files: dict) -> None:
    """Write ``{name: bytes}`` into ``out_dir``, every file complete or none replaced.

    All files are written beside their targets first; only then are they renamed into
    place, so an interruption leaves the earlier set whole (the renames are the only
    window). A folder where one of the files goes is an error (IsADirectoryError) before
    anything is renamed. Other files in ``out_dir`` are kept.
    """
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in files:                    # a folder in a file's place: refuse before any rename
        if (out / name).is_dir() and not (out / name).is_symlink():
            raise IsADirectoryError(errno.EISDIR, f"{out / name} is a directory, not a file")
    partials = {name: out / f".{name}.partial" for name in files}
    try:
        for name, data in files.items():
            partials[name].write_bytes(data)
        for name, partial in partials.items():
            os.replace(partial, out / name)
    finally:
        for partial in partials.values():
            partial.unlink(missing_ok=True)
