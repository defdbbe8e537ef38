# LuGre friction on scalars: the C mirror of frictionlab/friction.py.
# Convention: S(v) = Fc + (Fs - Fc) exp(-(v/vs)^2) is a force level (paper: g = 1/S).
from libc.math cimport exp, expm1, fabs

cdef struct LuGre:
    double sigma0       # bristle stiffness σ0 (paper μ0)               N·m/rad
    double sigma1       # bristle damping σ1 (paper μ1)                 N·m·s/rad
    double sigma2       # viscous coefficient σ2 (paper μ2)             N·m·s/rad
    double Fc           # Coulomb level (paper τc)                      N·m
    double Fs           # stiction level (paper τs)                     N·m
    double vs           # Stribeck velocity (paper ωs)                  rad/s
    double inv_vs       # 1/vs, so S(v) needs no division               s/rad


cdef inline double stribeck_level(const LuGre* p, double v) noexcept nogil:
    # S(v), paper eq. (4) as 1/g
    cdef double r = v * p.inv_vs
    return p.Fc + (p.Fs - p.Fc) * exp(-r * r)


cdef inline double bristle_rate(const LuGre* p, double v) noexcept nogil:
    # λ(v) = σ0 |v| / S(v) [1/s] (paper μ0 f(ω))
    return p.sigma0 * fabs(v) / stribeck_level(p, v)


cdef inline double z_dot(const LuGre* p, double v, double z) noexcept nogil:
    # paper eq. (2)
    return v - p.sigma0 * fabs(v) * z / stribeck_level(p, v)


cdef inline double lugre_force(const LuGre* p, double v, double z) noexcept nogil:
    # paper eq. (5)
    return p.sigma0 * z + p.sigma1 * z_dot(p, v, z) + p.sigma2 * v


cdef inline double phi1(double x) noexcept nogil:
    # φ1(x) = (1 - e^-x)/x, φ1(0) = 1 (docs/algorithms.md, Helpers and conventions), via expm1
    if x == 0.0:
        return 1.0
    return -expm1(-x) / x


cdef inline double z_exact_step(const LuGre* p, double z, double v, double h) noexcept nogil:
    # z over h with v frozen, exactly (docs/integrator.md §e.1 step 1)
    cdef double x = bristle_rate(p, v) * h
    return exp(-x) * z + v * h * phi1(x)
