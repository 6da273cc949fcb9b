"""Recorders: the time series, streamed to disk as the run goes.

:class:`Recorder` buffers rows and every ``flush_every`` rows writes them out, so a
crash or Ctrl-C loses at most the rows since the last flush (and on a Python-level
failure or Ctrl-C, none: ``finish`` flushes). Formats:

* ``csv``: one file, header then chunks of rows, flushed and fsync'ed per chunk.
* ``parquet``: each chunk is a complete parquet file ``<stem>.parts/part-NNNNN.parquet``
  (readable even if the process dies hard); ``finish`` merges them into ``path`` and
  removes the parts. :func:`read_recording` reads either form.

Columns are the master's row columns (``time`` in s, ``unit.variable`` in SI).
:class:`MemoryRecorder` keeps the rows in memory (tests, small runs).
"""
from __future__ import annotations

import csv
import os
import shutil
from pathlib import Path
from typing import Any

from cosim.errors import BadInput
from cosim.observers.base import Observer

__all__ = ["Recorder", "MemoryRecorder", "read_recording"]


class _Columns:
    """The column subset a recorder keeps: all (wanted None) or the named ones, in that order."""

    wanted: list[str] | None
    columns: list[str]
    _idx: list[int] | None

    def needs(self, available: list[str]) -> list[str] | None:
        return None if self.wanted is None else list(self.wanted)

    def _select(self, info: Any) -> None:
        if self.wanted is None:
            self.columns = list(info.columns)
            self._idx = None
        else:
            from cosim.observers.base import column_index

            self._idx = [column_index(info.columns, c, type(self).__name__) for c in self.wanted]
            self.columns = list(self.wanted)


class MemoryRecorder(_Columns, Observer):
    """Keeps every row (or only ``columns``) in memory; ``frame()`` gives a pandas DataFrame."""

    def __init__(self, columns: list[str] | None = None) -> None:
        self.wanted = columns
        self.columns: list[str] = []
        self.rows: list[list[Any]] = []
        self._idx: list[int] | None = None
        self.result: Any = None

    def start(self, info: Any) -> None:
        self._select(info)

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        if self._idx is None:
            self.rows.append(row)
        else:
            self.rows.append([row[i] for i in self._idx])

    def finish(self, result: Any) -> None:
        self.result = result

    def column(self, name: str) -> list[Any]:
        i = self.columns.index(name)
        return [r[i] for r in self.rows]

    def frame(self):
        import pandas as pd

        return pd.DataFrame(self.rows, columns=self.columns)


class Recorder(_Columns, Observer):
    """Streams rows to ``path`` (``.csv`` or ``.parquet``, chosen by suffix or ``format``).

    path: output file; flush_every: rows per chunk (>= 1); columns: subset to record
    (default all); format: ``csv`` / ``parquet`` / None (from the suffix).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        flush_every: int = 1000,
        columns: list[str] | None = None,
        format: str | None = None,
    ) -> None:
        self.path = Path(path)
        fmt = format or self.path.suffix.lstrip(".").lower()
        if fmt not in ("csv", "parquet"):
            raise BadInput(f"recorder {self.path}: format {fmt!r} must be 'csv' or 'parquet'", field="recorder.format")
        if flush_every < 1:
            raise BadInput(f"recorder flush_every {flush_every} must be >= 1", field="recorder.flush_every")
        self.format = fmt
        self.flush_every = int(flush_every)
        self.wanted = columns
        self.rows_written = 0
        self._buf: list[list[Any]] = []
        self._idx: list[int] | None = None
        self.columns: list[str] = []
        self._types: list[str] = []
        self._fh = None
        self._writer = None
        self._parts: Path | None = None
        self._nparts = 0

    def start(self, info: Any) -> None:
        self._select(info)
        self._types = [
            (info.variables.get(c).type if info.variables.get(c) is not None else "Real") for c in self.columns
        ]
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.format == "csv":
            self._fh = open(self.path, "w", newline="")
            self._writer = csv.writer(self._fh)
            self._writer.writerow(self.columns)
            self._fh.flush()
        else:
            self._parts = self.path.with_name(self.path.stem + ".parts")
            if self._parts.exists():
                shutil.rmtree(self._parts)
            self._parts.mkdir(parents=True)
            if self.path.exists():
                self.path.unlink()

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        idx = self._idx
        self._buf.append(row if idx is None else [row[i] for i in idx])
        if len(self._buf) >= self.flush_every:
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows now."""
        if not self._buf:
            return
        if self.format == "csv":
            self._writer.writerows(self._buf)
            self._fh.flush()
            os.fsync(self._fh.fileno())
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            cols = list(zip(*self._buf))
            arrays = []
            for name, typ, col in zip(self.columns, self._types, cols):
                if typ == "Boolean":
                    arrays.append(pa.array(col, type=pa.bool_()))
                elif typ == "Integer":
                    arrays.append(pa.array(col, type=pa.int64()))
                else:
                    arrays.append(pa.array(col, type=pa.float64()))
            table = pa.Table.from_arrays(arrays, names=self.columns)
            part = self._parts / f"part-{self._nparts:05d}.parquet"
            tmp = part.with_suffix(".tmp")
            pq.write_table(table, tmp)
            os.replace(tmp, part)
            self._nparts += 1
        self.rows_written += len(self._buf)
        self._buf = []

    def finish(self, result: Any) -> None:
        self.flush()
        if self.format == "csv":
            if self._fh is not None:
                self._fh.close()
                self._fh = None
            return
        if self._parts is None:
            return
        import pyarrow.parquet as pq

        parts = sorted(self._parts.glob("part-*.parquet"))
        if parts:
            schema = pq.read_schema(parts[0])
            with pq.ParquetWriter(self.path, schema) as w:
                for p in parts:
                    w.write_table(pq.read_table(p))
        else:
            import pyarrow as pa

            pq.write_table(pa.table({c: pa.array([], type=pa.float64()) for c in self.columns}), self.path)
        shutil.rmtree(self._parts)
        self._parts = None


def read_recording(path: str | os.PathLike):
    """A pandas DataFrame from a recording: ``.csv``, ``.parquet``, or the ``.parts`` left by a crash."""
    import pandas as pd

    path = Path(path)
    if path.suffix == ".csv":
        return pd.read_csv(path)
    if path.exists():
        return pd.read_parquet(path)
    parts_dir = path.with_name(path.stem + ".parts")
    parts = sorted(parts_dir.glob("part-*.parquet"))
    if not parts:
        raise BadInput(f"no recording at {path} (nor parts in {parts_dir})", field="path")
    return pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True)
