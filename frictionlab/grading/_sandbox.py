"""Sealed runs: each submission's kernel in its own folder, namespaces and limits.

The grading command (:mod:`frictionlab.grading.grade`) starts every submission's kernel
through this module, run as a script (``python -I _sandbox.py ... -- KERNEL-COMMAND``),
which becomes the kernel's parent and, where it can, PID 1 of a new PID namespace.
What is enforced depends on the machine (``docs/grading.md``, *Sealed runs*):

``namespaces`` (Linux with ``unshare``; as root, or as a normal user where unprivileged
user namespaces are allowed)
    new PID, mount, network, IPC and UTS namespaces: the kernel sees only its own
    processes, cannot signal the grader or anything outside, has no network but the
    loopback device, and every file system is read-only to it but its own folder; the
    folders of the submissions and of ``--out`` are hidden under empty read-only
    ``tmpfs``. It runs with no capabilities (so it cannot undo a mount) and
    ``no_new_privs``. When the kernel ends, or the grader ends its turn, PID 1 exits
    and the kernel (Linux) kills every process left in the namespace, however it
    detached.
``subreaper`` (Linux without usable namespaces)
    this process is a child subreaper (``prctl(PR_SET_CHILD_SUBREAPER)``): whatever the
    kernel starts, detached or not, is re-parented to it and killed when the kernel
    ends. Files and signals are not sealed.
``session`` (elsewhere)
    the kernel runs in a new session whose process group is killed when it ends.

In every mode the kernel starts in a new session, in its own folder, under resource
limits (:data:`LIMITS`). This file imports only the standard library at module level, so
it runs as a script without the package.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys

#: Resource limits of a submission's kernel and of each process it starts.
LIMITS = {"RLIMIT_AS": 4 << 30,          # address space, bytes
          "RLIMIT_CPU": 1800,            # CPU time, s
          "RLIMIT_FSIZE": 256 << 20,     # size of a file written, bytes
          "RLIMIT_CORE": 0}              # no core dumps
#: Processes (threads count) the kernel may add to those its user already runs.
EXTRA_PROCESSES = 256

_MS_RDONLY, _MS_NOSUID, _MS_NODEV, _MS_NOEXEC = 1, 2, 4, 8
_MS_REMOUNT, _MS_BIND, _MS_REC = 32, 4096, 16384
_MS_NOATIME, _MS_NODIRATIME, _MS_RELATIME, _MS_STRICTATIME = 1024, 2048, 1 << 21, 1 << 24
_KEPT = {"nosuid": _MS_NOSUID, "nodev": _MS_NODEV, "noexec": _MS_NOEXEC,
         "noatime": _MS_NOATIME, "nodiratime": _MS_NODIRATIME, "relatime": _MS_RELATIME,
         "strictatime": _MS_STRICTATIME}
_PR_CAPBSET_DROP, _PR_SET_CHILD_SUBREAPER, _PR_SET_NO_NEW_PRIVS = 24, 36, 38


def _libc():
    return ctypes.CDLL(None, use_errno=True)


def _mount(libc, source, target, fstype, flags, data=None) -> None:
    args = [None if a is None else os.fsencode(a) for a in (source, target, fstype, data)]
    if libc.mount(*args[:3], ctypes.c_ulong(flags), args[3]) != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"mount {target}: {os.strerror(err)}")


def _mounts():
    """(mount point, per-mount flags to keep) of /proc/self/mountinfo, outermost first."""
    out = []
    with open("/proc/self/mountinfo", encoding="utf-8") as fh:
        for line in fh:
            fields = line.split()
            point = fields[4].encode().decode("unicode_escape")        # \040 is a space
            flags = 0
            for opt in fields[5].split(","):
                flags |= _KEPT.get(opt, 0)
            out.append((point, flags))
    return out


def _seal_filesystem(libc, folder: str, hide) -> None:
    """Hide ``hide`` under empty tmpfs, keep ``folder`` writable, the rest read-only."""
    for path in hide:
        _mount(libc, "tmpfs", path, "tmpfs", _MS_RDONLY | _MS_NOSUID | _MS_NODEV, "size=4k")
    _mount(libc, folder, folder, None, _MS_BIND | _MS_REC)
    for point, flags in _mounts():
        if point == folder or point == "/dev" or point.startswith(("/proc", "/sys")):
            continue
        try:
            _mount(libc, None, point, None, _MS_REMOUNT | _MS_BIND | _MS_RDONLY | flags)
        except OSError:
            if point == "/":
                raise
            # a mount hidden by another one (or under a hidden folder) cannot be reached


def _drop_privileges(libc) -> None:
    """No capability after exec (an empty bounding set), and no way to gain one."""
    for cap in range(64):
        if libc.prctl(_PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
            break                                     # past the last capability
    if libc.prctl(_PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_NO_NEW_PRIVS) failed")


def _limit(processes: int) -> None:
    """Set :data:`LIMITS` (and the process count); a limit the system lacks is skipped."""
    import resource

    limits = dict(LIMITS, **({"RLIMIT_NPROC": processes} if processes > 0 else {}))
    for name, value in limits.items():
        which = getattr(resource, name, None)
        if which is None:
            continue
        hard = resource.getrlimit(which)[1]
        value = value if hard == resource.RLIM_INFINITY else min(value, hard)
        try:
            resource.setrlimit(which, (value, value))
        except (ValueError, OSError):        # e.g. RLIMIT_AS on macOS: best effort there
            if sys.platform.startswith("linux"):
                raise


def _children() -> list:
    pids = []
    try:
        for task in os.listdir("/proc/self/task"):
            with open(f"/proc/self/task/{task}/children", encoding="ascii") as fh:
                pids += [int(p) for p in fh.read().split()]
    except OSError:
        pass
    return pids


def _kill_descendants(kernel_pid: int) -> None:
    """Kill and reap every process below this one (they are re-parented to it)."""
    for target in (-kernel_pid, kernel_pid):        # the kernel's session first
        try:
            os.kill(target, signal.SIGKILL)
        except OSError:
            pass
    while True:
        for pid in _children():
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        try:
            os.waitpid(-1, 0)
        except ChildProcessError:
            if not _children():
                return


def launch(argv) -> int:
    """``--mode M --folder DIR [--hide DIR]... [--processes N] -- COMMAND...``: run it sealed."""
    split = argv.index("--")
    options, command = argv[:split], argv[split + 1:]
    mode, folder, hide, processes = "session", None, [], 0
    for key, value in zip(options[::2], options[1::2]):
        if key == "--mode":
            mode = value
        elif key == "--folder":
            folder = value
        elif key == "--hide":
            hide.append(value)
        elif key == "--processes":
            processes = int(value)
    libc = _libc() if mode in ("namespaces", "subreaper") else None
    if mode == "namespaces":
        _seal_filesystem(libc, folder, hide)
    elif mode == "subreaper" and libc.prctl(_PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_CHILD_SUBREAPER) failed")
    pid = os.fork()
    if pid == 0:
        try:
            os.setsid()
            os.chdir(folder)
            _limit(processes)
            if mode == "namespaces":
                _drop_privileges(libc)
            env = dict(os.environ)
            env.pop("JPY_PARENT_PID", None)      # ipykernel would poll a parent it cannot see
            quiet = os.open(os.devnull, os.O_RDWR)   # the kernel talks over its sockets only,
            for fd in (0, 1, 2):                     # never on the grader's terminal
                os.dup2(quiet, fd)
            os.execvpe(command[0], command, env)
        except BaseException as exc:
            print(f"frictionlab sandbox: cannot start the kernel: {exc}", file=sys.stderr)
        finally:
            os._exit(127)
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, lambda *_: (_kill_descendants(pid), os._exit(1)))
    status = 0
    while True:
        try:
            done, status = os.waitpid(-1, 0)
        except ChildProcessError:
            break
        if done == pid:
            break
    _kill_descendants(pid)
    return os.waitstatus_to_exitcode(status) if status else 0


# -- the grader's side ------------------------------------------------------------------------

_UNSHARE = ["--fork", "--pid", "--mount-proc", "--kill-child", "--net", "--ipc", "--uts"]
_MODE = []


def _namespaces_prefix() -> list:
    user = [] if os.geteuid() == 0 else ["--user", "--map-root-user"]
    return ["unshare", *user, *_UNSHARE]


def mode() -> str:
    """How this machine seals a run: ``"namespaces"``, ``"subreaper"`` or ``"session"``.

    Tried once per process: a kernel-less sealed run of ``python -c pass`` in namespaces
    (``unshare``, util-linux), else the subreaper where ``prctl`` exists (Linux).
    """
    if not _MODE:
        import shutil
        import subprocess
        import tempfile

        found = "session"
        if sys.platform.startswith("linux"):
            found = "subreaper"
            if shutil.which("unshare"):
                with tempfile.TemporaryDirectory(prefix="frictionlab-probe-") as folder:
                    try:
                        ok = subprocess.run(
                            [*_namespaces_prefix(), sys.executable, "-I", __file__, "--mode",
                             "namespaces", "--folder", folder, "--", sys.executable, "-I",
                             "-c", "pass"], capture_output=True, timeout=60).returncode == 0
                    except (OSError, subprocess.SubprocessError):
                        ok = False
                found = "namespaces" if ok else found
        _MODE.append(found)
    return _MODE[0]


def _processes_of_user() -> int:
    """Processes and threads of this user now (what RLIMIT_NPROC counts)."""
    uid, count = os.getuid(), 0
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/status", encoding="ascii", errors="replace") as fh:
                    status = dict(line.split(":", 1) for line in fh if ":" in line)
            except OSError:
                continue
            if int(status.get("Uid", "-1").split()[0]) == uid:
                count += int(status.get("Threads", "1"))
    return count


def sealed_prefix(folder: str, hide=()) -> list:
    """The command that runs a kernel command sealed in ``folder`` (prepend it).

    ``hide``: folders the kernel must not see (those of the submissions and of the scores),
    but for one that holds ``folder``, the Python installation, the package or a folder of
    ``sys.path``.
    """
    how = mode()
    prefix = _namespaces_prefix() if how == "namespaces" else []
    prefix += [sys.executable, "-I", os.path.abspath(__file__), "--mode", how,
               "--folder", folder]
    if how == "namespaces":
        needed = [os.path.realpath(p) for p in (folder, sys.prefix, os.path.dirname(__file__),
                                                 os.path.dirname(os.__file__), *sys.path) if p]
        for path in sorted({os.path.realpath(p) for p in hide}):
            if os.path.isdir(path) and not any(os.path.commonpath([path, n]) == path
                                               for n in needed):
                prefix += ["--hide", path]
    if how != "session":
        prefix += ["--processes", str(_processes_of_user() + EXTRA_PROCESSES)]
    return prefix + ["--"]


def kernel_manager(folder: str, hide=()):
    """A Jupyter kernel manager whose kernel runs sealed in ``folder``.

    The kernel talks to the grader over Unix sockets in ``folder`` (it has no network);
    its connection file is there too.
    """
    from jupyter_client.manager import AsyncKernelManager

    prefix = sealed_prefix(folder, hide)

    class SealedKernelManager(AsyncKernelManager):
        def format_kernel_cmd(self, extra_arguments=None):
            return prefix + super().format_kernel_cmd(extra_arguments)

        async def _async_launch_kernel(self, kernel_cmd, **kw):
            await super()._async_launch_kernel(kernel_cmd, **kw)
            self.sealed_process = self.provisioner.process

    return SealedKernelManager(kernel_name="python3", transport="ipc",
                               ip=os.path.join(folder, ".kernel"),
                               connection_file=os.path.join(folder, ".kernel.json"))



def end(km, grace: float = 5.0) -> None:
    """End a sealed kernel's turn: its launcher and everything below it are dead on return.

    With namespaces the launcher is killed: ``unshare --kill-child`` kills PID 1, and the
    end of PID 1 is the end of every process in the namespace. Otherwise the launcher is
    asked first (SIGTERM: it kills every descendant), and killed after ``grace`` s.
    """
    import subprocess

    process = getattr(km, "sealed_process", None)
    if process is None:
        return
    if process.poll() is None:
        if mode() == "namespaces":
            process.kill()
        else:
            process.terminate()
        try:
            process.wait(grace)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()

if __name__ == "__main__":
    sys.exit(launch(sys.argv[1:]))
