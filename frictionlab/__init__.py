"""frictionlab: friction compensation in servo systems, for the lab and the classroom.

The public API (see the README for a map of the code)::

    import frictionlab as fl
    r = fl.simulate(fl.TABLE1_CORRECTED, fl.SMC_OB(), duration=20.0)
    r.metrics(window=(10, 20)); r.plot()
"""

from ._version import __version__ as __version__
from ._backend import HAVE_EXTENSION
from ._config import show_config
from .controllers import PID, SMC, SMC_OB, SMC_RFNS, Measurement, OpenLoop, variant
from .observers import LuGreObserver
from .rfnn import RFNN
from .robust import AdaptiveBound
from .params import (CANUDAS1995, TABLE1_CORRECTED, TABLE1_PRINTED, ActuatorParams, LuGreParams,
                     PlantParams, SensorParams, preset)
from .results import Result, load
from .signals import PAPER_REFERENCE, Reference, Signal, paper_disturbance
from .signals import ramp, sine, step
from .simulate import Simulation, SimulationDiverged, simulate
from .batch import BatchResult, simulate_batch
from . import identify as identify  # friction identification (numpy only when it runs)

__all__ = [
    "simulate", "Simulation", "SimulationDiverged", "simulate_batch", "BatchResult", "Result",
    "load", "show_config", "HAVE_EXTENSION",
    "PlantParams", "LuGreParams", "SensorParams", "ActuatorParams", "preset",
    "TABLE1_PRINTED", "TABLE1_CORRECTED", "CANUDAS1995",
    "Signal", "Reference", "sine", "step", "ramp", "PAPER_REFERENCE", "paper_disturbance",
    "SMC", "SMC_OB", "SMC_RFNS", "PID", "OpenLoop", "variant", "LuGreObserver", "RFNN",
    "AdaptiveBound", "Measurement",
]
