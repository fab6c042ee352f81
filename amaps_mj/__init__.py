"""The MuJoCo side of the AMAPS testbed: model building, the Blasius damping
callback, simulation, diagnostics, Rerun logging and the ``amaps-mj`` CLI.

Builds on :mod:`analytic` (configuration and shared physics); never the reverse.
"""
