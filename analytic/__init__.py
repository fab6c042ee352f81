"""MuJoCo-free reference physics for the AMAPS testbed.

Everything here is numpy/scipy (plus numba for compiled right-hand sides and
sympy for the symbolic derivation). Nothing in this package imports MuJoCo:
it is the independent reference the engine is checked against.
"""
