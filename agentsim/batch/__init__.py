"""Batch runs: many runs of one scenario, side by side or judged.

- :mod:`~agentsim.batch.sweep`: plans (``--vary``, replicate seeds), the
  executor-agnostic runner and the fits.
- :mod:`~agentsim.batch.executors`: ``--executor``, local processes or a Dask cluster.
- :mod:`~agentsim.batch.compare`: variants side by side (``agentsim compare``).
- :mod:`~agentsim.batch.expect`: scenario tests (``agentsim test``).

The paper's reproduction, which runs its claims as sweeps, is :mod:`agentsim.reproduce`.
"""
