# Sensor (encoder + velocity estimate) and actuator (saturation + DAC + lag), docs/models.md §b.4, docs/scenarios.md §f.2a:
# the C mirror of frictionlab/plant.py's Encoder and Actuator.
from libc.math cimport floor

cdef struct Sensor:
    bint ideal          # pass the true θ and ω through (scenario F)
    double q            # encoder quantum 2π/counts (0: not quantised)  rad
    double delta        # phase offset δ from a count edge              counts
    double zero_count   # floor(δ + 1/2): the count read at θ = 0       counts
    double a            # low-pass pole exp(−2π f_c T)                  1
    double T            # sample period                                 s
    double theta_prev   # previous measured position θ_m,k−1            rad
    double omega_f      # filtered velocity ω_k−1                       rad/s
    bint started        # θ_−1 = θ_0 on the first sample

cdef struct Actuator:
    double gain         # torque per volt K_t·K_a                       N·m/V
    double v_max        # saturation                                    V
    double u_max        # gain·v_max                                    N·m
    double dac_step     # DAC step 2 v_max / 2^bits (0: no DAC)         V
    double code_min     # lowest DAC code −2^(bits−1)                   1
    double code_max     # highest DAC code 2^(bits−1) − 1               1
    double lag_pole     # exp(−T/τ_a): the lag's output carried over T  1
    double lag_mean     # (τ_a/T)(1 − lag_pole), its weight in the sample's mean (0: no lag)  1
    double lagged       # the lag's output at t_k                       N·m


cdef inline double quantise(const Sensor* S, double theta) noexcept nogil:
    # θ_m = q (round(θ/q + δ) − round(δ)), rounding half up
    if S.q == 0.0:
        return theta
    return S.q * (floor(theta / S.q + S.delta + 0.5) - S.zero_count)


cdef inline void measure(Sensor* S, double theta, double omega, double noise,
                         double* theta_m, double* omega_m) noexcept nogil:
    cdef double th
    if S.ideal:
        theta_m[0] = theta
        omega_m[0] = omega
        return
    th = quantise(S, theta + noise)
    if not S.started:
        S.theta_prev = th
        S.started = True
    S.omega_f = S.a * S.omega_f + (1.0 - S.a) * ((th - S.theta_prev) / S.T)
    S.theta_prev = th
    theta_m[0] = th
    omega_m[0] = S.omega_f


cdef inline double clip(double x, double lo, double hi) noexcept nogil:
    return lo if x < lo else (hi if x > hi else x)


cdef inline double command(const Actuator* A, double u) noexcept nogil:
    # torque request -> torque command, saturated and quantised
    cdef double code
    if A.dac_step == 0.0:
        return clip(u, -A.u_max, A.u_max)
    code = floor(clip(u / A.gain, -A.v_max, A.v_max) / A.dac_step + 0.5)
    return A.gain * A.dac_step * clip(code, A.code_min, A.code_max)


cdef inline double actuate(Actuator* A, double u) noexcept nogil:
    # torque request -> the torque applied over the sample: the command through the lag, as
    # its mean over the sample (docs/models.md §b.4)
    cdef double uc = command(A, u), d
    if A.lag_mean == 0.0:
        return uc
    d = A.lagged - uc
    A.lagged = uc + A.lag_pole * d
    return uc + A.lag_mean * d
