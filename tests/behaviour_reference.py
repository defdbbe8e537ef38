"""Independent references for the behavioural tests: the equations written out again.

Nothing here imports frictionlab's equations. The plant is paper eq. (1) with θ' = ω
(docs/errata.md, erratum 1) and LuGre friction, eqs. (2)-(5):

    θ' = ω,   J ω' = u − τ_d(t) − (σ0 z + σ1 z' + σ2 ω) − k θ,
    z' = ω − σ0 |ω| z / S(ω),   S(ω) = Fc + (Fs − Fc) exp(−(ω/vs)²).

The integrator written here is the one docs/integrator.md §e.1 specifies (RK4 when λh < 0.5
before and after the step, else a Strang split), so the package's can be compared with it to
rounding; ``radau`` integrates the same right-hand side with a stiff solver.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp


class Plant:
    """Plant constants: inertia J, spring k and the six LuGre parameters."""

    def __init__(self, J, sigma0, sigma1, sigma2, Fc, Fs, vs, spring=0.0):
        self.J, self.k = J, spring
        self.s0, self.s1, self.s2, self.Fc, self.Fs, self.vs = sigma0, sigma1, sigma2, Fc, Fs, vs

    @classmethod
    def of(cls, params):
        """The constants of a frictionlab PlantParams (numbers only, no equations)."""
        f = params.friction
        return cls(params.J, f.sigma0, f.sigma1, f.sigma2, f.Fc, f.Fs, f.vs, params.spring)

    def S(self, w):
        return self.Fc + (self.Fs - self.Fc) * math.exp(-(w / self.vs) ** 2)

    def rate(self, w):
        return self.s0 * abs(w) / self.S(w)

    def zdot(self, w, z):
        return w - self.s0 * abs(w) * z / self.S(w)

    def force(self, w, z):
        return self.s0 * z + self.s1 * self.zdot(w, z) + self.s2 * w

    def accel(self, th, w, z, u):
        return (u - self.force(w, z) - self.k * th) / self.J

    def rhs(self, t, y, u, load=None):
        th, w, z = (float(q) for q in y)
        net = u - (load(t) if load else 0.0)
        return [w, self.accel(th, w, z, net), self.zdot(w, z)]

    def jac(self, t, y, u, load=None):
        th, w, z = (float(q) for q in y)
        e = math.exp(-(w / self.vs) ** 2)
        s = self.Fc + (self.Fs - self.Fc) * e
        ds = -2.0 * (self.Fs - self.Fc) * w / self.vs ** 2 * e
        sgn = math.copysign(1.0, w) if w != 0.0 else 0.0
        dzw = 1.0 - (self.s0 * sgn / s - self.s0 * abs(w) * ds / s ** 2) * z
        dzz = -self.s0 * abs(w) / s
        return [[0.0, 1.0, 0.0],
                [-self.k / self.J, -(self.s1 * dzw + self.s2) / self.J,
                 -(self.s0 + self.s1 * dzz) / self.J],
                [0.0, dzw, dzz]]

    def radau(self, x0, u, t0, t1, load=None, rtol=1e-12):
        """The state at t1 from x0 at t0 with u held: Radau with the analytic Jacobian."""
        zscale = max(self.Fc, self.Fs) / self.s0
        sol = solve_ivp(self.rhs, (t0, t1), list(x0), method="Radau", jac=self.jac,
                        args=(u, load), rtol=rtol, atol=[1e-15, 1e-15, 1e-13 * zscale])
        assert sol.success, sol.message
        return sol.y[:, -1]

    # --- the hybrid scheme of docs/integrator.md §e.1, written out ------------------------

    def exact_z(self, z, w, h):
        lam = self.rate(w) * h
        zss = math.copysign(self.S(w) / self.s0, w) if w != 0.0 else 0.0
        return z if w == 0.0 else zss + (z - zss) * math.exp(-lam)

    def rk4(self, x, u0, um, u1, h):
        def f(y, u):
            return np.array([y[1], self.accel(y[0], y[1], y[2], u), self.zdot(y[1], y[2])])
        y = np.array(x, dtype=float)
        k1 = f(y, u0)
        k2 = f(y + 0.5 * h * k1, um)
        k3 = f(y + 0.5 * h * k2, um)
        k4 = f(y + h * k3, u1)
        return tuple(y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4))

    def strang(self, x, u0, um, u1, h):
        th, w, z = x
        z = self.exact_z(z, w, 0.5 * h)

        def f(y, u):
            return np.array([y[1], self.accel(y[0], y[1], z, u)])
        y = np.array([th, w])
        k1 = f(y, u0)
        k2 = f(y + 0.5 * h * k1, um)
        k3 = f(y + 0.5 * h * k2, um)
        k4 = f(y + h * k3, u1)
        th, w = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        return (th, w, self.exact_z(z, w, 0.5 * h))

    def hybrid(self, x, u, t0, T, nsub, load=None):
        """One sample of the hybrid scheme; also returns the branch taken per sub-step."""
        h = T / nsub
        branches = []
        for i in range(nsub):
            t = t0 + i * h
            w0, wm, w1 = (u - (load(s) if load else 0.0) for s in (t, t + 0.5 * h, t + h))
            if self.rate(x[1]) * h < 0.5:
                trial = self.rk4(x, w0, wm, w1, h)
                if self.rate(trial[1]) * h < 0.5:
                    x = trial
                    branches.append("rk4")
                    continue
            x = self.strang(x, w0, wm, w1, h)
            branches.append("strang")
        return x, branches
