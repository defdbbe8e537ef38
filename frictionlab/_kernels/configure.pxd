# Filling the model structs from the plain tuples and dicts the Python side builds
# (frictionlab/_backend.py, the controllers' kernel_config()): shared by the kernels.
from frictionlab._kernels.lugre cimport LuGre
from frictionlab._kernels.observer cimport Observer
from frictionlab._kernels.rfnn cimport RFNN, MAX_MF
from frictionlab._kernels.robust cimport Bound


cdef inline LuGre lugre_from(tuple p):
    cdef LuGre f
    f.sigma0, f.sigma1, f.sigma2, f.Fc, f.Fs, f.vs = p
    f.inv_vs = 1.0 / f.vs
    return f


cdef inline Observer observer_from(dict o, double T):
    cdef Observer obs
    obs.nom = lugre_from(o["nominal"])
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


cdef inline RFNN rfnn_from(dict c):
    cdef RFNN R
    cdef int i, j, n = len(c["means"])
    if n > MAX_MF:
        raise ValueError(f"an RFNN may have at most {MAX_MF} membership functions per input")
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


cdef inline Bound bound_from(tuple b):
    cdef Bound B
    B.E0, B.eta, B.dead_zone, B.sigma, B.E_max, B.phi, B.T, B.printed, B.smooth = b
    B.E = B.E0
    return B
