"""agentsim: agent-based, discrete-event simulation of two-time-scale consensus
over clustered networks with communication delays.

>>> import agentsim
>>> scenario = agentsim.parse_scenario({"name": "tiny", "clusters": {"count": 2, "size": 3}})
>>> result = agentsim.simulate(agentsim.build_model(scenario), engine="des")
>>> result.x.shape
(201, 6, 1)
"""

from agentsim.config.build import build_model
from agentsim.config.scenario import Scenario, load_scenario, parse_scenario
from agentsim.engines import ENGINES, simulate
from agentsim.errors import AgentsimError
from agentsim.model import Model
from agentsim.result import Result

__version__ = "0.1.0"

__all__ = [
    "ENGINES",
    "AgentsimError",
    "Model",
    "Result",
    "Scenario",
    "__version__",
    "build_model",
    "load_scenario",
    "parse_scenario",
    "simulate",
]
