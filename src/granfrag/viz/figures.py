"""The figures of a crushing run, drawn from recorded arrays (they can be redrawn from results.h5).

* ``load_piston.png`` (:func:`.timeseries.plot_load`): the load and the bed's reaction on the
  piston, the piston displacement and the largest overlap vs time, as in Jiang 2014 Fig. 5;
* ``broken_bonds.png`` (:func:`.timeseries.plot_broken_bonds`): broken bonds vs time by mode;
* ``grain_fragmentation.png`` (:func:`.timeseries.plot_grain_fragmentation`): a bottom, a middle
  and a top grain that break, and each third's mean damage, as in Jiang 2014 Fig. 8;
* ``fragment_sizes.png`` (:func:`.distributions.plot_fragment_sizes`): fragment masses and the
  sieve curve with t_n at the end;
* ``snapshot_<t>ms.png`` (:func:`.snapshots.plot_snapshot`): the bed at a requested time, to
  scale, in 3-D and cut through the axis, coloured by damage, as in Jiang 2014 Fig. 7.

Every file is written atomically (:func:`.save.save_figure`).
"""
from __future__ import annotations

from .distributions import plot_fragment_sizes
from .snapshots import plot_snapshot, snapshot_name
from .timeseries import (plot_broken_bonds, plot_grain_fragmentation, plot_load,
                         representative_grains)

__all__ = ["plot_load", "plot_broken_bonds", "plot_grain_fragmentation", "representative_grains",
           "plot_fragment_sizes", "plot_snapshot", "snapshot_name"]
