"""Compiled engine: controller kernels and the sampled-data loop.

A ``Loop`` owns the plant state, the sensor, the actuator, the exogenous signals
and one ``ControllerKernel``; ``Loop.run(k0, k1)`` advances samples k0..k1−1
without touching Python (for built-in controllers). The readable twins of every
equation are in frictionlab/*.py; tests hold the two together.

Per sample k (spec §c, §f.2a item 7): measure → reference → controller step
(u_k from the current states, then state updates) → actuator → plant over T.
The Cython directives (no bounds checks, C division, ...) are set once, in meson.build.
"""

from libc.math cimport sin, cos, floor, sqrt
from libc.stdlib cimport malloc, free

from frictionlab._kernels.lugre cimport (LuGre, stribeck_level, bristle_rate, z_dot, lugre_force,
                                         z_exact_step)
from frictionlab._kernels.plant cimport Plant, Signal, advance, signal_eval
from frictionlab._kernels.io cimport Sensor, Actuator, measure, actuate, clip
from frictionlab._kernels.observer cimport Observer, observe, adapt, observer_commit
from frictionlab._kernels.rfnn cimport (RFNN, MAX_MF, rfnn_forward, rfnn_adapt_weights,
                                       rfnn_backprop)
from frictionlab._kernels.robust cimport Bound, bound_term, bound_adapt

# indices into the per-sample input vector y handed to controllers
cdef enum:
    Y_THETA = 0      # measured position θ_m              rad
    Y_OMEGA = 1      # measured (filtered) velocity ω_m   rad/s
    Y_THD = 2        # reference θ_d                      rad
    Y_WD = 3         # reference ω_d                      rad/s
    Y_WDD = 4        # reference ω̇_d                      rad/s²


cdef LuGre _lugre(tuple p):
    cdef LuGre f
    f.sigma0, f.sigma1, f.sigma2, f.Fc, f.Fs, f.vs = p
    f.inv_vs = 1.0 / f.vs
    return f


cdef Observer _observer(dict o, double T):
    cdef Observer obs
    obs.nom = _lugre(o["nominal"])
    obs.T = T
    obs.k = o["k"]
    obs.z_max = o["z_max"]
    obs.instantaneous = o["instantaneous"]
    obs.rate_injected = o["rate_injected"]
    obs.psv = o["psv"]
    obs.eta0, obs.eta1, obs.eta2 = o["eta"]
    obs.adaptive = obs.eta0 > 0 or obs.eta1 > 0 or obs.eta2 > 0
    obs.sigma_mu = o["sigma_mu"]
    obs.e_modification = o["leakage"] == "e"
    (obs.lo0, obs.hi0), (obs.lo1, obs.hi1), (obs.lo2, obs.hi2) = o["boxes"]
    obs.mu0, obs.mu1, obs.mu2 = obs.nom.sigma0, obs.nom.sigma1, obs.nom.sigma2
    obs.zhat = obs.zhat_next = obs.zhat_dot = obs.tau_f = 0.0
    return obs


cdef RFNN _rfnn(dict c):
    cdef RFNN R
    cdef int i, j, n = len(c["means"])
    R.n_mf = n
    R.full = c["full"]
    R.n_rules = n * n if R.full else n
    R.product_form = c["product"]
    for i in range(2):
        for j in range(n):
            R.m[i * MAX_MF + j] = c["means"][j]
            R.sig[i * MAX_MF + j] = c["width"]
            R.mu[i * MAX_MF + j] = 0.0
        R.r[i] = c["recurrent"]
        R.O[i] = R.O_prev[i] = 0.0
    for j in range(R.n_rules):
        R.U[j] = R.W[j] = 0.0
    R.T, R.eta_w, R.sigma_w, R.W_max = c["T"], c["eta_w"], c["sigma_w"], c["W_max"]
    R.eta_m, R.eta_sig, R.eta_r = c["learn"]
    R.sig_min = 1e-3
    return R


cdef Bound _bound(tuple b):
    cdef Bound B
    B.E0, B.eta, B.dead_zone, B.sigma, B.E_max, B.phi, B.T, B.printed, B.smooth = b
    B.E = B.E0
    return B


cdef class ControllerKernel:
    """Base of the compiled controllers: ``step`` computes u_k, then updates states."""

    cdef readonly tuple channel_names
    cdef Py_ssize_t n_channels
    cdef double rec[64]             # the channels of the last step, in channel_names order

    def __init__(self):
        self._set_channels(())

    cdef _set_channels(self, tuple names):
        if len(names) > 64:
            raise ValueError("a controller may record at most 64 channels")
        self.channel_names = names
        self.n_channels = len(names)

    cdef int step(self, double t, const double* y, double* u) except -1 nogil:
        u[0] = 0.0
        return 0

    cdef void channels(self, double* out) noexcept nogil:
        cdef Py_ssize_t i
        for i in range(self.n_channels):
            out[i] = self.rec[i]

    def reset(self):
        """Return every state to its initial value."""

    def py_step(self, double t, double theta, double omega, double theta_d, double omega_d,
                double omega_d_dot):
        """One sample from Python (a rig loop): returns ``(u, channels)``."""
        cdef double y[5]
        cdef double u = 0.0
        cdef double* ch = <double*> malloc((self.n_channels + 1) * sizeof(double))
        y[0], y[1], y[2], y[3], y[4] = theta, omega, theta_d, omega_d, omega_d_dot
        try:
            self.step(t, y, &u)
            self.channels(ch)
            return u, tuple([ch[i] for i in range(self.n_channels)])
        finally:
            free(ch)


cdef class OpenLoopKernel(ControllerKernel):
    """u_k = signal(t_k), held over the sample."""

    cdef Signal sig
    cdef object _keep        # owns the breakpoint arrays

    def __init__(self, tuple signal):
        self._set_channels(())
        self._keep = signal
        _fill_signal(&self.sig, signal)

    cdef int step(self, double t, const double* y, double* u) except -1 nogil:
        u[0] = signal_eval(&self.sig, t)
        return 0

    def reset(self):
        self.sig.cursor = 0


cdef class PIDKernel(ControllerKernel):
    """u = kp e + ki I + kd ė (+ τ̂_f), conditional-integration anti-windup at ±u_max."""

    cdef double kp, ki, kd, u_max, T
    cdef double integral
    cdef bint has_observer
    cdef Observer obs
    cdef dict _obs_cfg

    def __init__(self, double kp, double ki, double kd, double u_max, double T, observer=None):
        self.kp, self.ki, self.kd, self.u_max, self.T = kp, ki, kd, u_max, T
        self.has_observer = observer is not None
        self._obs_cfg = observer
        self._set_channels(("e", "integral") + (
            ("zhat", "tau_f_hat") if self.has_observer else ()))
        self.reset()

    def reset(self):
        self.integral = 0.0
        self.rec[0] = self.rec[1] = self.rec[2] = self.rec[3] = 0.0
        if self.has_observer:
            self.obs = _observer(self._obs_cfg, self.T)

    cdef int step(self, double t, const double* y, double* u) except -1 nogil:
        cdef double e = y[Y_THD] - y[Y_THETA]
        cdef double ed = y[Y_WD] - y[Y_OMEGA]
        cdef double v = self.kp * e + self.ki * self.integral + self.kd * ed
        self.rec[0] = e
        self.rec[1] = self.integral
        if self.has_observer:
            self.rec[2] = self.obs.zhat
            v += observe(&self.obs, y[Y_OMEGA], e)
            self.rec[3] = self.obs.tau_f
        u[0] = clip(v, -self.u_max, self.u_max)
        if not ((v > self.u_max and e > 0.0) or (v < -self.u_max and e < 0.0)):
            self.integral += self.T * e
        if self.has_observer:
            observer_commit(&self.obs)
        return 0


cdef class SMCKernel(ControllerKernel):
    """Sliding-mode control with optional observer, RFNN and adaptive bound (spec §c.1-c.4)."""

    cdef double J, k1, alpha, K_sw, phi, u_max, T
    cdef bint has_observer, has_rfnn, has_bound
    cdef Observer obs
    cdef RFNN net
    cdef Bound bound
    cdef int rfnn_inputs            # 0: (ω_d, ω̇_d), 1: (s, ṡ), 2: (e, ė)
    cdef double scale1, scale2      # RFNN input scaling
    cdef bint learn_structure
    cdef double s_prev
    cdef bint started
    cdef dict _obs_cfg, _rfnn_cfg
    cdef tuple _bound_cfg

    def __init__(self, double J, double k1, double alpha, double K_sw, double phi,
                 double u_max, double T, observer=None, rfnn=None, bound=None):
        self.J, self.k1, self.alpha, self.K_sw, self.phi = J, k1, alpha, K_sw, phi
        self.u_max, self.T = u_max, T
        self.has_observer = observer is not None
        self.has_rfnn = rfnn is not None
        self.has_bound = bound is not None
        self._obs_cfg, self._rfnn_cfg, self._bound_cfg = observer, rfnn, bound
        if self.has_rfnn:
            self.rfnn_inputs = rfnn["inputs"]
            self.scale1, self.scale2 = rfnn["scale"]
            self.learn_structure = any(rate > 0 for rate in rfnn["learn"])
        self._set_channels(("e", "s")
            + (("zhat", "zhat_dot", "tau_f_hat", "mu0_hat", "mu1_hat", "mu2_hat")
               if self.has_observer else ())
            + (("tau_d_hat", "W_norm") if self.has_rfnn else ())
            + (("tau_us_hat", "E_hat") if self.has_bound else ()))
        self.reset()

    def reset(self):
        cdef int i
        for i in range(64):
            self.rec[i] = 0.0
        self.started = False
        self.s_prev = 0.0
        if self.has_observer:
            self.obs = _observer(self._obs_cfg, self.T)
        if self.has_rfnn:
            self.net = _rfnn(self._rfnn_cfg)
        if self.has_bound:
            self.bound = _bound(self._bound_cfg)

    cdef int step(self, double t, const double* y, double* u) except -1 nogil:
        cdef double e = y[Y_THD] - y[Y_THETA]                                  # c.1 step 3
        cdef double ed = y[Y_WD] - y[Y_OMEGA]
        cdef double s = ed + self.k1 * e
        cdef double v = self.J * (y[Y_WDD] + self.k1 * ed) + self.alpha * s    # c.1 step 4
        cdef double x1, x2, value, norm2
        cdef int i = 2, l
        if self.K_sw != 0.0:
            v += self.K_sw * clip(s / self.phi, -1.0, 1.0)                      # c.2 step 5
        self.rec[0] = e
        self.rec[1] = s
        if self.has_observer:
            self.rec[i] = self.obs.zhat
            v += observe(&self.obs, y[Y_OMEGA], s)                              # c.3 steps 5-9
            self.rec[i + 1] = self.obs.zhat_dot
            self.rec[i + 2] = self.obs.tau_f
            self.rec[i + 3] = self.obs.mu0
            self.rec[i + 4] = self.obs.mu1
            self.rec[i + 5] = self.obs.mu2
            i += 6
        if self.has_rfnn:                                                       # c.4 steps 12-16
            if self.rfnn_inputs == 0:
                x1, x2 = y[Y_WD], y[Y_WDD]
            elif self.rfnn_inputs == 1:
                if not self.started:
                    self.s_prev = s
                x1, x2 = s, (s - self.s_prev) / self.T
                self.s_prev = s
            else:
                x1, x2 = e, ed
            self.started = True
            value = rfnn_forward(&self.net, x1 / self.scale1, x2 / self.scale2)
            v += value
            norm2 = 0.0
            for l in range(self.net.n_rules):
                norm2 += self.net.W[l] * self.net.W[l]
            self.rec[i] = value
            self.rec[i + 1] = sqrt(norm2)
            i += 2
        if self.has_bound:
            value = bound_term(&self.bound, s)
            v += value
            self.rec[i] = value
            self.rec[i + 1] = self.bound.E
        if self.has_rfnn:                                                       # c.4 step 18
            if self.learn_structure:
                rfnn_backprop(&self.net, self.T * s)
            rfnn_adapt_weights(&self.net, s)
        if self.has_bound:                                                      # c.4 step 19
            bound_adapt(&self.bound, s)
        if self.has_observer:                                                   # c.3 step 11
            adapt(&self.obs, y[Y_OMEGA], s)
            observer_commit(&self.obs)
        u[0] = clip(v, -self.u_max, self.u_max)                                 # c.4 step 17
        return 0


cdef class PythonControllerKernel(ControllerKernel):
    """Calls a Python object's ``step(t, measurement)`` every sample (with the GIL)."""

    cdef object ctrl
    cdef object make_measurement

    def __init__(self, ctrl, make_measurement):
        self.ctrl = ctrl
        self.make_measurement = make_measurement
        self._set_channels(tuple(getattr(ctrl, "channel_names", ())))

    def reset(self):
        reset = getattr(self.ctrl, "reset", None)
        if reset is not None:
            reset()

    cdef int step(self, double t, const double* y, double* u) except -1 nogil:
        with gil:
            meas = self.make_measurement(y[0], y[1], y[2], y[3], y[4])
            u[0] = float(self.ctrl.step(t, meas))
            if self.n_channels:
                values = self.ctrl.channels()
                for i in range(self.n_channels):
                    self.rec[i] = values[i]
        return 0


cdef void _fill_signal(Signal* s, tuple spec):
    # spec = (offset, slope, amplitude, omega, phase, times, values); times/values: double[::1]
    cdef double[::1] times, values
    s.offset, s.slope, s.amplitude, s.omega, s.phase = spec[:5]
    s.n = 0
    s.times = s.values = NULL
    s.cursor = 0
    if spec[5] is not None and len(spec[5]) > 0:
        times = spec[5]
        values = spec[6]
        s.times = &times[0]
        s.values = &values[0]
        s.n = times.shape[0]
    s.zero = (s.offset == 0.0 and s.slope == 0.0 and s.amplitude == 0.0 and (
        s.n == 0 or all(v == 0.0 for v in spec[6])))


cdef class Loop:
    """The sampled-data closed loop of one simulation (resumable in chunks).

    Parameters are plain tuples built by ``frictionlab.simulate`` from the
    validated dataclasses: ``plant = (J, spring, (σ0, σ1, σ2, Fc, Fs, vs))``,
    ``sensor = (ideal, q, δ, a)``, ``actuator = (gain, v_max, dac_step, bits)``,
    ``reference = (kind, A, f, t0, table)`` and signals as in ``_fill_signal``.
    """

    cdef Plant plant
    cdef Sensor sensor
    cdef Actuator act
    cdef Signal drive, load
    cdef ControllerKernel ctrl
    cdef double T
    cdef int nsub
    cdef int ref_kind
    cdef double ref_a, ref_w, ref_t0
    cdef double[::1] ref_table      # (θ_d, ω_d, ω̇_d) per sample for a tabulated reference
    cdef double[::1] noise          # position noise per sample (empty: none)
    cdef double x[3]
    cdef object _keep

    def __init__(self, tuple plant, tuple sensor, tuple actuator, tuple reference,
                 tuple drive, tuple load, ControllerKernel ctrl, double T, int nsub,
                 tuple x0, noise):
        self.plant.J, self.plant.spring = plant[0], plant[1]
        self.plant.inv_J = 1.0 / self.plant.J
        self.plant.fr = _lugre(plant[2])
        self.plant.rate_bound = self.plant.fr.sigma0 / min(self.plant.fr.Fc, self.plant.fr.Fs)
        self.sensor.ideal, self.sensor.q, self.sensor.delta, self.sensor.a = sensor
        self.sensor.zero_count = floor(self.sensor.delta + 0.5)
        self.sensor.T = T
        self.sensor.theta_prev = 0.0
        self.sensor.omega_f = 0.0
        self.sensor.started = False
        gain, v_max, dac_step, bits = actuator
        self.act.gain, self.act.v_max, self.act.dac_step = gain, v_max, dac_step
        self.act.u_max = gain * v_max
        self.act.code_min = -(2.0 ** (bits - 1)) if bits else 0.0
        self.act.code_max = 2.0 ** (bits - 1) - 1.0 if bits else 0.0
        kind, self.ref_a, f, self.ref_t0, table = reference
        self.ref_kind = {"sine": 0, "step": 1, "ramp": 2, "table": 3}[kind]
        self.ref_w = 2.0 * 3.141592653589793 * f
        self.ref_table = table if table is not None else _EMPTY
        self.noise = noise if noise is not None else _EMPTY
        self._keep = (drive, load)
        _fill_signal(&self.drive, drive)
        _fill_signal(&self.load, load)
        self.ctrl = ctrl
        self.T, self.nsub = T, nsub
        self.x[0], self.x[1], self.x[2] = x0

    @property
    def state(self):
        """The plant state (θ, ω, z) now."""
        return (self.x[0], self.x[1], self.x[2])

    cdef inline void _reference(self, Py_ssize_t k, double t, double* y) noexcept nogil:
        cdef double wt
        if self.ref_kind == 0:
            wt = self.ref_w * t
            y[Y_THD] = self.ref_a * sin(wt)
            y[Y_WD] = self.ref_a * self.ref_w * cos(wt)
            y[Y_WDD] = -self.ref_a * self.ref_w * self.ref_w * sin(wt)
        elif self.ref_kind == 1:
            y[Y_THD] = self.ref_a if t >= self.ref_t0 else 0.0
            y[Y_WD] = y[Y_WDD] = 0.0
        elif self.ref_kind == 2:
            if t >= self.ref_t0:
                y[Y_THD] = self.ref_a * (t - self.ref_t0)
                y[Y_WD] = self.ref_a
            else:
                y[Y_THD] = y[Y_WD] = 0.0
            y[Y_WDD] = 0.0
        else:
            y[Y_THD] = self.ref_table[3 * k]
            y[Y_WD] = self.ref_table[3 * k + 1]
            y[Y_WDD] = self.ref_table[3 * k + 2]

    def run(self, Py_ssize_t k0, Py_ssize_t k1, double[::1] states, double[::1] samples,
            double[::1] channels):
        """Advance samples k0..k1−1 and write the records.

        ``states[3k:3k+3] = (θ, ω, z)`` at t_k for k0..k1 (so size ≥ 3(k1+1));
        ``samples[6k:6k+6] = (θ_m, ω_m, θ_d, ω_d, u_req, u_applied)``;
        ``channels[nch·k : nch·(k+1)]`` the controller's named channels.
        """
        cdef Py_ssize_t k, nch = self.ctrl.n_channels
        cdef double t, u, ua, n
        cdef double y[5]
        cdef bint has_noise = self.noise.shape[0] > 0
        if states.shape[0] < 3 * (k1 + 1) or samples.shape[0] < 6 * k1 or (
                channels.shape[0] < nch * k1):
            raise ValueError("Loop.run: record buffers too small")
        if self.ref_kind == 3 and self.ref_table.shape[0] < 3 * k1:
            raise ValueError("Loop.run: reference table shorter than the run")
        if has_noise and self.noise.shape[0] < k1:
            raise ValueError("Loop.run: noise sequence shorter than the run")
        with nogil:
            for k in range(k0, k1):
                t = k * self.T
                states[3 * k] = self.x[0]
                states[3 * k + 1] = self.x[1]
                states[3 * k + 2] = self.x[2]
                n = self.noise[k] if has_noise else 0.0
                measure(&self.sensor, self.x[0], self.x[1], n, &y[Y_THETA], &y[Y_OMEGA])
                self._reference(k, t, y)
                self.ctrl.step(t, y, &u)
                ua = actuate(&self.act, u)
                samples[6 * k] = y[Y_THETA]
                samples[6 * k + 1] = y[Y_OMEGA]
                samples[6 * k + 2] = y[Y_THD]
                samples[6 * k + 3] = y[Y_WD]
                samples[6 * k + 4] = u
                samples[6 * k + 5] = ua
                if nch:
                    self.ctrl.channels(&channels[nch * k])
                advance(&self.plant, self.x, ua, &self.drive, &self.load, t, self.T, self.nsub)
            states[3 * k1] = self.x[0]
            states[3 * k1 + 1] = self.x[1]
            states[3 * k1 + 2] = self.x[2]


cdef double[::1] _EMPTY = __import__("array").array("d")


def advance_plant(tuple plant, tuple x, double u, double t0, double T, int nsub,
                  tuple drive, tuple load):
    """Advance the plant alone over one sample with u held (tests, identification)."""
    cdef Plant P
    cdef Signal d, l
    cdef double xs[3]
    P.J, P.spring = plant[0], plant[1]
    P.inv_J = 1.0 / P.J
    P.fr = _lugre(plant[2])
    P.rate_bound = P.fr.sigma0 / min(P.fr.Fc, P.fr.Fs)
    _fill_signal(&d, drive)
    _fill_signal(&l, load)
    xs[0], xs[1], xs[2] = x
    advance(&P, xs, u, &d, &l, t0, T, nsub)
    return (xs[0], xs[1], xs[2])


def lugre_eval(tuple p, double v, double z, double h):
    """The kernel's friction functions at one point, for the twin tests.

    Returns ``(S(v), λ(v), z', F, z after an exact step h)``.
    """
    cdef LuGre f = _lugre(p)
    return (stribeck_level(&f, v), bristle_rate(&f, v), z_dot(&f, v, z), lugre_force(&f, v, z),
            z_exact_step(&f, z, v, h))
