"""A campaign's files: the resumable partial folder, and the finished set moved into place.

While a campaign runs, ``DIR/partial/`` holds ``manifest.json`` (the campaign file's and its
scenarios' SHA-256, the run count; written by ``runs.outputs.json_files.write_json``) and
``parts/part-*.parquet``, the finished rows in batches, each part written to a temporary name
and renamed (``os.replace``), so a part is whole or absent whatever kills the process.
``--resume`` reads the parts' run keys and runs only the others. At the end the rows are
de-duplicated by run key, sorted by run index, their columns put in one canonical order, and
``runs.parquet``, ``summary.json``, ``campaign.json`` and ``figures/`` are staged in a hidden
folder and moved into ``DIR``; the partial folder is removed last. Every file this feature
writes goes through this module.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import time
import uuid
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from odin_sim.common import atomic
from odin_sim.runs.config.campaign import Campaign
from odin_sim.runs.errors import UserError
from odin_sim.runs.outputs.json_files import write_json
from odin_sim.runs.sweep.task import VOLATILE_COLUMNS

PARTIAL = "partial"
RESULT_FILES = ("runs.parquet", "summary.json", "campaign.json")


def _replace_into(path: Path, write: Callable[[Path], None]) -> None:
    """Write through ``write(tmp)`` beside ``path``, renamed into place (``common.atomic``)."""
    with atomic.atomic_path(path) as tmp:
        write(tmp)


def manifest(campaign: Campaign, total: int) -> dict[str, object]:
    """What identifies a campaign for ``--resume``.

    Parameters
    ----------
    campaign : Campaign
        The loaded campaign.
    total : int
        Its number of runs.

    Returns
    -------
    dict[str, object]
        Name, file, SHA-256 of the campaign and of its scenario files, ``total_runs``,
        ``status`` "partial" (``partial/manifest.json``).
    """
    return {
        "campaign": campaign.name,
        "campaign_file": str(campaign.source),
        "campaign_sha256": campaign.sha256,
        "scenario_sha256": dict(campaign.scenario_sha256),
        "total_runs": total,
        "status": "partial",
    }


class PartialStore:
    """The partial folder of one campaign in ``out``.

    Parameters
    ----------
    out : Path
        The campaign's output folder (``out/partial`` holds the parts).
    """

    def __init__(self, out: Path) -> None:
        self.out = out
        self.folder = out / PARTIAL
        self.parts = self.folder / "parts"

    @classmethod
    def open(cls, out: Path, campaign: Campaign, total: int, resume: bool) -> PartialStore:
        """Start (or, with ``resume``, reopen) the partial folder; UserError if it conflicts.

        Parameters
        ----------
        out : Path
            The output folder.
        campaign : Campaign
            The campaign: its file's and scenarios' SHA-256 must match a resumed manifest.
        total : int
            Its number of runs.
        resume : bool
            Reopen an existing partial folder (else there must be none).

        Returns
        -------
        PartialStore
            The store, its ``parts`` folder present.

        Raises
        ------
        UserError
            No partial folder to resume, a changed campaign or scenario, or (without
            ``resume``) a partial folder already there.
        """
        store = cls(out)
        path = store.folder / "manifest.json"
        expected = manifest(campaign, total)
        if resume:
            if not path.is_file():
                raise UserError(f"--resume: {out} holds no partial campaign ({path} is missing)")

            try:
                found = json.loads(path.read_text())
            except (OSError, ValueError) as exc:
                raise UserError(f"--resume: {path}: cannot read it ({exc})") from None
            if found.get("campaign_sha256") != campaign.sha256:
                raise UserError(
                    f"--resume: {campaign.source}: the campaign file changed since the partial "
                    f"run in {out} (sha256 {str(found.get('campaign_sha256'))[:12]}… then, "
                    f"{campaign.sha256[:12]}… now); run it into another --out folder"
                )
            if found.get("scenario_sha256") != expected["scenario_sha256"]:
                raise UserError(
                    f"--resume: a scenario file of {campaign.source} changed since the partial "
                    f"run in {out}; run it into another --out folder"
                )
            store.parts.mkdir(exist_ok=True)
            return store
        if store.folder.exists():
            raise UserError(
                f"--out {out}: holds a partial campaign ({store.folder}); continue it with "
                "--resume, or remove that folder to start over"
            )
        store.parts.mkdir(parents=True)
        write_json(path, expected)
        return store

    def write_part(self, rows: Sequence[Mapping[str, object]]) -> None:
        """Append a batch of finished rows (one Parquet part file, whole or absent).

        Parameters
        ----------
        rows : Sequence[Mapping[str, object]]
            Table rows (none: nothing is written).
        """
        if not rows:
            return
        table = pa.Table.from_pylist(list(rows))
        name = f"part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"  # sorts by time
        _replace_into(self.parts / name, lambda tmp: pq.write_table(table, tmp))

    def _part_files(self) -> list[Path]:
        return sorted(self.parts.glob("part-*.parquet"))

    def done_keys(self) -> set[str]:
        """Run keys already stored.

        Returns
        -------
        set[str]
            The ``run`` column of every part.
        """
        keys: set[str] = set()
        for path in self._part_files():
            keys.update(pq.read_table(path, columns=["run"]).column("run").to_pylist())
        return keys

    def read_all(self, key_columns: Sequence[str]) -> pa.Table:
        """Every stored row once (the first written copy of a run key), sorted by index (a
        stable sort), in canonical column order.

        Parameters
        ----------
        key_columns : Sequence[str]
            The campaign's key columns (:func:`canonical_columns`).

        Returns
        -------
        pyarrow.Table
            The rows (an empty table without parts); a metric null in every row is float64.
        """
        tables = [pq.read_table(p) for p in self._part_files()]
        if not tables:
            return pa.table({})
        table = pa.concat_tables(tables, promote_options="permissive").combine_chunks()
        table = table.sort_by([("index", "ascending")])
        seen: set[str] = set()
        keep = []
        for i, key in enumerate(table.column("run").to_pylist()):
            if key not in seen:
                seen.add(key)
                keep.append(i)
        table = table.take(keep)
        table = table.select(canonical_columns(table.column_names, key_columns))
        for i, f in enumerate(table.schema):  # a metric null in every run is still a number
            if f.name.startswith("metrics.") and pa.types.is_null(f.type):
                table = table.set_column(i, f.name, table.column(i).cast(pa.float64()))
        return table

    def remove(self) -> None:
        """Delete the partial folder (errors ignored)."""
        shutil.rmtree(self.folder, ignore_errors=True)


def canonical_columns(names: Iterable[str], key_columns: Sequence[str]) -> list[str]:
    """Key columns, then metrics (sorted), status and message, then the volatile columns.

    Parameters
    ----------
    names : Iterable[str]
        The table's columns.
    key_columns : Sequence[str]
        The campaign's key columns, after ``run`` and ``index``.

    Returns
    -------
    list[str]
        ``run``, ``index``, the key columns, any other column (sorted), the metrics (sorted),
        ``status``, ``message`` and the volatile columns; only those present.
    """
    names = list(names)
    first = ["run", "index", *key_columns]
    head = [n for n in first if n in names]
    metrics = sorted(n for n in names if n.startswith("metrics."))
    tail = [n for n in ("status", "message", *VOLATILE_COLUMNS) if n in names]
    rest = sorted(set(names) - set(head) - set(metrics) - set(tail))
    return head + rest + metrics + tail


def finish(
    out: Path,
    table: pa.Table,
    summary: Mapping[str, object],
    info: Mapping[str, object],
    write_figures: Callable[[Path], list[Path]],
    store: PartialStore,
) -> list[Path]:
    """Stage the finished campaign, move it into ``out``, then remove the partial folder.

    Parameters
    ----------
    out : Path
        The output folder.
    table : pyarrow.Table
        The campaign's rows (``runs.parquet``).
    summary : Mapping[str, object]
        ``summary.json``.
    info : Mapping[str, object]
        ``campaign.json``.
    write_figures : Callable[[Path], list[Path]]
        Draws the figures into the folder it is given.
    store : PartialStore
        The partial folder, removed once the results are in place.

    Returns
    -------
    list[Path]
        The files written into ``out`` (figures under ``out/figures``).
    """
    staging = atomic.make_staging(out)  # named after this process: cleanable if abandoned
    try:
        pq.write_table(table, staging / "runs.parquet")
        write_json(staging / "summary.json", summary)
        write_json(staging / "campaign.json", info)
        figures = write_figures(staging / "figures")
        written = atomic.commit_staging(staging, out, RESULT_FILES)
        if figures:
            old = out / "figures"
            aside = staging / "old-figures"
            if old.is_dir():
                os.replace(old, aside)
            os.replace(staging / "figures", old)
            written += [old / p.name for p in figures]
        store.remove()
        return written
    finally:
        with contextlib.suppress(OSError):
            shutil.rmtree(staging)
