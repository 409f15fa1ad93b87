"""Energy bookkeeping: moved to :mod:`granfrag.engine.energies` (energies are read back from the
engine's state, like forces).  Importing it from here still works for one release."""
import warnings

from ..engine.energies import *  # noqa: F401,F403
from ..engine.energies import energies, kinetic_energy  # noqa: F401

warnings.warn("granfrag.analysis.energies moved to granfrag.engine.energies", DeprecationWarning,
              stacklevel=2)
