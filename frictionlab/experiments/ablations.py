"""Ablations of the paper's controllers: which part gives which gain (scenario A).

Each entry removes or changes one part of SMC_OB / SMC_RFNS (paper laws), or adds
what the paper did not compare against, with the nominal J and friction of the
scenario:

=======================  =================================================================
``SMC_OB_nominal``       the LuGre observer with the nominal parameters, no adaptation (η = 0)
``SMC_RFNN_only``        the SMC plus the RFNN estimate τ̂_d, no observer, no bound
``SMC_bound_only``       the SMC plus the adaptive bound τ̂_us, no observer, no RFNN
``SMC_RFNS_r0``          SMC_RFNS with recurrent gain r = 0 (a feed-forward fuzzy net)
``SMC_RFNS_r0.5``        SMC_RFNS with r = 0.5 (default 0.1)
``SMC_RFNS_printed25``   SMC_RFNS with Ê of (25) as printed (docs/errata.md, erratum 16)
``SMC_switching``        the SMC with a switching term K_sw sat(s/φ), K_sw = 0.01 N·m
=======================  =================================================================
"""

from __future__ import annotations

import dataclasses

from ..controllers import SMC, SMC_OB, SMC_RFNS
from ..rfnn import RFNN
from ..robust import AdaptiveBound

__all__ = ["ABLATIONS", "SWITCHING_GAIN", "controllers"]

#: Switching gain of ``SMC_switching``, N·m (boundary layer the SMC default φ).
SWITCHING_GAIN = 0.01

#: Label → what the ablation changes (for the report).
ABLATIONS = {
    "SMC_OB_nominal": "nominal LuGre observer, no adaptation",
    "SMC_RFNN_only": "RFNN only (no observer, no bound)",
    "SMC_bound_only": "adaptive bound only (no observer, no RFNN)",
    "SMC_RFNS_r0": "SMC_RFNS, recurrent gain r = 0",
    "SMC_RFNS_r0.5": "SMC_RFNS, recurrent gain r = 0.5",
    "SMC_RFNS_printed25": "SMC_RFNS with (25) as printed",
    "SMC_switching": f"SMC + switching term K_sw = {SWITCHING_GAIN:g} N·m",
}


def _build(label: str, sc) -> SMC:
    nominal, J = sc.nominal.friction, sc.nominal.J
    smc = SMC(J=J)
    builders = {
        "SMC_OB_nominal": lambda: SMC_OB("paper", nominal=nominal, eta=(0.0, 0.0, 0.0), J=J),
        "SMC_RFNN_only": lambda: dataclasses.replace(smc, rfnn=RFNN()),
        "SMC_bound_only": lambda: dataclasses.replace(smc, bound=AdaptiveBound()),
        "SMC_RFNS_r0": lambda: SMC_RFNS("paper", nominal=nominal, rfnn=RFNN(recurrent=0.0), J=J),
        "SMC_RFNS_r0.5": lambda: SMC_RFNS("paper", nominal=nominal, rfnn=RFNN(recurrent=0.5),
                                          J=J),
        "SMC_RFNS_printed25": lambda: SMC_RFNS("paper", nominal=nominal,
                                               bound=AdaptiveBound(law="printed"), J=J),
        "SMC_switching": lambda: dataclasses.replace(smc, K_sw=SWITCHING_GAIN),
    }
    return builders[label]()


def controllers() -> dict:
    """``{label: builder(scenario) -> controller}`` for :func:`.scenarios.run`."""
    return {label: (lambda sc, label=label: _build(label, sc)) for label in ABLATIONS}
