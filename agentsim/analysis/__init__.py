"""Analysis: what a run measured and what the paper says it should.

- :mod:`~agentsim.analysis.metrics`: the measures every run records as it goes
  (disagreement, errors, times to tolerance); the engines use it, so it is core.
- :mod:`~agentsim.analysis.theory`: Section III's quantities of a model.
- :mod:`~agentsim.analysis.bounds`: the bound curves beside a trajectory.
- :mod:`~agentsim.analysis.verdict`: the consensus and oscillation rules a run is judged by.

This package imports none of its modules, so the core importing
:mod:`~agentsim.analysis.metrics` loads nothing else.
"""
