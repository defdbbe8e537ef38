# Plant, exogenous signals and the hybrid exp-z/RK4 integrator (docs/integrator.md §e.1):
# the C mirror of frictionlab/plant.py and frictionlab/signals.py.
from libc.math cimport fabs, sin, cos, floor
from frictionlab._kernels.lugre cimport LuGre, z_dot, bristle_rate, z_exact_step

cdef struct Plant:
    double J            # inertia (mass)                                kg·m² (kg)
    double inv_J        # 1/J, so ω' needs no division                  1/(kg·m²)
    double spring       # restoring stiffness toward θ = 0              N·m/rad
    double rate_bound   # σ0 / min(Fc, Fs): λ(v) ≤ rate_bound·|v|       1/rad
    LuGre fr            # true friction

cdef struct Signal:
    bint zero           # identically zero: skipped
    double offset       # constant part                                 unit of the signal
    double slope        # linear part                                   unit/s
    double amplitude    # sine amplitude                                unit
    double omega        # sine angular frequency 2πf                    rad/s
    double phase        # sine phase                                    rad
    const double* times # piecewise-linear breakpoints (NULL: none)     s
    const double* values  # values at the breakpoints                   unit
    Py_ssize_t n        # number of breakpoints
    Py_ssize_t cursor   # last interval used (times are visited in order)


cdef struct Reference:
    int kind            # REF_SINE, REF_STEP, REF_RAMP or REF_TABLE     -
    double a            # amplitude (sine, step) or slope (ramp)        rad, rad/s
    double w            # sine angular frequency 2πf                    rad/s
    double t0           # step / ramp start                             s
    const double* table # (θ_d, ω_d, ω̇_d) per sample for REF_TABLE     rad, rad/s, rad/s²

cdef enum:
    REF_SINE = 0
    REF_STEP = 1
    REF_RAMP = 2
    REF_TABLE = 3


cdef inline void reference_eval(const Reference* r, Py_ssize_t k, double t,
                                double* y) noexcept nogil:
    # θ_d, ω_d, ω̇_d at sample k, t = kT, into y[0..2] (docs/models.md §b.4)
    cdef double wt
    if r.kind == REF_SINE:
        wt = r.w * t
        y[0] = r.a * sin(wt)
        y[1] = r.a * r.w * cos(wt)
        y[2] = -r.a * r.w * r.w * sin(wt)
    elif r.kind == REF_STEP:
        y[0] = r.a if t >= r.t0 else 0.0
        y[1] = y[2] = 0.0
    elif r.kind == REF_RAMP:
        if t >= r.t0:
            y[0] = r.a * (t - r.t0)
            y[1] = r.a
        else:
            y[0] = y[1] = 0.0
        y[2] = 0.0
    else:
        y[0] = r.table[3 * k]
        y[1] = r.table[3 * k + 1]
        y[2] = r.table[3 * k + 2]


cdef inline double signal_eval(Signal* s, double t) noexcept nogil:
    cdef double y = s.offset + s.slope * t
    cdef Py_ssize_t i
    if s.amplitude != 0.0:
        y += s.amplitude * sin(s.omega * t + s.phase)
    if s.n > 0:
        if t <= s.times[0]:
            y += s.values[0]
        elif t >= s.times[s.n - 1]:
            y += s.values[s.n - 1]
        else:
            i = s.cursor
            if t < s.times[i]:
                i = 0
            while s.times[i + 1] <= t:
                i += 1
            s.cursor = i
            y += s.values[i] + (t - s.times[i]) / (s.times[i + 1] - s.times[i]) * (
                s.values[i + 1] - s.values[i])
    return y


cdef inline double exogenous(double u, Signal* drive, Signal* load, double t) noexcept nogil:
    # net input u + drive(t) - τ_d(t)
    if not drive.zero:
        u += signal_eval(drive, t)
    if not load.zero:
        u -= signal_eval(load, t)
    return u


cdef inline double omega_dot(const Plant* P, double theta, double omega, double z,
                             double zd, double w) noexcept nogil:
    # J ω' = w − (σ0 z + σ1 z' + σ2 ω) − k θ, paper eq. (1), with z' = zd given;
    # the part independent of z' first, so only σ1 z' waits for z's division
    cdef double net = w - P.fr.sigma0 * z - P.fr.sigma2 * omega
    if P.spring != 0.0:
        net = net - P.spring * theta
    return (net - P.fr.sigma1 * zd) * P.inv_J


cdef inline bint rk4_allowed(const Plant* P, double omega, double h) noexcept nogil:
    # λ(ω) h < 0.5 (docs/integrator.md §e.1); the cheap bound first, exp only near the limit
    if fabs(omega) * P.rate_bound * h < 0.5:
        return True
    return bristle_rate(&P.fr, omega) * h < 0.5


cdef inline void rk4_stage(const Plant* P, int i, const double* x, double* k, double w,
                           double h) noexcept nogil:
    # stage i = 0..3 of classical RK4 on (θ, ω, z): the slopes (θ', ω', z') = k[3i..3i+2] at
    # x + c_i h k_{i-1}, c = (0, ½, ½, 1); z' is evaluated once per stage (docs/integrator.md §e.1)
    cdef double c, th, om, z
    if i == 0:
        th, om, z = x[0], x[1], x[2]
    else:
        c = h if i == 3 else 0.5 * h
        th = x[0] + c * k[3 * i - 3]
        om = x[1] + c * k[3 * i - 2]
        z = x[2] + c * k[3 * i - 1]
    k[3 * i] = om
    k[3 * i + 2] = z_dot(&P.fr, om, z)
    k[3 * i + 1] = omega_dot(P, th, om, z, k[3 * i + 2], w)


cdef inline void rk4_combine(const double* x, const double* k, double h,
                             double* out) noexcept nogil:
    # the RK4 step from its four stages' slopes k (rk4_stage)
    cdef int m
    for m in range(3):
        out[m] = x[m] + (h / 6.0) * (k[m] + 2.0 * k[3 + m] + 2.0 * k[6 + m] + k[9 + m])


cdef inline void rk4_full(const Plant* P, const double* x, double* out, double w0, double wm,
                          double w1, double h) noexcept nogil:
    # one classical RK4 step on (θ, ω, z)
    cdef double k[12]
    rk4_stage(P, 0, x, k, w0, h)
    rk4_stage(P, 1, x, k, wm, h)
    rk4_stage(P, 2, x, k, wm, h)
    rk4_stage(P, 3, x, k, w1, h)
    rk4_combine(x, k, h, out)


cdef inline double omega_dot_frozen(const Plant* P, double theta, double omega, double z,
                                    double w) noexcept nogil:
    # ω' with z frozen (Strang inner step): z' = ω − λ(ω) z still depends on ω
    return omega_dot(P, theta, omega, z, z_dot(&P.fr, omega, z), w)


cdef inline void strang_step(const Plant* P, double* x, double w0, double wm, double w1,
                             double h) noexcept nogil:
    # exact z half-step, RK4 on (θ, ω) with z frozen, exact z half-step (docs/integrator.md §e.1)
    cdef double th = x[0], om = x[1], hh = 0.5 * h
    cdef double z = z_exact_step(&P.fr, x[2], om, hh)
    cdef double k1o = omega_dot_frozen(P, th, om, z, w0)
    cdef double k2t = om + hh * k1o
    cdef double k2o = omega_dot_frozen(P, th + hh * om, k2t, z, wm)
    cdef double k3t = om + hh * k2o
    cdef double k3o = omega_dot_frozen(P, th + hh * k2t, k3t, z, wm)
    cdef double k4t = om + h * k3o
    cdef double k4o = omega_dot_frozen(P, th + h * k3t, k4t, z, w1)
    x[0] = th + (h / 6.0) * (om + 2.0 * k2t + 2.0 * k3t + k4t)
    x[1] = om + (h / 6.0) * (k1o + 2.0 * k2o + 2.0 * k3o + k4o)
    x[2] = z_exact_step(&P.fr, z, x[1], hh)


cdef inline void advance(const Plant* P, double* x, double u, Signal* drive, Signal* load,
                         double t0, double T, int nsub) noexcept nogil:
    # x(t0) -> x(t0 + T) with u held (ZOH), nsub hybrid sub-steps
    cdef double h = T / nsub, t, w0, wm, w1
    cdef double trial[3]
    cdef int i
    for i in range(nsub):
        t = t0 + i * h
        w0 = exogenous(u, drive, load, t)
        wm = exogenous(u, drive, load, t + 0.5 * h)
        w1 = exogenous(u, drive, load, t + h)
        if rk4_allowed(P, x[1], h):
            rk4_full(P, x, trial, w0, wm, w1, h)
            if rk4_allowed(P, trial[1], h):
                x[0] = trial[0]
                x[1] = trial[1]
                x[2] = trial[2]
                continue
        strang_step(P, x, w0, wm, w1, h)
