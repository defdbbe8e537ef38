# Type stubs of the batch kernel (_batch.pyx), one build per x86-64 level: _batch_generic,
# _batch_x86_64_v3 and _batch_x86_64_v4 have this one interface (frictionlab/meson.build).
from typing import Any

SIMD: dict[str, Any]

class Block:
    def __init__(self) -> None: ...
    def set_lane(self, plant: tuple, sensor: tuple, actuator: tuple, reference: tuple,
                 load: tuple, kind: str, gains: tuple, observer: dict | None,
                 rfnn: dict | None, bound: Any, x0: Any, T: float, noise: Any) -> int: ...
    @property
    def rfnn_planes(self) -> bool: ...
    def run(self, n_samples: int, T: float, nsub: int, theta: Any, metrics: Any, status: Any,
            k_lo: int = ..., k_hi: int = ...) -> None: ...
