# The public names of flatpush.planning, each loaded on first use (flatpush._lazy).
__all__: list[str]  # the names below, sorted (flatpush._lazy)
from ..scenario import Scenario as Scenario
from ..scenario import default_scenario as default_scenario
from ..scenario import load_scenario as load_scenario
from ..scenario import parse_scenario as parse_scenario
from .options import PlannerOptions as PlannerOptions
from .planner import Plan as Plan
from .planner import plan as plan
from .replan import replan as replan
from .routes.guesses import InitialGuess as InitialGuess
from .routes.guesses import initial_guesses as initial_guesses
