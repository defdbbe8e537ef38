"""LuGre's bristle state z along a prescribed velocity (no mass): E1–E3 and the LuGre explorer.

z is advanced by exact steps with the velocity frozen over each step
(:func:`frictionlab.friction.z_exact_step`, docs/integrator.md §e.1 step 1) in the
compiled engine (``_engine.lugre_velocity_path``, free of the GIL); without the compiled
kernels the same steps run in Python, on the same functions.
"""

from __future__ import annotations

import numpy as np

from .. import _backend
from ..friction import lugre_force, z_exact_step

__all__ = ["velocity_path"]


def velocity_path(p, v_step, h: float, z0: float = 0.0, v_force=None):
    """z on the grid t_j = j·h, and optionally the friction force F there.

    Parameters
    ----------
    p : LuGreParams
    v_step : array_like
        The velocity held over step j, j = 0 … n − 1 (m/s or rad/s).
    h : float
        Step, s (> 0).
    z0 : float
        z at t = 0.
    v_force : array_like, optional
        The velocity at the grid points t_0 … t_n, for ``F_j = lugre_force(v_force[j], z_j)``
        (paper eq. (5)).

    Returns
    -------
    numpy.ndarray or (numpy.ndarray, numpy.ndarray)
        z_0 … z_n, and F_0 … F_n when ``v_force`` is given. ValueError for a non-finite
        velocity, h ≤ 0 or v_force of the wrong length.
    """
    if _backend.HAVE_EXTENSION:
        friction = (p.sigma0, p.sigma1, p.sigma2, p.Fc, p.Fs, p.vs)
        out = _backend.engine.lugre_velocity_path(friction, _doubles(v_step), h, z0,
                                                  None if v_force is None else _doubles(v_force))
        return tuple(map(np.asarray, out)) if v_force is not None else np.asarray(out)
    return _python_path(p, v_step, h, z0, v_force)


def _doubles(v):
    return np.ascontiguousarray(v, dtype=float) if isinstance(v, np.ndarray) else v


def _python_path(p, v_step, h, z0, v_force):
    """The same steps in Python (the fallback without compiled kernels)."""
    v_step = np.asarray(v_step, dtype=float)
    if not (h > 0 and np.isfinite(h)) or not np.all(np.isfinite(v_step)):
        raise ValueError(f"velocity_path: h = {h!r} must be > 0 and every velocity finite")
    z = np.empty(len(v_step) + 1)
    z[0] = z0
    for j, v in enumerate(v_step.tolist()):
        z[j + 1] = z_exact_step(float(z[j]), v, h, p)
    if v_force is None:
        return z
    v_force = np.asarray(v_force, dtype=float)
    if v_force.shape != z.shape or not np.all(np.isfinite(v_force)):
        raise ValueError(f"velocity_path: v_force must hold {len(z)} finite velocities")
    return z, np.array([lugre_force(v, zj, p) for v, zj in zip(v_force.tolist(), z.tolist())])
