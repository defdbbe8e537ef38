"""The recurrent fuzzy neural network (RFNN) of the paper, corrected (docs/algorithms.md §c.4).

Four layers, two inputs (paper Fig. 1, eqs. (27)–(38) with errata 18–22):

1. **recurrent input layer** ``O_i(N) = x_i(N) + r_i O_i(N−1)`` — the standard
   self-feedback node. The printed (27), a product ``x·r·O(N−1)``, starts at
   O(0) = 0 and stays zero forever (erratum 18); it is available as
   ``recurrent="product"`` only to show that.
2. **membership layer** ``μ_ij = exp(−((O_i − m_ij)/σ_ij)²)`` — σ is the width,
   not the standard deviation (erratum 19); 5 per input, means (−1, −½, 0, ½, 1),
   σ = 0.5.
3. **rule layer** ``U_{(j,l)} = μ_1j μ_2l``: 25 rules with full connection
   (``rules="full"``, the default), or the paper's "5 rules" by a one-to-one
   pairing ``U_j = μ_1j μ_2j`` (``rules="diag"``; erratum 21).
4. **output layer** ``τ̂_d = Ŵᵀ U``.

Only Ŵ is adapted by the Lyapunov-derived law (19) (erratum 22), with
σ-modification and norm projection (docs/algorithms.md §c.4 step 18, docs/lyapunov.md §d.6):
``Ŵ ← Ŵ + T(η_w U s − σ_w Ŵ)``, then ``‖Ŵ‖ ≤ W_max``.

The online back-propagation of means, widths and recurrent weights that the
paper omits ("we omit the online learning algorithm") is available, **off by
default and outside the Lyapunov proof** (docs/lyapunov.md §d.8): ``θ ← θ + η_θ δ ∂τ̂_d/∂θ``
with δ = T·s in the loop (δ = target − output when fitting offline, see
:meth:`RFNNState.fit`), in the style of Lee & Teng (2000) and Lin et al. Their
convergence analysis (discrete Lyapunov) bounds the rates, roughly
``0 < η_θ < 2 / max‖∂y/∂θ‖²``; with the default structure ``|∂y/∂m| ≲
2.3·‖Ŵ‖/σ``, so rates around 0.1–1 for δ in N·m are safe for ‖Ŵ‖ ≤ 0.05 N·m.

The compiled mirror is ``_kernels/rfnn.pxd``.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

from ._validate import real

__all__ = ["RFNN", "RFNNState", "INPUTS"]

#: Selectable input pairs and what they mean (docs/algorithms.md §c.4 step 12).
INPUTS = {
    ("omega_d", "omega_d_dot"): "desired velocity and acceleration (noise-free; the default)",
    ("s", "s_dot"): "sliding variable and its difference quotient (noisy with an encoder)",
    ("e", "e_dot"): "position error and its rate (noisy with an encoder)",
}

_MAX_MF = 9


@dataclasses.dataclass(frozen=True)
class RFNN:
    """RFNN structure and learning settings (defaults: docs/scenarios.md §f.1).

    Parameters
    ----------
    inputs : tuple of str
        One of the keys of :data:`INPUTS`.
    input_scale : (float, float) or None
        Divides the raw inputs so they span about ±1. ``None``: for
        ("omega_d", "omega_d_dot") the reference's peaks AΩ and AΩ² (docs/scenarios.md §f.2a
        item 6); for ("s", "s_dot") (φ, k1·φ); for ("e", "e_dot") (φ/k1, φ)
        — frictionlab's choice, the docs give none.
    means : tuple of float
        Membership means, the same for both inputs (at most 9).
    width : float
        Gaussian width σ (> 0).
    recurrent : float
        Self-feedback weight r (|r| < 1).
    rules : {"full", "diag"}
        25-rule full connection or the printed 5 diagonal rules.
    form : {"additive", "product"}
        The recurrent node: corrected (27) or as printed (degenerate; warns).
    eta_w : float or None
        Weight gain η_w, N·m/rad; ``None``: 0.3 with the paper law set, 0.1 with
        the PSV (docs/scenarios.md §f.2a item 8).
    sigma_w : float
        σ-modification of Ŵ, 1/s.
    W_max : float
        Norm bound on Ŵ, N·m.
    learn_means, learn_widths, learn_recurrent : float
        Back-propagation rates; 0 (the default) leaves the structure fixed.
    """

    inputs: tuple = ("omega_d", "omega_d_dot")
    input_scale: tuple | None = None
    means: tuple = (-1.0, -0.5, 0.0, 0.5, 1.0)
    width: float = 0.5
    recurrent: float = 0.1
    rules: str = "full"
    form: str = "additive"
    eta_w: float | None = None
    sigma_w: float = 0.01
    W_max: float = 0.05
    learn_means: float = 0.0
    learn_widths: float = 0.0
    learn_recurrent: float = 0.0

    def __post_init__(self):
        owner = "RFNN"
        object.__setattr__(self, "inputs", tuple(self.inputs))
        if self.inputs not in INPUTS:
            raise ValueError(f"{owner}.inputs = {self.inputs!r}: choose one of "
                             f"{[list(k) for k in INPUTS]}")
        if self.input_scale is not None:
            scale = tuple(real(owner, "input_scale", v) for v in self.input_scale)
            if len(scale) != 2 or not all(v > 0 for v in scale):
                raise ValueError(f"{owner}.input_scale = {self.input_scale!r}: two numbers > 0")
            object.__setattr__(self, "input_scale", scale)
        means = tuple(real(owner, "means", m) for m in self.means)
        if not 1 <= len(means) <= _MAX_MF:
            raise ValueError(f"{owner}.means = {self.means!r}: 1 to {_MAX_MF} finite numbers")
        object.__setattr__(self, "means", means)
        for name in ("width", "recurrent", "sigma_w", "W_max", "learn_means", "learn_widths",
                     "learn_recurrent") + (("eta_w",) if self.eta_w is not None else ()):
            object.__setattr__(self, name, real(owner, name, getattr(self, name)))
        if not self.width > 0:
            raise ValueError(f"{owner}.width = {self.width!r}: must be > 0")
        if not abs(self.recurrent) < 1:
            raise ValueError(f"{owner}.recurrent = {self.recurrent!r}: "
                             "|r| must be < 1 (stable node)")
        if self.rules not in ("full", "diag"):
            raise ValueError(f"{owner}.rules = {self.rules!r}: must be 'full' or 'diag'")
        if self.form not in ("additive", "product"):
            raise ValueError(f"{owner}.form = {self.form!r}: must be 'additive' or 'product'")
        if self.form == "product":
            warnings.warn("RFNN(form='product') is the paper's (27) as printed: with O(0) = 0 the "
                          "recurrent node stays 0 forever and the network is degenerate "
                          "(erratum 18)", UserWarning, stacklevel=3)
        if self.eta_w is not None and not self.eta_w >= 0:
            raise ValueError(f"{owner}.eta_w = {self.eta_w!r}: must be finite and >= 0")
        for name in ("sigma_w", "W_max", "learn_means", "learn_widths", "learn_recurrent"):
            v = getattr(self, name)
            if not v >= 0 or (name == "W_max" and v == 0):
                raise ValueError(f"{owner}.{name} = {v!r}: must be finite and "
                                 f"{'> 0' if name == 'W_max' else '>= 0'}")

    @property
    def n_rules(self) -> int:
        """Number of rules l (the length of U and Ŵ)."""
        n = len(self.means)
        return n * n if self.rules == "full" else n

    @property
    def learns_structure(self) -> bool:
        """True when back-propagation of means, widths or recurrent weights is on."""
        return bool(self.learn_means or self.learn_widths or self.learn_recurrent)

    def bind(self, law: str, reference, k1: float, phi: float) -> "RFNN":
        """Fill ``eta_w`` (by law set) and ``input_scale`` (from the reference or gains)."""
        eta_w = self.eta_w if self.eta_w is not None else (0.3 if law == "paper" else 0.1)
        scale = self.input_scale
        if scale is None:
            if self.inputs[0] == "omega_d":
                if reference.kind != "sine":
                    raise ValueError("RFNN.input_scale: give it explicitly for a non-sine "
                                     "reference (the default uses the sine's AΩ and AΩ²)")
                w = 2 * math.pi * reference.frequency
                scale = (abs(reference.amplitude) * w, abs(reference.amplitude) * w * w)
            elif self.inputs[0] == "s":
                scale = (phi, k1 * phi)
            else:
                scale = (phi / k1, phi)
        return dataclasses.replace(self, eta_w=eta_w, input_scale=scale)

    def kernel_config(self, T: float) -> dict:
        """Plain values for the compiled network (bound settings only)."""
        return {"means": self.means, "width": self.width, "recurrent": self.recurrent,
                "full": self.rules == "full", "product": self.form == "product",
                "T": T, "eta_w": self.eta_w, "sigma_w": self.sigma_w, "W_max": self.W_max,
                "learn": (self.learn_means, self.learn_widths, self.learn_recurrent),
                "inputs": ("omega_d", "s", "e").index(self.inputs[0]),
                "scale": self.input_scale}

    def stepper(self, T: float) -> "RFNNState":
        """A stateful Python twin (bound settings, or ``eta_w`` given)."""
        return RFNNState(self, T)


def _dot(a, b) -> float:
    """Σ a_l b_l summed as the kernel sums it (four interleaved partial sums, then pairwise),
    so that twin and kernel agree to the last bit."""
    p = [0.0, 0.0, 0.0, 0.0]
    full = len(a) - len(a) % 4
    for i in range(full):
        p[i % 4] += a[i] * b[i]
    for i in range(full, len(a)):
        p[0] += a[i] * b[i]
    return (p[0] + p[1]) + (p[2] + p[3])


class RFNNState:
    """The network's state and its per-sample steps (Python twin of ``rfnn.pxd``).

    Examples
    --------
    >>> net = RFNN(eta_w=0.3).stepper(T=0.004)
    >>> net.forward(0.5, -0.2)       # Ŵ = 0 initially
    0.0
    >>> len(net.U)
    25
    """

    def __init__(self, settings: RFNN, T: float):
        self.settings = settings
        self.T = T
        self.reset()

    def reset(self) -> None:
        """O = 0, Ŵ = 0 and the structure back at its settings."""
        st = self.settings
        n = len(st.means)
        self.m = [list(st.means), list(st.means)]
        self.sig = [[st.width] * n, [st.width] * n]
        self.r = [st.recurrent, st.recurrent]
        self.O = [0.0, 0.0]
        self.O_prev = [0.0, 0.0]
        self.mu = [[0.0] * n, [0.0] * n]
        self.U = [0.0] * st.n_rules
        self.W = [0.0] * st.n_rules

    def forward(self, x1: float, x2: float) -> float:
        """Layers 1–4 for the (scaled) inputs; returns τ̂_d = Ŵᵀ U (N·m)."""
        st = self.settings
        n = len(st.means)
        for i, x in enumerate((x1, x2)):
            self.O_prev[i] = self.O[i]
            if st.form == "product":
                self.O[i] = x * self.r[i] * self.O[i]
            else:
                self.O[i] = x + self.r[i] * self.O[i]
            for j in range(n):
                d = (self.O[i] - self.m[i][j]) / self.sig[i][j]
                self.mu[i][j] = math.exp(-d * d)
        mu1, mu2 = self.mu
        if st.rules == "full":
            self.U = [mu1[j] * mu2[k] for j in range(n) for k in range(n)]
        else:
            self.U = [mu1[j] * mu2[j] for j in range(n)]
        return _dot(self.W, self.U)

    def adapt_weights(self, s: float) -> None:
        """(19) with σ-modification, then ‖Ŵ‖ ≤ W_max (docs/algorithms.md §c.4 step 18)."""
        st, T = self.settings, self.T
        self.W = [w + T * (st.eta_w * u * s - st.sigma_w * w) for w, u in zip(self.W, self.U)]
        norm2 = _dot(self.W, self.W)
        if norm2 > st.W_max * st.W_max:
            scale = st.W_max / math.sqrt(norm2)
            self.W = [w * scale for w in self.W]

    def backprop(self, delta: float, sig_min: float = 1e-3) -> None:
        """One gradient step ``θ += η_θ δ ∂τ̂_d/∂θ`` on means, widths, recurrent weights."""
        st = self.settings
        n = len(st.means)
        for i in range(2):
            g_r = 0.0
            for j in range(n):
                if st.rules == "full":
                    dy_dmu = 0.0
                    for k in range(n):
                        if i == 0:
                            dy_dmu += self.W[j * n + k] * self.mu[1][k]
                        else:
                            dy_dmu += self.W[k * n + j] * self.mu[0][k]
                else:
                    dy_dmu = self.W[j] * self.mu[1 - i][j]
                mu = self.mu[i][j]
                diff = self.O[i] - self.m[i][j]
                s2 = self.sig[i][j] * self.sig[i][j]
                g_r += dy_dmu * mu * (-2.0 * diff / s2) * self.O_prev[i]
                self.m[i][j] += st.learn_means * delta * dy_dmu * mu * 2.0 * diff / s2
                self.sig[i][j] += (st.learn_widths * delta * dy_dmu * mu * 2.0 * diff * diff
                                   / (s2 * self.sig[i][j]))
                if self.sig[i][j] < sig_min:
                    self.sig[i][j] = sig_min
            r = self.r[i] + st.learn_recurrent * delta * g_r
            self.r[i] = -0.99 if r < -0.99 else (0.99 if r > 0.99 else r)

    @property
    def weight_norm(self) -> float:
        """‖Ŵ‖, N·m."""
        return math.sqrt(_dot(self.W, self.W))

    def fit(self, samples, targets, epochs: int = 20, rate: float = 0.5) -> list:
        """Offline supervised fitting (a teaching aid): LMS on Ŵ plus back-propagation.

        For each sample the network is reset to O = 0 (a static map) and, with
        δ = target − output, the output weights take the LMS step
        ``Ŵ += rate·δ·U`` and, when the settings enable it, the structure takes
        the back-propagation step of :meth:`backprop` with the same δ.

        Parameters
        ----------
        samples : sequence of (x1, x2)
        targets : sequence of float
        epochs : int
        rate : float
            LMS step; stable for ``0 < rate < 2/‖U‖²`` (‖U‖ ≤ number of rules).

        Returns
        -------
        list of float
            The mean squared error after each epoch.
        """
        history = []
        for _ in range(epochs):
            for (x1, x2), y in zip(samples, targets):
                self.O = [0.0, 0.0]
                delta = y - self.forward(x1, x2)
                if self.settings.learns_structure:
                    self.backprop(delta)
                self.W = [w + rate * delta * u for w, u in zip(self.W, self.U)]
            sq = 0.0
            for (x1, x2), y in zip(samples, targets):
                self.O = [0.0, 0.0]
                sq += (y - self.forward(x1, x2)) ** 2
            history.append(sq / len(targets))
        return history
