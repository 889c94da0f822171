"""The shared multi-objective core every algorithm of the suite builds on.

- :mod:`~pbmorl.core.interface`: the algorithm protocol, budgets and run records.
- :mod:`~pbmorl.core.recording`: the recorder that turns evaluations into a run record.
- :mod:`~pbmorl.core.archive`, :mod:`~pbmorl.core.metrics`, :mod:`~pbmorl.core.weights`:
  the Pareto archive (EP), the ε/hypervolume/sparsity metrics, Das–Dennis weights.
- :mod:`~pbmorl.core.decision`, :mod:`~pbmorl.core.go2_profiles`: decision makers.
- :mod:`~pbmorl.core.buffers`, :mod:`~pbmorl.core.snapshots`: PGMORL's performance buffers and
  policy snapshots.
- :mod:`~pbmorl.core.moppo`: batched multi-objective PPO.
- :mod:`~pbmorl.core.atomic`: atomic file writes.

The core imports neither PBMORL's method (``pbmorl.algorithm``, ``consult``, ``translate``,
``preference``, ``stored``, ``interactive``) nor ``baselines`` or ``reproduce``
(``tests/test_import_boundaries.py`` walks the imports).
"""
