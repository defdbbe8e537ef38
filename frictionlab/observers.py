"""LuGre friction-state observers.

:class:`LuGreObserver` is the fixed-parameter observer (spec §c.3 steps 5–9 with
η = 0), optionally with output injection as in Canudas de Wit et al. (1995):

    ẑ' = ω − λ_n(ω) ẑ + k·err,     λ_n(ω) = σ0n |ω| / S_n(ω)
    τ̂_f = σ0n ẑ + σ1n ẑ' + σ2n ω

where err is the controller's feedback error (s for SMC, e = θ_d − θ for PID;
the sign is + for e = θ_d − θ, spec §d.4). Over one sample the observer is
advanced *exactly* for ω and err held (spec §c.3 step 7):

    ẑ_{k+1} = e^{−λT} ẑ_k + (ω_k + k·err_k) T φ1(λT),  clipped to ±z_max

which is unconditionally stable and keeps |ẑ| ≤ max(Fc,Fs)/σ0n (spec §e.3).
The rate ẑ' used in τ̂_f is the exact interval mean ``(ẑ^m − ẑ_k)/T`` of the
model part by default (spec §c.3 step 8), or the instantaneous
``ω − λ ẑ`` (the benchmark workload's form).

The compiled mirror is ``_kernels/observer.pxd``. Adaptive observers (the
paper's (16)–(18) and the provably stable variant) come with issue 3.
"""

from __future__ import annotations

import dataclasses
import math

from .friction import bristle_rate, phi1
from .params import LuGreParams

__all__ = ["LuGreObserver", "ObserverState"]


@dataclasses.dataclass(frozen=True)
class LuGreObserver:
    """Fixed-parameter LuGre observer settings.

    Parameters
    ----------
    nominal : LuGreParams or None
        The identified friction the observer assumes; ``None`` takes the
        simulated plant's (an exact model).
    k : float
        Output-injection gain on the feedback error (1/s per unit of err);
        0 gives the paper's (12).
    rate : {"interval", "instantaneous"}
        How ẑ' in τ̂_f is formed (see the module docstring).
    rate_includes_injection : bool
        Add the injection to ẑ' in τ̂_f (Canudas et al. 1995, experiment E8).
        Off by default, as in the spec's PSV (§c.3 step 8).
    z_max : float or None
        Clip bound on |ẑ|, rad; ``None`` gives 2 max(Fc, Fs)/σ0 (spec §c.3).
    """

    nominal: LuGreParams | None = None
    k: float = 0.0
    rate: str = "interval"
    rate_includes_injection: bool = False
    z_max: float | None = None

    def __post_init__(self):
        if self.nominal is not None and not isinstance(self.nominal, LuGreParams):
            raise ValueError(f"LuGreObserver.nominal = {self.nominal!r}: must be LuGreParams or None")
        if not math.isfinite(self.k):
            raise ValueError(f"LuGreObserver.k = {self.k!r}: must be finite")
        if self.rate not in ("interval", "instantaneous"):
            raise ValueError(f"LuGreObserver.rate = {self.rate!r}: must be 'interval' or 'instantaneous'")
        if self.z_max is not None and not self.z_max > 0:
            raise ValueError(f"LuGreObserver.z_max = {self.z_max!r}: must be > 0")

    def bind(self, friction: LuGreParams) -> "LuGreObserver":
        """Fill ``nominal`` and ``z_max`` from the plant's friction where unset."""
        nominal = self.nominal or friction
        z_max = self.z_max if self.z_max is not None else 2.0 * nominal.F_max / nominal.sigma0
        return dataclasses.replace(self, nominal=nominal, z_max=z_max)

    def kernel_config(self) -> dict:
        """The plain values the compiled observer is built from (bound settings only)."""
        n = self.nominal
        return {"nominal": (n.sigma0, n.sigma1, n.sigma2, n.Fc, n.Fs, n.vs), "k": float(self.k),
                "z_max": float(self.z_max), "instantaneous": self.rate == "instantaneous",
                "rate_injected": bool(self.rate_includes_injection)}

    def stepper(self, T: float) -> "ObserverState":
        """A stateful Python twin at sample period T (bound settings only)."""
        return ObserverState(self, T)


class ObserverState:
    """The observer's state ẑ and its per-sample step (Python twin of ``observer.pxd``)."""

    def __init__(self, settings: LuGreObserver, T: float):
        self.settings = settings
        self.T = T
        self.reset()

    def reset(self) -> None:
        """ẑ = 0."""
        self.zhat = 0.0
        self.zhat_next = 0.0
        self.zhat_dot = 0.0
        self.tau_f = 0.0

    def observe(self, omega: float, err: float) -> float:
        """Friction estimate τ̂_f from the current ẑ; prepares ẑ_{k+1}."""
        s, n, T = self.settings, self.settings.nominal, self.T
        lam = bristle_rate(omega, n)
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
        self.tau_f = n.sigma0 * self.zhat + n.sigma1 * self.zhat_dot + n.sigma2 * omega
        return self.tau_f

    def commit(self) -> None:
        """ẑ_k ← clip(ẑ_{k+1}, ±z_max)."""
        zmax = self.settings.z_max
        self.zhat = min(max(self.zhat_next, -zmax), zmax)
