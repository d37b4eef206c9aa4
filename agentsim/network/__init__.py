"""The network: graphs, weights, and the clustered network built from them.

- :mod:`~agentsim.network.topology`: the follower graphs and the leaders' schedule.
- :mod:`~agentsim.network.weights`: weight rules and the checks of Assumption 1.
- :mod:`~agentsim.network.network`: :class:`Network` (clusters, leaders, weights),
  :func:`build_network` and :func:`check_assumptions` (Assumptions 1-3).
"""

from agentsim.network.network import Network, build_network, check_assumptions

__all__ = ["Network", "build_network", "check_assumptions"]
