"""Where a study's runs go: a local process pool, or a Dask distributed cluster.

Both engines call the same :func:`run_cell` in a worker process (or the ``work`` given to
``run``: ``mmb-lite evaluate`` hands them :func:`mmb_lite.evaluation.evaluate_starts`).
:func:`run_cell` loads the cell's scenario (from the text the driver ships: a worker need
not have the study's files), builds the :class:`~mmb_lite.experiment.Experiment` exactly as
``mmb-lite run`` does and runs it into the run directory the driver named. **Workers write
the run directories themselves**, cycle by cycle, with atomic renames: so a killed worker or
driver loses at most the cycle in flight of each run in flight, a study's files never cross
the network twice, and the driver holds only small outcome records. On a cluster, the output
directory must therefore be on a file system every worker and the driver share (NFS,
Lustre, GPFS, ...); the driver checks that it sees each finished run's files and fails
the run with that advice if it does not.

:class:`LocalPool`  ``--jobs N`` processes on this machine (default: every core).
:class:`DaskCluster`  ``--scheduler ADDRESS`` (a running scheduler) or ``--scheduler local``
    (a ``distributed.LocalCluster`` of ``--jobs`` single-threaded worker processes, on
    loopback, over TLS with temporary credentials: no other local process can use it).
    ``--tls-ca-file/--tls-cert/--tls-key`` are the credentials for a running ``tls://``
    scheduler. Needs the ``[cluster]`` extra (``pip install "mmb-lite[cluster]"``).

The work of a worker is :mod:`.worker`; the engines are :mod:`.local_pool` and
:mod:`.dask_cluster`. Each has ``run(tasks)``, yielding every task's outcome as it ends.
"""

from __future__ import annotations

from .dask_cluster import DaskCluster
from .local_pool import LocalPool
from .worker import lost, run_cell

__all__ = ["DaskCluster", "LocalPool", "lost", "run_cell"]
