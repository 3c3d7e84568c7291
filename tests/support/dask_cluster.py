"""A local Dask cluster for the tests: single-threaded worker processes on 127.0.0.1."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

from odin_sim.runs.sweep import cluster as sweep_cluster


@contextlib.contextmanager
def local_client(workers: int) -> Iterator[Any]:
    """A client of a LocalCluster of ``workers`` processes on 127.0.0.1, with the sweep's
    worker settings (the cluster ``odin-sim sweep --workers N`` starts), closed on exit."""
    cluster, client = sweep_cluster.start_local_cluster(workers)
    try:
        yield client
    finally:
        sweep_cluster.close_cluster(client, cluster)
