"""From a validated :class:`~granfrag.scenario.schema.Scenario` to a ready :class:`~granfrag.engine.simulation.Simulation`.

The crushing set-up of docs/physics.md section 5: grain centres from the packing, each grain filled
with bonded elements, a bottom plane at z = 0 (normal +z), the inner surface of a vertical cylinder of
the container's diameter, and the piston: a plane with normal -z resting ``piston.gap`` above the
highest grain, a rigid plate of mass m_p driven by the load table (force, or pressure x pi D^2/4)
and the bed's reaction, m_p z'' = -F_load(t) + R_z - m_p g, or by a prescribed velocity.

>>> from granfrag.scenario import load_scenario          # doctest: +SKIP
>>> sim = build_simulation(load_scenario("examples/quick.toml")).simulation   # doctest: +SKIP
"""
from __future__ import annotations

from dataclasses import dataclass

from ..analysis.fragments import analyse_fragments
from ..engine.builder import SystemBuilder
from ..engine.simulation import Simulation
from ..geometry.grains import GrainSet, add_grains
from ..geometry.packing import Packing
from . import records
from .packing import grain_centres
from .schema import Scenario

WALL_BOTTOM, WALL_CYLINDER, WALL_PISTON = 0, 1, 2


@dataclass
class Setup:
    """A built scenario: the simulation and what it was made of.

    Attributes
    ----------
    simulation : Simulation
    scenario : Scenario
    packing : Packing
    grains : GrainSet
    piston_wall : int
        Wall id of the piston plane (bottom 0, cylinder 1, piston 2).
    piston_start : float
        Initial z of the piston plane [m].
    """

    simulation: Simulation
    scenario: Scenario
    packing: Packing
    grains: GrainSet
    piston_wall: int
    piston_start: float

    def fragments(self):
        """The fragments of every grain now: a :class:`~granfrag.analysis.fragments.FragmentReport`
        (the same as ``analyse_fragments(setup.simulation)``)."""
        return analyse_fragments(self.simulation)


def build_simulation(scn: Scenario, packing: Packing | None = None) -> Setup:
    """Pack, fill, wall in and drive the bed of ``scn``; returns a :class:`Setup`."""
    if scn.run.threads:
        import numba

        numba.set_num_threads(min(scn.run.threads, numba.config.NUMBA_NUM_THREADS))
    packing = packing or grain_centres(scn)
    b = SystemBuilder(gravity=tuple(scn.run.gravity), contact=records.contact_law(scn))
    mat = b.add_material(records.material_record(scn))
    g = scn.grains
    grains = add_grains(b, packing.centres, g.radius, g.element_radius, mat, records.bond_law(scn),
                        lattice=g.lattice, orientation=g.orientation, seed=scn.run.seed,
                        element_density=g.element_density)
    c = scn.container
    b.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), records.wall_material(scn, "bottom"),
                friction=c.bottom.friction, restitution=c.bottom.restitution)
    b.add_cylinder(c.diameter / 2.0, records.wall_material(scn, "cylinder"), friction=c.cylinder.friction,
                   restitution=c.cylinder.restitution)
    z0 = packing.height + scn.piston.gap
    wall = b.add_plane((0.0, 0.0, z0), (0.0, 0.0, -1.0), records.wall_material(scn, "piston"),
                       friction=c.piston.friction, restitution=c.piston.restitution)
    times, values = records.load_table(scn)
    b.set_piston(wall, scn.piston.mass, times, values,
                 mode="velocity" if scn.piston.drive == "velocity" else "force")
    sim = b.build(dt=scn.run.dt, skin=scn.run.skin, local_damping=scn.run.local_damping,
                  max_overlap=scn.run.max_overlap)
    setup = Setup(sim, scn, packing, grains, wall, z0)
    return setup
