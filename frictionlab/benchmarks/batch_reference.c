/*
 * Plain-C SIMD batch reference of the benchmark workload (docs/benchmarks.md): the
 * Monte-Carlo batch, many simulations of sampled-data SMC + fixed LuGre observer, each
 * with its own plant parameters and the nominal ones in the controller. Lanes of
 * FL_BLOCK simulations advance together; the per-lane loops carry `#pragma omp simd`
 * (built with -fopenmp-simd) and call the C library's vector exp (libmvec) declared
 * below, without -ffast-math. Written from the workload's equations, independently of
 * frictionlab's kernels; compiled at benchmark time by c_reference.build_batch.
 */
#include <math.h>

#if defined(FL_VECTOR_EXP) && FL_VECTOR_EXP
extern double exp(double) __attribute__((simd("notinbranch")));
#endif

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#ifndef FL_BLOCK
#define FL_BLOCK 16
#endif

enum { P_J = 0, P_FC, P_FS, P_VS, P_SIGMA0, P_SIGMA1, P_SIGMA2, P_COUNT };

/*
 * plants[n_sims * 7]: J, Fc, Fs, vs, sigma0, sigma1, sigma2 of each simulation;
 * nominal[7]: the controller's; out[n_sims * 4]: theta(N T), max_k |e_k|, rms_k e_k,
 * finite flag (1.0 / 0.0). Returns 0, or -1 on bad arguments.
 */
int fl_batch_run(const double *plants, const double *nominal, double k1, double alpha,
                 double umax, double T, long N, int M, long n_sims, double *out)
{
    const double w = 2.0 * M_PI * 0.2;
    const double h = T / M, hh = h / 2.0;
    const double Jn = nominal[P_J], Fcn = nominal[P_FC], Fsn = nominal[P_FS];
    const double vsn = nominal[P_VS], s0n = nominal[P_SIGMA0], s1n = nominal[P_SIGMA1];
    const double s2n = nominal[P_SIGMA2];
    long b0, k;
    int i, j;

    if (N < 1 || M < 1 || !(T > 0.0) || n_sims < 0)
        return -1;
    for (b0 = 0; b0 < n_sims; b0 += FL_BLOCK) {
        const int L = (int)(n_sims - b0 < FL_BLOCK ? n_sims - b0 : FL_BLOCK);
        double J[FL_BLOCK], Fc[FL_BLOCK], Fs[FL_BLOCK], vs[FL_BLOCK], s0[FL_BLOCK];
        double s1[FL_BLOCK], s2[FL_BLOCK];
        double th[FL_BLOCK], om[FL_BLOCK], z[FL_BLOCK], zh[FL_BLOCK], u[FL_BLOCK];
        double emax[FL_BLOCK], e2[FL_BLOCK];
        for (j = 0; j < L; ++j) {
            const double *p = plants + (b0 + j) * P_COUNT;
            J[j] = p[P_J]; Fc[j] = p[P_FC]; Fs[j] = p[P_FS]; vs[j] = p[P_VS];
            s0[j] = p[P_SIGMA0]; s1[j] = p[P_SIGMA1]; s2[j] = p[P_SIGMA2];
            th[j] = om[j] = z[j] = zh[j] = 0.0;
            emax[j] = e2[j] = 0.0;
        }
        for (k = 0; k < N; ++k) {
            const double t = k * T;
            const double thd = 0.1 * sin(w * t), thd1 = 0.1 * w * cos(w * t);
            const double thd2 = -0.1 * w * w * sin(w * t);
            #pragma omp simd
            for (j = 0; j < L; ++j) {
                const double omega = om[j], r = omega / vsn;
                const double a = s0n * fabs(omega) / (Fcn + (Fsn - Fcn) * exp(-(r * r)));
                const double zh_dot = omega - a * zh[j];
                const double tfh = s0n * zh[j] + s1n * zh_dot + s2n * omega;
                const double e = thd - th[j], ed = thd1 - omega, s = ed + k1 * e;
                const double v = Jn * (thd2 + k1 * ed) + alpha * s + tfh;
                u[j] = v < -umax ? -umax : (v > umax ? umax : v);
                emax[j] = fabs(e) > emax[j] ? fabs(e) : emax[j];
                e2[j] += e * e;
                zh[j] = a > 0.0 ? zh[j] * exp(-a * T) - omega * expm1(-a * T) / a
                                : zh[j] + omega * T;
            }
            for (i = 0; i < M; ++i) {
                #pragma omp simd
                for (j = 0; j < L; ++j) {
                    double x_om = om[j], x_z = z[j], k1o, k1z, k2o, k2z, k3o, k3z, k4o, k4z;
                    double r, g, zd, o, zz;
#define FL_RHS(O, Z, OD, ZD) \
    r = (O) / vs[j]; g = Fc[j] + (Fs[j] - Fc[j]) * exp(-(r * r)); \
    zd = (O) - s0[j] * fabs(O) * (Z) / g; \
    ZD = zd; OD = (u[j] - (s0[j] * (Z) + s1[j] * zd + s2[j] * (O))) / J[j]
                    FL_RHS(x_om, x_z, k1o, k1z);
                    o = x_om + hh * k1o; zz = x_z + hh * k1z;
                    FL_RHS(o, zz, k2o, k2z);
                    const double k2t = o;
                    o = x_om + hh * k2o; zz = x_z + hh * k2z;
                    FL_RHS(o, zz, k3o, k3z);
                    const double k3t = o;
                    o = x_om + h * k3o; zz = x_z + h * k3z;
                    FL_RHS(o, zz, k4o, k4z);
                    const double k4t = o;
#undef FL_RHS
                    th[j] = th[j] + (h / 6.0) * (x_om + 2.0 * k2t + 2.0 * k3t + k4t);
                    om[j] = x_om + (h / 6.0) * (k1o + 2.0 * k2o + 2.0 * k3o + k4o);
                    z[j] = x_z + (h / 6.0) * (k1z + 2.0 * k2z + 2.0 * k3z + k4z);
                }
            }
        }
        for (j = 0; j < L; ++j) {
            double *o = out + (b0 + j) * 4;
            o[0] = th[j];
            o[1] = emax[j];
            o[2] = sqrt(e2[j] / N);
            o[3] = (isfinite(th[j]) && isfinite(om[j]) && isfinite(z[j])) ? 1.0 : 0.0;
        }
    }
    return 0;
}
