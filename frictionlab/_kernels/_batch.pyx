"""Batch kernel: many closed-loop simulations, vectorised across simulations.

A ``Block`` holds up to ``LANES`` simulations (lanes). Per sample every lane
runs the same steps as ``_engine.Loop.run`` (measure → reference → controller →
actuator → plant over T); the plant's RK4 sub-steps, 97 % of the work, run as
one loop over the lanes that the compiler vectorises, calling the scalar model
functions of the .pxd files lane by lane (one equation in one place) and the C
library's vector exp where the build has it (``SIMD`` says which). The rest of
the sample (sensor, controller, the hybrid scheme's stiff-step fallback) is
done lane by lane in scalar code. The whole run is free of the GIL.
"""

import array

from libc.math cimport exp, sqrt, fabs, isfinite, NAN
from libc.string cimport memset

from frictionlab._kernels.plant cimport (Plant, Signal, Reference, REF_TABLE, signal_eval,
                                        reference_eval, rk4_allowed, rk4_stage, rk4_combine,
                                        strang_step)
from frictionlab._kernels.io cimport Sensor, Actuator, measure, actuate
from frictionlab._kernels.rfnn cimport (RFNN, MAX_MF, MAX_RULES, rfnn_exponents_planes,
                                       rfnn_output, rfnn_rules_planes, rfnn_dot_planes,
                                       rfnn_weights_planes)
from frictionlab._kernels.control cimport (SMC, PID, smc_begin, smc_finish, smc_learn, pid_step,
                                          Y_THETA, Y_OMEGA, Y_THD, Y_WD, Y_WDD)
from frictionlab._kernels._engine cimport (plant_from, sensor_from, actuator_from, reference_from,
                                          fill_signal, smc_from, pid_from)

cdef extern from *:
    # glibc declares its vector exp (libmvec) only under -ffast-math; the build defines
    # FL_VECTOR_EXP=1 where it links (frictionlab/meson.build), and this declaration alone
    # lets the vectoriser call it on a block of lanes, with no other change of semantics.
    """
    #include <math.h>
    #if defined(FL_VECTOR_EXP) && FL_VECTOR_EXP
    extern double exp(double) __attribute__((simd("notinbranch")));
    #endif
    #ifndef FL_VECTOR_EXP
    #define FL_VECTOR_EXP 0
    #endif
    #ifndef FL_SIMD_ISA
    #define FL_SIMD_ISA "generic"
    #endif
    #ifndef FL_LANES
    #define FL_LANES 8
    #endif
    """
    const int FL_VECTOR_EXP
    const char* FL_SIMD_ISA
    const int FL_LANES

cdef enum:
    LANES = 32          # lanes per block: four 8-wide registers in flight, to hide latency
    CTRL_SMC = 0
    CTRL_PID = 1

# row status codes (frictionlab/batch.py turns them into words)
cdef enum:
    OK = 0
    DIVERGED = 1

SIMD = {"isa": FL_SIMD_ISA.decode(), "vector_exp": bool(FL_VECTOR_EXP),
        "register_lanes": FL_LANES, "block_lanes": LANES}


cdef struct Lane:
    Sensor sensor
    Actuator act
    int load                # its load torque: Block.loads[load]
    const double* noise     # per-sample position noise, NULL: none
    Py_ssize_t n_noise      # its length
    int ctrl                # CTRL_SMC or CTRL_PID
    SMC smc
    PID pid
    # metrics over the window k_lo ≤ k ≤ k_hi: the true error e_k = θ_d − θ_k, the
    # increments of the requested and of the applied torque (k ≥ 1)
    double max_e, sum_e2, sum_du2, sum_dua2
    double u_prev, ua_prev
    int status
    long fail_sample


cdef struct PlantLanes:
    # the Plant fields of every lane, one array per field, so the vectorised loop
    # reads contiguous lanes; plants[j] holds the same values as a struct
    double J[LANES]
    double inv_J[LANES]
    double spring[LANES]
    double rate_bound[LANES]
    double sigma0[LANES]
    double sigma1[LANES]
    double sigma2[LANES]
    double Fc[LANES]
    double Fs[LANES]
    double vs[LANES]
    double inv_vs[LANES]


cdef struct RFNNPlanes:
    # the RFNNs of a block whose lanes all run SMC with a network of one shape, plane by
    # plane (rfnn.pxd: value l of lane j at [l * LANES + j]), so that layers 2-4 and the
    # weight law run as loops over the lanes that the compiler vectorises. Loaded from the
    # lanes' RFNN structs when Block.run starts and stored back when it ends.
    bint on             # the block runs its RFNNs this way
    int n_mf, n_rules
    bint full
    double O[2 * LANES]             # recurrent node outputs O_i             input units
    double m[2 * MAX_MF * LANES]    # Gaussian means (fixed structure)       input units
    double sig[2 * MAX_MF * LANES]  # Gaussian widths                        input units
    double W[MAX_RULES * LANES]     # Ŵ                                      N·m
    double U[MAX_RULES * LANES]     # rule firing strengths                  -
    double s[LANES]                 # each lane's s_k (0 for a stopped lane) rad/s
    double T[LANES]
    double eta_w[LANES]
    double sigma_w[LANES]
    double W_max[LANES]
    double value[LANES]             # Ŵᵀ U                                   N·m
    double part[4 * LANES]          # scratch of rfnn_dot_planes
    double scale[LANES]             # scratch of rfnn_weights_planes


cdef void _planes_load(RFNNPlanes* Q, Lane* lanes, int n) noexcept nogil:
    # Q.on when every lane has an SMC with an RFNN of lane 0's shape and fixed structure
    # (rfnn_backprop is per lane); then the weights and gains go into the planes
    cdef int j, l
    cdef RFNN* R = &lanes[0].smc.net
    Q.on = n > 0
    for j in range(n):
        Q.on = Q.on and (lanes[j].ctrl == CTRL_SMC and lanes[j].smc.has_rfnn
                         and not lanes[j].smc.learn_structure
                         and lanes[j].smc.net.n_mf == R.n_mf and lanes[j].smc.net.full == R.full)
    if not Q.on:
        return
    Q.n_mf, Q.n_rules, Q.full = R.n_mf, R.n_rules, R.full
    memset(Q.W, 0, sizeof(Q.W))
    for j in range(LANES):          # unused lanes: zero gains, Ŵ stays 0, finite memberships
        Q.T[j] = Q.eta_w[j] = Q.sigma_w[j] = Q.W_max[j] = Q.s[j] = 0.0
        Q.O[j] = Q.O[LANES + j] = 0.0
        for l in range(2 * MAX_MF):
            Q.m[l * LANES + j], Q.sig[l * LANES + j] = 0.0, 1.0
    for j in range(n):
        R = &lanes[j].smc.net
        Q.T[j], Q.eta_w[j], Q.sigma_w[j], Q.W_max[j] = R.T, R.eta_w, R.sigma_w, R.W_max
        for l in range(2 * MAX_MF):
            Q.m[l * LANES + j], Q.sig[l * LANES + j] = R.m[l], R.sig[l]
        for l in range(Q.n_rules):
            Q.W[l * LANES + j] = R.W[l]


cdef void _planes_store(const RFNNPlanes* Q, Lane* lanes, int n) noexcept nogil:
    cdef int j, l
    if Q.on:
        for j in range(n):
            for l in range(Q.n_rules):
                lanes[j].smc.net.W[l] = Q.W[l * LANES + j]


cdef inline void _lane_plant(const PlantLanes* S, int j, Plant* P) noexcept nogil:
    # lane j's Plant assembled from the arrays (in a vectorised loop the struct dissolves)
    P.J, P.inv_J, P.spring, P.rate_bound = S.J[j], S.inv_J[j], S.spring[j], S.rate_bound[j]
    P.fr.sigma0, P.fr.sigma1, P.fr.sigma2 = S.sigma0[j], S.sigma1[j], S.sigma2[j]
    P.fr.Fc, P.fr.Fs, P.fr.vs, P.fr.inv_vs = S.Fc[j], S.Fs[j], S.vs[j], S.inv_vs[j]


cdef inline void _stage_lanes(const PlantLanes* S, int i, const double* x, double* k,
                              const double* w, double h) noexcept nogil:
    # plant.rk4_stage i on every lane, one loop over the lanes that the compiler vectorises;
    # the stages run one after the other over all lanes (not lane after lane), so the
    # lanes' independent exp → divide chains overlap. x: (θ, ω, z) planes of LANES values;
    # k: the 12 slope planes of rk4_stage
    cdef Plant P
    cdef double xl[3]
    cdef double kl[12]
    cdef int j, m
    for j in range(LANES):
        _lane_plant(S, j, &P)
        for m in range(3):
            xl[m] = x[m * LANES + j]
        if i > 0:
            for m in range(3 * i - 3, 3 * i):
                kl[m] = k[m * LANES + j]
        rk4_stage(&P, i, xl, kl, w[j], h)
        for m in range(3 * i, 3 * i + 3):
            k[m * LANES + j] = kl[m]


cdef inline void _rk4_lanes(const PlantLanes* S, const double* x, double* trial, double* k,
                            const double* w0, const double* wm, const double* w1,
                            double h) noexcept nogil:
    # plant.rk4_full on every lane
    cdef double xl[3]
    cdef double kl[12]
    cdef double out[3]
    cdef int j, m
    _stage_lanes(S, 0, x, k, w0, h)
    _stage_lanes(S, 1, x, k, wm, h)
    _stage_lanes(S, 2, x, k, wm, h)
    _stage_lanes(S, 3, x, k, w1, h)
    for j in range(LANES):
        for m in range(3):
            xl[m] = x[m * LANES + j]
        for m in range(12):
            kl[m] = k[m * LANES + j]
        rk4_combine(xl, kl, h, out)
        for m in range(3):
            trial[m * LANES + j] = out[m]


cdef void _plant_substeps(const PlantLanes* S, Plant* P, double* x, double* trial,
                          const double* ua, Lane* lanes, int n, Signal* loads, int n_loads,
                          double t0, double T, int nsub) noexcept nogil:
    # _engine's plant.advance for n lanes at once, same operations in the same order per lane:
    # the RK4 trial of every lane in one vectorised loop, then per lane the step-size test
    # of the hybrid scheme (docs/integrator.md §e.1) keeps it or takes the exact-z step.
    # x and trial are (θ, ω, z) planes of LANES values each. Each distinct load torque
    # τ_d(t) is evaluated once per instant, however many lanes share it.
    cdef double h = T / nsub, t
    cdef double d0[LANES]
    cdef double dm[LANES]
    cdef double d1[LANES]
    cdef double w0[LANES]
    cdef double wm[LANES]
    cdef double w1[LANES]
    cdef double k[12 * LANES]
    cdef double xl[3]
    cdef int i, j, d
    cdef bint loaded = False
    for d in range(n_loads):
        loaded = loaded or not loads[d].zero
    for j in range(n):
        w0[j] = wm[j] = w1[j] = ua[j]
    for i in range(nsub):
        t = t0 + i * h
        if loaded:
            for d in range(n_loads):
                if not loads[d].zero:
                    d0[d] = signal_eval(&loads[d], t)
                    dm[d] = signal_eval(&loads[d], t + 0.5 * h)
                    d1[d] = signal_eval(&loads[d], t + h)
            for j in range(n):
                d = lanes[j].load
                if not loads[d].zero:               # plant.exogenous: u − τ_d(t)
                    w0[j] = ua[j] - d0[d]
                    wm[j] = ua[j] - dm[d]
                    w1[j] = ua[j] - d1[d]
        _rk4_lanes(S, x, trial, k, w0, wm, w1, h)   # every lane: see Block.run
        for j in range(n):
            if rk4_allowed(&P[j], x[LANES + j], h) and rk4_allowed(&P[j], trial[LANES + j], h):
                x[j] = trial[j]
                x[LANES + j] = trial[LANES + j]
                x[2 * LANES + j] = trial[2 * LANES + j]
            else:
                xl[0], xl[1], xl[2] = x[j], x[LANES + j], x[2 * LANES + j]
                strang_step(&P[j], xl, w0[j], wm[j], w1[j], h)
                x[j], x[LANES + j], x[2 * LANES + j] = xl[0], xl[1], xl[2]


cdef void _memberships(RFNNPlanes* Q, Lane* lanes, const bint* pending, int n,
                       double* mu) noexcept nogil:
    # rfnn_memberships of every pending SMC lane with an RFNN at once, into planes (μ_ij of
    # lane j at mu[(i·MAX_MF + j')·LANES + j]; 1 where a lane has none), so that the exp
    # loop runs on the vector exp. On planes (Q.on) from the lanes' O_i; otherwise lane by
    # lane, and the memberships go back into the lanes' RFNN structs.
    cdef int j, i, m, n_mf = 0
    cdef RFNN* R
    if Q.on:
        n_mf = Q.n_mf
        for j in range(n):
            Q.O[j], Q.O[LANES + j] = lanes[j].smc.net.O[0], lanes[j].smc.net.O[1]
        rfnn_exponents_planes(Q.O, Q.m, Q.sig, mu, n_mf, LANES)
    else:
        for j in range(n):
            if lanes[j].smc.has_rfnn and lanes[j].smc.net.n_mf > n_mf:
                n_mf = lanes[j].smc.net.n_mf
        for i in range(2):
            memset(&mu[i * MAX_MF * LANES], 0, n_mf * LANES * sizeof(double))
        for j in range(n):
            if pending[j] and lanes[j].smc.has_rfnn:
                R = &lanes[j].smc.net
                rfnn_exponents_planes(R.O, R.m, R.sig, R.mu, R.n_mf, 1)
                for i in range(2):
                    for m in range(R.n_mf):
                        mu[(i * MAX_MF + m) * LANES + j] = R.mu[i * MAX_MF + m]
    for i in range(2):
        for m in range(n_mf * LANES):
            mu[i * MAX_MF * LANES + m] = exp(mu[i * MAX_MF * LANES + m])    # (29)-(30)
    if not Q.on:
        for j in range(n):
            if pending[j] and lanes[j].smc.has_rfnn:
                R = &lanes[j].smc.net
                for i in range(2):
                    for m in range(R.n_mf):
                        R.mu[i * MAX_MF + m] = mu[(i * MAX_MF + m) * LANES + j]


cdef inline double _command(Lane* L, double u, Py_ssize_t k, Py_ssize_t k_lo,
                            Py_ssize_t k_hi) noexcept nogil:
    # the actuator's torque for the controller's u_k; the increments of both inside the window
    cdef double ua = actuate(&L.act, u)
    if k >= 1 and k_lo <= k <= k_hi:
        L.sum_du2 += (u - L.u_prev) * (u - L.u_prev)
        L.sum_dua2 += (ua - L.ua_prev) * (ua - L.ua_prev)
    L.u_prev, L.ua_prev = u, ua
    return ua


cdef class Block:
    """Up to ``LANES`` simulations with their settings; ``run`` advances them all.

    Rows are set one by one with :meth:`set_lane` from the settings' ``kernel_config()``, as
    ``_engine.Loop`` takes them.
    """

    cdef Lane lanes[LANES]
    cdef Plant plants[LANES]
    cdef PlantLanes soa
    cdef double x[3 * LANES]
    cdef double trial[3 * LANES]
    cdef Reference ref              # one reference per block
    cdef Signal loads[LANES]        # the distinct load torques of the lanes
    cdef int n_loads
    cdef list _load_keys
    cdef RFNNPlanes rfnn            # the lanes' RFNNs on planes, while run() runs
    cdef int n
    cdef list _keep

    def __init__(self):
        memset(self.lanes, 0, sizeof(self.lanes))
        self.n = 0
        self.n_loads = 0
        self._load_keys = []
        self._keep = []

    def set_lane(self, plant, sensor, actuator, reference, load, str kind, tuple gains,
                 observer, rfnn, bound, x0, double T, noise):
        """Append one simulation; ``kind`` is "smc" (gains J, k1, α, K_sw, φ, u_max)
        or "pid" (gains kp, ki, kd, u_max); the other arguments are those of
        ``_engine.Loop``, checked by the same builders. Returns the lane index."""
        cdef int j = self.n
        cdef Lane* L
        cdef Plant* P
        cdef Reference ref
        cdef double[::1] nz
        if j >= LANES:
            raise ValueError(f"Block: at most {LANES} lanes")
        ref = reference_from(reference)
        if ref.kind == REF_TABLE:
            raise ValueError("Block: a tabulated reference is not in the batch kernel")
        if j > 0 and (ref.kind, ref.a, ref.w, ref.t0) != (
                self.ref.kind, self.ref.a, self.ref.w, self.ref.t0):
            raise ValueError("Block: the lanes of a block share one reference")
        L = &self.lanes[j]
        P = &self.plants[j]
        memset(L, 0, sizeof(Lane))
        P[0] = plant_from(plant)
        self.soa.J[j], self.soa.inv_J[j], self.soa.spring[j] = P.J, P.inv_J, P.spring
        self.soa.rate_bound[j] = P.rate_bound
        self.soa.sigma0[j], self.soa.sigma1[j], self.soa.sigma2[j] = (P.fr.sigma0, P.fr.sigma1,
                                                                      P.fr.sigma2)
        self.soa.Fc[j], self.soa.Fs[j], self.soa.vs[j] = P.fr.Fc, P.fr.Fs, P.fr.vs
        self.soa.inv_vs[j] = P.fr.inv_vs
        L.sensor = sensor_from(sensor, T)
        L.act = actuator_from(actuator)
        keep = self._load(L, load)
        if noise is not None:
            nz = array.array("d", noise)
            keep = (keep, nz)
            L.n_noise = nz.shape[0]
            L.noise = &nz[0] if L.n_noise else NULL
        self._keep.append(keep)
        if kind == "smc":
            L.ctrl = CTRL_SMC
            J, k1, alpha, K_sw, phi, u_max = gains
            L.smc = smc_from(J, k1, alpha, K_sw, phi, u_max, T, observer, rfnn, bound)
        elif kind == "pid":
            L.ctrl = CTRL_PID
            kp, ki, kd, u_max = gains
            L.pid = pid_from(kp, ki, kd, u_max, T, observer)
        else:
            raise ValueError(f"Block: controller kind {kind!r}")
        self.x[j], self.x[LANES + j], self.x[2 * LANES + j] = [float(v) for v in x0]
        self.ref = ref
        L.status = OK
        L.fail_sample = -1
        self.n += 1
        return j

    @property
    def rfnn_planes(self):
        """Whether the last ``run`` ran the RFNNs' layers 2-4 and weight law on planes
        (every lane an SMC with an RFNN of one shape and fixed structure)."""
        return bool(self.rfnn.on)

    cdef object _load(self, Lane* L, load):
        # lane L's load torque: one of the block's distinct ones, or a new one (checked)
        cdef Signal s
        owned = fill_signal(&s, load, "load")
        key = (s.offset, s.slope, s.amplitude, s.omega, s.phase) + (
            tuple(bytes(a) for a in owned) if owned is not None else ())
        if key in self._load_keys:
            L.load = self._load_keys.index(key)
            return None
        L.load = self.n_loads
        self.loads[self.n_loads] = s
        self.n_loads += 1
        self._load_keys.append(key)
        return owned

    def run(self, Py_ssize_t n_samples, double T, int nsub, double[:, ::1] theta,
            double[:, ::1] metrics, long[:, ::1] status, Py_ssize_t k_lo=0,
            Py_ssize_t k_hi=-1):
        """Run every lane over ``n_samples`` samples.

        ``theta`` (lanes × (n_samples + 1)) receives θ_k, or has zero rows (metrics only);
        ``metrics[j] = (θ(end), max |e_k|, rms e_k, rms Δu_k, rms Δu_applied,k)`` over the
        samples k_lo ≤ k ≤ k_hi (default all; Δu at k ≥ 1 only, 0 when there is none);
        ``status[j] = (code, sample)``, code 1 when the state stopped being finite at that
        sample (the row's metrics are then NaN; the other lanes go on).
        """
        cdef Py_ssize_t k
        cdef int j, n = self.n
        cdef double t, nz, e, value
        cdef Py_ssize_t n_e, n_du
        cdef double ref[3]
        cdef double y[5 * LANES]            # each lane's (θ_m, ω_m, θ_d, ω_d, ω̇_d)
        cdef double mu[2 * MAX_MF * LANES]  # the lanes' memberships, plane by plane
        cdef bint pending[LANES]            # lanes between smc_begin and smc_finish
        cdef RFNNPlanes* Q = &self.rfnn
        cdef double* yj
        cdef double ua[LANES]
        cdef bint keep = theta.shape[0] > 0
        cdef Lane* L
        cdef double* field
        cdef int f
        if metrics.shape[0] < n or metrics.shape[1] < 5 or status.shape[0] < n or (
                status.shape[1] < 2):
            raise ValueError("Block.run: metrics or status buffer too small")
        if k_hi < 0:
            k_hi = n_samples - 1
        if not 0 <= k_lo <= k_hi < n_samples:
            raise ValueError(f"Block.run: window samples {k_lo}..{k_hi} not within "
                             f"0..{n_samples - 1}")
        n_e = k_hi - k_lo + 1
        n_du = k_hi - (k_lo if k_lo > 0 else 1) + 1
        if keep and (theta.shape[0] < n or theta.shape[1] < n_samples + 1):
            raise ValueError("Block.run: theta buffer too small")
        for j in range(n):
            if self.lanes[j].noise != NULL and self.lanes[j].n_noise < n_samples:
                raise ValueError(f"Block.run: lane {j} has {self.lanes[j].n_noise} noise "
                                 f"samples for {n_samples} samples")
        if n == 0:
            return
        # the vectorised RK4 runs on all LANES lanes, unused ones holding copies of lane 0:
        # a row then always takes the same vector code (and vector exp), whatever its block
        # neighbours, so a batch's table does not depend on how it was split into chunks
        for j in range(n, LANES):
            ua[j] = 0.0
            self.x[j] = self.x[LANES + j] = self.x[2 * LANES + j] = 0.0
            for f in range(sizeof(PlantLanes) // sizeof(double) // LANES):
                field = <double*> &self.soa + f * LANES
                field[j] = field[0]
        with nogil:
            _planes_load(Q, self.lanes, n)
            for k in range(n_samples):
                t = k * T
                reference_eval(&self.ref, k, t, ref)             # one reference per block
                for j in range(n):                               # sensor, controller up to
                    L = &self.lanes[j]                           # the RFNN layer 1
                    pending[j] = False
                    ua[j] = 0.0
                    if L.status != OK:
                        continue
                    if keep:
                        theta[j, k] = self.x[j]
                    e = ref[0] - self.x[j]
                    if not (isfinite(self.x[j]) and isfinite(self.x[LANES + j])
                            and isfinite(self.x[2 * LANES + j])):
                        L.status = DIVERGED
                        L.fail_sample = k
                        self.x[j] = self.x[LANES + j] = self.x[2 * LANES + j] = 0.0
                        continue
                    if k_lo <= k <= k_hi:
                        L.max_e = fabs(e) if fabs(e) > L.max_e else L.max_e
                        L.sum_e2 += e * e
                    nz = L.noise[k] if L.noise != NULL else 0.0
                    yj = &y[5 * j]
                    measure(&L.sensor, self.x[j], self.x[LANES + j], nz, &yj[Y_THETA],
                            &yj[Y_OMEGA])
                    yj[Y_THD], yj[Y_WD], yj[Y_WDD] = ref[0], ref[1], ref[2]
                    if L.ctrl == CTRL_SMC:
                        smc_begin(&L.smc, yj, NULL)
                        pending[j] = True
                    else:
                        ua[j] = _command(L, pid_step(&L.pid, yj, NULL), k, k_lo, k_hi)
                _memberships(Q, self.lanes, pending, n, mu)
                if Q.on:                                         # layers 3-4, every lane
                    rfnn_rules_planes(mu, Q.U, Q.n_mf, Q.full, LANES)
                    rfnn_dot_planes(Q.W, Q.U, Q.n_rules, LANES, Q.part, Q.value)
                for j in range(n):
                    Q.s[j] = 0.0
                    if not pending[j]:
                        continue
                    L = &self.lanes[j]
                    if Q.on:
                        value = Q.value[j]
                    elif L.smc.has_rfnn:
                        value = rfnn_output(&L.smc.net)
                    else:
                        value = 0.0
                    ua[j] = _command(L, smc_finish(&L.smc, &y[5 * j], NULL, value), k, k_lo,
                                     k_hi)
                    if Q.on:
                        Q.s[j] = L.smc.s
                    elif L.smc.has_rfnn:
                        smc_learn(&L.smc)
                if Q.on:                                         # the weight law, every lane
                    rfnn_weights_planes(Q.W, Q.U, Q.s, Q.n_rules, LANES, Q.T, Q.eta_w,
                                        Q.sigma_w, Q.W_max, Q.part, Q.scale)
                _plant_substeps(&self.soa, self.plants, self.x, self.trial, ua, self.lanes, n,
                                self.loads, self.n_loads, t, T, nsub)
            _planes_store(Q, self.lanes, n)
            for j in range(n):
                L = &self.lanes[j]
                if L.status == OK and not (isfinite(self.x[j]) and isfinite(
                        self.x[LANES + j]) and isfinite(self.x[2 * LANES + j])):
                    L.status = DIVERGED
                    L.fail_sample = n_samples
                if L.status == OK:
                    if keep:
                        theta[j, n_samples] = self.x[j]
                    metrics[j, 0] = self.x[j]
                    metrics[j, 1] = L.max_e
                    metrics[j, 2] = sqrt(L.sum_e2 / n_e)
                    metrics[j, 3] = sqrt(L.sum_du2 / n_du) if n_du > 0 else 0.0
                    metrics[j, 4] = sqrt(L.sum_dua2 / n_du) if n_du > 0 else 0.0
                else:
                    for f in range(5):
                        metrics[j, f] = NAN
                status[j, 0] = L.status
                status[j, 1] = L.fail_sample
