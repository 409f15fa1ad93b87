"""The disk space a run's outputs need, estimated before it starts, against the space free.

From the counts of the set-up and the scenario's output intervals (bytes; the sizes follow each
file's layout): results.h5 holds the geometry (24 bytes an element, 16 a bond), 64 bytes an
element a frame (x, v, fragment, intact bonds) and 8 bytes a column plus 32 a grain a sample, and
a first chunk of each of its growing datasets; a
ParaView frame (base64 of 13 numbers an element) about 139 bytes an element and 4.5 kB of headers
and the piston's disc; timeseries.csv
about 14 characters a value; a checkpoint the size of the state
(:func:`granfrag.engine.checkpoint.state_bytes`), three of them at the moment a new one is written
(the last two kept and the new one: :mod:`granfrag.io.reporters.checkpoint`), one for a run without
``checkpoint_interval`` (the one a stop signal writes); the figures a few MB.
"""
from __future__ import annotations

import math

from .. import diskspace
from ..diskspace import size_text
from ..engine.checkpoint import state_bytes
from .hdf5 import CHUNK_TARGET
from .reporters.series import SERIES

FIGURE_BYTES = 400_000


def output_space(setup, start: float = 0.0, until: float | None = None) -> dict[str, int]:
    """Bytes the outputs of ``setup``'s run from time ``start`` to ``until`` [s] (default the
    scenario's duration) need, by file kind."""
    scn, sim = setup.scenario, setup.simulation
    n, bonds, grains = sim.elements.count, sim.bonds.count, setup.grains.count
    end = scn.run.duration if until is None else until
    span = max(end - start, 0.0)
    kinds = set(scn.output.outputs)
    samples = math.floor(span / scn.series_interval) + 1
    frames = math.floor(span / scn.frame_interval) + 1 if scn.frame_interval else 0
    out = {}
    if "hdf5" in kinds:
        geometry = 0 if start > 0 else 24 * n + 16 * bonds + 32 * grains
        # and a first chunk of each growing dataset (HDF5 allocates chunks whole)
        chunks = (len(SERIES) + 18) * CHUNK_TARGET if start == 0 else 0
        out["results.h5"] = (geometry + chunks + 64 * n * frames
                             + (8 * len(SERIES) + 32 * grains) * samples)
    if "vtk" in kinds:
        out["frames"] = (139 * n + 4500) * frames  # and the headers, the piston's disc
    if "csv" in kinds:
        out["csv"] = 14 * len(SERIES) * samples + 100 * grains
    if "figures" in kinds:
        out["figures"] = FIGURE_BYTES * (4 + len(scn.snapshot_times))
    copies = 3 if getattr(scn.output, "checkpoint_interval", None) else 1
    out["checkpoints"] = copies * state_bytes(sim)
    return out


def space_warning(folder, setup, start: float = 0.0, until: float | None = None) -> str | None:
    """A plain line when the file system of ``folder`` has less free space than the run's outputs
    need (:func:`output_space`), else None."""
    need = output_space(setup, start, until)
    total = sum(need.values())
    free = diskspace.free_bytes(folder)
    if free is None or free >= total:
        return None
    parts = ", ".join(f"{k} {size_text(v)}" for k, v in need.items() if v)
    return (f"the outputs of this run need about {size_text(total)} ({parts}) and the file "
            f"system of {folder} has {size_text(free)} free: the run will stop (exit status 4, "
            "the last checkpoint kept) when it is full unless space is freed")
