"""Campaigns on Dask: the engine, its tasks, store, statistics, figures, progress."""
