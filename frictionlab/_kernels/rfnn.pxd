# The 4-layer recurrent fuzzy neural network (docs/algorithms.md §c.4 steps 13-18, paper (27)-(38) corrected):
# the C mirror of frictionlab/rfnn.py:RFNNState. Two inputs; arrays are flat, row i = input i.
from libc.math cimport exp, sqrt
from frictionlab._kernels.io cimport clip

cdef enum:
    MAX_MF = 9          # membership functions per input, at most
    MAX_RULES = 81      # MAX_MF², the full rule layer

cdef struct RFNN:
    int n_mf            # membership functions per input                -
    int n_rules         # n_mf² (full) or n_mf (diag)                   -
    bint full           # full rule connection (25 rules) or diagonal (the printed 5)
    bint product_form   # the printed (27) O = x·r·O_prev (degenerate)  -
    double m[2 * MAX_MF]    # Gaussian means m_ij                       input units
    double sig[2 * MAX_MF]  # Gaussian widths σ_ij, exp(−((O−m)/σ)²)    input units
    double r[2]         # recurrent self-feedback weights               -
    double O[2]         # recurrent node outputs O_i(N)                 input units
    double O_prev[2]    # O_i(N−1)                                      input units
    double mu[2 * MAX_MF]   # memberships μ_ij                          -
    double U[MAX_RULES] # rule firing strengths (the regressor)         -
    double W[MAX_RULES] # output weights Ŵ                              N·m
    double T            # sample period                                 s
    double eta_w        # weight adaptation gain η_w                    N·m/rad (per unit s)
    double sigma_w      # σ-modification of Ŵ                           1/s
    double W_max        # norm projection bound ‖Ŵ‖ ≤ W_max             N·m
    double eta_m        # back-propagation rate of the means (0: off)   -
    double eta_sig      # back-propagation rate of the widths (0: off)  -
    double eta_r        # back-propagation rate of the recurrent weights (0: off)
    double sig_min      # lower bound kept on learnt widths             input units


cdef inline double rfnn_dot(const double* a, const double* b, int n) noexcept nogil:
    # Σ a_l b_l in four interleaved partial sums, added pairwise at the end: four independent
    # chains of additions instead of one (a quarter of the latency); the Python twin's plain
    # running sum may differ from it in the last bits
    cdef double p0 = 0.0, p1 = 0.0, p2 = 0.0, p3 = 0.0
    cdef int l = 0
    while l + 4 <= n:
        p0 += a[l] * b[l]
        p1 += a[l + 1] * b[l + 1]
        p2 += a[l + 2] * b[l + 2]
        p3 += a[l + 3] * b[l + 3]
        l += 4
    while l < n:
        p0 += a[l] * b[l]
        l += 1
    return (p0 + p1) + (p2 + p3)


cdef inline void rfnn_layer1(RFNN* R, double x1, double x2) noexcept nogil:
    # layer 1, the recurrent input node first (docs/scenarios.md §f.2a item 6), and the
    # Gaussian exponents −((O − m)/σ)² of layer 2, left in R.mu for rfnn_memberships
    cdef int i, j, n = R.n_mf
    cdef double d
    cdef double x[2]
    x[0] = x1
    x[1] = x2
    for i in range(2):
        R.O_prev[i] = R.O[i]
        if R.product_form:
            R.O[i] = x[i] * R.r[i] * R.O[i]                 # (27) as printed
        else:
            R.O[i] = x[i] + R.r[i] * R.O[i]                 # (27) corrected, erratum 18
        for j in range(n):
            d = (R.O[i] - R.m[i * MAX_MF + j]) / R.sig[i * MAX_MF + j]
            R.mu[i * MAX_MF + j] = -d * d


cdef inline void rfnn_memberships(RFNN* R) noexcept nogil:
    # layer 2: μ_ij = exp(−((O_i − m_ij)/σ_ij)²), (29)-(30), from rfnn_layer1's exponents
    cdef int i, j
    for i in range(2):
        for j in range(R.n_mf):
            R.mu[i * MAX_MF + j] = exp(R.mu[i * MAX_MF + j])


cdef inline double rfnn_output(RFNN* R) noexcept nogil:
    # layers 3-4 from the memberships: U from O_k, returns Ŵᵀ U
    cdef int j, l, n = R.n_mf
    if R.full:
        for j in range(n):
            for l in range(n):
                R.U[j * n + l] = R.mu[j] * R.mu[MAX_MF + l]  # (31): rule (j, l)
    else:
        for j in range(n):
            R.U[j] = R.mu[j] * R.mu[MAX_MF + j]
    return rfnn_dot(R.W, R.U, R.n_rules)                  # (35)-(36)


cdef inline void rfnn_adapt_weights(RFNN* R, double s) noexcept nogil:
    # (19) with σ-modification, then norm projection (docs/algorithms.md §c.4 step 18)
    cdef int l
    cdef double norm2, scale
    for l in range(R.n_rules):
        R.W[l] += R.T * (R.eta_w * R.U[l] * s - R.sigma_w * R.W[l])
    norm2 = rfnn_dot(R.W, R.W, R.n_rules)
    if norm2 > R.W_max * R.W_max:
        scale = R.W_max / sqrt(norm2)
        for l in range(R.n_rules):
            R.W[l] *= scale


cdef inline void rfnn_backprop(RFNN* R, double delta) noexcept nogil:
    # one gradient step on means, widths and recurrent weights: θ += η δ ∂y/∂θ
    # (Lee & Teng 2000 style; outside the Lyapunov proof). ∂O/∂r is truncated to O(N−1).
    cdef int i, j, l, n = R.n_mf, idx
    cdef double dy_dmu, mu, diff, s2, g_r
    for i in range(2):
        g_r = 0.0
        for j in range(n):
            idx = i * MAX_MF + j
            dy_dmu = 0.0
            if R.full:
                for l in range(n):
                    if i == 0:
                        dy_dmu += R.W[j * n + l] * R.mu[MAX_MF + l]
                    else:
                        dy_dmu += R.W[l * n + j] * R.mu[l]
            else:
                dy_dmu = R.W[j] * R.mu[(1 - i) * MAX_MF + j]
            mu = R.mu[idx]
            diff = R.O[i] - R.m[idx]
            s2 = R.sig[idx] * R.sig[idx]
            g_r += dy_dmu * mu * (-2.0 * diff / s2) * R.O_prev[i]
            R.m[idx] += R.eta_m * delta * dy_dmu * mu * 2.0 * diff / s2
            R.sig[idx] += R.eta_sig * delta * dy_dmu * mu * 2.0 * diff * diff / (s2 * R.sig[idx])
            if R.sig[idx] < R.sig_min:
                R.sig[idx] = R.sig_min
        R.r[i] = clip(R.r[i] + R.eta_r * delta * g_r, -0.99, 0.99)
