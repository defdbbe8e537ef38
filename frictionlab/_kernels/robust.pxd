# Robust term τ̂_us = Ê sat(s/φ) with the adaptive bound Ê (docs/algorithms.md §c.4 steps 16, 19, docs/lyapunov.md §d.6):
# the C mirror of frictionlab/robust.py:BoundState.
from libc.math cimport fabs, tanh
from frictionlab._kernels.io cimport clip

cdef struct Bound:
    double E            # the estimate Ê                                N·m
    double E0           # initial value and leakage target Ê0           N·m
    double eta          # η_E                                           N·m/rad
    double dead_zone    # d_E: Ê frozen while |s| ≤ d_E                 rad/s
    double sigma        # σ_E leakage                                   1/s
    double E_max        # projection Ê ∈ [0, E_max]                     N·m
    double phi          # boundary layer φ of sat(s/φ)                  rad/s
    double T            # sample period                                 s
    bint printed        # the paper's (25) as printed: Ê' = η_E |s|      -
    bint smooth         # tanh(s/φ) instead of sat(s/φ)                 -


cdef inline double bound_term(const Bound* B, double s) noexcept nogil:
    # τ̂_us = Ê sat(s/φ) or Ê tanh(s/φ), erratum 14
    if B.smooth:
        return B.E * tanh(s / B.phi)
    return B.E * clip(s / B.phi, -1.0, 1.0)


cdef inline void bound_adapt(Bound* B, double s) noexcept nogil:
    cdef double a = fabs(s)
    if B.printed:
        B.E = clip(B.E + B.T * B.eta * a, 0.0, B.E_max)                       # (25)
    else:
        B.E = clip(B.E + B.T * (B.eta * (a - B.dead_zone if a > B.dead_zone else 0.0)
                                - B.sigma * (B.E - B.E0)), 0.0, B.E_max)     # step 19
