"""Present only in the pure-Python install: it has no compiled kernels, by design.

``meson.build`` installs this module when it builds with ``-Dpure=true`` (the
``py3-none-any`` wheel, docs/install.md) and leaves it out of a compiled build, so its
presence tells :mod:`frictionlab._backend` why the kernels are missing. The figures say
how much slower the Python twins run than the kernels; ``tools/twin_speed.py`` measures
them with a compiled install and writes them here.
"""

#: Median time of a 20-s closed loop on the Python twin over the kernel's (the bench workload).
TWIN_OVER_KERNEL = 37.9
#: When that was measured.
MEASURED = "2026-12-24"
