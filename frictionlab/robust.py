"""The robust term τ̂_us = Ê sat(s/φ) with an adaptive bound Ê.

See docs/algorithms.md §c.4 and docs/lyapunov.md §d.6.

The paper's (20)/(22) use ``Ê sgn(s)`` and its (25) integrates ``Ê' = η_E |s|``
for ever (errata 14, 16). frictionlab uses a boundary layer φ (sat), and for the
bound a dead-zone, leakage and projection (docs/algorithms.md §c.4 step 19):

    Ê ← Π_[0, E_max]( Ê + T [η_E max(|s| − d_E, 0) − σ_E (Ê − Ê0)] )

With noise, |s| never vanishes: as printed (``law="printed"``, kept to show
it) Ê climbs to its cap and the control increments grow. The compiled mirror is
``_kernels/robust.pxd``.
"""

from __future__ import annotations

import dataclasses
import math

from ._validate import real

__all__ = ["AdaptiveBound", "BoundState"]


@dataclasses.dataclass(frozen=True)
class AdaptiveBound:
    """Settings of the adaptive bound Ê (defaults: docs/scenarios.md §f.1).

    Parameters
    ----------
    E0 : float
        Initial value and leakage target, N·m.
    eta : float
        η_E, N·m/rad.
    dead_zone : float
        d_E, rad/s: Ê is frozen while |s| ≤ d_E (choose d_E ≥ φ).
    sigma : float
        σ_E leakage, 1/s.
    E_max : float
        Projection bound, N·m.
    law : {"deadzone", "printed"}
        Step 19 above, or the paper's (25) as printed (``Ê' = η_E |s|``, with the
        projection kept so the drift stops at E_max).
    shape : {"sat", "tanh"}
        The boundary-layer function of τ̂_us = Ê·shape(s/φ) (erratum 14; the
        residual inside the layer is ≤ φ/4 for sat, ≤ 0.2785 φ for tanh, §d.6).
    """

    E0: float = 0.0
    eta: float = 0.01
    dead_zone: float = 0.1
    sigma: float = 0.0
    E_max: float = 0.02
    law: str = "deadzone"
    shape: str = "sat"

    def __post_init__(self):
        for name in ("E0", "eta", "dead_zone", "sigma", "E_max"):
            v = real("AdaptiveBound", name, getattr(self, name))
            if v < 0:
                raise ValueError(f"AdaptiveBound.{name} = {v!r}: must be finite and >= 0")
            object.__setattr__(self, name, v)
        if self.E0 > self.E_max:
            raise ValueError(f"AdaptiveBound.E0 = {self.E0!r}: must be <= E_max = {self.E_max!r}")
        if self.law not in ("deadzone", "printed"):
            raise ValueError(f"AdaptiveBound.law = {self.law!r}: must be 'deadzone' or 'printed'")
        if self.shape not in ("sat", "tanh"):
            raise ValueError(f"AdaptiveBound.shape = {self.shape!r}: must be 'sat' or 'tanh'")

    def kernel_config(self, T: float, phi: float) -> tuple:
        """Plain values for the compiled bound."""
        return (self.E0, self.eta, self.dead_zone, self.sigma, self.E_max, phi, T,
                self.law == "printed", self.shape == "tanh")

    def stepper(self, T: float, phi: float) -> "BoundState":
        """A stateful Python twin."""
        return BoundState(self, T, phi)


class BoundState:
    """Ê and its per-sample steps (Python twin of ``robust.pxd``)."""

    def __init__(self, settings: AdaptiveBound, T: float, phi: float):
        self.settings, self.T, self.phi = settings, T, phi
        self.reset()

    def reset(self) -> None:
        """Ê = Ê0."""
        self.E = self.settings.E0

    def term(self, s: float) -> float:
        """τ̂_us = Ê sat(s/φ) (or Ê tanh(s/φ)), N·m."""
        x = s / self.phi
        if self.settings.shape == "tanh":
            return self.E * math.tanh(x)
        return self.E * (-1.0 if x < -1.0 else (1.0 if x > 1.0 else x))

    def adapt(self, s: float) -> None:
        """One update of Ê (step 19, or (25) as printed)."""
        st, a = self.settings, abs(s)
        if st.law == "printed":
            E = self.E + self.T * st.eta * a
        else:
            E = self.E + self.T * (st.eta * max(a - st.dead_zone, 0.0)
                                   - st.sigma * (self.E - st.E0))
        self.E = 0.0 if E < 0.0 else (st.E_max if E > st.E_max else E)
