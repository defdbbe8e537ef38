"""Build and call the plain-C reference loop (``reference_loop.c``) through ctypes.

The C file is compiled at benchmark time with the system C compiler into a
temporary directory (``cc -O2 -shared -fPIC -ffp-contract=off``; the last flag
keeps the compiler from fusing a*b+c into an FMA, so the C loop does the same
IEEE operations as docs/benchmarks.md, the kernel and the Python twin). When no compiler
is found, :func:`build` returns ``None`` and says why.
"""

from __future__ import annotations

import array
import ctypes
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from .workload import GAINS, M, N, PARAM_ORDER, SET1, T

__all__ = ["SOURCE", "find_compiler", "build", "CReference"]

SOURCE = Path(__file__).with_name("reference_loop.c")
BASE_FLAGS = ["-O2", "-shared", "-fPIC"]
EXTRA_FLAGS = ["-ffp-contract=off"]


def find_compiler() -> str | None:
    """The system C compiler: $CC, else cc, gcc, clang on PATH; None if there is none."""
    candidates = [os.environ["CC"].split()[0]] if os.environ.get("CC") else []
    for name in candidates + ["cc", "gcc", "clang"]:
        path = shutil.which(name)
        if path:
            return path
    return None


def _compiler_version(cc: str) -> str:
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30)
        return out.stdout.splitlines()[0] if out.stdout else ""
    except (OSError, subprocess.SubprocessError):
        return ""


class CReference:
    """The compiled C reference: ``run(n)`` → (θ array, u array)."""

    def __init__(self, lib_path: str, cc: str, flags: list, build_s: float, tmpdir):
        self.lib_path = lib_path
        self.cc = cc
        self.flags = flags
        self.build_s = build_s
        self._tmpdir = tmpdir           # keeps the directory alive as long as the object
        self._lib = ctypes.CDLL(lib_path)
        dp = ctypes.POINTER(ctypes.c_double)
        f = self._lib.fl_reference_run
        f.argtypes = [dp, dp, ctypes.c_double, ctypes.c_double, ctypes.c_double,
                      ctypes.c_double, ctypes.c_long, ctypes.c_int, dp, dp, dp, dp]
        f.restype = ctypes.c_int
        self._run = f
        g = self._lib.fl_reference_open_loop
        g.argtypes = [dp, ctypes.c_double, ctypes.c_long, ctypes.c_int, dp, dp, dp]
        g.restype = ctypes.c_int
        self._open_loop = g
        self._dp = dp
        self.set_params()

    def set_params(self, params: dict | None = None, nominal: dict | None = None,
                   gains: dict | None = None) -> None:
        """Plant, controller-nominal parameters and gains (default: set 1)."""
        p = SET1 if params is None else params
        c = p if nominal is None else nominal
        self._plant = (ctypes.c_double * 7)(*[p[k] for k in PARAM_ORDER])
        self._nominal = (ctypes.c_double * 7)(*[c[k] for k in PARAM_ORDER])
        self._gains = dict(GAINS if gains is None else gains)
        self._x0 = (ctypes.c_double * 3)(0.0, 0.0, 0.0)

    def _ptr(self, buf):
        return ctypes.cast(ctypes.c_void_p(buf.buffer_info()[0]), self._dp)

    def run(self, n: int = N, Ts: float = T, substeps: int = M, states: bool = False):
        """One closed-loop run: returns (θ_0..θ_n, u_0..u_{n-1}[, states]) as array.array."""
        theta = array.array("d", bytes(8 * (n + 1)))
        u = array.array("d", bytes(8 * n))
        st = array.array("d", bytes(8 * 3 * (n + 1))) if states else None
        g = self._gains
        rc = self._run(self._plant, self._nominal, g["k1"], g["alpha"], g["umax"], Ts, n,
                       substeps, self._x0, self._ptr(theta), self._ptr(u),
                       self._ptr(st) if st is not None else None)
        if rc != 0:
            raise RuntimeError(f"fl_reference_run returned {rc}")
        return (theta, u, st) if states else (theta, u)

    def open_loop(self, u_seq, Ts: float = T, substeps: int = M, x0=(0.0, 0.0, 0.0)):
        """The plant alone under a ZOH input sequence: states (θ, ω, z) at every sample."""
        u_arr = array.array("d", u_seq)
        n = len(u_arr)
        st = array.array("d", bytes(8 * 3 * (n + 1)))
        x = (ctypes.c_double * 3)(*x0)
        rc = self._open_loop(self._plant, Ts, n, substeps, x, self._ptr(u_arr), self._ptr(st))
        if rc != 0:
            raise RuntimeError(f"fl_reference_open_loop returned {rc}")
        return st


def _compile(cc: str, source: Path, flags: list, drop_on_failure=()):
    """Compile ``source`` into a shared library in a temporary directory.

    Returns ``((library, flags, command, build_s, tmpdir), None)`` or ``(None, reason)``;
    when the build fails and some of ``drop_on_failure`` are among the flags, it is tried
    once more without them (a compiler that lacks them).
    """
    import time

    tmp = tempfile.TemporaryDirectory(prefix="frictionlab-bench-")
    lib = os.path.join(tmp.name, source.stem + (".dylib" if sys.platform == "darwin" else ".so"))
    t0 = time.perf_counter()
    try:
        cmd = [cc, *flags, "-o", lib, str(source), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        if proc.returncode != 0 and any(f in flags for f in drop_on_failure):
            flags = [f for f in flags if f not in drop_on_failure]
            cmd = [cc, *flags, "-o", lib, str(source), "-lm"]
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.SubprocessError) as exc:
        tmp.cleanup()
        return None, f"C compiler failed to run: {exc}"
    if proc.returncode != 0:
        tmp.cleanup()
        return None, f"C build failed ({' '.join(cmd)}): {proc.stderr.strip()[:500]}"
    return (lib, flags, " ".join(cmd), time.perf_counter() - t0, tmp), None


def build(cc: str | None = None, flags: list | None = None):
    """Compile ``reference_loop.c`` into a temporary directory.

    Returns ``(CReference, None)`` or ``(None, reason)`` when there is no
    compiler or the build fails.
    """

    cc = cc or find_compiler()
    if cc is None:
        return None, "no C compiler found (tried $CC, cc, gcc, clang)"
    if not SOURCE.exists():
        return None, f"C source not found: {SOURCE}"
    if flags is None:
        flags = BASE_FLAGS + EXTRA_FLAGS
    built, reason = _compile(cc, SOURCE, flags, drop_on_failure=EXTRA_FLAGS)
    if built is None:
        return None, reason
    lib, flags, command, build_s, tmp = built
    ref = CReference(lib, cc, flags, build_s, tmp)
    ref.compiler_version = _compiler_version(cc)
    ref.command = command
    return ref, None


BATCH_SOURCE = Path(__file__).with_name("batch_reference.c")


class CBatchReference:
    """The compiled SIMD batch reference: ``run(plants, nominal)`` → (n, 4) metrics."""

    def __init__(self, lib_path: str, command: str, build_s: float, tmpdir):
        self.command, self.build_s, self._tmpdir = command, build_s, tmpdir
        self._lib = ctypes.CDLL(lib_path)
        dp = ctypes.POINTER(ctypes.c_double)
        f = self._lib.fl_batch_run
        f.argtypes = [dp, dp, ctypes.c_double, ctypes.c_double, ctypes.c_double,
                      ctypes.c_double, ctypes.c_long, ctypes.c_int, ctypes.c_long, dp]
        f.restype = ctypes.c_int
        self._run = f

    def run(self, plants, nominal: dict | None = None, n: int = N, Ts: float = T,
            substeps: int = M):
        """plants: (n_sims, 7) float64 array in PARAM_ORDER; returns (n_sims, 4):
        θ(end), max |e_k|, rms e_k, finite flag."""
        import numpy as np

        plants = np.ascontiguousarray(plants, dtype=np.float64)
        if plants.ndim != 2 or plants.shape[1] != len(PARAM_ORDER):
            raise ValueError(f"plants: shape {plants.shape}, expected (n, {len(PARAM_ORDER)})")
        c = SET1 if nominal is None else nominal
        nom = np.array([c[k] for k in PARAM_ORDER])
        out = np.zeros((plants.shape[0], 4))
        dp = ctypes.POINTER(ctypes.c_double)
        g = GAINS
        rc = self._run(plants.ctypes.data_as(dp), nom.ctypes.data_as(dp), g["k1"], g["alpha"],
                       g["umax"], Ts, n, substeps, plants.shape[0], out.ctypes.data_as(dp))
        if rc != 0:
            raise RuntimeError(f"fl_batch_run returned {rc}")
        return out


def build_batch(isa: str | None = None, vector_exp: bool = True, cc: str | None = None,
                block: int = 16):
    """Compile ``batch_reference.c`` with the batch kernel's flags (same ISA level, vector
    exp, no -ffast-math, ``block`` simulations per block). Returns ``(CBatchReference,
    None)`` or ``(None, reason)``."""

    cc = cc or find_compiler()
    if cc is None:
        return None, "no C compiler found (tried $CC, cc, gcc, clang)"
    flags = ["-std=c99", "-O3", "-shared", "-fPIC", "-fopenmp-simd", "-fno-math-errno",
             "-fno-trapping-math", "-ffp-contract=off", f"-DFL_VECTOR_EXP={int(vector_exp)}",
             f"-DFL_BLOCK={int(block)}"]
    if isa and isa != "generic":
        flags.append(f"-march={isa}")
    built, reason = _compile(cc, BATCH_SOURCE, flags)
    if built is None:
        return None, reason
    lib, _, command, build_s, tmp = built
    return CBatchReference(lib, command, build_s, tmp), None
