# The x86_64_v3 build of the batch kernel has the interface of _batch_generic.
from ._batch_generic import SIMD as SIMD, Block as Block
