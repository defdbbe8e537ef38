"""Parameter values: frozen, validated dataclasses and the presets.

Every model parameter of frictionlab lives in one of these dataclasses. They are
validated once, on construction: a bad value raises ``ValueError`` naming the
field and the rule it breaks, so nothing downstream has to re-check.

Naming
------
The code uses the LuGre names of Canudas de Wit et al. (1995). The seed paper
writes the same quantities with other symbols:

==========  ===============  =====================================  =================
code        paper            meaning                                unit (rotary)
==========  ===============  =====================================  =================
``sigma0``  μ0               bristle stiffness                      N·m/rad
``sigma1``  μ1               bristle damping                        N·m·s/rad
``sigma2``  μ2               viscous coefficient                    N·m·s/rad
``Fc``      τc (T_c)         Coulomb level                          N·m
``Fs``      τs (T_s)         stiction level                         N·m
``vs``      ωs               Stribeck velocity                      rad/s
``J``       J                inertia (mass for the translational)   kg·m² (kg)
==========  ===============  =====================================  =================

For the translational unit mass of the classic experiments read N for N·m and
m for rad.

Examples
--------
>>> from frictionlab import params
>>> p = params.TABLE1_CORRECTED
>>> p.friction.Fs
0.011
>>> p.scaled(J=1.2).J  # 20 % more inertia, e.g. scenario E
0.0002952
"""

from __future__ import annotations

import dataclasses
import math
from ._validate import flag, integer, is_real, real as _finite, require as _require

__all__ = [
    "LuGreParams",
    "PlantParams",
    "ActuatorParams",
    "SensorParams",
    "TABLE1_PRINTED",
    "TABLE1_CORRECTED",
    "CANUDAS1995",
    "PRESETS",
    "preset",
]


class _Validated:
    """Mix-in: ``replace`` and ``scaled`` for frozen dataclasses."""

    def replace(self, **changes):
        """Return a copy with some fields changed (validated again)."""
        fields = {f.name for f in dataclasses.fields(self)}
        for name in changes:
            if name not in fields:
                raise ValueError(f"{type(self).__name__} has no field {name!r}; fields: "
                                 f"{', '.join(sorted(fields))}")
        return dataclasses.replace(self, **changes)

    def scaled(self, **factors):
        """Return a copy with fields multiplied by factors, e.g. ``scaled(Fc=1.3)``."""
        owner = type(self).__name__
        changes = {}
        for name, factor in factors.items():
            if name not in {f.name for f in dataclasses.fields(self)}:
                raise ValueError(f"{owner} has no field {name!r} to scale")
            value = getattr(self, name)
            _require(is_real(value), owner, name, "is not a number and cannot be scaled", value)
            changes[name] = value * _finite(f"{owner}.scaled", name, factor)
        return self.replace(**changes)

    def as_dict(self) -> dict:
        """Plain dict of the fields (nested dataclasses become dicts)."""
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class LuGreParams(_Validated):
    """LuGre friction parameters (paper eqs. (2)–(5)).

    Parameters
    ----------
    sigma0 : float
        Bristle stiffness σ0 (paper μ0), N·m/rad, > 0.
    sigma1 : float
        Bristle damping σ1 (paper μ1), N·m·s/rad, ≥ 0.
    sigma2 : float
        Viscous coefficient σ2 (paper μ2), N·m·s/rad, ≥ 0.
    Fc : float
        Coulomb level (paper τc), N·m, > 0.
    Fs : float
        Stiction level (paper τs), N·m, > 0 and ≥ Fc unless
        ``allow_inverse_stribeck`` is set.
    vs : float
        Stribeck velocity (paper ωs), rad/s, > 0.
    allow_inverse_stribeck : bool
        Accept Fs < Fc (an inverse Stribeck curve, as in the paper's Table 1
        as printed; see erratum 24).
    """

    sigma0: float
    sigma1: float
    sigma2: float
    Fc: float
    Fs: float
    vs: float
    allow_inverse_stribeck: bool = False

    def __post_init__(self):
        owner = "LuGreParams"
        object.__setattr__(self, "allow_inverse_stribeck",
                           flag(owner, "allow_inverse_stribeck", self.allow_inverse_stribeck))
        for name in ("sigma0", "sigma1", "sigma2", "Fc", "Fs", "vs"):
            object.__setattr__(self, name, _finite(owner, name, getattr(self, name)))
        _require(self.sigma0 > 0, owner, "sigma0", "bristle stiffness must be > 0", self.sigma0)
        _require(self.sigma1 >= 0, owner, "sigma1", "bristle damping must be >= 0", self.sigma1)
        _require(self.sigma2 >= 0, owner, "sigma2", "viscous coefficient must be >= 0", self.sigma2)
        _require(self.Fc > 0, owner, "Fc", "Coulomb level must be > 0", self.Fc)
        _require(self.Fs > 0, owner, "Fs", "stiction level must be > 0", self.Fs)
        _require(self.vs > 0, owner, "vs", "Stribeck velocity must be > 0", self.vs)
        _require(
            self.Fs >= self.Fc or self.allow_inverse_stribeck,
            owner,
            "Fs",
            f"stiction level below the Coulomb level Fc = {self.Fc!r} "
            "(pass allow_inverse_stribeck=True to accept an inverse Stribeck curve)",
            self.Fs,
        )
        # S(v) >= Fc + (Fs - Fc) in floating point: zero when Fs << Fc, then λ = σ0|v|/S is
        # inf in C and a ZeroDivisionError in Python (docs/errors.md)
        _require(self.Fc + (self.Fs - self.Fc) > 0, owner, "Fs",
                 f"so far below Fc = {self.Fc!r} that the Stribeck level S(v) rounds to 0",
                 self.Fs)

    @property
    def F_max(self) -> float:
        """max(Fc, Fs): σ0·|z| never exceeds it (invariant set of docs/models.md §b.1)."""
        return max(self.Fc, self.Fs)

    def kernel_config(self) -> tuple:
        """The kernel's friction: ``(σ0, σ1, σ2, Fc, Fs, vs)`` (``_kernels/lugre.pxd``)."""
        return (self.sigma0, self.sigma1, self.sigma2, self.Fc, self.Fs, self.vs)


@dataclasses.dataclass(frozen=True)
class PlantParams(_Validated):
    """A rotary servo (or translational mass) with LuGre friction.

    ``J ω' = u − τ_f − τ_d − k_spring θ``, ``θ' = ω`` (paper eq. (1) with
    erratum 1's θ' = ω added).

    Parameters
    ----------
    J : float
        Inertia, kg·m² (mass in kg for ``kind="translational"``), > 0.
    friction : LuGreParams
        Friction parameters.
    spring : float
        Restoring stiffness toward θ = 0, N·m/rad (N/m), ≥ 0. Zero for the
        servo; the stick-slip experiment E6 uses 2 N/m.
    kind : {"rotary", "translational"}
        Only changes labels and units in plots and docs.
    """

    J: float
    friction: LuGreParams
    spring: float = 0.0
    kind: str = "rotary"

    def __post_init__(self):
        owner = "PlantParams"
        object.__setattr__(self, "J", _finite(owner, "J", self.J))
        object.__setattr__(self, "spring", _finite(owner, "spring", self.spring))
        _require(self.J > 0, owner, "J", "inertia must be > 0", self.J)
        _require(self.spring >= 0, owner, "spring", "stiffness must be >= 0", self.spring)
        _require(
            isinstance(self.friction, LuGreParams), owner, "friction",
            "must be a LuGreParams", self.friction,
        )
        _require(
            self.kind in ("rotary", "translational"), owner, "kind",
            "must be 'rotary' or 'translational'", self.kind,
        )

    def with_friction(self, **factors) -> "PlantParams":
        """Copy with friction fields scaled, e.g. ``with_friction(Fc=1.3, vs=0.8)``."""
        return self.replace(friction=self.friction.scaled(**factors))

    def kernel_config(self) -> tuple:
        """The kernel's plant: ``(J, spring, friction.kernel_config())``
        (``_kernels/plant.pxd``)."""
        return (self.J, self.spring, self.friction.kernel_config())


@dataclasses.dataclass(frozen=True)
class ActuatorParams(_Validated):
    """Voltage command → torque: amplifier and motor, with saturation and DAC.

    The controller's torque request u is converted to a voltage ``u/gain``,
    clipped to ±``v_max`` and optionally quantised by a ``dac_bits`` DAC over
    ±``v_max``; the torque command is ``gain`` times that voltage, and the torque applied
    follows it through a first-order lag of time constant ``lag`` (docs/models.md §b.4).

    Parameters
    ----------
    gain : float
        Torque per volt K_t·K_a, N·m/V, > 0 (Table 1: 0.24·2.17 = 0.5208).
    v_max : float
        Saturation voltage, V, > 0 (may be ``inf`` for an ideal actuator).
    dac_bits : int
        DAC resolution over ±v_max; 0 turns quantisation off.
    lag : float
        Time constant τ_a of the torque's first-order lag (the winding's L/R), s, ≥ 0;
        0 (the default) applies the command at once.
    """

    gain: float = 0.24 * 2.17
    v_max: float = 10.0
    dac_bits: int = 0
    lag: float = 0.0

    def __post_init__(self):
        owner = "ActuatorParams"
        object.__setattr__(self, "gain", _finite(owner, "gain", self.gain))
        _require(self.gain > 0, owner, "gain", "must be > 0", self.gain)
        object.__setattr__(self, "v_max", _finite(owner, "v_max", self.v_max, allow_inf=True))
        _require(self.v_max > 0, owner, "v_max", "must be > 0", self.v_max)
        object.__setattr__(self, "dac_bits", integer(owner, "dac_bits", self.dac_bits))
        _require(0 <= self.dac_bits <= 32, owner, "dac_bits",
                 "must be an integer in 0..32 (0 = no DAC)", self.dac_bits)
        _require(self.dac_bits == 0 or math.isfinite(2.0 * self.v_max), owner, "v_max",
                 "a DAC needs a finite range (2 v_max finite)", self.v_max)
        object.__setattr__(self, "lag", _finite(owner, "lag", self.lag))
        _require(self.lag >= 0, owner, "lag", "time constant must be >= 0 s (0 = no lag)",
                 self.lag)

    @property
    def u_max(self) -> float:
        """Torque limit gain·v_max, N·m."""
        return self.gain * self.v_max

    @property
    def dac_step(self) -> float:
        """DAC voltage step 2·v_max/2**bits, V (0 when off)."""
        return 2.0 * self.v_max / 2**self.dac_bits if self.dac_bits else 0.0

    def lag_coefficients(self, T: float) -> tuple[float, float]:
        """The lag's exact discretisation at sample period T: ``(a, b)``.

        ``a = exp(−T/τ_a)`` carries the lag's output from t_k to t_k+1 and
        ``b = (τ_a/T)(1 − a)`` weighs it in the mean over the sample (docs/models.md §b.4);
        ``(0, 0)`` without a lag.
        """
        if self.lag == 0.0:
            return 0.0, 0.0
        x = T / self.lag
        return math.exp(-x), -math.expm1(-x) / x

    def kernel_config(self, T: float) -> tuple:
        """The kernel's actuator for a loop sampled at T s: ``(gain, v_max, dac_step, bits,
        a, b)``, a and b of :meth:`lag_coefficients` (``_kernels/io.pxd``)."""
        return (self.gain, self.v_max, self.dac_step, self.dac_bits,
                *self.lag_coefficients(T))


IDEAL_ACTUATOR = ActuatorParams(gain=1.0, v_max=math.inf)


@dataclasses.dataclass(frozen=True)
class SensorParams(_Validated):
    """Encoder and velocity estimate (docs/models.md §b.4, docs/scenarios.md §f.2a items 1–3).

    Measured position ``θ_m = q (round(θ/q + δ) − round(δ))`` with
    ``q = 2π / counts_per_rev``; velocity by backward difference
    ``(θ_m,k − θ_m,k−1)/T`` through a first-order low-pass
    ``ω_k = a ω_k−1 + (1−a) ω_raw``, ``a = exp(−2π f_c T)``.

    Parameters
    ----------
    counts_per_rev : int
        Encoder counts per revolution after quadrature (8000 = 2000 lines ×4);
        0 means no quantisation.
    phase_offset : float
        δ, the shaft's distance from a count edge at power-up, in counts.
    velocity_cutoff_hz : float
        Low-pass cut-off, Hz; ``inf`` means no filter.
    noise_std : float
        Std of white position noise added before quantisation, rad.
    seed : int or None
        Seed of the ``numpy.random.Generator`` that draws the noise.
    ideal : bool
        The controller gets the true θ and ω (scenario F); overrides the rest.
    """

    counts_per_rev: int = 8000
    phase_offset: float = 0.0
    velocity_cutoff_hz: float = 20.0
    noise_std: float = 0.0
    seed: int | None = None
    ideal: bool = False

    def __post_init__(self):
        owner = "SensorParams"
        object.__setattr__(self, "counts_per_rev",
                           integer(owner, "counts_per_rev", self.counts_per_rev))
        _require(0 <= self.counts_per_rev <= 2**53, owner, "counts_per_rev",
                 "must be an integer in 0..2**53 (0 = no quantisation)", self.counts_per_rev)
        object.__setattr__(self, "phase_offset", _finite(owner, "phase_offset", self.phase_offset))
        cutoff = _finite(owner, "velocity_cutoff_hz", self.velocity_cutoff_hz, allow_inf=True)
        _require(cutoff > 0, owner, "velocity_cutoff_hz", "must be > 0 (inf = no filter)",
                 self.velocity_cutoff_hz)
        object.__setattr__(self, "velocity_cutoff_hz", cutoff)
        object.__setattr__(self, "noise_std", _finite(owner, "noise_std", self.noise_std))
        _require(self.noise_std >= 0, owner, "noise_std", "must be >= 0", self.noise_std)
        if self.seed is not None:
            object.__setattr__(self, "seed", integer(owner, "seed", self.seed))
            _require(self.seed >= 0, owner, "seed", "must be an integer >= 0 or None", self.seed)
        object.__setattr__(self, "ideal", flag(owner, "ideal", self.ideal))

    @property
    def resolution(self) -> float:
        """Encoder quantum q = 2π/counts_per_rev, rad (0 when not quantised)."""
        return 2.0 * math.pi / self.counts_per_rev if self.counts_per_rev else 0.0

    def filter_pole(self, T: float) -> float:
        """Low-pass coefficient a = exp(−2π f_c T) at sample period T."""
        return math.exp(-2.0 * math.pi * self.velocity_cutoff_hz * T)

    def kernel_config(self, T: float) -> tuple:
        """The kernel's sensor for a loop sampled at T s: ``(ideal, q, δ, a)``
        (``_kernels/io.pxd``)."""
        return (self.ideal, self.resolution, self.phase_offset, self.filter_pole(T))


IDEAL_SENSOR = SensorParams(ideal=True)

#: The paper's Table 1 exactly as printed (τs = 0.0011 < τc, erratum 24).
TABLE1_PRINTED = PlantParams(
    J=0.000246,
    friction=LuGreParams(sigma0=0.225, sigma1=0.0055, sigma2=0.00023, Fc=0.0088, Fs=0.0011,
                         vs=0.025, allow_inverse_stribeck=True),
)
#: Table 1 with the dropped zero restored: τs = 0.011 N·m (errata 24–25). The default.
TABLE1_CORRECTED = TABLE1_PRINTED.replace(
    friction=LuGreParams(sigma0=0.225, sigma1=0.0055, sigma2=0.00023, Fc=0.0088, Fs=0.011,
                         vs=0.025)
)
#: The classic stiff set of Canudas de Wit et al. (1995): unit mass, SI units.
CANUDAS1995 = PlantParams(
    J=1.0,
    friction=LuGreParams(sigma0=1e5, sigma1=math.sqrt(1e5), sigma2=0.4, Fc=1.0, Fs=1.5,
                         vs=0.001),
    kind="translational",
)

PRESETS = {
    "table1_printed": TABLE1_PRINTED,
    "table1_corrected": TABLE1_CORRECTED,
    "canudas1995": CANUDAS1995,
}


def preset(name: str) -> PlantParams:
    """Return a plant preset by name (``table1_printed``, ``table1_corrected``, ``canudas1995``)."""
    try:
        return PRESETS[name.lower()]
    except (KeyError, AttributeError):
        raise ValueError(f"unknown plant preset {name!r}; choose one of {sorted(PRESETS)}"
                         ) from None
