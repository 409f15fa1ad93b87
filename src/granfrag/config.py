"""Deprecated: the scenario schema, loading and derived quantities moved to :mod:`granfrag.scenario`
(``schema``, ``loading``, ``derived``, ``records``).  This module re-exports the old names for one
release and warns on import."""
import warnings

from .scenario.derived import (MAX_FAILURE_STRAIN, MAX_OVERLAP_RATIO, Derived,  # noqa: F401
                               derived_quantities, hertz_overlap, one_grain)
from .scenario.errors import MISSING as _MISSING  # noqa: F401
from .scenario.errors import ScenarioError  # noqa: F401
from .scenario.loading import load_scenario, parse_scenario  # noqa: F401
from .scenario.schema import *  # noqa: F401,F403
from .scenario.schema import OUTPUT_KINDS, RIGID, Scenario  # noqa: F401

warnings.warn("granfrag.config is deprecated: import from granfrag.scenario", DeprecationWarning,
              stacklevel=2)
