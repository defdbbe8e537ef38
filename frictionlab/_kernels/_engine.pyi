# Type stubs of the compiled engine (_engine.pyx): the plain tuples its builders take are
# documented there and in frictionlab/simulate.py, which is the only caller.
from collections.abc import Callable, Sequence
from typing import Any

def cpu_levels() -> tuple[str, ...]: ...

class ControllerKernel:
    channel_names: tuple[str, ...]
    def reset(self) -> None: ...
    def py_step(self, t: float, theta: float, omega: float, theta_d: float, omega_d: float,
                omega_d_dot: float) -> tuple[float, tuple[float, ...]]: ...

class OpenLoopKernel(ControllerKernel):
    def __init__(self, signal: tuple) -> None: ...

class PIDKernel(ControllerKernel):
    def __init__(self, kp: float, ki: float, kd: float, u_max: float, T: float,
                 observer: dict | None = ...) -> None: ...

class SMCKernel(ControllerKernel):
    def __init__(self, J: float, k1: float, alpha: float, K_sw: float, phi: float,
                 u_max: float, T: float, observer: dict | None = ..., rfnn: dict | None = ...,
                 bound: Sequence[float] | None = ...) -> None: ...

class PythonControllerKernel(ControllerKernel):
    def __init__(self, ctrl: Any, make_measurement: Callable[..., Any]) -> None: ...

class Loop:
    fault: int
    fault_k: int
    fault_value: float
    def __init__(self, plant: tuple, sensor: tuple, actuator: tuple, reference: tuple,
                 drive: tuple, load: tuple, ctrl: ControllerKernel, T: float, nsub: int,
                 x0: Sequence[float], noise: Any) -> None: ...
    @property
    def state(self) -> tuple[float, float, float]: ...
    def run(self, k0: int, k1: int, states: Any, samples: Any, channels: Any) -> bool: ...

def advance_plant(plant: tuple, x: Sequence[float], u: float, t0: float, T: float, nsub: int,
                  drive: tuple, load: tuple) -> tuple[float, float, float]: ...
def lugre_eval(p: tuple, v: float, z: float, h: float) -> tuple[float, ...]: ...
def lugre_velocity_path(p: tuple, v_step: Any, h: float, z0: float = ...,
                        v_force: Any = ...) -> Any: ...
