"""sympy checks of the derivations in docs/lyapunov.md (§d.9 lists them).

Each check returns True when the identity or inequality holds; ``python
docs/scripts/lyapunov_checks.py`` prints them, ``tests/test_docs.py`` asserts them.
"""

import sympy as sp

s, zt, zh, zhd, w, f = sp.symbols("s ztilde zhat zhat_dot omega f", real=True)
J, a, k1, kz = sp.symbols("J alpha k1 k_z", positive=True)
m0, m1, m2, m0n, th0 = sp.symbols("mu0 mu1 mu2 mu0n theta0", positive=True)
h0, h1, h2, hth0 = sp.symbols("mu0hat mu1hat mu2hat theta0hat", real=True)
e0, e1, e2 = sp.symbols("eta0 eta1 eta2", positive=True)
z = zh + zt


def check_d1():
    """J ṡ = −α s + μ0(1 − μ1 f) z̃ + (1 − μ1 f) ẑ μ̃0 + ẑ' μ̃1 + ω μ̃2 (no RFNN, no τ_us)."""
    zdot = w - m0 * f * z                          # (2) with f = g|ω|
    zhat_dot = w - h0 * f * zh                     # (12)
    tau_f = m0 * z + m1 * zdot + m2 * w            # (5)
    tau_f_hat = h0 * zh + h1 * zhat_dot + h2 * w   # corrected (10)
    Jsdot = -a * s + tau_f - tau_f_hat             # erratum 3
    target = (-a * s + m0 * (1 - m1 * f) * zt + (1 - m1 * f) * zh * (m0 - h0)
              + zhat_dot * (m1 - h1) + w * (m2 - h2))
    ztdot = zdot - zhat_dot
    return (sp.expand(Jsdot - target) == 0
            and sp.expand(ztdot - (-m0 * f * zt - f * zh * (m0 - h0))) == 0)   # (13)


def vdot_paper_residual():
    """V̇1 of the printed (14) with the corrected (16)–(18): the residual."""
    zhat_dot = w - h0 * f * zh
    Jsdot = (-a * s + m0 * (1 - m1 * f) * zt + (1 - m1 * f) * zh * (m0 - h0)
             + zhat_dot * (m1 - h1) + w * (m2 - h2))
    ztdot = -m0 * f * zt - f * zh * (m0 - h0)
    laws = [e0 * zh * s, e1 * zhat_dot * s, e2 * w * s]          # corrected (16)–(18)
    tilde = [m0 - h0, m1 - h1, m2 - h2]
    Vdot = s * Jsdot + zt * ztdot + sum(-t * law / e
                                        for t, law, e in zip(tilde, laws, (e0, e1, e2)))
    return sp.expand(Vdot)


def check_d3():
    """The residual equals −ΦᵀMΦ with the paper's M (with ẑ), and sym(M) has negative minors."""
    R = vdot_paper_residual()
    mt0 = sp.Symbol("mt0", real=True)
    R = sp.expand(R.subs(h0, m0 - mt0))
    Phi = sp.Matrix([s, zt, mt0])
    M = sp.Matrix([[a, m0 * (m1 * f - 1), m1 * zh * f], [0, m0 * f, zh * f], [0, 0, 0]])
    ok = sp.expand(R + (Phi.T * M * Phi)[0]) == 0
    Ms = (M + M.T) / 2
    minor_23 = sp.simplify(Ms[1:, 1:].det())
    minor_12 = sp.expand(Ms[:2, :2].det())
    ok &= sp.simplify(minor_23 + zh**2 * f**2 / 4) == 0
    ok &= sp.simplify(minor_12 - (a * m0 * f - m0**2 * (1 - m1 * f)**2 / 4)) == 0
    ok &= sp.limit(minor_12, f, 0) == -m0**2 / 4
    return bool(ok)


def check_d4():
    """Known parameters with injection: V = (Js − μ1 z̃)²/(2J) + c z̃²/2 gives the stated V̇."""
    ztdot = -m0 * f * zt - kz * s
    Jsdot = -a * s + m0 * zt + m1 * ztdot
    c = (m0 + a * m1 / J) / kz
    x = J * s - m1 * zt                                # ẋ = J ṡ − μ1 z̃'
    Vdot = x / J * (Jsdot - m1 * ztdot) + c * zt * ztdot
    target = -a * s**2 - m0 * m1 / J * zt**2 - c * m0 * f * zt**2
    return sp.expand(Vdot - target) == 0


def check_d5():
    """PSV: J ṡ, z̃', and V̇ with every cross term cancelled; the determinant condition."""
    fn = f                                            # (A1): μ0 f = μ0n f_n
    zdot = w - m0n * fn * z
    zhat_dot_m = w - m0n * fn * zh
    zhat_dot = zhat_dot_m + kz * s
    tau_f = th0 * z + m1 * zdot + m2 * w
    tau_f_hat = hth0 * zh + h1 * zhat_dot_m + h2 * w
    Jsdot = sp.expand(-a * s + tau_f - tau_f_hat)
    ok = sp.expand(Jsdot - (-a * s + th0 * zt - m1 * m0n * fn * zt + zh * (th0 - hth0)
                            + zhat_dot_m * (m1 - h1) + w * (m2 - h2))) == 0
    ztdot = sp.expand(zdot - zhat_dot)
    ok &= sp.expand(ztdot - (-m0n * fn * zt - kz * s)) == 0
    laws = [e0 * zh * s, e1 * zhat_dot_m * s, e2 * w * s]
    tilde = [th0 - hth0, m1 - h1, m2 - h2]
    Vdot = (s * Jsdot + th0 / kz * zt * ztdot
            + sum(-t * law / e for t, law, e in zip(tilde, laws, (e0, e1, e2))))
    target = -a * s**2 - m1 * m0n * fn * s * zt - th0 * m0n * fn / kz * zt**2
    ok &= sp.expand(Vdot - target) == 0
    Q = sp.Matrix([[a, m1 * m0n * fn / 2], [m1 * m0n * fn / 2, th0 * m0n * fn / kz]])
    fstar = 4 * a * th0 / (kz * m1**2 * m0n)
    ok &= sp.simplify(Q.det() - m0n**2 * m1**2 * fn * (fstar - fn) / 4) == 0
    cc = sp.Symbol("c", positive=True)
    young = (-(1 - cc) * a * s**2 - th0 * m0n * fn / kz * (1 - fn / (cc * fstar)) * zt**2)
    remainder = sp.simplify(target - young)            # must be ≤ 0: a negative square
    ok &= sp.simplify(remainder + (2 * a * cc * s + m1 * m0n * fn * zt)**2 / (4 * a * cc)) == 0
    return bool(ok)


def check_steady_state():
    """Erratum 28: at ẑ' = 0, μ̂0 ẑ_ss = ω/f = sgn(ω)/g whatever μ̂0 is."""
    g = sp.Symbol("g", positive=True)
    wp = sp.Symbol("w", positive=True)
    zss = sp.solve(sp.Eq(wp - h0 * g * wp * zh, 0), zh)[0]
    return sp.simplify(h0 * zss - 1 / g) == 0


def check_boundary_layer():
    """|s| − s sat(s/φ) ≤ φ/4 and |s| − s tanh(s/φ) ≤ 0.2785 φ (x = |s|/φ)."""
    x = sp.Symbol("x", positive=True)
    sat_max = sp.maximum(x - x**2, x, sp.Interval(0, 1))
    xt = sp.nsolve(sp.diff(x - x * sp.tanh(x), x), x, 1.0)
    tanh_max = float((x - x * sp.tanh(x)).subs(x, xt))
    return sat_max == sp.Rational(1, 4) and abs(tanh_max - 0.2785) < 5e-5


def check_leakage():
    """σ-modification: μ̃(μ − μn − μ̃) = −μ̃²/2 + (μ − μn)²/2 − (μ̃ − (μ − μn))²/2."""
    mt, d = sp.symbols("mt d", real=True)
    return sp.expand(mt * (d - mt) - (-mt**2 / 2 + d**2 / 2 - (mt - d)**2 / 2)) == 0


def check_dead_zone():
    """Outside the dead zone: ε s − Ê|s| − (E − Ê)(|s| − d_E) = ε s − E|s| + (E − Ê) d_E."""
    eps, E, Eh, dE = sp.symbols("epsilon E Ehat d_E", real=True)
    sa = sp.Symbol("abs_s", positive=True)
    lhs = eps * s - Eh * sa - (E - Eh) * (sa - dE)
    return sp.expand(lhs - (eps * s - E * sa + (E - Eh) * dE)) == 0


CHECKS = {"d.1 J ṡ and (13)": check_d1, "d.3 residual = −ΦᵀMΦ, minors": check_d3,
          "d.4 known parameters": check_d4, "d.5 PSV": check_d5,
          "erratum 28 steady state": check_steady_state, "d.6 boundary layer": check_boundary_layer,
          "d.6 dead zone": check_dead_zone, "d.6 leakage": check_leakage}

if __name__ == "__main__":
    for name, check in CHECKS.items():
        print(f"{name}: {check()}")
