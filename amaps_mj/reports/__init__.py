"""The testbed's public reports: ``reproduce`` (the paper) and ``validate`` (the engine).

Each computes a JSON-serialisable results dict, writes it to ``results.json`` and renders
``README.md`` and PNG figures from that file alone (:mod:`amaps_mj.reports.common`).
"""
