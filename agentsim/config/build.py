"""From a scenario to a model: :func:`build_model`.

:func:`build_model` turns a :class:`~agentsim.config.scenario.Scenario` into a
:class:`~agentsim.model.Model`, the one input both engines take.  All randomness
comes from a single :class:`numpy.random.Generator` seeded with the scenario's
``seed``; it spawns one independent child stream for the network and one for the
initial values, so that changing the graph does not change the initial values.
Neither depends on the algorithm: the same seed gives the same network and
initial values for ``two_time_scale`` and ``flat``.
"""

from __future__ import annotations

import numpy as np

from agentsim.algorithms import Algorithm, Flat, TwoTimeScale
from agentsim.config.budget import check_scenario
from agentsim.config.scenario import CLUSTER_GRAPHS, LEADER_GRAPHS, AlgorithmSpec, Scenario
from agentsim.errors import NetworkError
from agentsim.model import Model
from agentsim.network import build_network, check_assumptions

__all__ = ["build_model"]


def _params(spec, table: dict[str, tuple[str, ...]]) -> dict:
    return {name: getattr(spec, name) for name in table.get(spec.graph, ())}


def _algorithm(spec: AlgorithmSpec) -> Algorithm:
    if spec.name == "flat":
        return Flat(spec.alpha)
    return TwoTimeScale(spec.gamma, spec.beta, spec.self_term)


def build_model(scenario: Scenario) -> Model:
    """Draw the network and initial values of ``scenario`` and check Assumptions 1-3.

    Raises
    ------
    AssumptionError
        When the network violates an assumption and the scenario does not
        set ``allow_assumption_violations`` (then each violation is an
        :class:`~agentsim.errors.AssumptionWarning` instead).
    NetworkError
        When a random graph cannot be drawn connected.
    ResourceError
        When the run would not fit in memory, before anything is drawn
        (:func:`agentsim.config.budget.check_scenario`, which also warns
        :class:`~agentsim.errors.HorizonWarning` for delays beyond the run).
    """
    check_scenario(scenario)
    rng = np.random.default_rng(scenario.seed)
    network_rng, initial_rng = rng.spawn(2)
    c, lead = scenario.clusters, scenario.leaders
    try:
        network = build_network(
            c.sizes,
            c.graph,
            _params(c, CLUSTER_GRAPHS),
            c.weights,
            lead.graph,
            _params(lead, LEADER_GRAPHS),
            lead.weights,
            scenario.time.iterations,
            network_rng,
        )
    except NetworkError as exc:  # one line naming the file and the keys to change
        raise exc.located(scenario.source) from None
    violations = check_assumptions(
        network,
        c.weights,
        lead.weights,
        allow=scenario.allow_assumption_violations,
        source=scenario.source,
    )
    init = scenario.initial
    if init.values is not None:
        initial = np.array(init.values, dtype=float).reshape(network.n_agents, -1)
    else:
        initial = initial_rng.uniform(init.low, init.high, size=(network.n_agents, init.dim))
    return Model(
        network=network,
        initial=initial,
        dt=scenario.time.dt,
        iterations=scenario.time.iterations,
        algorithm=_algorithm(scenario.algorithm),
        cluster_latency=tuple(c.latency),
        leader_latency=lead.latency,
        tolerance=scenario.metrics.tolerance,
        record_every=scenario.time.record_every,
        violations=tuple(violations),
    )
