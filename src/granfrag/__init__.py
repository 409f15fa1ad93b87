"""granfrag: discrete element simulation of the impact fragmentation of granular beds.

Grains are clusters of rigid sphere elements joined by breakable spring bonds (Jiang et al. 2014).
"""
from .config import ScenarioError, load_scenario
from .engine.builder import SystemBuilder
from .engine.simulation import Simulation, SimulationError
from .physics.bonds import BondLaw
from .physics.contact import ContactLaw
from .physics.materials import Material

__version__ = "0.1.0"
__all__ = ["load_scenario", "ScenarioError", "SystemBuilder", "Simulation", "SimulationError", "BondLaw", "ContactLaw", "Material"]
