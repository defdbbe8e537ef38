"""LuGre friction-state observers: fixed, with output injection, and adaptive.

One observer covers the three uses of the package (docs/algorithms.md §c.3,
docs/lyapunov.md §d.4–d.5):

* **fixed** (η = 0): ``ẑ' = ω − λ_n(ω) ẑ``, ``τ̂_f = σ0n ẑ + σ1n ẑ' + σ2n ω``;
* **with output injection** k on the feedback error (Canudas de Wit et al. 1995,
  experiment E8; the PSV's kz·s): ``ẑ' = ω − λ ẑ + k·err``;
* **adaptive** (η > 0), in two law sets:

  ``law="paper"`` — the paper's (12), (16)–(18) with errata 4, 10–12 fixed:

      λ = μ̂0 f(ω),  τ̂_f = μ̂0 ẑ + μ̂1 ẑ' + μ̂2 ω,
      μ̂0' = η0 ẑ s,  μ̂1' = η1 ẑ' s,  μ̂2' = η2 ω s.

  No Lyapunov proof exists for it (docs/lyapunov.md §d.3: the paper's M is indefinite,
  erratum 13), and the steady sliding state gives μ̂0 ẑ_ss = sgn(ω)/g(ω)
  whatever μ̂0 is (erratum 28): it cannot correct a wrong Coulomb level.

  ``law="psv"`` — the provably stable variant (docs/lyapunov.md §d.5): the observer rate is
  the fixed nominal λ = σ0n f(ω), the injection kz·s is added to ẑ' (but kept
  out of the ẑ' used in τ̂_f and the μ1 regressor, docs/algorithms.md §c.3 step 8,
  docs/lyapunov.md §d.7), and the adapted gain θ̂0 is the *output* stiffness:

      τ̂_f = θ̂0 ẑ + μ̂1 ẑ'_m + μ̂2 ω,  θ̂0' = η0 ẑ s,  μ̂1' = η1 ẑ'_m s,  μ̂2' = η2 ω s.

  With V = ½Js² + θ0/(2kz) z̃² + Σ μ̃²/(2η) the cross terms cancel exactly
  (see :func:`lyapunov_function`).

Per sample (docs/algorithms.md §c.3 steps 5–11): with ω and err held over the period the
observer is advanced *exactly*,
``ẑ_{k+1} = e^{−λT} ẑ_k + (ω_k + k·err_k) T φ1(λT)`` clipped to ±z_max —
unconditionally stable, a convex combination that keeps |ẑ| bounded (§e.3).
The adaptation is Euler with σ-modification toward nominal and projection onto
boxes (docs/algorithms.md §c.3 step 11, docs/lyapunov.md §d.6–d.7). The compiled mirror is
``_kernels/observer.pxd``.
"""

from __future__ import annotations

import dataclasses
import math

from ._validate import flag, real
from .friction import phi1, stribeck_level
from .params import LuGreParams

__all__ = ["LuGreObserver", "ObserverState", "lyapunov_function"]


def _clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


def _box(owner, name, box):
    try:
        lo, hi = (real(owner, name, b, allow_inf=True) for b in box)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} = {box!r}: must be a pair (low, high)") from None
    if not (0 <= lo <= hi) or math.isnan(hi):
        raise ValueError(f"{owner}.{name} = {box!r}: need 0 <= low <= high")
    return (lo, hi)


@dataclasses.dataclass(frozen=True)
class LuGreObserver:
    """LuGre friction-state observer settings (fixed when all η are 0).

    Parameters
    ----------
    nominal : LuGreParams or None
        The identified friction the observer assumes; ``None`` takes the
        simulated plant's (an exact model).
    law : {"paper", "psv"}
        Adaptation law set (see the module docstring).
    eta : (η0, η1, η2)
        Adaptation gains, N·m/rad³, N·m·s²/rad³, N·m·s²/rad³; (0, 0, 0) = fixed.
        docs/scenarios.md §f.1 default for the adaptive controllers: (10, 0.1, 10).
    sigma_mu : float
        Leakage rate toward nominal, 1/s (default 0.05, docs/scenarios.md §f.1). It bounds the
        estimates under noise (docs/lyapunov.md §d.7) at the price of a bias: when the true
        parameters differ from the nominal ones (even inside the PSV's model class (A1)) the
        leak pulls the estimates toward the wrong values, and the Lyapunov candidate of
        :func:`lyapunov_function` is no longer non-increasing. Set it to 0 to see the
        proof's case.
    leakage : {"sigma", "e"}
        σ-modification ``−σ(μ̂ − μn)`` (default) or e-modification
        ``−σ|s|(μ̂ − μn)`` (Narendra–Annaswamy; the leak vanishes as s → 0, docs/lyapunov.md §d.6).
    k : float
        Output injection on the feedback error (PSV kz, dimensionless on s;
        1/s on e for PID). The PSV default is 3; the paper's (12) has none.
    mu0_box, mu1_box, mu2_box : (low, high)
        Projection boxes as multiples of the nominal σ0, σ1, σ2. docs/algorithms.md §c.3:
        [0.2, 5]·μ0n, [0, 5]·μ1n and [0, 0.0033] N·m·s/rad = [0, 14.35]·μ2n for
        Table 1. Projection away from 0 for μ̂0 keeps the observer rate positive.
    rate : {"interval", "instantaneous"}
        ẑ' in τ̂_f: the exact interval mean ``(ẑ^m − ẑ_k)/T`` (the default, docs/algorithms.md
        §c.3 step 8) or ``ω − λ ẑ`` (the benchmark workload).
    rate_includes_injection : bool
        Add the injection to that ẑ' (Canudas 1995, E8). Off by default (§c.3 step 8).
    z_max : float or None
        Clip bound on |ẑ|, rad; ``None`` gives 2 max(Fc, Fs)/σ0 of the nominal.
    """

    nominal: LuGreParams | None = None
    law: str = "paper"
    eta: tuple = (0.0, 0.0, 0.0)
    sigma_mu: float = 0.05
    leakage: str = "sigma"
    k: float = 0.0
    mu0_box: tuple = (0.2, 5.0)
    mu1_box: tuple = (0.0, 5.0)
    mu2_box: tuple = (0.0, 14.35)
    rate: str = "interval"
    rate_includes_injection: bool = False
    z_max: float | None = None

    def __post_init__(self):
        owner = "LuGreObserver"
        if self.nominal is not None and not isinstance(self.nominal, LuGreParams):
            raise ValueError(f"{owner}.nominal = {self.nominal!r}: must be LuGreParams or None")
        if self.law not in ("paper", "psv"):
            raise ValueError(f"{owner}.law = {self.law!r}: must be 'paper' or 'psv'")
        try:
            eta = tuple(real(owner, "eta", e) for e in self.eta)
        except (TypeError, ValueError):
            raise ValueError(f"{owner}.eta = {self.eta!r}: must be three finite gains >= 0"
                             ) from None
        if len(eta) != 3 or not all(e >= 0 for e in eta):
            raise ValueError(f"{owner}.eta = {self.eta!r}: must be three finite gains >= 0")
        object.__setattr__(self, "eta", eta)
        object.__setattr__(self, "sigma_mu", real(owner, "sigma_mu", self.sigma_mu))
        if self.sigma_mu < 0:
            raise ValueError(f"{owner}.sigma_mu = {self.sigma_mu!r}: must be finite and >= 0")
        object.__setattr__(self, "k", real(owner, "k", self.k))
        if self.leakage not in ("sigma", "e"):
            raise ValueError(f"{owner}.leakage = {self.leakage!r}: must be 'sigma' or 'e'")
        for name in ("mu0_box", "mu1_box", "mu2_box"):
            object.__setattr__(self, name, _box(owner, name, getattr(self, name)))
        if self.mu0_box[0] <= 0 and self.adaptive:
            raise ValueError(f"{owner}.mu0_box = {self.mu0_box!r}: the lower bound must be > 0 "
                             "(projection away from 0 keeps ẑ bounded, docs/lyapunov.md §d.6)")
        object.__setattr__(self, "rate_includes_injection", flag(
            owner, "rate_includes_injection", self.rate_includes_injection))
        if self.rate not in ("interval", "instantaneous"):
            raise ValueError(f"{owner}.rate = {self.rate!r}: must be 'interval' or 'instantaneous'")
        if self.z_max is not None:
            object.__setattr__(self, "z_max", real(owner, "z_max", self.z_max))
            if not self.z_max > 0:
                raise ValueError(f"{owner}.z_max = {self.z_max!r}: must be > 0")

    @property
    def adaptive(self) -> bool:
        """True when any adaptation gain is positive."""
        return any(e > 0 for e in self.eta)

    def bind(self, friction: LuGreParams) -> "LuGreObserver":
        """Fill ``nominal`` and ``z_max`` from the plant's friction where unset."""
        nominal = self.nominal or friction
        z_max = self.z_max if self.z_max is not None else 2.0 * nominal.F_max / nominal.sigma0
        return dataclasses.replace(self, nominal=nominal, z_max=z_max)

    def boxes(self) -> tuple:
        """Absolute projection boxes ((lo0, hi0), (lo1, hi1), (lo2, hi2)) of a bound observer."""
        n = self.nominal
        return tuple((lo * ref, hi * ref) for (lo, hi), ref in
                     zip((self.mu0_box, self.mu1_box, self.mu2_box),
                         (n.sigma0, n.sigma1, n.sigma2)))

    def kernel_config(self) -> dict:
        """The plain values the compiled observer is built from (bound settings only)."""
        return {"nominal": self.nominal.kernel_config(), "k": float(self.k),
                "z_max": float(self.z_max), "instantaneous": self.rate == "instantaneous",
                "rate_injected": bool(self.rate_includes_injection), "psv": self.law == "psv",
                "eta": self.eta, "sigma_mu": float(self.sigma_mu), "leakage": self.leakage,
                "boxes": self.boxes()}

    def stepper(self, T: float) -> "ObserverState":
        """A stateful Python twin at sample period T (bound settings only)."""
        return ObserverState(self, T)


class ObserverState:
    """The observer's state and per-sample steps (Python twin of ``observer.pxd``)."""

    def __init__(self, settings: LuGreObserver, T: float):
        self.settings = settings
        self.T = T
        self.boxes = settings.boxes()
        self.reset()

    def reset(self) -> None:
        """ẑ = 0 and the estimates at nominal (docs/algorithms.md §c.3 initial values)."""
        n = self.settings.nominal
        self.mu0, self.mu1, self.mu2 = n.sigma0, n.sigma1, n.sigma2
        self.zhat = self.zhat_next = self.zhat_dot = self.tau_f = 0.0

    def observe(self, omega: float, err: float) -> float:
        """τ̂_f from the current ẑ and estimates; prepares ẑ_{k+1} (steps 5–9)."""
        s, n, T = self.settings, self.settings.nominal, self.T
        rate0 = n.sigma0 if s.law == "psv" else self.mu0
        lam = rate0 * abs(omega) / stribeck_level(omega, n)
        x = lam * T
        p = phi1(x)
        zm = math.exp(-x) * self.zhat + omega * T * p
        inj = s.k * err * T * p
        if s.rate == "instantaneous":
            self.zhat_dot = omega - lam * self.zhat
            if s.rate_includes_injection:
                self.zhat_dot += s.k * err
        else:
            self.zhat_dot = (zm - self.zhat) / T
            if s.rate_includes_injection:
                self.zhat_dot += inj / T
        self.zhat_next = zm + inj
        self.tau_f = self.mu0 * self.zhat + self.mu1 * self.zhat_dot + self.mu2 * omega
        return self.tau_f

    def adapt(self, omega: float, s: float) -> None:
        """Step 11: Euler with leakage toward nominal, then projection (old ẑ_k, ẑ'_k)."""
        st = self.settings
        if not st.adaptive:
            return
        sm = st.sigma_mu * abs(s) if st.leakage == "e" else st.sigma_mu
        n, T = st.nominal, self.T
        (lo0, hi0), (lo1, hi1), (lo2, hi2) = self.boxes
        eta0, eta1, eta2 = st.eta
        self.mu0 = _clip(self.mu0 + T * (eta0 * self.zhat * s - sm * (self.mu0 - n.sigma0)),
                         lo0, hi0)
        self.mu1 = _clip(self.mu1 + T * (eta1 * self.zhat_dot * s - sm * (self.mu1 - n.sigma1)),
                         lo1, hi1)
        self.mu2 = _clip(self.mu2 + T * (eta2 * omega * s - sm * (self.mu2 - n.sigma2)), lo2, hi2)

    def commit(self) -> None:
        """ẑ_k ← clip(ẑ_{k+1}, ±z_max)."""
        zmax = self.settings.z_max
        self.zhat = _clip(self.zhat_next, -zmax, zmax)


def lyapunov_function(result, plant, observer: LuGreObserver, J: float):
    """The Lyapunov candidate of the observer's law set along a run (a simulation diagnostic).

    * ``law="psv"`` (docs/lyapunov.md §d.5, without the W̃ and Ẽ terms):
      ``V = ½ J s² + θ0/(2 kz) z̃² + θ̃0²/(2η0) + μ̃1²/(2η1) + μ̃2²/(2η2)``. It is a
      Lyapunov function inside the model class (A1) (uniform friction variation,
      ωs known, τ_d = 0) and the validity region |ω| < c f* τ_min.
    * ``law="paper"``: the paper's (14) as printed,
      ``V1 = ½ J s² + ½ z̃² + Σ μ̃i²/(2ηi)`` — dimensionally inconsistent
      (erratum 8) and not decreasing in general (errata 13, 17): shown to see why.

    Both use the true θ0 = σ0, μ1 = σ1, μ2 = σ2 of ``plant`` and z̃ = z − ẑ.

    Parameters
    ----------
    result : Result
        A run of an adaptive ``SMC_OB`` (channels s, zhat, mu0_hat, mu1_hat, mu2_hat).
    plant : PlantParams
        The true plant.
    observer : LuGreObserver
        The (bound) observer of the run.
    J : float
        The true inertia, kg·m².

    Returns
    -------
    numpy.ndarray or None
        V at the sample instants (J), or None when the candidate is not defined
        (an η is 0, or the PSV has kz ≤ 0).
    """
    if not all(e > 0 for e in observer.eta) or (observer.law == "psv" and observer.k <= 0):
        return None
    f = plant.friction
    s = result["s"]
    z_tilde = result.z[:-1] - result["zhat"]
    eta0, eta1, eta2 = observer.eta
    weight = f.sigma0 / observer.k if observer.law == "psv" else 1.0
    return (0.5 * J * s * s + 0.5 * weight * z_tilde ** 2
            + (f.sigma0 - result["mu0_hat"]) ** 2 / (2 * eta0)
            + (f.sigma1 - result["mu1_hat"]) ** 2 / (2 * eta1)
            + (f.sigma2 - result["mu2_hat"]) ** 2 / (2 * eta2))
