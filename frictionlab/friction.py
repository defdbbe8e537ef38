"""Friction models: the readable Python reference twins.

Scalar functions on plain floats, one equation each, mirrored line by line by
the Cython kernel ``frictionlab/_kernels/lugre.pxd``; the tests hold the two
together to 1e-12.

Convention (stated once; docs/models.md §b.1 and docs/canudas1995.md): the Stribeck function
is the *force level*

    S(v) = Fc + (Fs − Fc) exp(−(v/vs)²)                 [N·m]

and the bristle state obeys ``z' = v − σ0 |v| z / S(v)``. The seed paper writes
the same thing with ``g(ω) = 1/S(ω)`` and ``f(ω) = g(ω)|ω|`` (eqs. (2)–(4)),
Canudas de Wit et al. (1995) with ``g_C(v) = S(v)/σ0``. All three give the same
z' (see :func:`paper_g` and the tests).

Examples
--------
>>> from frictionlab.params import CANUDAS1995
>>> p = CANUDAS1995.friction
>>> round(steady_state_force(1e-3, p), 7)   # Fc + (Fs-Fc)/e + σ2 v
1.1843397
"""

from __future__ import annotations

import math

from .params import LuGreParams

__all__ = [
    "coulomb",
    "viscous",
    "stribeck_level",
    "steady_state_force",
    "paper_g",
    "bristle_rate",
    "lugre_z_dot",
    "lugre_force",
    "lugre_z_steady",
    "dahl_z_dot",
    "passivity_index",
    "phi1",
    "z_exact_step",
]


def _sign(v: float) -> float:
    # float() first: numpy booleans cannot be subtracted
    return float(v > 0) - float(v < 0)


def coulomb(v: float, Fc: float) -> float:
    """Coulomb friction ``Fc·sgn(v)`` [N·m]; zero at v = 0."""
    return Fc * _sign(v)


def viscous(v: float, sigma2: float) -> float:
    """Viscous friction ``σ2·v`` [N·m]."""
    return sigma2 * v


def stribeck_level(v: float, p: LuGreParams) -> float:
    """Stribeck level ``S(v) = Fc + (Fs − Fc) exp(−(v/vs)²)`` [N·m] (paper eq. (4): S = 1/g)."""
    r = v * (1.0 / p.vs)          # as the kernel: 1/vs once, then a product
    return p.Fc + (p.Fs - p.Fc) * math.exp(-r * r)


def steady_state_force(v: float, p: LuGreParams) -> float:
    """Steady-state LuGre friction ``sgn(v) S(v) + σ2 v`` [N·m] (the Stribeck curve, E1)."""
    return _sign(v) * stribeck_level(v, p) + p.sigma2 * v


def paper_g(v: float, p: LuGreParams) -> float:
    """The paper's ``g(ω) = 1/(τc + (τs − τc) exp(−(ω/ωs)²))`` [1/(N·m)], eq. (4)."""
    return 1.0 / stribeck_level(v, p)


def bristle_rate(v: float, p: LuGreParams) -> float:
    """Bristle relaxation rate ``λ(v) = σ0 |v| / S(v)`` [1/s] (paper: μ0 f(ω))."""
    return p.sigma0 * abs(v) / stribeck_level(v, p)


def lugre_z_dot(v: float, z: float, p: LuGreParams) -> float:
    """Bristle dynamics ``z' = v − σ0 |v| z / S(v)`` [rad/s], paper eq. (2)."""
    return v - p.sigma0 * abs(v) * z / stribeck_level(v, p)


def lugre_force(v: float, z: float, p: LuGreParams) -> float:
    """LuGre friction ``F = σ0 z + σ1 z' + σ2 v`` [N·m], paper eq. (5)."""
    return p.sigma0 * z + p.sigma1 * lugre_z_dot(v, z, p) + p.sigma2 * v


def lugre_z_steady(v: float, p: LuGreParams) -> float:
    """Steady bristle deflection ``z_ss = sgn(v) S(v)/σ0`` [rad] (zero at v = 0)."""
    return _sign(v) * stribeck_level(v, p) / p.sigma0


def dahl_z_dot(v: float, z: float, sigma0: float, Fc: float) -> float:
    """Dahl model ``z' = v − σ0 |v| z / Fc`` [rad/s]; friction ``F = σ0 z``.

    LuGre with Fs = Fc and σ1 = σ2 = 0 reduces to it.
    """
    return v - sigma0 * abs(v) * z / Fc


def passivity_index(p: LuGreParams) -> float:
    """``ρ = σ2 − σ1 (Fs − Fc)/Fc`` [N·m·s/rad].

    The map v ↦ F is input-strictly passive when ρ > 0 (Olsson et al. 1998);
    the CANUDAS1995 set gives ρ < 0.
    """
    return p.sigma2 - p.sigma1 * (p.Fs - p.Fc) / p.Fc


def phi1(x: float) -> float:
    """``φ1(x) = (1 − e^{−x})/x`` with φ1(0) = 1, computed as ``−expm1(−x)/x`` (no cancellation)."""
    return -math.expm1(-x) / x if x != 0.0 else 1.0


def z_exact_step(z: float, v: float, h: float, p: LuGreParams) -> float:
    """Advance z over h with v frozen, exactly: ``z ← e^{−λh} z + v h φ1(λh)``.

    Equals ``z_ss + (z − z_ss) e^{−λh}`` and leaves z unchanged at v = 0
    (docs/integrator.md §e.1 step 1). Unconditionally stable: a convex combination of z and
    z_ss, so |z| ≤ F_max/σ0 is kept for any h.
    """
    x = bristle_rate(v, p) * h
    return math.exp(-x) * z + v * h * phi1(x)
