# LuGre friction-state observer, fixed or adaptive (docs/algorithms.md §c.3 steps 5-11, docs/lyapunov.md §d.5):
# the C mirror of frictionlab/observers.py:ObserverState.
from libc.math cimport exp, fabs
from frictionlab._kernels.lugre cimport LuGre, stribeck_level, phi1
from frictionlab._kernels.io cimport clip

cdef struct Observer:
    LuGre nom           # nominal friction parameters                   (see LuGre)
    double T            # sample period                                 s
    double k            # output injection on the feedback error (PSV kz) 1/s per error unit
    double z_max        # |ẑ| clip, 2 max(Fc, Fs)/σ0                    rad
    bint instantaneous  # ẑ' = ω − λẑ instead of the interval mean     -
    bint rate_injected  # the injection enters ẑ' used in τ̂_f          -
    bint psv            # λ = σ0n f (PSV) instead of μ̂0 f (paper law)   -
    bint adaptive       # any of η0, η1, η2 > 0                         -
    double eta0         # η0: μ̂0 (θ̂0) adaptation gain                   N·m/rad³
    double eta1         # η1: μ̂1 adaptation gain                        N·m·s²/rad³
    double eta2         # η2: μ̂2 adaptation gain                        N·m·s²/rad³
    double sigma_mu     # leakage rate toward nominal                   1/s
    bint e_modification # leak σ|s|(μ̂ − μn) (Narendra-Annaswamy) instead of σ(μ̂ − μn)
    double lo0, hi0     # projection box of μ̂0 (θ̂0)                     N·m/rad
    double lo1, hi1     # projection box of μ̂1                          N·m·s/rad
    double lo2, hi2     # projection box of μ̂2                          N·m·s/rad
    double mu0          # μ̂0 (paper) or θ̂0 (PSV)                        N·m/rad
    double mu1          # μ̂1                                            N·m·s/rad
    double mu2          # μ̂2                                            N·m·s/rad
    double zhat         # state ẑ_k                                     rad
    double zhat_next    # ẑ_k+1 before the clip                         rad
    double zhat_dot     # ẑ' used in τ̂_f and the μ1 regressor          rad/s
    double tau_f        # friction estimate τ̂_f                        N·m


cdef inline double observe(Observer* O, double omega, double err) noexcept nogil:
    # τ̂_f from the current ẑ and estimates; prepares ẑ_k+1 (docs/algorithms.md §c.3 steps 5-9)
    cdef double rate0 = O.nom.sigma0 if O.psv else O.mu0                  # step 6
    cdef double lam = rate0 * fabs(omega) / stribeck_level(&O.nom, omega)
    cdef double x = lam * O.T
    cdef double p = phi1(x)
    cdef double zm = exp(-x) * O.zhat + omega * O.T * p                 # step 7, model part
    cdef double inj = O.k * err * O.T * p                                # PSV s-injection
    if O.instantaneous:
        O.zhat_dot = omega - lam * O.zhat
        if O.rate_injected:
            O.zhat_dot += O.k * err
    else:
        O.zhat_dot = (zm - O.zhat) / O.T                                 # step 8
        if O.rate_injected:
            O.zhat_dot += inj / O.T
    O.zhat_next = zm + inj
    O.tau_f = O.mu0 * O.zhat + O.mu1 * O.zhat_dot + O.mu2 * omega        # step 9
    return O.tau_f


cdef inline void adapt(Observer* O, double omega, double s) noexcept nogil:
    # step 11: Euler, leakage toward nominal (σ- or e-modification, docs/lyapunov.md §d.6), projection;
    # with the old ẑ_k and ẑ'_k
    cdef double leak
    if not O.adaptive:
        return
    leak = O.sigma_mu * fabs(s) if O.e_modification else O.sigma_mu
    O.mu0 = clip(O.mu0 + O.T * (O.eta0 * O.zhat * s - leak * (O.mu0 - O.nom.sigma0)),
                 O.lo0, O.hi0)
    O.mu1 = clip(O.mu1 + O.T * (O.eta1 * O.zhat_dot * s - leak * (O.mu1 - O.nom.sigma1)),
                 O.lo1, O.hi1)
    O.mu2 = clip(O.mu2 + O.T * (O.eta2 * omega * s - leak * (O.mu2 - O.nom.sigma2)),
                 O.lo2, O.hi2)


cdef inline void observer_commit(Observer* O) noexcept nogil:
    # ẑ_k ← clip(ẑ_k+1): the clip acts on the stored value only (docs/scenarios.md §f.2a item 7)
    O.zhat = clip(O.zhat_next, -O.z_max, O.z_max)
