"""The event engine (``des``): every agent a SimPy process, every state a delivered message.

- :mod:`~agentsim.engines.des.engine`: :func:`run`, which wires one model into processes.
- :mod:`~agentsim.engines.des.scheduler`: iterations as send, deliver and update phases.
- :mod:`~agentsim.engines.des.channels`: messages, latency channels and inboxes.
- :mod:`~agentsim.engines.des.agents`: the follower and leader processes and their update rules.
- :mod:`~agentsim.engines.des.asynchronous`: agents on their own clocks, in seconds, over
  :mod:`~agentsim.engines.des.wires` (messages in flight in continuous time); each agent's
  process wakes at its ticks and joins the batch they are evaluated in.
"""

from agentsim.engines.des.engine import run

__all__ = ["run"]
