"""The sweep's results on disk: one Parquet part per finished batch, merged into one table.

Layout of a sweep's folder ``OUT``:

* ``OUT/parts/part-<time>-<first run>.parquet``: the rows of one finished batch, each written
  to a temporary name and renamed into place, so a part is complete or absent; a killed sweep
  loses only the batches in flight;
* ``OUT/results.parquet``: every run of the sweep as it is now, one row each (merged from the
  parts, written atomically at the end of every ``shoal sweep``);
* ``OUT/runs/<run id>/result.nc``: each run's Result, when asked for (``--netcdf``);
* ``OUT/parts-damaged/``: parts that could not be read (truncated or damaged after they were
  written: by a full disk, a copy cut short, a crash of the file system), moved there by the next
  ``shoal sweep``, which says so and runs their runs again.

A rerun of the same sweep skips a run whose index and scenario hash (the content of its
document) are recorded with a final status (``ok`` or ``diverged``) and retries the others.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

from shoal.errors import OutputError
from shoal.sim.result import write_atomic
from shoal.sweep.batch import BASE_COLUMNS, FINAL_STATUSES, METRIC_PREFIX

TABLE = "results.parquet"
#: Where unreadable parts are moved (:meth:`Store.set_aside_damaged`).
DAMAGED = "parts-damaged"


def _column(values: list):
    """One pyarrow column for a swept key's values: numbers, booleans, text, lists of numbers, or JSON."""
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.array(values, type=pa.bool_())
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.array(values, type=pa.int64())
    if present and all(isinstance(v, int | float) and not isinstance(v, bool) for v in present):
        return pa.array([None if v is None else float(v) for v in values], type=pa.float64())
    if present and all(isinstance(v, str) for v in present):
        return pa.array(values, type=pa.string())
    numeric_list = all(
        isinstance(v, list) and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v) for v in present
    )
    if present and numeric_list:
        return pa.array([None if v is None else [float(x) for x in v] for v in values], type=pa.list_(pa.float64()))
    return pa.array([None if v is None else json.dumps(v, sort_keys=True) for v in values], type=pa.string())


def _metric_column(values: list):
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.array(values, type=pa.int64())
    if present and all(isinstance(v, bool) for v in present):
        return pa.array(values, type=pa.bool_())
    return pa.array([None if v is None else float(v) for v in values], type=pa.float64())


def to_table(rows: list[dict], swept_keys: list[str]):
    """A pyarrow Table of ``rows``: the base columns, the swept values, then the metrics."""
    import pyarrow as pa

    metric_names: list[str] = []
    seen = set()
    for row in rows:
        for k in row:
            if k.startswith(METRIC_PREFIX) and k not in seen:
                seen.add(k)
                metric_names.append(k)
    cols = {}
    for name in BASE_COLUMNS:
        vals = [row.get(name) for row in rows]
        if name in ("run_id", "design", "replicate", "seed", "batch_size"):
            cols[name] = pa.array(vals, type=pa.int64())
        elif name in ("compile_time_s", "wall_time_s"):
            cols[name] = pa.array(vals, type=pa.float64())
        else:
            cols[name] = pa.array(vals, type=pa.string())
    for key in swept_keys:
        cols[key] = _column([row.get("values", {}).get(key) if "values" in row else row.get(key) for row in rows])
    for name in metric_names:
        cols[name] = _metric_column([row.get(name) for row in rows])
    return pa.table(cols)


def from_table(table) -> list[dict]:
    """Rows of a stored table (swept values gathered back into ``values`` by the caller's keys)."""
    return table.to_pylist()


class Store:
    """The parts and the table of one sweep's folder (module docstring)."""

    def __init__(self, out: Path, swept_keys: list[str]):
        self.out = Path(out)
        self.parts = self.out / "parts"
        self.keys = list(swept_keys)

    def open(self) -> None:
        try:
            self.parts.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"--out {self.out}: cannot write there ({exc.strerror or exc}); choose a writable folder") from None

    def set_aside_damaged(self) -> list[tuple[Path, str]]:
        """Move every part that cannot be read into ``OUT/parts-damaged/``; ``[(where it is now, why)]``.

        A part is written under a temporary name and renamed into place, so an unreadable one was
        damaged afterwards; its runs are not recorded (:meth:`recorded` skips it) and run again.
        Kept, not deleted: it is the user's data and may tell what happened.
        """
        import pyarrow.parquet as pq

        moved = []
        for path in self._part_files():
            try:
                pq.read_metadata(path)
                continue
            except Exception as exc:  # noqa: BLE001 - whatever pyarrow says: it cannot be read
                why = f"{exc.__class__.__name__}: {exc}"
            target = self.out / DAMAGED / path.name
            try:
                target.parent.mkdir(exist_ok=True)
                os.replace(path, target)
            except OSError as exc:
                raise OutputError(
                    f"{path} cannot be read ({why}) nor moved aside ({exc.strerror or exc}); move or delete it, "
                    "then rerun"
                ) from None
            moved.append((target, why))
        return moved

    def _part_files(self) -> list[Path]:
        return sorted(self.parts.glob("part-*.parquet")) if self.parts.is_dir() else []

    def recorded(self) -> dict:
        """``{(run_id, scenario_sha): row}``: the latest row of each run in the parts, a final one
        (``ok``, ``diverged``) before any other (a part that cannot be read is skipped)."""
        import pyarrow.parquet as pq

        rows: dict = {}
        for path in self._part_files():
            try:
                table = pq.read_table(path)
            except Exception:  # noqa: BLE001, S112 - not a complete part (it would have been renamed into place)
                continue
            for row in table.to_pylist():
                key = (row["run_id"], row["scenario_sha"])
                prev = rows.get(key)
                if prev is None or row["status"] in FINAL_STATUSES or prev["status"] not in FINAL_STATUSES:
                    rows[key] = row
        return rows

    def done(self, runs) -> set:
        """Indices of ``runs`` already recorded with a final status and the same scenario hash."""
        rec = self.recorded()
        return {r.index for r in runs if (r.index, r.sha) in rec and rec[r.index, r.sha]["status"] in FINAL_STATUSES}

    def write_part(self, rows: list[dict]) -> Path:
        """Write one batch's rows as a part, atomically."""
        import pyarrow.parquet as pq

        table = to_table(rows, self.keys)
        first = min(row["run_id"] for row in rows)
        path = self.parts / f"part-{time.time_ns():020d}-{first:07d}.parquet"
        try:
            write_atomic(path, lambda p: pq.write_table(table, p))
        except OSError as exc:
            raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
        return path

    def write_netcdf(self, run_id: int, data: bytes) -> None:
        folder = self.out / "runs" / f"{run_id:06d}"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            write_atomic(folder / "result.nc", lambda p: p.write_bytes(data))
        except OSError as exc:
            raise OutputError(f"cannot write {folder / 'result.nc'}: {exc.strerror or exc}") from None

    def merge(self, runs):
        """The table of ``runs`` as recorded (one row per recorded run, in run order), written to
        ``OUT/results.parquet`` atomically. Rows of runs no longer in the sweep are left out."""
        import pyarrow.parquet as pq

        rec = self.recorded()
        rows = []
        for r in runs:
            row = rec.get((r.index, r.sha))
            if row is None:
                continue
            row = dict(row)
            row["values"] = {k: row.pop(k, None) for k in self.keys}
            row["values"] = {k: _decode(v) for k, v in row["values"].items()}
            rows.append(row)
        table = to_table(rows, self.keys)
        try:
            write_atomic(self.out / TABLE, lambda p: pq.write_table(table, p))
        except OSError as exc:
            raise OutputError(f"cannot write {self.out / TABLE}: {exc.strerror or exc}") from None
        return table


def _decode(v):
    """A swept value as stored (JSON text for values that are not numbers, text or number lists)."""
    if isinstance(v, str) and v[:1] in "[{":
        try:
            return json.loads(v)
        except ValueError:
            return v
    if isinstance(v, float) and math.isnan(v):
        return None
    return v


def comparable(table, drop=()) -> list[dict]:
    """Rows of a results table without the machine-dependent columns (for comparing two sweeps)."""
    from shoal.sweep.batch import TIMING_COLUMNS

    names = [c for c in table.column_names if c not in TIMING_COLUMNS and c not in drop]
    return table.select(names).to_pylist()


__all__ = ["TABLE", "Store", "comparable", "to_table"]
