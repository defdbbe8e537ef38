# Fixed-parameter LuGre friction observer with optional output injection
# (spec §c.3 steps 5-9 with η = 0; Canudas de Wit et al. 1995): the C mirror of
# frictionlab/observers.py:FixedObserver.
from libc.math cimport exp
from frictionlab._kernels.lugre cimport LuGre, bristle_rate, phi1
from frictionlab._kernels.io cimport clip

cdef struct FixedObserver:
    LuGre nom           # nominal friction parameters                   (see LuGre)
    double T            # sample period                                 s
    double k            # output-injection gain on the feedback error   1/s (on s) or 1/s·(1/s) (on e)
    double z_max        # |ẑ| clip, 2 max(Fc, Fs)/σ0                    rad
    bint instantaneous  # ẑ' = ω − λẑ instead of the interval mean     -
    bint rate_injected  # the injection enters ẑ' used in τ̂_f          -
    double zhat         # state ẑ_k                                     rad
    double zhat_next    # ẑ_k+1 before the clip                         rad
    double zhat_dot     # ẑ' used in τ̂_f                               rad/s
    double tau_f        # friction estimate τ̂_f                        N·m


cdef inline double observe(FixedObserver* O, double omega, double err) noexcept nogil:
    # τ̂_f = σ0 ẑ + σ1 ẑ' + σ2 ω from the current ẑ; prepares ẑ_k+1 (spec §c.3 steps 5-9)
    cdef double lam = bristle_rate(&O.nom, omega)
    cdef double x = lam * O.T
    cdef double p = phi1(x)
    cdef double zm = exp(-x) * O.zhat + omega * O.T * p      # model part ẑ^m
    cdef double inj = O.k * err * O.T * p                     # injection over the period
    if O.instantaneous:
        O.zhat_dot = omega - lam * O.zhat
        if O.rate_injected:
            O.zhat_dot += O.k * err
    else:
        O.zhat_dot = (zm - O.zhat) / O.T
        if O.rate_injected:
            O.zhat_dot += inj / O.T
    O.zhat_next = zm + inj
    O.tau_f = O.nom.sigma0 * O.zhat + O.nom.sigma1 * O.zhat_dot + O.nom.sigma2 * omega
    return O.tau_f


cdef inline void observer_commit(FixedObserver* O) noexcept nogil:
    # ẑ_k ← clip(ẑ_k+1) (spec §c.3 step 7, last line)
    O.zhat = clip(O.zhat_next, -O.z_max, O.z_max)
