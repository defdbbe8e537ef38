"""Reproductions of published experiments, computed by the package at run time.

* :mod:`frictionlab.experiments.canudas1995` — the classic LuGre experiments
  E1–E8 of Canudas de Wit et al. (1995).
"""
