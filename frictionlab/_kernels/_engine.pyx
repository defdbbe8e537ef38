"""Compiled engine: controller kernels and the sampled-data loop.

A ``Loop`` owns the plant state, the sensor, the actuator, the exogenous signals
and one ``ControllerKernel``; ``Loop.run(k0, k1)`` advances samples k0..k1−1
without touching Python (for built-in controllers). The readable twins of every
equation are in frictionlab/*.py; tests hold the two together.

Per sample k (docs/algorithms.md; docs/scenarios.md §f.2a item 7): measure → reference → controller step
(u_k from the current states, then state updates) → actuator → plant over T.
The Cython directives (no bounds checks, C division, ...) are set once, in meson.build.

Because nothing is bounds-checked in C, every value that comes from Python is
checked here, where it enters (lengths, types, finiteness, ranges), with a
``ValueError`` naming it; a Python controller's return values are checked every
sample by the same functions the Python twin uses (``frictionlab._validate``).
``Loop.run`` stops at the first sample where the state, the measurement, the
reference, the controller's output or a recorded channel is not finite and
reports it in ``fault`` / ``fault_k`` / ``fault_value`` (docs/errors.md); every
few thousand sub-steps it takes the GIL to let Ctrl-C through.
"""

import array
import numbers

from cpython.exc cimport PyErr_CheckSignals
from libc.math cimport sin, cos, floor, sqrt, isfinite
from libc.stdlib cimport malloc, free
from libc.string cimport memset

from frictionlab._validate import (MAX_CHANNELS, controller_channels, controller_names,
                                   controller_output)

from frictionlab._kernels.lugre cimport (LuGre, stribeck_level, bristle_rate, z_dot, lugre_force,
                                         z_exact_step)
from frictionlab._kernels.plant cimport (Plant, Signal, Reference, REF_SINE, REF_STEP, REF_RAMP,
                                        REF_TABLE, advance, reference_eval, signal_eval)
from frictionlab._kernels.io cimport Sensor, Actuator, measure, actuate, clip
from frictionlab._kernels.observer cimport Observer
from frictionlab._kernels.rfnn cimport RFNN, MAX_MF
from frictionlab._kernels.robust cimport Bound
from frictionlab._kernels.control cimport (SMC, PID, smc_step, pid_step, Y_THETA, Y_OMEGA,
                                          Y_THD, Y_WD, Y_WDD)

# -- which x86-64 levels the running CPU supports (frictionlab/_kernels/levels.py) ---------
# This module is compiled for the baseline ISA, so it can ask before any wider build of the
# batch kernel is imported. __builtin_cpu_supports reads CPUID and checks that the OS saves
# the wider registers (XGETBV); the build defines FL_CPU_LEVELS=1 where the compiler knows
# the level names (frictionlab/meson.build), and builds no wider level elsewhere.
cdef extern from *:
    """
    #if defined(FL_CPU_LEVELS) && FL_CPU_LEVELS
    static int fl_cpu_level(void) {
        __builtin_cpu_init();
        if (__builtin_cpu_supports("x86-64-v4")) return 4;
        if (__builtin_cpu_supports("x86-64-v3")) return 3;
        return 1;
    }
    #else
    static int fl_cpu_level(void) { return 1; }
    #endif
    """
    int fl_cpu_level() noexcept nogil


def cpu_levels():
    """The batch kernel's levels this CPU runs, narrowest first: ``("generic", ...)``.

    ``"x86-64-v3"`` (AVX2, FMA, BMI2, ...) and ``"x86-64-v4"`` (AVX-512 F/BW/CD/DQ/VL) are
    named only where the build could ask the CPU for them; elsewhere the answer is
    ``("generic",)``.
    """
    cdef int level = fl_cpu_level()
    return ("generic",) + (("x86-64-v3",) if level >= 3 else ()) + \
        (("x86-64-v4",) if level >= 4 else ())


# -- checks on what enters from Python (construction time, never per sample) --------------

def _real(str what, value, str rule="finite", bint allow_inf=False):
    """``value`` as a double, or ValueError naming it: ``rule`` is "finite", ">0" or ">=0"."""
    cdef double x
    if type(value) is float:                # the common case, without the ABC check
        x = value
    elif isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{what} = {value!r}: must be a real number")
    else:
        try:
            x = float(value)
        except OverflowError:
            raise ValueError(f"{what} = {value!r}: out of the float range") from None
    if not (isfinite(x) or (allow_inf and x == x)):
        raise ValueError(f"{what} = {value!r}: must be finite")
    if (rule == ">0" and not x > 0) or (rule == ">=0" and not x >= 0):
        raise ValueError(f"{what} = {value!r}: must be {'> 0' if rule == '>0' else '>= 0'}")
    return x


def _flag(str what, value):
    if not isinstance(value, (bool, int)):
        raise ValueError(f"{what} = {value!r}: must be a boolean")
    return bool(value)


def _tuple(str what, value, Py_ssize_t n):
    """``value`` as a tuple of exactly n items."""
    try:
        items = tuple(value)
    except TypeError:
        raise ValueError(f"{what} = {value!r}: must be a sequence of {n} values") from None
    if len(items) != n:
        raise ValueError(f"{what} = {value!r}: must hold {n} values, not {len(items)}")
    return items


def _entry(str what, dict d, str key):
    try:
        return d[key]
    except KeyError:
        raise ValueError(f"{what}: missing entry {key!r}") from None


cdef LuGre lugre_from(p, str what="friction") except *:
    cdef LuGre f
    s0, s1, s2, fc, fs, vs = _tuple(what + " (σ0, σ1, σ2, Fc, Fs, vs)", p, 6)
    f.sigma0 = _real(what + " σ0", s0, ">0")
    f.sigma1 = _real(what + " σ1", s1, ">=0")
    f.sigma2 = _real(what + " σ2", s2, ">=0")
    f.Fc = _real(what + " Fc", fc, ">0")
    f.Fs = _real(what + " Fs", fs, ">0")
    f.vs = _real(what + " vs", vs, ">0")
    if not f.Fc + (f.Fs - f.Fc) > 0:
        raise ValueError(f"{what} Fs = {f.Fs!r}: so far below Fc = {f.Fc!r} that S(v) "
                         "rounds to 0")
    f.inv_vs = 1.0 / f.vs
    return f


cdef Observer _observer(dict o, double T) except *:
    cdef Observer obs
    w = "observer"
    obs.nom = lugre_from(_entry(w, o, "nominal"), "observer nominal")
    obs.T = T
    obs.k = _real("observer k", _entry(w, o, "k"))
    obs.z_max = _real("observer z_max", _entry(w, o, "z_max"), ">0")
    obs.instantaneous = _flag("observer instantaneous", _entry(w, o, "instantaneous"))
    obs.rate_injected = _flag("observer rate_injected", _entry(w, o, "rate_injected"))
    obs.psv = _flag("observer psv", _entry(w, o, "psv"))
    obs.eta0, obs.eta1, obs.eta2 = [_real("observer eta", e, ">=0")
                                    for e in _tuple("observer eta", _entry(w, o, "eta"), 3)]
    obs.adaptive = obs.eta0 > 0 or obs.eta1 > 0 or obs.eta2 > 0
    obs.sigma_mu = _real("observer sigma_mu", _entry(w, o, "sigma_mu"), ">=0")
    leakage = _entry(w, o, "leakage")
    if leakage not in ("sigma", "e"):
        raise ValueError(f"observer leakage = {leakage!r}: must be 'sigma' or 'e'")
    obs.e_modification = leakage == "e"
    boxes = [[_real("observer box", b, ">=0", allow_inf=True)
              for b in _tuple("observer box", box, 2)]
             for box in _tuple("observer boxes", _entry(w, o, "boxes"), 3)]
    (obs.lo0, obs.hi0), (obs.lo1, obs.hi1), (obs.lo2, obs.hi2) = boxes
    obs.mu0, obs.mu1, obs.mu2 = obs.nom.sigma0, obs.nom.sigma1, obs.nom.sigma2
    obs.zhat = obs.zhat_next = obs.zhat_dot = obs.tau_f = 0.0
    return obs


cdef RFNN _rfnn(dict c) except *:
    cdef RFNN R
    cdef int i, j, n
    w = "rfnn"
    means = [_real("rfnn means", m) for m in _entry(w, c, "means")]
    n = len(means)
    if not 1 <= n <= MAX_MF:            # R.m holds MAX_MF per input
        raise ValueError(f"rfnn means: {n} membership functions; must be 1 to {MAX_MF}")
    width = _real("rfnn width", _entry(w, c, "width"), ">0")
    recurrent = _real("rfnn recurrent", _entry(w, c, "recurrent"))
    R.n_mf = n
    R.full = _flag("rfnn full", _entry(w, c, "full"))
    R.n_rules = n * n if R.full else n
    R.product_form = _flag("rfnn product", _entry(w, c, "product"))
    for i in range(2):
        for j in range(n):
            R.m[i * MAX_MF + j] = means[j]
            R.sig[i * MAX_MF + j] = width
            R.mu[i * MAX_MF + j] = 0.0
        R.r[i] = recurrent
        R.O[i] = R.O_prev[i] = 0.0
    for j in range(R.n_rules):
        R.U[j] = R.W[j] = 0.0
    R.T = _real("rfnn T", _entry(w, c, "T"), ">0")
    R.eta_w = _real("rfnn eta_w", _entry(w, c, "eta_w"), ">=0")
    R.sigma_w = _real("rfnn sigma_w", _entry(w, c, "sigma_w"), ">=0")
    R.W_max = _real("rfnn W_max", _entry(w, c, "W_max"), ">0")
    R.eta_m, R.eta_sig, R.eta_r = [_real("rfnn learn", v, ">=0")
                                   for v in _tuple("rfnn learn", _entry(w, c, "learn"), 3)]
    R.sig_min = 1e-3
    return R


cdef Bound _bound(b) except *:
    cdef Bound B
    E0, eta, dead_zone, sigma, E_max, phi, T, printed, smooth = _tuple(
        "bound (E0, eta, dead_zone, sigma, E_max, phi, T, printed, smooth)", b, 9)
    B.E0 = _real("bound E0", E0, ">=0")
    B.eta = _real("bound eta", eta, ">=0")
    B.dead_zone = _real("bound dead_zone", dead_zone, ">=0")
    B.sigma = _real("bound sigma", sigma, ">=0")
    B.E_max = _real("bound E_max", E_max, ">=0", allow_inf=True)
    B.phi = _real("bound phi", phi, ">0")
    B.T = _real("bound T", T, ">0")
    B.printed = _flag("bound printed", printed)
    B.smooth = _flag("bound smooth", smooth)
    B.E = B.E0
    return B


cdef int smc_gains(SMC* C, J, k1, alpha, K_sw, phi, u_max) except -1:
    # the gains of an SMC struct, every value checked before any is set
    J, k1, alpha, K_sw, phi = [
        _real("SMC " + name, value, rule) for name, value, rule in (
            ("J", J, ">0"), ("k1", k1, ">0"), ("alpha", alpha, ">=0"), ("K_sw", K_sw, ">=0"),
            ("phi", phi, ">0"))]
    C.u_max = _real("SMC u_max", u_max, ">0", allow_inf=True)
    C.J, C.k1, C.alpha, C.K_sw, C.phi = J, k1, alpha, K_sw, phi
    return 0


cdef SMC smc_from(J, k1, alpha, K_sw, phi, u_max, T, observer, rfnn, bound) except *:
    # SMCKernel's and the batch's SMC struct, every value checked
    cdef SMC C
    memset(&C, 0, sizeof(SMC))
    smc_gains(&C, J, k1, alpha, K_sw, phi, u_max)
    C.T = _real("SMC T", T, ">0")
    for name, cfg in (("observer", observer), ("rfnn", rfnn)):
        if cfg is not None and not isinstance(cfg, dict):
            raise ValueError(f"SMC {name} = {cfg!r}: must be a kernel_config() dict")
    C.has_observer, C.has_rfnn, C.has_bound = (observer is not None, rfnn is not None,
                                               bound is not None)
    if C.has_observer:
        C.obs = _observer(observer, C.T)
    if C.has_rfnn:
        C.rfnn_inputs = _entry("rfnn", rfnn, "inputs")
        if C.rfnn_inputs not in (0, 1, 2):
            raise ValueError(f"rfnn inputs = {C.rfnn_inputs!r}: must be 0, 1 or 2")
        C.scale1, C.scale2 = [_real("rfnn scale", v, ">0")
                              for v in _tuple("rfnn scale", _entry("rfnn", rfnn, "scale"), 2)]
        C.learn_structure = any(rate > 0 for rate in _entry("rfnn", rfnn, "learn"))
        C.net = _rfnn(rfnn)
    if C.has_bound:
        C.bound = _bound(bound)
    return C


cdef int pid_gains(PID* C, kp, ki, kd, u_max) except -1:
    # the gains of a PID struct, every value checked before any is set
    kp, ki, kd = [_real("PID " + n, v, ">=0") for n, v in (("kp", kp), ("ki", ki), ("kd", kd))]
    C.u_max = _real("PID u_max", u_max, ">0", allow_inf=True)
    C.kp, C.ki, C.kd = kp, ki, kd
    return 0


cdef PID pid_from(kp, ki, kd, u_max, T, observer) except *:
    # PIDKernel's and the batch's PID struct, every value checked
    cdef PID C
    memset(&C, 0, sizeof(PID))
    pid_gains(&C, kp, ki, kd, u_max)
    C.T = _real("PID T", T, ">0")
    if observer is not None and not isinstance(observer, dict):
        raise ValueError(f"PID observer = {observer!r}: must be a kernel_config() dict")
    C.has_observer = observer is not None
    if C.has_observer:
        C.obs = _observer(observer, C.T)
    return C


cdef class ControllerKernel:
    """Base of the compiled controllers: ``step`` computes u_k, then updates states."""

    cdef readonly tuple channel_names
    cdef Py_ssize_t n_channels
    cdef Py_ssize_t k               # the sample being computed (set by Loop.run; for messages)
    cdef double rec[64]             # the channels of the last step, in channel_names order

    def __init__(self):
        self._set_channels(())

    cdef _set_channels(self, tuple names):
        if len(names) > 64 or MAX_CHANNELS != 64:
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

    def __init__(self, signal):
        self._set_channels(())
        self._keep = fill_signal(&self.sig, signal, "open-loop signal")

    cdef int step(self, double t, const double* y, double* u) except -1 nogil:
        u[0] = signal_eval(&self.sig, t)
        return 0

    def reset(self):
        self.sig.cursor = 0


cdef class PIDKernel(ControllerKernel):
    """u = kp e + ki I + kd ė (+ τ̂_f), conditional-integration anti-windup at ±u_max."""

    cdef PID c
    cdef tuple _args

    def __init__(self, kp, ki, kd, u_max, T, observer=None):
        self._args = (kp, ki, kd, u_max, T, observer)
        self.reset()
        self._set_channels(("e", "integral") + (
            ("zhat", "tau_f_hat") if self.c.has_observer else ()))

    def reset(self):
        kp, ki, kd, u_max, T, observer = self._args
        self.c = pid_from(kp, ki, kd, u_max, T, observer)
        self.rec[0] = self.rec[1] = self.rec[2] = self.rec[3] = 0.0

    def set_gains(self, kp, ki, kd, u_max):
        """New gains from the next sample on; every state (the integral, ẑ) carries over."""
        pid_gains(&self.c, kp, ki, kd, u_max)
        self._args = (kp, ki, kd, u_max) + self._args[4:]

    cdef int step(self, double t, const double* y, double* u) except -1 nogil:
        u[0] = pid_step(&self.c, y, self.rec)
        return 0


cdef class SMCKernel(ControllerKernel):
    """Sliding-mode control with optional observer, RFNN and adaptive bound (docs/algorithms.md §c.1-c.4)."""

    cdef SMC c
    cdef tuple _args

    def __init__(self, J, k1, alpha, K_sw, phi, u_max, T, observer=None, rfnn=None,
                 bound=None):
        self._args = (J, k1, alpha, K_sw, phi, u_max, T, observer, rfnn,
                      tuple(bound) if bound is not None else None)
        self.reset()
        self._set_channels(("e", "s")
            + (("zhat", "zhat_dot", "tau_f_hat", "mu0_hat", "mu1_hat", "mu2_hat")
               if self.c.has_observer else ())
            + (("tau_d_hat", "W_norm") if self.c.has_rfnn else ())
            + (("tau_us_hat", "E_hat") if self.c.has_bound else ()))

    def reset(self):
        cdef int i
        for i in range(64):
            self.rec[i] = 0.0
        J, k1, alpha, K_sw, phi, u_max, T, observer, rfnn, bound = self._args
        self.c = smc_from(J, k1, alpha, K_sw, phi, u_max, T, observer, rfnn, bound)

    def set_gains(self, J, k1, alpha, K_sw, phi, u_max):
        """New gains from the next sample on; every state (ẑ, μ̂, Ŵ, Ê) carries over."""
        smc_gains(&self.c, J, k1, alpha, K_sw, phi, u_max)
        self._args = (J, k1, alpha, K_sw, phi, u_max) + self._args[6:]

    cdef int step(self, double t, const double* y, double* u) except -1 nogil:
        u[0] = smc_step(&self.c, y, self.rec)
        return 0


cdef class PythonControllerKernel(ControllerKernel):
    """Calls a Python object's ``step(t, measurement)`` every sample (with the GIL)."""

    cdef object ctrl
    cdef object make_measurement

    def __init__(self, ctrl, make_measurement):
        self.ctrl = ctrl
        self.make_measurement = make_measurement
        self._set_channels(controller_names(ctrl))

    def reset(self):
        reset = getattr(self.ctrl, "reset", None)
        if reset is not None:
            reset()

    cdef int step(self, double t, const double* y, double* u) except -1 nogil:
        cdef Py_ssize_t i
        with gil:
            meas = self.make_measurement(y[0], y[1], y[2], y[3], y[4])
            u[0] = controller_output(self.ctrl, self.k, t, self.ctrl.step(t, meas))
            if self.n_channels:
                # checked: exactly n_channels real numbers (the C record reads them unchecked)
                values = controller_channels(self.ctrl, self.k, t, self.channel_names,
                                             self.ctrl.channels())
                for i in range(self.n_channels):
                    self.rec[i] = values[i]
        return 0


def _double_array(str what, seq):
    """A private copy of a sequence of reals as array('d') (a fast copy for array('d'))."""
    if seq is None:
        return array.array("d")
    if isinstance(seq, array.array) and seq.typecode == "d":
        return array.array("d", seq)
    try:
        return array.array("d", [_real(what, v, allow_inf=True) for v in seq])
    except TypeError:
        raise ValueError(f"{what} = {seq!r}: must be a sequence of numbers") from None


cdef object fill_signal(Signal* s, spec, str what):
    # spec = (offset, slope, amplitude, omega, phase, times, values); times/values: sequences
    # of float. The breakpoints are copied into arrays owned by the returned tuple, which the
    # caller keeps alive: s points into them.
    cdef double[::1] times, values
    cdef Py_ssize_t i
    offset, slope, amplitude, omega, phase, t_seq, v_seq = _tuple(
        what + " (offset, slope, amplitude, omega, phase, times, values)", spec, 7)
    s.offset = _real(what + " offset", offset)
    s.slope = _real(what + " slope", slope)
    s.amplitude = _real(what + " amplitude", amplitude)
    s.omega = _real(what + " omega", omega)
    s.phase = _real(what + " phase", phase)
    s.n = 0
    s.times = s.values = NULL
    s.cursor = 0
    owned = None
    t_arr = _double_array(what + " times", t_seq)
    v_arr = _double_array(what + " values", v_seq)
    if len(t_arr) != len(v_arr):
        raise ValueError(f"{what}: {len(v_arr)} values for {len(t_arr)} breakpoint times")
    if len(t_arr):
        times, values = t_arr, v_arr
        for i in range(times.shape[0]):
            if not (isfinite(times[i]) and isfinite(values[i])):
                raise ValueError(f"{what}: breakpoint {i} ({times[i]!r}, {values[i]!r}) is "
                                 "not finite")
            if i and not times[i] > times[i - 1]:
                raise ValueError(f"{what}: breakpoint times must be strictly increasing "
                                 f"(times[{i}] = {times[i]!r})")
        s.times = &times[0]
        s.values = &values[0]
        s.n = times.shape[0]
        owned = (t_arr, v_arr)
    s.zero = (s.offset == 0.0 and s.slope == 0.0 and s.amplitude == 0.0 and
              all(v == 0.0 for v in v_arr))
    return owned


cdef Plant plant_from(plant) except *:
    # plant = (J, spring, (σ0, σ1, σ2, Fc, Fs, vs)), checked
    cdef Plant P
    J, spring, friction = _tuple("plant (J, spring, friction)", plant, 3)
    P.J = _real("plant J", J, ">0")
    P.spring = _real("plant spring", spring, ">=0")
    P.inv_J = 1.0 / P.J
    P.fr = lugre_from(friction)
    P.rate_bound = P.fr.sigma0 / min(P.fr.Fc, P.fr.Fs)
    return P


cdef Sensor sensor_from(sensor, double T) except *:
    # sensor = (ideal, q, δ, a), checked; the state starts afresh
    cdef Sensor S
    memset(&S, 0, sizeof(Sensor))
    ideal, q, delta, a = _tuple("sensor (ideal, q, delta, a)", sensor, 4)
    S.ideal = _flag("sensor ideal", ideal)
    S.q = _real("sensor q", q, ">=0")
    S.delta = _real("sensor delta", delta)
    S.a = _real("sensor a", a, ">=0")
    if S.a > 1.0:
        raise ValueError(f"sensor a = {a!r}: the filter pole must be in [0, 1]")
    S.zero_count = floor(S.delta + 0.5)
    S.T = T
    return S


cdef Actuator actuator_from(actuator) except *:
    # actuator = (gain, v_max, dac_step, bits, lag_pole, lag_mean), checked; the lag at rest
    cdef Actuator A
    gain, v_max, dac_step, bits, pole, mean = _tuple(
        "actuator (gain, v_max, dac_step, bits, lag_pole, lag_mean)", actuator, 6)
    A.gain = _real("actuator gain", gain, ">0")
    A.v_max = _real("actuator v_max", v_max, ">0", allow_inf=True)
    A.dac_step = _real("actuator dac_step", dac_step, ">=0")
    if isinstance(bits, bool) or not isinstance(bits, numbers.Integral) or not (0 <= bits <= 32):
        raise ValueError(f"actuator bits = {bits!r}: must be an integer in 0..32")
    if (bits == 0) != (A.dac_step == 0.0):
        raise ValueError(f"actuator: dac_step = {dac_step!r} and bits = {bits!r} must be "
                         "both zero or both positive")
    A.u_max = A.gain * A.v_max
    A.code_min = -(2.0 ** (bits - 1)) if bits else 0.0
    A.code_max = 2.0 ** (bits - 1) - 1.0 if bits else 0.0
    A.lag_pole = _real("actuator lag_pole", pole, ">=0")
    A.lag_mean = _real("actuator lag_mean", mean, ">=0")
    if not (A.lag_pole <= 1.0 and A.lag_mean <= 1.0 and (A.lag_mean > 0.0 or A.lag_pole == 0.0)):
        raise ValueError(f"actuator: lag_pole = {pole!r} and lag_mean = {mean!r} must be in "
                         "[0, 1], lag_mean > 0 when lag_pole > 0")
    A.lagged = 0.0
    return A


cdef Reference reference_from(reference) except *:
    # reference = (kind, A, f, t0, table), checked; the table pointer is the caller's to set
    cdef Reference r
    kind, ref_a, f, ref_t0, table = _tuple("reference (kind, A, f, t0, table)", reference, 5)
    kinds = {"sine": REF_SINE, "step": REF_STEP, "ramp": REF_RAMP, "table": REF_TABLE}
    if kind not in kinds:
        raise ValueError(f"reference kind = {kind!r}: must be one of {sorted(kinds)}")
    r.kind = kinds[kind]
    r.a = _real("reference A", ref_a)
    r.w = 2.0 * 3.141592653589793 * _real("reference f", f)
    r.t0 = _real("reference t0", ref_t0)
    r.table = NULL
    return r


# What ``Loop.fault`` numbers, in the order the loop checks them within a sample (a recorded
# channel i is FAULT_CHANNEL + i); frictionlab/simulate.py names them and its Python twin
# checks in the same order.
cdef enum:
    FAULT_STATE = 0          # θ, ω, z at t_k
    FAULT_MEASURED = 3       # θ_m, ω_m
    FAULT_REFERENCE = 5      # θ_d, ω_d, ω̇_d
    FAULT_U = 8              # u_k requested, then u_k applied
    FAULT_CHANNEL = 10
    SIGNAL_CHECK_WORK = 16384  # sub-steps between two Ctrl-C checks (about 2 ms of work)


cdef inline Py_ssize_t _first_nonfinite(const double* v, Py_ssize_t n) noexcept nogil:
    # index of the first non-finite value, or -1 (only called when their sum is not finite:
    # one isfinite per group and sample on the fast path)
    cdef Py_ssize_t i
    for i in range(n):
        if not isfinite(v[i]):
            return i
    return -1


cdef class Loop:
    """The sampled-data closed loop of one simulation (resumable in chunks).

    Parameters are the plain tuples of the validated dataclasses' ``kernel_config()``
    (``PlantParams``, ``SensorParams``, ``ActuatorParams``, ``Reference``, ``Signal``), whose
    fields the .pxd cards name; each is checked here (ValueError naming the part).

    After ``run``, ``fault`` is −1, or the quantity (numbered as in the enum above) that was
    not finite at sample ``fault_k``, with its value ``fault_value``; the records then
    hold samples 0..fault_k−1 and states 0..fault_k.
    """

    cdef Plant plant
    cdef Sensor sensor
    cdef Actuator act
    cdef Signal drive, load
    cdef ControllerKernel ctrl
    cdef double T
    cdef int nsub
    cdef Reference ref
    cdef double[::1] ref_table      # (θ_d, ω_d, ω̇_d) per sample for a tabulated reference
    cdef double[::1] noise          # position noise per sample (empty: none)
    cdef double x[3]
    cdef object _keep
    cdef readonly int fault
    cdef readonly Py_ssize_t fault_k
    cdef readonly double fault_value

    def __init__(self, plant, sensor, actuator, reference, drive, load, ControllerKernel ctrl,
                 T, nsub, x0, noise):
        if ctrl is None:
            raise ValueError("Loop: ctrl must be a ControllerKernel")
        self.plant = plant_from(plant)
        self.T = _real("Loop T", T, ">0")
        if isinstance(nsub, bool) or not isinstance(nsub, numbers.Integral) or not (
                1 <= nsub <= 2147483647):
            raise ValueError(f"Loop nsub = {nsub!r}: must be an integer in 1..2**31-1")
        self.nsub = nsub
        self.sensor = sensor_from(sensor, self.T)
        self.act = actuator_from(actuator)
        self.ref = reference_from(reference)
        table = reference[4]
        if self.ref.kind == REF_TABLE and table is None:
            raise ValueError("reference kind 'table' needs a table")
        self.ref_table = table if table is not None else _EMPTY      # length checked in run
        if self.ref_table.shape[0]:
            self.ref.table = &self.ref_table[0]
        self.noise = noise if noise is not None else _EMPTY          # length checked in run
        self._keep = (fill_signal(&self.drive, drive, "drive"),
                      fill_signal(&self.load, load, "load"))
        self.ctrl = ctrl
        self.x[0], self.x[1], self.x[2] = [_real("x0", v) for v in _tuple("x0", x0, 3)]
        self.fault = -1
        self.fault_k = -1
        self.fault_value = 0.0

    @property
    def state(self):
        """The plant state (θ, ω, z) now."""
        return (self.x[0], self.x[1], self.x[2])

    def set_load(self, load):
        """A new load torque τ_d(t) (a ``Signal.kernel_config()``) from the next sample on."""
        cdef Signal s
        owned = fill_signal(&s, load, "load")           # checked before the loop's is replaced
        self.load = s
        self._keep = (self._keep[0], owned)

    cdef inline bint _faulty(self, Py_ssize_t k, int base, const double* v,
                             Py_ssize_t n) noexcept nogil:
        # record the first non-finite value of v[0..n) as fault base + i at sample k
        cdef Py_ssize_t i = _first_nonfinite(v, n)
        if i < 0:
            return False
        self.fault, self.fault_k, self.fault_value = base + i, k, v[i]
        return True

    def run(self, Py_ssize_t k0, Py_ssize_t k1, double[::1] states, double[::1] samples,
            double[::1] channels):
        """Advance samples k0..k1−1 and write the records; stop at a non-finite value.

        ``states[3k:3k+3] = (θ, ω, z)`` at t_k for k0..k1 (so size ≥ 3(k1+1));
        ``samples[6k:6k+6] = (θ_m, ω_m, θ_d, ω_d, u_req, u_applied)``;
        ``channels[nch·k : nch·(k+1)]`` the controller's named channels.
        Returns True when the samples were all run, False when a fault stopped them
        (see the class docstring).
        """
        cdef Py_ssize_t i, k, nch = self.ctrl.n_channels
        cdef Py_ssize_t check_every = max(1, SIGNAL_CHECK_WORK // self.nsub), next_check
        cdef double t, u, ua, n, sum_ch
        cdef double y[5]
        cdef double out[2]
        cdef double* ch
        cdef bint has_noise = self.noise.shape[0] > 0
        cdef bint stopped = False
        if self.fault >= 0:
            raise ValueError(f"Loop.run: the run stopped at sample {self.fault_k}")
        if not 0 <= k0 <= k1:
            raise ValueError(f"Loop.run: need 0 <= k0 <= k1, got k0 = {k0}, k1 = {k1}")
        if states.shape[0] < 3 * (k1 + 1) or samples.shape[0] < 6 * k1 or (
                channels.shape[0] < nch * k1):
            raise ValueError("Loop.run: record buffers too small")
        if self.ref.kind == REF_TABLE and self.ref_table.shape[0] < 3 * k1:
            raise ValueError("Loop.run: reference table shorter than the run")
        if has_noise and self.noise.shape[0] < k1:
            raise ValueError("Loop.run: noise sequence shorter than the run")
        next_check = k0 + check_every
        with nogil:
            for k in range(k0, k1):
                if k >= next_check:                                  # let Ctrl-C through
                    next_check = k + check_every
                    with gil:
                        PyErr_CheckSignals()
                t = k * self.T
                states[3 * k] = self.x[0]
                states[3 * k + 1] = self.x[1]
                states[3 * k + 2] = self.x[2]
                if not isfinite(self.x[0] + self.x[1] + self.x[2]) and self._faulty(
                        k, FAULT_STATE, self.x, 3):
                    stopped = True
                    break
                n = self.noise[k] if has_noise else 0.0
                measure(&self.sensor, self.x[0], self.x[1], n, &y[Y_THETA], &y[Y_OMEGA])
                reference_eval(&self.ref, k, t, &y[Y_THD])
                if not isfinite(y[0] + y[1] + y[2] + y[3] + y[4]) and self._faulty(
                        k, FAULT_MEASURED, y, 5):
                    stopped = True
                    break
                self.ctrl.k = k
                self.ctrl.step(t, y, &u)
                ua = actuate(&self.act, u)
                samples[6 * k] = y[Y_THETA]
                samples[6 * k + 1] = y[Y_OMEGA]
                samples[6 * k + 2] = y[Y_THD]
                samples[6 * k + 3] = y[Y_WD]
                samples[6 * k + 4] = u
                samples[6 * k + 5] = ua
                out[0], out[1] = u, ua
                if not isfinite(u + ua) and self._faulty(k, FAULT_U, out, 2):
                    stopped = True
                    break
                if nch:
                    ch = &channels[nch * k]
                    self.ctrl.channels(ch)
                    sum_ch = 0.0
                    for i in range(nch):
                        sum_ch += ch[i]
                    if not isfinite(sum_ch) and self._faulty(k, FAULT_CHANNEL, ch, nch):
                        stopped = True
                        break
                advance(&self.plant, self.x, ua, &self.drive, &self.load, t, self.T, self.nsub)
            if not stopped:
                states[3 * k1] = self.x[0]
                states[3 * k1 + 1] = self.x[1]
                states[3 * k1 + 2] = self.x[2]
                if not isfinite(self.x[0] + self.x[1] + self.x[2]) and self._faulty(
                        k1, FAULT_STATE, self.x, 3):
                    stopped = True
        return not stopped


cdef double[::1] _EMPTY = __import__("array").array("d")


def advance_plant(plant, x, u, t0, T, nsub, drive, load):
    """Advance the plant alone over one sample with u held (tests, identification).

    The arguments are checked as ``Loop``'s; ``u`` and ``x`` must be finite.
    """
    cdef Plant P = plant_from(plant)
    cdef Signal d, l
    cdef double xs[3]
    if isinstance(nsub, bool) or not isinstance(nsub, numbers.Integral) or not (
            1 <= nsub <= 2147483647):
        raise ValueError(f"advance_plant nsub = {nsub!r}: must be an integer in 1..2**31-1")
    keep = (fill_signal(&d, drive, "drive"), fill_signal(&l, load, "load"))
    xs[0], xs[1], xs[2] = [_real("x", v) for v in _tuple("x", x, 3)]
    advance(&P, xs, _real("u", u), &d, &l, _real("t0", t0), _real("T", T, ">0"), nsub)
    del keep
    return (xs[0], xs[1], xs[2])


def lugre_eval(p, v, z, h):
    """The kernel's friction functions at one point, for the twin tests.

    Returns ``(S(v), λ(v), z', F, z after an exact step h)``; ``p`` is checked as the
    plant's friction, v, z and h must be real numbers (non-finite ones pass).
    """
    cdef LuGre f = lugre_from(p)
    cdef double cv = _real("v", v, allow_inf=True) if v == v else float("nan")
    cdef double cz = _real("z", z, allow_inf=True) if z == z else float("nan")
    cdef double ch = _real("h", h, allow_inf=True) if h == h else float("nan")
    return (stribeck_level(&f, cv), bristle_rate(&f, cv), z_dot(&f, cv, cz),
            lugre_force(&f, cv, cz), z_exact_step(&f, cz, cv, ch))


# -- LuGre z along a prescribed velocity (experiments E1–E3, the LuGre explorer) -----------

cdef const double[::1] _velocities(str what, seq) except *:
    """``seq`` as a contiguous buffer of doubles: numpy float64 or array('d') without a
    copy, any other sequence of reals copied; ValueError for anything else."""
    if seq is None:
        raise ValueError(f"{what} = None: must be a sequence of velocities")
    try:
        return seq
    except (TypeError, ValueError, BufferError):
        return _double_array(what, seq)


cdef int _check_finite(str what, const double[::1] v) except -1:
    cdef Py_ssize_t bad = _first_nonfinite(&v[0], v.shape[0]) if v.shape[0] else -1
    if bad >= 0:
        raise ValueError(f"{what}[{bad}] = {v[bad]!r}: must be finite")
    return 0


def lugre_velocity_path(p, v_step, h, z0=0.0, v_force=None):
    """z (and F) of LuGre under a prescribed velocity, by exact steps with v frozen.

    ``z[0] = z0`` and ``z[j+1] = z_exact_step(z[j], v_step[j], h)`` for j < n = len(v_step):
    each step exact for its frozen velocity (docs/integrator.md §e.1 step 1). With
    ``v_force`` (the n + 1 velocities at the grid points t_j = j·h) also
    ``F[j] = lugre_force(v_force[j], z[j])`` (paper eq. (5)).

    ``p`` is checked as the plant's friction (σ0, σ1, σ2, Fc, Fs, vs); h > 0, z0 and every
    velocity must be finite (ValueError naming the first that is not). Returns ``z``, an
    array('d') of n + 1 values, or ``(z, F)`` with ``v_force``.
    """
    cdef LuGre f = lugre_from(p)
    cdef double ch = _real("h", h, ">0")
    cdef double cz = _real("z0", z0)
    cdef const double[::1] vs = _velocities("v_step", v_step)
    cdef const double[::1] vf = vs
    cdef double[::1] z, F
    cdef Py_ssize_t n = vs.shape[0], j, bad = -1
    cdef bint forces = v_force is not None
    if forces:
        vf = _velocities("v_force", v_force)
        if vf.shape[0] != n + 1:
            raise ValueError(f"v_force: {vf.shape[0]} velocities, must be len(v_step) + 1 = "
                             f"{n + 1} (one per grid point)")
    _check_finite("v_step", vs)
    if forces:
        _check_finite("v_force", vf)
    z_out = array.array("d", bytes(8 * (n + 1)))
    F_out = array.array("d", bytes(8 * (n + 1))) if forces else None
    z = z_out
    with nogil:
        z[0] = cz
        for j in range(n):
            z[j + 1] = z_exact_step(&f, z[j], vs[j], ch)
        bad = _first_nonfinite(&z[0], n + 1)
    if bad >= 0:
        raise ValueError(f"lugre_velocity_path: z is not finite after step {bad} "
                         f"(v = {vs[bad - 1]!r}, h = {ch!r}): the velocity or h is too large")
    if not forces:
        return z_out
    F = F_out
    with nogil:
        for j in range(n + 1):
            F[j] = lugre_force(&f, vf[j], z[j])
        bad = _first_nonfinite(&F[0], n + 1)
    if bad >= 0:
        raise ValueError(f"lugre_velocity_path: F is not finite at grid point {bad} "
                         f"(v = {vf[bad]!r})")
    return z_out, F_out
