"""The prepared bed a scenario asks for: made once, saved, and reused by every run that asks again.

:func:`prepare_bed` makes the bed of docs/physics.md section 5 (with
:mod:`granfrag.geometry.separate` and the protocols :mod:`granfrag.protocols.compact` and
:mod:`granfrag.protocols.settle`): spheres of ``bed.pack_ratio`` times the clusters' real extent
poured frictionless, each filled with its cluster, the clusters pushed apart and dropped onto each
other, the bed compacted with softened springs under the resting piston plate, stiffened back and
settled with the model itself until at rest; with ``[bed] method = "rigid"`` (the default) the
compaction and a first settle move the clusters as rigid bodies (:mod:`.rigid_bed`), and the bonds
are switched on, unloaded, for the last settle.  :func:`obtain_bed` returns the
bed for a scenario: read from ``[bed] file`` (or ``--bed``) or from the user cache
(``~/.cache/granfrag/beds/<key hash>.h5``, :func:`granfrag.cache_files.cache_root`) when one
made from the same keys exists, else prepared and written there.  A bed file made from other keys
is refused, naming each key that differs.

>>> import granfrag as gf                                    # doctest: +SKIP
>>> bed, note = obtain_bed(gf.load_scenario("examples/quick.toml"))   # doctest: +SKIP
"""
from __future__ import annotations

import hashlib
import json
import time as wallclock
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from ..cache_files import GRACE_DAYS, cache_root, mark_used, prune
from ..diskspace import DiskFull
from ..kernel_cache import source_fingerprint
from ..engine.builder import SystemBuilder
from ..geometry.bed import BED_VERSION, Bed, BedFileError, key_differences, read_bed, write_bed
from ..geometry.grains import add_grains
from ..geometry.lattice import sphere_lattice
from ..geometry.separate import cluster_extent, drop_clusters, separate_clusters
from ..geometry.statistics import bed_statistics, rms_speed_of
from ..protocols.compact import compact_softened
from ..protocols.pour import pour_fields
from ..protocols.settle import settle_until_at_rest
from . import records
from .errors import BedPreparationError
from .rigid_bed import bonded_state, settle_rigid
from .packing import grain_centres
from .schema import Scenario

#: Tables (and run keys) of a scenario that a prepared bed depends on.
BED_TABLES = ("material", "bond", "contact", "grains", "packing", "container")
BED_RUN_KEYS = ("gravity", "seed")
#: [bed] keys that only say where the bed is kept.
BED_STORAGE_KEYS = ("file", "cache")
#: [bond] keys a bed does not depend on: the strength disorder (docs/physics.md section 3) is
#: drawn when a run is built, not while its bed is prepared (which compacts with the bonds held at
#: 1e12 x their strength, then settles with the mean strengths), so one bed serves a scenario with
#: and without disorder, and the beds cached before these keys existed keep their key.
BED_BOND_RUN_KEYS = ("disorder", "disorder_modulus")


def bed_key(scn: Scenario) -> dict:
    """The scenario keys a prepared bed depends on, as plain JSON data (with the bed format version)."""
    key = {name: getattr(scn, name).model_dump(mode="json") for name in BED_TABLES}
    key["bed"] = {k: v for k, v in scn.bed.model_dump(mode="json").items()
                  if k not in BED_STORAGE_KEYS}
    if scn.bed.rigid_step == 1.0:  # a key of its own only where set: beds made before it stay valid
        del key["bed"]["rigid_step"]
    key["bond"] = {k: v for k, v in key["bond"].items() if k not in BED_BOND_RUN_KEYS}
    key["run"] = {k: getattr(scn.run, k) for k in BED_RUN_KEYS}
    key["piston"] = {"mass": scn.piston.mass}  # the plate rests on the bed as it settles
    key["bed_version"] = BED_VERSION
    return json.loads(json.dumps(key, sort_keys=True))


#: The sub-packages whose code prepares a bed (the pour, the separation, the compaction and the
#: settling, the engine that steps them, the laws): the user cache keeps a bed under its keys and
#: a fingerprint of these sources, so that a bed made by other code is prepared again rather than
#: reused (before, a quick bed cached at 07:24 on 2026-12-24 by the earlier pour gave the demo
#: 1,662 broken bonds where the code of the day prepares one that gives 1,628).  A bed file named
#: by ``[bed] file`` is checked by its keys only (:func:`obtain_bed`).
PREPARATION_PACKAGES = ("engine", "physics", "geometry", "protocols", "scenario")


def cache_path(scn: Scenario) -> Path:
    """Where the user cache keeps the bed of ``scn``'s keys, prepared by this code
    (:data:`PREPARATION_PACKAGES`)."""
    key = {"key": bed_key(scn), "code": source_fingerprint(parts=PREPARATION_PACKAGES)}
    digest = hashlib.sha1(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
    return cache_root() / "beds" / f"bed-{digest}.h5"


def bed_file_of(scn: Scenario) -> Optional[Path]:
    """``[bed] file`` resolved against the scenario file's folder (None when not set)."""
    if scn.bed.file is None:
        return None
    path = Path(scn.bed.file)
    if not path.is_absolute():
        path = (scn.source.parent if scn.source is not None else Path.cwd()) / path
    return path


def _preparation_builder(scn: Scenario, gravity) -> tuple[SystemBuilder, int]:
    b = SystemBuilder(gravity=tuple(gravity), contact=records.contact_law(scn))
    return b, b.add_material(records.material_record(scn))


def _frictionless(scn: Scenario) -> Scenario:
    """``scn`` with frictionless contacts and walls, for the sphere pour that only places grains:
    frictionless spheres pour densest, the closest start to the clusters' dense bed."""
    c = scn.container
    walls = {name: getattr(c, name).model_copy(update={"friction": 0.0})
             for name in ("bottom", "cylinder")}
    return scn.model_copy(update={"contact": scn.contact.model_copy(update={"friction": 0.0}),
                                  "container": c.model_copy(update=walls)})


def add_container(b: SystemBuilder, scn: Scenario) -> None:
    """The floor (wall 0, normal +z at z = 0) and the cylinder (wall 1) of ``[container]``."""
    c = scn.container
    b.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), records.wall_material(scn, "bottom"),
                friction=c.bottom.friction, restitution=c.bottom.restitution)
    b.add_cylinder(c.diameter / 2.0, records.wall_material(scn, "cylinder"),
                   friction=c.cylinder.friction, restitution=c.cylinder.restitution)


def add_piston(b: SystemBuilder, scn: Scenario, z: float, times, values,
               mode: str = "force") -> int:
    """The piston plate of ``[container.piston]`` and ``[piston] mass`` (wall 2 after
    :func:`add_container`, normal -z) at height ``z`` [m], driven by the table ``times``,
    ``values`` (``mode`` as in ``SystemBuilder.set_piston``); returns its wall id.

    The bed preparation lays it with no load (``[0.0], [0.0]``): it settles onto the bed under its
    own weight, as a plate laid on a bed in a test rig does, so that the loaded run starts with the
    plate on the bed, not above a loose top layer."""
    c = scn.container
    wall = b.add_plane((0.0, 0.0, z), (0.0, 0.0, -1.0), records.wall_material(scn, "piston"),
                       friction=c.piston.friction, restitution=c.piston.restitution)
    b.set_piston(wall, scn.piston.mass, times, values, mode=mode)
    return wall


def bond_order_map(first: np.ndarray, template_pairs: np.ndarray, bonds) -> np.ndarray:
    """Index into ``bonds`` (a built Simulation's Bonds) of each bond in add_grains order."""
    n_key = int(max(bonds.j.max(), bonds.i.max())) + 1 if bonds.count else 1
    pairs = (template_pairs[None, :, :] + first[:, None, None]).reshape(-1, 2)
    want = np.minimum(pairs[:, 0], pairs[:, 1]) * n_key + np.maximum(pairs[:, 0], pairs[:, 1])
    have = bonds.i * n_key + bonds.j
    order = np.argsort(have, kind="stable")
    where = order[np.searchsorted(have, want, sorter=order)]
    assert np.array_equal(have[where], want), "bond lists differ"
    return where


class _Silent:
    """The report of a stage nobody watches."""

    def loop(self, sim, done: float, total: float) -> None:
        pass

    def update(self, fraction=None, fields=None) -> None:
        pass


@contextmanager
def silent_stage(name: str, total, fields):
    """A stage reported to nobody (the default ``stage`` of :func:`prepare_bed`)."""
    yield _Silent()


def prepare_bed(scn: Scenario, stage: Optional[Callable] = None) -> Bed:
    """Prepare the settled bed of ``scn`` (module docstring).

    ``stage(name, total, fields)`` opens the report of each stage as a context manager ("pour" or
    "pack", "separate", "drop", "compact", "settle rigid" and "settle": the last with the bonds on);
    ``total`` is the stage's most simulated time [s] (None for a stage of geometry) and
    ``fields(sim)`` the numbers of its stop test.  The report it yields has ``loop(sim, done,
    total)``, the one loop's progress callback, and ``update(fraction, fields)``.  Raises
    :class:`BedPreparationError` if the clusters cannot be separated (``bed.pack_ratio``), if the
    bed does not come to rest within ``bed.settle_time``, if its weight breaks more than
    ``bed.max_broken`` of its bonds or loads one beyond ``bed.max_bond_load``."""
    t_start = wallclock.perf_counter()
    stage = stage or silent_stage
    g, bed_cfg = scn.grains, scn.bed
    rc = scn.container.diameter / 2.0
    template = sphere_lattice(g.radius, g.element_radius, g.lattice)
    extent = cluster_extent(template, g.element_radius)
    p = scn.packing
    poured = p.kind == "poured"
    with stage("pour" if poured else "pack", p.settle_time if poured else None,
               pour_fields(p.settle_speed)) as report:
        packing = grain_centres(_frictionless(scn), radius=bed_cfg.pack_ratio * extent,
                                progress=report.loop)
    law = records.bond_law(scn)
    # the clusters at the packed centres, with the orientations a run would give them (added to a
    # builder that is then dropped: add_grains is where the orientations come from)
    scratch, mat = _preparation_builder(scn, scn.run.gravity)
    grains = add_grains(scratch, packing.centres, g.radius, g.element_radius, mat, law,
                        lattice=g.lattice, orientation=g.orientation, seed=scn.run.seed,
                        element_density=g.element_density)
    with stage("separate", None, None) as report:
        x, separation = separate_clusters(grains.element_positions(), grains.first_element,
                                          grains.element_count, g.element_radius, rc,
                                          progress=report.update)
    if not separation.converged:
        raise BedPreparationError(
            "bed.pack_ratio", bed_cfg.pack_ratio,
            f"the clusters packed as spheres of {bed_cfg.pack_ratio:g} x their extent were not "
            f"separated within {separation.iterations} passes (elements still overlap by "
            f"{separation.max_overlap:.3g} r); raise bed.pack_ratio towards 1")
    with stage("drop", None, None):
        x, drops = drop_clusters(x, grains.first_element, grains.element_count, g.element_radius)
    def walls(builder, top: float) -> int:  # the container, and the plate laid on at ``top``
        add_container(builder, scn)
        return add_piston(builder, scn, top, [0.0], [0.0])

    rigid = None
    if bed_cfg.method == "rigid":
        rigid = settle_rigid(scn, grains, x, walls, stage)
        state = bonded_state(grains, rigid.x)
        plate_z = rigid.plate_z
    else:
        t = grains.template
        rest = np.linalg.norm(t[grains.template_pairs[:, 1]] - t[grains.template_pairs[:, 0]],
                              axis=1)
        state = {"x": x, "v": np.zeros_like(x), "w": np.zeros_like(x),
                 "rest_length": np.tile(rest, grains.count)}
        plate_z = float(np.max(x[:, 2])) + g.element_radius
    b, mat = _preparation_builder(scn, scn.run.gravity)
    add_grains(b, packing.centres, g.radius, g.element_radius, mat, law, lattice=g.lattice,
               seed=scn.run.seed, element_density=g.element_density, rotations=grains.rotations,
               state=state)
    plate = walls(b, plate_z)
    sim = b.build(dt="auto", local_damping=bed_cfg.settle_damping)
    sim.dt = sim.limits.stable_limit  # the largest step the engine accepts

    def settle_fields(s) -> dict:
        return {"rms speed": f"{rms_speed_of(s):.3g} m/s (at rest below "
                             f"{bed_cfg.settle_speed:g})"}
    if rigid is not None:
        # bonds switched on unloaded at the rigid clusters' rest, the contacts' springs kept
        sim.restore_springs(np.zeros((sim.bonds.count, 3)), rigid.pair_i, rigid.pair_j,
                            rigid.pair_history, rigid.wall_history, rigid.wall_touching,
                            walls=[0, 1, plate])
        compaction = rigid.compaction
        min_time = 0.0  # the rigid settle has settled at least bed.min_time
    else:
        with stage("compact", bed_cfg.settle_time, settle_fields) as report:
            # bonds held while the bed collapses softened (protocols/compact.py); released for
            # the settle of the model itself, where the bed's own weight may break a bond
            compaction = compact_softened(sim, bed_cfg.softening, bed_cfg.compaction_gravity,
                                          bed_cfg.settle_time, hold_bonds=True,
                                          progress=report.loop)
        min_time = bed_cfg.min_time
    t_model = sim.time
    with stage("settle", bed_cfg.settle_time, settle_fields) as report:
        result = settle_until_at_rest(sim, bed_cfg.settle_speed, bed_cfg.settle_time,
                                      min_time=min_time, quiet_time=bed_cfg.quiet_time,
                                      kinetic_damping=True, progress=report.loop)
    stats = bed_statistics(sim, g.radius, rc)
    top = float(np.max(sim.elements.x[:, 2])) + g.element_radius
    plate_z = float(sim.walls.point[plate, 2])
    stats.update({"piston_z": plate_z, "piston_on_highest": top - plate_z,
                  "piston_force_ratio": float(-sim.piston.reaction) / (
                      scn.piston.mass * float(np.linalg.norm(sim.gravity)))})
    if not result.converged:
        if result.max_speed >= bed_cfg.settle_speed:
            state = (f"the bed still moves at a root-mean-square speed of {result.max_speed:.3g} "
                     f"m/s >= bed.settle_speed = {bed_cfg.settle_speed:g} m/s")
        else:  # below the speed at the end, but not for a whole quiet window
            state = (f"the bed's root-mean-square speed ({result.max_speed:.3g} m/s at the end) "
                     f"did not stay below bed.settle_speed = {bed_cfg.settle_speed:g} m/s for "
                     f"bed.quiet_time = {bed_cfg.quiet_time:g} s")
        raise BedPreparationError(
            "bed.settle_time", bed_cfg.settle_time,
            f"{state} within {result.time - t_model:.4g} s of settling; raise bed.settle_time or "
            "bed.settle_damping")
    if stats["broken_bonds"] > bed_cfg.max_broken * sim.bonds.count:
        raise BedPreparationError(
            "bed.max_broken", bed_cfg.max_broken,
            f"at rest, the bed's own weight has broken {stats['broken_bonds']} of its "
            f"{sim.bonds.count} bonds: the bonds are too weak to carry the bed's weight")
    if stats["bond_load_ratio"] > bed_cfg.max_bond_load:
        raise BedPreparationError(
            "bed.max_bond_load", bed_cfg.max_bond_load,
            f"at rest, the bed's weight loads a bond to {stats['bond_load_ratio']:.3g} of its "
            "quasi-static strength: the bonds are too weak to carry the bed's weight")
    order = bond_order_map(grains.first_element, grains.template_pairs, sim.bonds)
    p = sim.pairs
    keep = np.any(p.history != 0.0, axis=1)
    walls = [0, 1, plate]
    stats.update({
        "cluster_extent": extent, "packed_radius": bed_cfg.pack_ratio * extent,
        "packed_fraction": packing.fraction, "separation_passes": separation.iterations,
        "mean_separation_move": separation.mean_move, "mean_drop": float(drops.mean()),
        "compaction_time": compaction.time, "compaction_wall_time": compaction.wall_time,
        "compaction_converged": compaction.converged, "settle_time": result.time - t_model,
        "settle_steps": result.steps, "settle_dt": sim.dt,
        "kinetic_damping_resets": result.resets + compaction.resets
        + (0 if rigid is None else rigid.settle.resets), "method": bed_cfg.method,
        "rigid_dt": None if rigid is None else rigid.dt,
        "rigid_settle_time": None if rigid is None else rigid.settle.time,
        "rigid_settle_steps": None if rigid is None else rigid.settle.steps,
        "wall_time": wallclock.perf_counter() - t_start, "packing_note": packing.note})
    return Bed(x=sim.elements.x.copy(), v=sim.elements.v.copy(), w=sim.elements.w.copy(),
               grain=sim.elements.grain.copy(), rotations=grains.rotations.copy(),
               rest_length=sim.bonds.rest_length[order].copy(),
               bond_shear=sim.bonds.shear[order].copy(),
               bond_mode=np.where(sim.bonds.intact[order] == 0, sim.bonds.break_mode[order],
                                  0).astype(np.int8), pair_i=p.i[keep].copy(),
               pair_j=p.j[keep].copy(), pair_history=p.history[keep].copy(),
               wall_history=sim.walls.history[:, walls, :].copy(),
               wall_touching=sim.walls.touching.copy(),
               piston_z=np.array([plate_z]), key=bed_key(scn), statistics=stats)


def check_bed(bed: Bed, scn: Scenario, source) -> None:
    """Refuse ``bed`` (read from ``source``) unless it was made from ``scn``'s keys."""
    differences = key_differences(bed_key(scn), bed.key)
    if differences:
        raise BedFileError(f"bed file {source} was prepared for another scenario: "
                           + "; ".join(differences[:8])
                           + (f" (and {len(differences) - 8} more)" if len(differences) > 8 else ""))


def obtain_bed(scn: Scenario, path: str | Path | None = None,
               progress: Optional[Callable] = None) -> tuple[Bed, str]:
    """The bed for ``scn`` and a note of where it came from (module docstring).

    ``path`` (or ``[bed] file``) names a bed file: read and checked if it exists, else written once
    prepared.  Without one, the user cache is used when ``[bed] cache`` is true."""
    path = Path(path) if path is not None else bed_file_of(scn)
    cached = cache_path(scn) if scn.bed.cache else None
    if cached is not None:  # the cache's beds unused for 30 days go (granfrag.cache_files), and
        prune(cached.parent.glob("bed-*.h5"), cached)  # the halves of killed writes after a day
        prune(cached.parent.glob(".bed-*.tmp"), None, max_age_days=GRACE_DAYS)
    for candidate, named in ((path, True), (cached, False)):
        if candidate is not None and candidate.exists():
            try:
                bed = read_bed(candidate)
                check_bed(bed, scn, candidate)
            except BedFileError:
                if named:
                    raise
                continue  # a stale or foreign cache entry: prepare anew
            if not named:
                mark_used(candidate)
            return bed, f"bed reused from {candidate}"
        if named and candidate is not None:
            break
    t0 = wallclock.perf_counter()
    bed = prepare_bed(scn, progress)
    written = [str(write_bed(bed, path))] if path is not None else []
    if cached is not None:
        try:
            written.append(str(write_bed(bed, cached)))
        except DiskFull as exc:  # the cache only saves time: the run goes on without it
            written.append(f"not to the cache ({exc})")
    s = bed.statistics
    note = (f"bed prepared in {wallclock.perf_counter() - t0:.1f} s (compacted "
            f"{s['compaction_time'] * 1e3:.3g} ms" + ("" if s["compaction_converged"] else
                                                     ", still sinking")
            + f", settled {s['settle_time'] * 1e3:.3g} ms; {s['broken_bonds']} bonds broken by its "
            f"weight); coordination {s['coordination']:.2f}, fraction {s['packing_fraction']:.3f}"
            + (f"; saved to {', '.join(written)}" if written else ""))
    return bed, note


def grain_centroids(bed: Bed) -> np.ndarray:
    """(g, 3) mean element position of each grain [m]."""
    g = bed.grain_count
    counts = np.bincount(bed.grain, minlength=g).astype(float)
    return np.column_stack([np.bincount(bed.grain, weights=bed.x[:, a], minlength=g) / counts
                            for a in range(3)])


__all__ = ["bed_key", "cache_path", "prepare_bed", "obtain_bed", "check_bed", "add_container",
           "add_piston",
           "bond_order_map", "grain_centroids", "BedPreparationError", "BedFileError"]
