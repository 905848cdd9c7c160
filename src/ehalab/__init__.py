"""ehalab: an open virtual prototype and control-design lab for
electro-hydrostatic actuators (EHAs).

The one obvious call is :func:`simulate`::

    import ehalab
    res = ehalab.simulate("case1-step-100kg", controller="afsmc")
    df = res.to_dataframe()
"""

from .analysis.fit import FitResult, fit
from .analysis.linearize import linearize, operating_point
from .model.scenario import Scenario, ScenarioError, list_scenarios, load_scenario
from .sim.control import Controller, Measurement
from .sim.result import Result, SimulationError, SimulationInterrupted
from .sim.simulate import simulate

__version__ = "0.1.0"

__all__ = ["simulate", "load_scenario", "list_scenarios", "Scenario", "ScenarioError",
           "Result", "SimulationError", "SimulationInterrupted", "Controller", "Measurement",
           "linearize", "operating_point", "fit", "FitResult", "__version__"]
