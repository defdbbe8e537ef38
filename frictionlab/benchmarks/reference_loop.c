/*
 * Plain-C reference of the benchmark workload (docs/benchmarks.md):
 * sampled-data sliding-mode control + fixed LuGre friction observer, servo plant
 * with LuGre friction integrated by classical RK4 with M sub-steps per sample.
 *
 * Written straight from docs/benchmarks.md, independently of frictionlab's kernels, in
 * the workload's order of operations.  Compiled at benchmark time with the system C
 * compiler (cc -O2 -shared -fPIC -ffp-contract=off) and called through ctypes
 * by frictionlab/benchmarks/c_reference.py.  No global state; no allocation.
 */
#include <math.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* Parameter vector layout (7 doubles), the table columns of docs/benchmarks.md J..sigma2. */
enum { P_J = 0, P_FC, P_FS, P_VS, P_SIGMA0, P_SIGMA1, P_SIGMA2, P_COUNT };

typedef struct {
    double J, Fc, Fs, vs, sigma0, sigma1, sigma2;
} params_t;

static params_t unpack(const double *p)
{
    params_t q;
    q.J = p[P_J];
    q.Fc = p[P_FC];
    q.Fs = p[P_FS];
    q.vs = p[P_VS];
    q.sigma0 = p[P_SIGMA0];
    q.sigma1 = p[P_SIGMA1];
    q.sigma2 = p[P_SIGMA2];
    return q;
}

/* g(omega) = Fc + (Fs - Fc) * exp(-(omega/vs)^2), with r = omega/vs; r*r */
static inline double g_of(const params_t *p, double omega)
{
    double r = omega / p->vs;
    return p->Fc + (p->Fs - p->Fc) * exp(-(r * r));
}

/* Plant right-hand side: (omega_dot, z_dot) for state (omega, z) and input u. */
static inline void plant_rhs(const params_t *p, double u, double omega, double z,
                             double *omega_dot, double *z_dot)
{
    double zd = omega - p->sigma0 * fabs(omega) * z / g_of(p, omega);
    double tau_f = p->sigma0 * z + p->sigma1 * zd + p->sigma2 * omega;
    *z_dot = zd;
    *omega_dot = (u - tau_f) / p->J;
}

/* One classical RK4 step of length h on x = (theta, omega, z) with u held. */
static inline void rk4_step(const params_t *p, double u, double h, double x[3])
{
    double hh = h / 2.0;
    double th = x[0], om = x[1], z = x[2];
    double k1t, k1o, k1z, k2t, k2o, k2z, k3t, k3o, k3z, k4t, k4o, k4z;

    k1t = om;
    plant_rhs(p, u, om, z, &k1o, &k1z);
    k2t = om + hh * k1o;
    plant_rhs(p, u, om + hh * k1o, z + hh * k1z, &k2o, &k2z);
    k3t = om + hh * k2o;
    plant_rhs(p, u, om + hh * k2o, z + hh * k2z, &k3o, &k3z);
    k4t = om + h * k3o;
    plant_rhs(p, u, om + h * k3o, z + h * k3z, &k4o, &k4z);

    x[0] = th + (h / 6.0) * (k1t + 2.0 * k2t + 2.0 * k3t + k4t);
    x[1] = om + (h / 6.0) * (k1o + 2.0 * k2o + 2.0 * k3o + k4o);
    x[2] = z + (h / 6.0) * (k1z + 2.0 * k2z + 2.0 * k3z + k4z);
}

static inline double clip(double v, double lo, double hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

/*
 * One closed-loop run.
 *
 * plant[7], nominal[7]: J, Fc, Fs, vs, sigma0, sigma1, sigma2 of the true plant
 *     and of the controller/observer (equal except in a Monte-Carlo batch).
 * k1, alpha, umax: controller gains and torque limit.
 * T: sample period (s); N: number of samples; M: RK4 sub-steps per sample.
 * x0[3]: initial (theta, omega, z); the observer starts at z_hat = 0.
 * theta_out[N+1]: theta_k, k = 0..N.  u_out[N]: u_k, k = 0..N-1.
 * state_out[3(N+1)] (may be NULL): (theta, omega, z) at every sample.
 * Returns 0, or -1 on bad arguments.
 */
int fl_reference_run(const double *plant, const double *nominal, double k1, double alpha,
                     double umax, double T, long N, int M, const double *x0,
                     double *theta_out, double *u_out, double *state_out)
{
    const params_t P = unpack(plant);
    const params_t C = unpack(nominal);
    const double w = 2.0 * M_PI * 0.2;
    const double h = T / M;
    double x[3], zh = 0.0;
    long k;
    int i;

    if (N < 0 || M < 1 || !(T > 0.0))
        return -1;
    x[0] = x0[0];
    x[1] = x0[1];
    x[2] = x0[2];

    for (k = 0; k < N; ++k) {
        const double t = k * T;
        const double theta = x[0], omega = x[1];
        double thd, thd1, thd2, a, zh_dot, tfh, e, ed, s, u;

        theta_out[k] = theta;
        if (state_out) {
            state_out[3 * k] = x[0];
            state_out[3 * k + 1] = x[1];
            state_out[3 * k + 2] = x[2];
        }

        /* reference */
        thd = 0.1 * sin(w * t);
        thd1 = 0.1 * w * cos(w * t);
        thd2 = -0.1 * w * w * sin(w * t);

        /* friction observer (fixed parameters), instantaneous rate */
        a = C.sigma0 * fabs(omega) / g_of(&C, omega);
        zh_dot = omega - a * zh;
        tfh = C.sigma0 * zh + C.sigma1 * zh_dot + C.sigma2 * omega;

        /* sliding-mode law */
        e = thd - theta;
        ed = thd1 - omega;
        s = ed + k1 * e;
        u = clip(C.J * (thd2 + k1 * ed) + alpha * s + tfh, -umax, umax);
        u_out[k] = u;

        /* observer update over one period with omega held (exact exponential) */
        if (a > 0.0)
            zh = zh * exp(-a * T) - omega * expm1(-a * T) / a;
        else
            zh = zh + omega * T;

        /* plant over [t_k, t_k + T] with u held */
        for (i = 0; i < M; ++i)
            rk4_step(&P, u, h, x);
    }
    theta_out[N] = x[0];
    if (state_out) {
        state_out[3 * N] = x[0];
        state_out[3 * N + 1] = x[1];
        state_out[3 * N + 2] = x[2];
    }
    return 0;
}

/* The plant alone over n samples with a given ZOH input sequence u[n] (tests). */
int fl_reference_open_loop(const double *plant, double T, long n, int M, const double *x0,
                           const double *u, double *state_out)
{
    const params_t P = unpack(plant);
    const double h = T / M;
    double x[3];
    long k;
    int i;

    if (n < 0 || M < 1 || !(T > 0.0))
        return -1;
    x[0] = x0[0];
    x[1] = x0[1];
    x[2] = x0[2];
    for (k = 0; k < n; ++k) {
        state_out[3 * k] = x[0];
        state_out[3 * k + 1] = x[1];
        state_out[3 * k + 2] = x[2];
        for (i = 0; i < M; ++i)
            rk4_step(&P, u[k], h, x);
    }
    state_out[3 * n] = x[0];
    state_out[3 * n + 1] = x[1];
    state_out[3 * n + 2] = x[2];
    return 0;
}
