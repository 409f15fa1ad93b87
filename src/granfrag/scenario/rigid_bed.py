"""The rigid-cluster stages of a bed preparation (``[bed] method = "rigid"``, docs/physics.md 5).

The clusters, pushed apart and dropped by geometry, compact and settle as rigid bodies
(:class:`~granfrag.protocols.rigid.RigidClusters`): the softened compaction of
:mod:`granfrag.protocols.compact` and the settle until at rest of :mod:`granfrag.protocols.settle`
run on them unchanged, at the time step of rigid clusters, with no bond to step.  What they leave,
the element positions, the tangential springs of the contacts and the piston plate where it came to
rest, is where the bonds are switched on: :func:`bonded_state` takes each bond's rest length from
the settled positions, so the switch loads no bond.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..engine.builder import SystemBuilder
from ..engine.simulation import SimulationError
from ..protocols.compact import CompactionResult, compact_softened
from ..protocols.rigid import RigidClusters
from ..protocols.settle import SettleResult, settle_until_at_rest
from . import records
from .errors import BedPreparationError


@dataclass
class RigidSettle:
    """What the rigid stages left: element positions [m], the contacts' tangential springs
    (``pair_i``, ``pair_j``, ``pair_history`` [m]), the walls' (``wall_history`` [m], the floor,
    cylinder and plate, and ``wall_touching``), the plate's height [m], how the compaction and
    the settle ended and the rigid time step [s]."""

    x: np.ndarray
    pair_i: np.ndarray
    pair_j: np.ndarray
    pair_history: np.ndarray
    wall_history: np.ndarray
    wall_touching: np.ndarray
    plate_z: float
    compaction: CompactionResult
    settle: SettleResult
    dt: float


def settle_rigid(scn, grains, x: np.ndarray, add_walls, stage) -> RigidSettle:
    """Compact and settle the clusters of ``grains`` (a GrainSet) at positions ``x`` as rigid
    bodies; ``add_walls(builder, top)`` adds the container and the resting plate above ``top``
    [m] and returns the plate's wall id; ``stage(name, total, fields)`` reports each stage
    (see :func:`granfrag.scenario.bed.prepare_bed`)."""
    g, bed = scn.grains, scn.bed
    b = SystemBuilder(gravity=tuple(scn.run.gravity), contact=records.contact_law(scn))
    mat = b.add_material(records.material_record(scn))
    k = int(grains.element_count[0])
    b.add_elements(x, g.element_radius, material=mat,
                   masses=np.repeat(grains.grain_mass / grains.element_count, k),
                   grain=np.repeat(grains.grain_ids, k))
    plate = add_walls(b, float(np.max(x[:, 2])) + g.element_radius)
    rigid = RigidClusters(b.build(dt="auto"), grains.first_element, grains.element_count,
                          damping=bed.settle_damping, step=bed.rigid_step)
    try:
        with stage("compact", bed.settle_time, _sinking_fields(rigid)) as report:
            compaction = compact_softened(rigid, bed.softening, bed.compaction_gravity,
                                          bed.settle_time, hold_bonds=False, progress=report.loop)
        with stage("settle rigid", bed.settle_time,
                   _speed_fields(rigid, bed.settle_speed)) as report:
            settle = settle_until_at_rest(rigid, bed.settle_speed, bed.settle_time,
                                          min_time=bed.min_time, quiet_time=bed.quiet_time,
                                          kinetic_damping=True, progress=report.loop)
    except SimulationError as error:
        raise BedPreparationError(
            "bed.rigid_step", bed.rigid_step,
            f"the clusters' rigid stages stopped ({error}; their step {rigid.dt:.3g} s): fine "
            "grains need a smaller fraction of the contact time scale (0.5 at R/r = 10, "
            "docs/physics.md section 5), or set bed.method = \"bonded\"") from error
    sim = rigid.sim
    p = sim.pairs
    keep = np.any(p.history != 0.0, axis=1)
    return RigidSettle(sim.elements.x.copy(), p.i[keep].copy(), p.j[keep].copy(),
                       p.history[keep].copy(), sim.walls.history[:, [0, 1, plate], :].copy(),
                       sim.walls.touching.copy(), float(sim.walls.point[plate, 2]), compaction,
                       settle, rigid.dt)


def bonded_state(grains, x: np.ndarray) -> dict:
    """The state of ``add_grains`` for bonds switched on at positions ``x``: zero velocities and
    each bond's rest length its present length, so that no bond is loaded by the switch."""
    pairs = (grains.template_pairs[None, :, :] + grains.first_element[:, None, None]).reshape(-1, 2)
    rest = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
    return {"x": x, "v": np.zeros_like(x), "w": np.zeros_like(x), "rest_length": rest}


def _sinking_fields(rigid):
    from ..geometry.statistics import rms_speed_of

    def fields(_):
        return {"dt": f"{rigid.dt:.3g} s", "rms speed": f"{rms_speed_of(rigid):.3g} m/s",
                "stops": "when the centre of mass stops sinking"}
    return fields


def _speed_fields(sim, speed: float):
    from ..geometry.statistics import rms_speed_of

    def fields(_):
        return {"rms speed": f"{rms_speed_of(sim):.3g} m/s (at rest below {speed:g})"}
    return fields


__all__ = ["RigidSettle", "bonded_state", "settle_rigid"]
