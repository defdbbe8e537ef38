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

from libc.math cimport sin, cos, floor, sqrt, fabs, isfinite, NAN
from libc.string cimport memset

from frictionlab._kernels.lugre cimport LuGre
from frictionlab._kernels.plant cimport (Plant, Signal, exogenous, rk4_allowed, rk4_stage,
                                        rk4_combine, strang_step)
from frictionlab._kernels.io cimport Sensor, Actuator, measure, actuate, clip
from frictionlab._kernels.observer cimport Observer, observe, adapt, observer_commit
from frictionlab._kernels.rfnn cimport RFNN, rfnn_forward, rfnn_adapt_weights, rfnn_backprop
from frictionlab._kernels.robust cimport Bound, bound_term, bound_adapt
from frictionlab._kernels.configure cimport lugre_from, observer_from, rfnn_from, bound_from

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
    REF_SINE = 0
    REF_STEP = 1
    REF_RAMP = 2

# row status codes (frictionlab/batch.py turns them into words)
cdef enum:
    OK = 0
    DIVERGED = 1

cdef Signal _NO_DRIVE          # the batch has no continuous drive (open loop is not batched)
memset(&_NO_DRIVE, 0, sizeof(Signal))
_NO_DRIVE.zero = True

SIMD = {"isa": FL_SIMD_ISA.decode(), "vector_exp": bool(FL_VECTOR_EXP),
        "register_lanes": FL_LANES, "block_lanes": LANES}


cdef struct Lane:
    Sensor sensor
    Actuator act
    Signal load
    int ref_kind
    double ref_a, ref_w, ref_t0
    const double* noise     # per-sample position noise, NULL: none
    int ctrl                # CTRL_SMC or CTRL_PID
    double J, k1, alpha, K_sw, phi, u_max     # SMC (k1 … u_max) / PID uses kp=k1, ki, kd
    double ki, kd, integral
    bint has_observer, has_rfnn, has_bound
    int rfnn_inputs         # 0: (ω_d, ω̇_d), 1: (s, ṡ), 2: (e, ė)
    double scale1, scale2
    bint learn_structure
    double s_prev
    bint started
    Observer obs
    RFNN net
    Bound bound
    # metrics over k = 0..N−1 of the true error e_k = θ_d − θ_k
    double max_e, sum_e2
    int status
    long fail_sample


cdef inline void _reference(const Lane* L, double t, double* thd, double* wd,
                            double* wdd) noexcept nogil:
    # the Loop's reference, sine / step / ramp (docs/models.md §b.4)
    cdef double wt
    if L.ref_kind == REF_SINE:
        wt = L.ref_w * t
        thd[0] = L.ref_a * sin(wt)
        wd[0] = L.ref_a * L.ref_w * cos(wt)
        wdd[0] = -L.ref_a * L.ref_w * L.ref_w * sin(wt)
    elif L.ref_kind == REF_STEP:
        thd[0] = L.ref_a if t >= L.ref_t0 else 0.0
        wd[0] = wdd[0] = 0.0
    else:
        if t >= L.ref_t0:
            thd[0] = L.ref_a * (t - L.ref_t0)
            wd[0] = L.ref_a
        else:
            thd[0] = wd[0] = 0.0
        wdd[0] = 0.0


cdef inline double _smc(Lane* L, double theta, double omega, double thd, double wd,
                        double wdd, double T) noexcept nogil:
    # the composition of _engine.SMCKernel.step without its channel records
    # (docs/algorithms.md §c.1–c.4); tests/test_batch.py holds the two together
    cdef double e = thd - theta
    cdef double ed = wd - omega
    cdef double s = ed + L.k1 * e
    cdef double v = L.J * (wdd + L.k1 * ed) + L.alpha * s
    cdef double x1, x2
    if L.K_sw != 0.0:
        v += L.K_sw * clip(s / L.phi, -1.0, 1.0)
    if L.has_observer:
        v += observe(&L.obs, omega, s)
    if L.has_rfnn:
        if L.rfnn_inputs == 0:
            x1, x2 = wd, wdd
        elif L.rfnn_inputs == 1:
            if not L.started:
                L.s_prev = s
            x1, x2 = s, (s - L.s_prev) / T
            L.s_prev = s
        else:
            x1, x2 = e, ed
        L.started = True
        v += rfnn_forward(&L.net, x1 / L.scale1, x2 / L.scale2)
    if L.has_bound:
        v += bound_term(&L.bound, s)
    if L.has_rfnn:
        if L.learn_structure:
            rfnn_backprop(&L.net, T * s)
        rfnn_adapt_weights(&L.net, s)
    if L.has_bound:
        bound_adapt(&L.bound, s)
    if L.has_observer:
        adapt(&L.obs, omega, s)
        observer_commit(&L.obs)
    return clip(v, -L.u_max, L.u_max)


cdef inline double _pid(Lane* L, double theta, double omega, double thd, double wd,
                        double T) noexcept nogil:
    # the composition of _engine.PIDKernel.step (kp in k1)
    cdef double e = thd - theta
    cdef double ed = wd - omega
    cdef double v = L.k1 * e + L.ki * L.integral + L.kd * ed
    cdef double u
    if L.has_observer:
        v += observe(&L.obs, omega, e)
    u = clip(v, -L.u_max, L.u_max)
    if not ((v > L.u_max and e > 0.0) or (v < -L.u_max and e < 0.0)):
        L.integral += T * e
    if L.has_observer:
        observer_commit(&L.obs)
    return u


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
                          const double* ua, Lane* lanes, int n, double t0, double T,
                          int nsub) noexcept nogil:
    # _engine's plant.advance for n lanes at once, same operations in the same order per lane:
    # the RK4 trial of every lane in one vectorised loop, then per lane the step-size test
    # of the hybrid scheme (docs/integrator.md §e.1) keeps it or takes the exact-z step.
    # x and trial are (θ, ω, z) planes of LANES values each.
    cdef double h = T / nsub, t
    cdef double w0[LANES]
    cdef double wm[LANES]
    cdef double w1[LANES]
    cdef double k[12 * LANES]
    cdef double xl[3]
    cdef int i, j
    cdef bint loaded = False
    for j in range(n):
        loaded = loaded or not lanes[j].load.zero
        w0[j] = wm[j] = w1[j] = ua[j]
    for i in range(nsub):
        t = t0 + i * h
        for j in range(n):
            if loaded:
                w0[j] = exogenous(ua[j], &_NO_DRIVE, &lanes[j].load, t)
                wm[j] = exogenous(ua[j], &_NO_DRIVE, &lanes[j].load, t + 0.5 * h)
                w1[j] = exogenous(ua[j], &_NO_DRIVE, &lanes[j].load, t + h)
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


cdef class Block:
    """Up to ``LANES`` simulations with their settings; ``run`` advances them all.

    Rows are set one by one with :meth:`set_lane` from the plain tuples and dicts
    ``frictionlab.simulate`` builds for ``_engine.Loop``.
    """

    cdef Lane lanes[LANES]
    cdef Plant plants[LANES]
    cdef PlantLanes soa
    cdef double x[3 * LANES]
    cdef double trial[3 * LANES]
    cdef int n
    cdef list _keep

    def __init__(self):
        memset(self.lanes, 0, sizeof(self.lanes))
        self.n = 0
        self._keep = []

    def set_lane(self, tuple plant, tuple sensor, tuple actuator, tuple reference, tuple load,
                 str kind, tuple gains, observer, rfnn, bound, tuple x0, double T, noise):
        """Append one simulation; ``kind`` is "smc" (gains J, k1, α, K_sw, φ, u_max)
        or "pid" (gains kp, ki, kd, u_max). Returns the lane index."""
        cdef int j = self.n
        cdef Lane* L
        cdef Plant* P
        cdef double[::1] nz
        cdef double[::1] times, values
        if j >= LANES:
            raise ValueError(f"Block: at most {LANES} lanes")
        L = &self.lanes[j]
        P = &self.plants[j]
        memset(L, 0, sizeof(Lane))
        P.J, P.spring = plant[0], plant[1]
        P.inv_J = 1.0 / P.J
        P.fr = lugre_from(plant[2])
        P.rate_bound = P.fr.sigma0 / min(P.fr.Fc, P.fr.Fs)
        self.soa.J[j], self.soa.inv_J[j], self.soa.spring[j] = P.J, P.inv_J, P.spring
        self.soa.rate_bound[j] = P.rate_bound
        self.soa.sigma0[j], self.soa.sigma1[j], self.soa.sigma2[j] = (P.fr.sigma0, P.fr.sigma1,
                                                                      P.fr.sigma2)
        self.soa.Fc[j], self.soa.Fs[j], self.soa.vs[j] = P.fr.Fc, P.fr.Fs, P.fr.vs
        self.soa.inv_vs[j] = P.fr.inv_vs
        L.sensor.ideal, L.sensor.q, L.sensor.delta, L.sensor.a = sensor
        L.sensor.zero_count = floor(L.sensor.delta + 0.5)
        L.sensor.T = T
        gain, v_max, dac_step, bits = actuator
        L.act.gain, L.act.v_max, L.act.dac_step = gain, v_max, dac_step
        L.act.u_max = gain * v_max
        L.act.code_min = -(2.0 ** (bits - 1)) if bits else 0.0
        L.act.code_max = 2.0 ** (bits - 1) - 1.0 if bits else 0.0
        rkind, L.ref_a, f, L.ref_t0, _ = reference
        if rkind not in ("sine", "step", "ramp"):
            raise ValueError(f"Block: reference kind {rkind!r} is not in the batch kernel")
        L.ref_kind = {"sine": REF_SINE, "step": REF_STEP, "ramp": REF_RAMP}[rkind]
        L.ref_w = 2.0 * 3.141592653589793 * f
        if j > 0 and (L.ref_kind, L.ref_a, L.ref_w, L.ref_t0) != (
                self.lanes[0].ref_kind, self.lanes[0].ref_a, self.lanes[0].ref_w,
                self.lanes[0].ref_t0):
            raise ValueError("Block: the lanes of a block share one reference")
        L.load.offset, L.load.slope, L.load.amplitude, L.load.omega, L.load.phase = load[:5]
        L.load.times = L.load.values = NULL
        if load[5] is not None and len(load[5]) > 0:
            times, values = load[5], load[6]
            L.load.times, L.load.values, L.load.n = &times[0], &values[0], times.shape[0]
            self._keep.append((times, values))
        L.load.zero = (L.load.offset == 0.0 and L.load.slope == 0.0 and L.load.amplitude == 0.0
                       and (L.load.n == 0 or all(v == 0.0 for v in load[6])))
        L.noise = NULL
        if noise is not None:
            nz = noise
            L.noise = &nz[0]
            self._keep.append(nz)
        if kind == "smc":
            L.ctrl = CTRL_SMC
            L.J, L.k1, L.alpha, L.K_sw, L.phi, L.u_max = gains
        elif kind == "pid":
            L.ctrl = CTRL_PID
            L.k1, L.ki, L.kd, L.u_max = gains
        else:
            raise ValueError(f"Block: controller kind {kind!r}")
        L.has_observer, L.has_rfnn, L.has_bound = (observer is not None, rfnn is not None,
                                                   bound is not None)
        if L.has_observer:
            L.obs = observer_from(observer, T)
        if L.has_rfnn:
            L.net = rfnn_from(rfnn)
            L.rfnn_inputs = rfnn["inputs"]
            L.scale1, L.scale2 = rfnn["scale"]
            L.learn_structure = any(rate > 0 for rate in rfnn["learn"])
        if L.has_bound:
            L.bound = bound_from(bound)
        self.x[j], self.x[LANES + j], self.x[2 * LANES + j] = x0
        L.status = OK
        L.fail_sample = -1
        self.n += 1
        return j

    def run(self, Py_ssize_t n_samples, double T, int nsub, double[:, ::1] theta,
            double[:, ::1] metrics, long[:, ::1] status):
        """Run every lane over ``n_samples`` samples.

        ``theta`` (lanes × (n_samples + 1)) receives θ_k, or has zero rows (metrics only);
        ``metrics[j] = (θ(end), max |e_k|, rms e_k)``; ``status[j] = (code, sample)``,
        code 1 when the state stopped being finite at that sample (the row's metrics
        are then NaN; the other lanes go on).
        """
        cdef Py_ssize_t k
        cdef int j, n = self.n
        cdef double t, thd, wd, wdd, u, th_m, om_m, nz, e
        cdef double ua[LANES]
        cdef bint keep = theta.shape[0] > 0
        cdef Lane* L
        cdef double* field
        cdef int f
        if metrics.shape[0] < n or metrics.shape[1] < 3 or status.shape[0] < n or (
                status.shape[1] < 2):
            raise ValueError("Block.run: metrics or status buffer too small")
        if keep and (theta.shape[0] < n or theta.shape[1] < n_samples + 1):
            raise ValueError("Block.run: theta buffer too small")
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
            for k in range(n_samples):
                t = k * T
                _reference(&self.lanes[0], t, &thd, &wd, &wdd)     # one reference per block
                for j in range(n):
                    L = &self.lanes[j]
                    if L.status != OK:
                        ua[j] = 0.0
                        continue
                    if keep:
                        theta[j, k] = self.x[j]
                    e = thd - self.x[j]
                    if not (isfinite(self.x[j]) and isfinite(self.x[LANES + j])
                            and isfinite(self.x[2 * LANES + j])):
                        L.status = DIVERGED
                        L.fail_sample = k
                        self.x[j] = self.x[LANES + j] = self.x[2 * LANES + j] = 0.0
                        ua[j] = 0.0
                        continue
                    L.max_e = fabs(e) if fabs(e) > L.max_e else L.max_e
                    L.sum_e2 += e * e
                    nz = L.noise[k] if L.noise != NULL else 0.0
                    measure(&L.sensor, self.x[j], self.x[LANES + j], nz, &th_m, &om_m)
                    if L.ctrl == CTRL_SMC:
                        u = _smc(L, th_m, om_m, thd, wd, wdd, T)
                    else:
                        u = _pid(L, th_m, om_m, thd, wd, T)
                    ua[j] = actuate(&L.act, u)
                _plant_substeps(&self.soa, self.plants, self.x, self.trial, ua, self.lanes, n, t, T, nsub)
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
                    metrics[j, 2] = sqrt(L.sum_e2 / n_samples)
                else:
                    metrics[j, 0] = metrics[j, 1] = metrics[j, 2] = NAN
                status[j, 0] = L.status
                status[j, 1] = L.fail_sample
