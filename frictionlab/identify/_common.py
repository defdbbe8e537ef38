"""What every stage of the identification shares: the parameters' names and the refusal.

A module of its own, so that the stages (:mod:`.estimate`, :mod:`.refine`, :mod:`.report`)
need not import the package that runs them (no import circle).
"""

from __future__ import annotations

__all__ = ["NAMES", "IdentificationError"]

#: The parameters, in this order everywhere (keys of identification.json).
NAMES = ("J", "Fc", "Fs", "vs", "sigma0", "sigma1", "sigma2")


class IdentificationError(ValueError):
    """A parameter cannot be identified from the data the rig gave.

    Attributes
    ----------
    parameters : dict
        name → the reason, for each parameter that cannot be identified (keys of
        :data:`NAMES`).
    stage : str
        The step that found it (docs/identification.md).
    """

    def __init__(self, stage: str, parameters: dict):
        self.stage, self.parameters = stage, dict(parameters)
        by_reason = {}
        for name, why in self.parameters.items():
            by_reason.setdefault(why, []).append(name)
        reasons = "; ".join(f"{', '.join(names)}: {why}" for why, names in by_reason.items())
        super().__init__(f"identify: {stage}: cannot identify {reasons}")
