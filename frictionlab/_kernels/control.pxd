# The built-in controllers' per-sample steps (docs/algorithms.md §c.1-c.4): the C mirror of
# frictionlab/controllers.py, shared by the single-run engine (_engine.SMCKernel, PIDKernel)
# and the batch kernel (_batch.Block). A step reads the measurement and the reference from
# y = (θ_m, ω_m, θ_d, ω_d, ω̇_d); ``rec``, when not NULL, receives the recorded channels in
# the order of the engine's channel_names.
from libc.math cimport sqrt
from frictionlab._kernels.io cimport clip
from frictionlab._kernels.observer cimport Observer, observe, adapt, observer_commit
from frictionlab._kernels.rfnn cimport (RFNN, rfnn_recurrent, rfnn_memberships, rfnn_output,
                                       rfnn_adapt_weights, rfnn_backprop, rfnn_dot)
from frictionlab._kernels.robust cimport Bound, bound_term, bound_adapt

cdef enum:
    Y_THETA = 0      # measured position θ_m              rad
    Y_OMEGA = 1      # measured (filtered) velocity ω_m   rad/s
    Y_THD = 2        # reference θ_d                      rad
    Y_WD = 3         # reference ω_d                      rad/s
    Y_WDD = 4        # reference ω̇_d                      rad/s²

cdef struct SMC:
    double J            # nominal inertia in the feedforward              kg·m²
    double k1           # sliding-surface slope s = ė + k1 e              1/s
    double alpha        # reaching gain                                   N·m·s/rad
    double K_sw         # switching gain (0: none)                        N·m
    double phi          # boundary layer of sat(s/φ)                      rad/s
    double u_max        # command limit                                   N·m
    double T            # sample period                                   s
    bint has_observer, has_rfnn, has_bound
    Observer obs
    RFNN net
    Bound bound
    int rfnn_inputs     # 0: (ω_d, ω̇_d), 1: (s, ṡ), 2: (e, ė)
    double scale1       # RFNN input scaling                              input units
    double scale2
    bint learn_structure
    double s_prev       # s of the previous sample (ṡ input)              rad/s
    bint started
    double s            # the sample in progress, from smc_begin to smc_learn
    double v

cdef struct PID:
    double kp, ki, kd   # gains                                           N·m/rad, N·m/(rad·s), N·m·s/rad
    double u_max        # command limit                                   N·m
    double T            # sample period                                   s
    double integral     # ∫e dt                                           rad·s
    bint has_observer
    Observer obs


cdef inline void smc_begin(SMC* C, const double* y, double* rec) noexcept nogil:
    # the sample up to the RFNN's layer 1 (rfnn_recurrent); smc_finish completes it
    cdef double e = y[Y_THD] - y[Y_THETA]                                  # c.1 step 3
    cdef double ed = y[Y_WD] - y[Y_OMEGA]
    cdef double s = ed + C.k1 * e
    cdef double v = C.J * (y[Y_WDD] + C.k1 * ed) + C.alpha * s               # c.1 step 4
    cdef double x1, x2
    if C.K_sw != 0.0:
        v += C.K_sw * clip(s / C.phi, -1.0, 1.0)                             # c.2 step 5
    if rec != NULL:
        rec[0] = e
        rec[1] = s
    if C.has_observer:
        if rec != NULL:
            rec[2] = C.obs.zhat
        v += observe(&C.obs, y[Y_OMEGA], s)                                  # c.3 steps 5-9
        if rec != NULL:
            rec[3] = C.obs.zhat_dot
            rec[4] = C.obs.tau_f
            rec[5] = C.obs.mu0
            rec[6] = C.obs.mu1
            rec[7] = C.obs.mu2
    if C.has_rfnn:                                                           # c.4 steps 12-14
        if C.rfnn_inputs == 0:
            x1, x2 = y[Y_WD], y[Y_WDD]
        elif C.rfnn_inputs == 1:
            if not C.started:
                C.s_prev = s
            x1, x2 = s, (s - C.s_prev) / C.T
            C.s_prev = s
        else:
            x1, x2 = e, ed
        C.started = True
        rfnn_recurrent(&C.net, x1 / C.scale1, x2 / C.scale2)
    C.s, C.v = s, v


cdef inline double smc_finish(SMC* C, const double* y, double* rec,
                              double rfnn_value) noexcept nogil:
    # from the RFNN's output Ŵᵀ U (rfnn_output; unused without an RFNN) to u_k, then the
    # bound's and the observer's updates; returns u_k. The RFNN learns in smc_learn.
    cdef double s = C.s, v = C.v, value
    cdef int i = 8 if C.has_observer else 2
    if C.has_rfnn:                                                           # c.4 steps 15-16
        v += rfnn_value
        if rec != NULL:
            rec[i] = rfnn_value
            rec[i + 1] = sqrt(rfnn_dot(C.net.W, C.net.W, C.net.n_rules))
        i += 2
    if C.has_bound:
        value = bound_term(&C.bound, s)
        v += value
        if rec != NULL:
            rec[i] = value
            rec[i + 1] = C.bound.E
        bound_adapt(&C.bound, s)                                             # c.4 step 19
    if C.has_observer:                                                       # c.3 step 11
        adapt(&C.obs, y[Y_OMEGA], s)
        observer_commit(&C.obs)
    return clip(v, -C.u_max, C.u_max)                                        # c.4 step 17


cdef inline void smc_learn(SMC* C) noexcept nogil:
    # c.4 step 18: the RFNN's updates from the sample's s, after smc_finish (they change
    # only the network, which nothing after Ŵᵀ U reads in the sample)
    if C.learn_structure:
        rfnn_backprop(&C.net, C.T * C.s)
    rfnn_adapt_weights(&C.net, C.s)


cdef inline double smc_step(SMC* C, const double* y, double* rec) noexcept nogil:
    # one sample of SMC / SMC_OB / SMC_RFNS: u_k from the current states, then the updates
    cdef double u, value = 0.0
    smc_begin(C, y, rec)
    if C.has_rfnn:
        rfnn_memberships(&C.net)
        value = rfnn_output(&C.net)
    u = smc_finish(C, y, rec, value)
    if C.has_rfnn:
        smc_learn(C)
    return u


cdef inline double pid_step(PID* C, const double* y, double* rec) noexcept nogil:
    # u = kp e + ki I + kd ė (+ τ̂_f), conditional-integration anti-windup at ±u_max
    cdef double e = y[Y_THD] - y[Y_THETA]
    cdef double ed = y[Y_WD] - y[Y_OMEGA]
    cdef double v = C.kp * e + C.ki * C.integral + C.kd * ed
    cdef double u
    if rec != NULL:
        rec[0] = e
        rec[1] = C.integral
    if C.has_observer:
        if rec != NULL:
            rec[2] = C.obs.zhat
        v += observe(&C.obs, y[Y_OMEGA], e)
        if rec != NULL:
            rec[3] = C.obs.tau_f
    u = clip(v, -C.u_max, C.u_max)
    if not ((v > C.u_max and e > 0.0) or (v < -C.u_max and e < 0.0)):
        C.integral += C.T * e
    if C.has_observer:
        observer_commit(&C.obs)
    return u
