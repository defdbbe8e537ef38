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


# Layers 3-4 and the weight law are written once, for ``lanes`` networks of the same shape
# stored plane by plane (value l of network j at [l * lanes + j]). The single run calls them
# with lanes = 1 on the RFNN struct's own arrays; the batch kernel with all its lanes on
# planes, where the loop over the lanes vectorises. Each lane gets the same operations in
# the same order either way, so the two agree bit for bit.

cdef inline void rfnn_dot_planes(const double* a, const double* b, int n, int lanes,
                                 double* part, double* out) noexcept nogil:
    # out_j = Σ_l a_lj b_lj in four interleaved partial sums (``part``: 4 × lanes scratch),
    # added pairwise at the end: four independent chains of additions per lane instead of
    # one. The Python twin (frictionlab/rfnn.py:_dot) sums in the same order.
    cdef int j, l = 0, q
    for q in range(4 * lanes):
        part[q] = 0.0
    while l + 4 <= n:
        for q in range(4):
            for j in range(lanes):
                part[q * lanes + j] += a[(l + q) * lanes + j] * b[(l + q) * lanes + j]
        l += 4
    while l < n:
        for j in range(lanes):
            part[j] += a[l * lanes + j] * b[l * lanes + j]
        l += 1
    for j in range(lanes):
        out[j] = (part[j] + part[lanes + j]) + (part[2 * lanes + j] + part[3 * lanes + j])


cdef inline double rfnn_dot(const double* a, const double* b, int n) noexcept nogil:
    # Σ a_l b_l of one network (rfnn_dot_planes with one lane)
    cdef double part[4]
    cdef double out
    rfnn_dot_planes(a, b, n, 1, part, &out)
    return out


cdef inline void rfnn_rules_planes(const double* mu, double* U, int n_mf, bint full,
                                   int lanes) noexcept nogil:
    # layer 3, (31): rule (a, b) fires U = μ_1a μ_2b (full, 25 rules) or rule a fires
    # μ_1a μ_2a (diagonal); mu holds the memberships μ_ij at plane i·MAX_MF + j
    cdef int a, b, j
    if full:
        for a in range(n_mf):
            for b in range(n_mf):
                for j in range(lanes):
                    U[(a * n_mf + b) * lanes + j] = (mu[a * lanes + j]
                                                     * mu[(MAX_MF + b) * lanes + j])
    else:
        for a in range(n_mf):
            for j in range(lanes):
                U[a * lanes + j] = mu[a * lanes + j] * mu[(MAX_MF + a) * lanes + j]


cdef inline void rfnn_weights_planes(double* W, const double* U, const double* s, int n_rules,
                                     int lanes, const double* T, const double* eta_w,
                                     const double* sigma_w, const double* W_max,
                                     double* part, double* scale) noexcept nogil:
    # (19) with σ-modification, then the norm projection ‖Ŵ‖ ≤ W_max (docs/algorithms.md
    # §c.4 step 18), for each lane j with its own s_j and gains; part: 4 × lanes and
    # scale: lanes scratch
    cdef int j, l
    cdef bint project = False
    for l in range(n_rules):
        for j in range(lanes):
            W[l * lanes + j] += T[j] * (eta_w[j] * U[l * lanes + j] * s[j]
                                        - sigma_w[j] * W[l * lanes + j])
    rfnn_dot_planes(W, W, n_rules, lanes, part, scale)
    for j in range(lanes):
        if scale[j] > W_max[j] * W_max[j]:
            scale[j] = W_max[j] / sqrt(scale[j])
            project = True
        else:
            scale[j] = 1.0                  # Ŵ · 1.0 is Ŵ exactly
    if project:
        for l in range(n_rules):
            for j in range(lanes):
                W[l * lanes + j] *= scale[j]


cdef inline void rfnn_recurrent(RFNN* R, double x1, double x2) noexcept nogil:
    # layer 1: the recurrent input nodes O_i(N) (docs/scenarios.md §f.2a item 6)
    cdef int i
    cdef double x[2]
    x[0] = x1
    x[1] = x2
    for i in range(2):
        R.O_prev[i] = R.O[i]
        if R.product_form:
            R.O[i] = x[i] * R.r[i] * R.O[i]                 # (27) as printed
        else:
            R.O[i] = x[i] + R.r[i] * R.O[i]                 # (27) corrected, erratum 18


cdef inline void rfnn_exponents_planes(const double* O, const double* m, const double* sig,
                                       double* mu, int n_mf, int lanes) noexcept nogil:
    # layer 2's Gaussian exponents −((O_i − m_ij)/σ_ij)² into mu, plane i·MAX_MF + j (O:
    # plane i); rfnn_memberships takes their exp
    cdef int i, q, j, at
    cdef double d
    for i in range(2):
        for q in range(n_mf):
            at = (i * MAX_MF + q) * lanes
            for j in range(lanes):
                d = (O[i * lanes + j] - m[at + j]) / sig[at + j]
                mu[at + j] = -d * d


cdef inline void rfnn_memberships(RFNN* R) noexcept nogil:
    # layer 2: μ_ij = exp(−((O_i − m_ij)/σ_ij)²), (29)-(30), from rfnn_recurrent's O_i
    cdef int i, j
    rfnn_exponents_planes(R.O, R.m, R.sig, R.mu, R.n_mf, 1)
    for i in range(2):
        for j in range(R.n_mf):
            R.mu[i * MAX_MF + j] = exp(R.mu[i * MAX_MF + j])


cdef inline double rfnn_output(RFNN* R) noexcept nogil:
    # layers 3-4 from the memberships: U from O_k, returns Ŵᵀ U, (31), (35)-(36)
    cdef double part[4]
    cdef double value
    rfnn_rules_planes(R.mu, R.U, R.n_mf, R.full, 1)
    rfnn_dot_planes(R.W, R.U, R.n_rules, 1, part, &value)
    return value


cdef inline void rfnn_adapt_weights(RFNN* R, double s) noexcept nogil:
    # (19) with σ-modification, then norm projection (docs/algorithms.md §c.4 step 18)
    cdef double part[4]
    cdef double scale
    rfnn_weights_planes(R.W, R.U, &s, R.n_rules, 1, &R.T, &R.eta_w, &R.sigma_w, &R.W_max,
                        part, &scale)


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
