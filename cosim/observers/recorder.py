"""Recorders: the time series, streamed to disk as the run goes.

:class:`Recorder` buffers rows and every ``flush_every`` rows writes them out, so a
crash or Ctrl-C loses at most the rows since the last flush (and on a Python-level
failure or Ctrl-C, none: ``finish`` flushes). Formats:

* ``csv``: one file, header then chunks of rows, flushed and fsync'ed per chunk.
* ``parquet``: each chunk is appended as one record batch to an Arrow IPC stream
  ``<stem>.parts/rows.arrows`` (written straight to the operating system, so the
  batches written survive the process dying hard; a batch costs a tenth of a parquet
  chunk's encoding and no new file). The same chunks are encoded into the parquet file
  as the run goes, a row group per ``ROW_GROUP_ROWS`` rows, into ``<stem>.parts`` (in the
  compiled loop that encoding runs on the observers' thread, beside the loop: a 20 s
  trapezoid's 53k rows cost 0.1 s to encode at the end); ``finish`` writes the last
  rows, moves the file to ``path`` and removes the parts. Dictionary encoding for
  Integer and Boolean columns only: for floats it cost 5x the time and made the file
  larger.
  :func:`read_recording` reads either form: the complete batches of a stream cut short
  by a crash, and the parquet parts older runs left.

Columns are the master's row columns (``time`` in s, ``unit.variable`` in SI), each
written with its variable's type (Real float64, Integer int64, Boolean bool). Both take
the master's blocks of rows (``observe_block``) as well as single rows; parquet chunks
are built from the block's arrays with pyarrow directly (no pandas: converting Python
lists makes pyarrow import it, ~0.8 s).
:class:`MemoryRecorder` keeps the rows in memory (tests, small runs).
"""
from __future__ import annotations

import csv
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import BadInput
from cosim.observers.base import Observer, typed_column

__all__ = ["Recorder", "MemoryRecorder", "read_recording", "ROW_GROUP_ROWS"]

ROW_GROUP_ROWS = 8192  # rows per parquet row group: what finish may still have to encode


class _Columns:
    """The column subset a recorder keeps: all (wanted None) or the named ones, in that order."""

    wanted: list[str] | None
    columns: list[str]
    _idx: list[int] | None
    _types: list[str]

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
        self._types = [(info.variables.get(c).type if info.variables.get(c) is not None else "Real")
                       for c in self.columns]

    def _pick(self, rows: Any) -> Any:
        """The kept columns of a block."""
        return rows if self._idx is None else rows[:, self._idx]


class MemoryRecorder(_Columns, Observer):
    """Keeps every row (or only ``columns``) in memory; ``frame()`` gives a pandas DataFrame."""

    def __init__(self, columns: list[str] | None = None) -> None:
        self.wanted = columns
        self.columns: list[str] = []
        self.rows: list[list[Any]] = []
        self._idx: list[int] | None = None
        self._types: list[str] = []
        self.result: Any = None

    def start(self, info: Any) -> None:
        self._select(info)

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        if self._idx is None:
            self.rows.append(row)
        else:
            self.rows.append([row[i] for i in self._idx])

    def observe_block(self, rows: Any) -> None:
        """The rows of a block as lists of Python values of each column's type."""
        sel = self._pick(rows)
        cols = [typed_column(sel[:, k], typ) for k, typ in enumerate(self._types)]
        self.rows.extend(map(list, zip(*cols)))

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
        self._buf: list[list[Any]] = []  # single rows (observe)
        self._blocks: list[Any] = []     # arrays of rows, kept columns only (observe_block)
        self._nblock = 0
        self._idx: list[int] | None = None
        self.columns: list[str] = []
        self._types: list[str] = []
        self._fh = None
        self._writer = None
        self._parts: Path | None = None
        self._stream: Any = None  # (file, ipc writer) once the first chunk is written
        self._parquet: Any = None  # the parquet writer once the first row group is written
        self._pending: list[Any] = []  # tables not yet in a row group
        self._n_pending = 0

    def start(self, info: Any) -> None:
        self._select(info)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.format == "csv":
            self._fh = open(self.path, "w", newline="")
            self._writer = csv.writer(self._fh)
            self._writer.writerow(self.columns)
            self._fh.flush()
        else:
            # pyarrow is imported at the first chunk: in the compiled loop on the observers'
            # thread, beside the loop (~45 ms with pyarrow.parquet)
            self._parts = self.path.with_name(self.path.stem + ".parts")
            if self._parts.exists():
                shutil.rmtree(self._parts)
            self._parts.mkdir(parents=True)
            if self.path.exists():
                self.path.unlink()

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        if self._blocks:
            self._flush_blocks(everything=True)
        idx = self._idx
        self._buf.append(row if idx is None else [row[i] for i in idx])
        if len(self._buf) >= self.flush_every:
            self.flush()

    def observe_block(self, rows: Any) -> None:
        """Keep a block's rows; write a chunk per ``flush_every`` rows."""
        if self._buf:
            self.flush()
        self._blocks.append(self._pick(rows))
        self._nblock += len(rows)
        if self._nblock >= self.flush_every:
            self._flush_blocks(everything=False)

    def flush(self) -> None:
        """Write the buffered rows now."""
        if self._buf:
            rows, self._buf = self._buf, []
            if self.format == "csv":
                self._write_csv(rows)
            else:
                self._write_part(np.array(rows, dtype=np.float64).reshape(len(rows), len(self.columns)))
            self.rows_written += len(rows)
        self._flush_blocks(everything=True)

    def _flush_blocks(self, *, everything: bool) -> None:
        """Write the kept blocks in chunks of flush_every rows (the rest too if everything)."""
        if not self._blocks:
            return
        arr = self._blocks[0] if len(self._blocks) == 1 else np.concatenate(self._blocks)
        self._blocks, self._nblock = [], 0
        k = self.flush_every
        end = len(arr) if everything else len(arr) - len(arr) % k
        for a in range(0, end, k):
            chunk = arr[a:min(a + k, end)]
            if self.format == "csv":
                self._write_csv(list(map(list, zip(*(typed_column(chunk[:, j], t) for j, t in enumerate(self._types))))))
            else:
                self._write_part(chunk)
            self.rows_written += len(chunk)
        if end < len(arr):
            self._blocks, self._nblock = [arr[end:]], len(arr) - end

    def _write_csv(self, rows: list[list[Any]]) -> None:
        self._writer.writerows(rows)
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def _write_part(self, chunk: Any) -> None:
        """One complete parquet file of a chunk (rows x columns, float64), each column as its type."""
        import pyarrow as pa
        import pyarrow.ipc as ipc

        n = len(chunk)
        cols = np.ascontiguousarray(chunk.T)  # one pass; each column is then a contiguous row
        arrays = []
        for j, typ in enumerate(self._types):
            col = cols[j]
            if typ == "Boolean":
                buf, pt = np.packbits(col != 0, bitorder="little"), pa.bool_()
            elif typ == "Integer":
                buf, pt = col.astype(np.int64), pa.int64()
            else:
                buf, pt = col, pa.float64()
            arrays.append(pa.Array.from_buffers(pt, n, [None, pa.py_buffer(buf)]))
        table = pa.Table.from_arrays(arrays, names=self.columns)
        if self._stream is None:
            f = pa.OSFile(str(self._parts / _STREAM), "wb")
            self._stream = (f, ipc.new_stream(f, table.schema))
        self._stream[1].write_table(table)
        self._pending.append(table)
        self._n_pending += n
        if self._n_pending >= ROW_GROUP_ROWS:
            self._write_row_group()

    def _write_row_group(self) -> None:
        """The pending chunks as one row group of the parquet file in the parts folder."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = self._pending[0] if len(self._pending) == 1 else pa.concat_tables(self._pending)
        self._pending, self._n_pending = [], 0
        if self._parquet is None:
            coded = [c for c, t in zip(self.columns, self._types) if t in ("Integer", "Boolean")]
            self._parquet = pq.ParquetWriter(str(self._parts / _PARQUET), table.schema, use_dictionary=coded)
        self._parquet.write_table(table, row_group_size=len(table))

    def finish(self, result: Any) -> None:
        self.flush()
        if self.format == "csv":
            if self._fh is not None:
                self._fh.close()
                self._fh = None
            return
        if self._parts is None:
            return
        import pyarrow as pa
        import pyarrow.parquet as pq

        if self._stream is not None:
            f, w = self._stream
            w.close()
            f.close()
            self._stream = None
        if self._pending:
            self._write_row_group()
        if self._parquet is not None:
            self._parquet.close()
            self._parquet = None
            os.replace(self._parts / _PARQUET, self.path)
        else:  # no row at all: an empty file with the columns
            table = pa.Table.from_arrays([pa.Array.from_buffers(pa.float64(), 0, [None, pa.py_buffer(b"")])
                                          for _ in self.columns], names=self.columns)
            tmp = self.path.with_name(self.path.name + ".tmp")
            pq.write_table(table, tmp)
            os.replace(tmp, self.path)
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
    if (parts_dir / _STREAM).exists():
        return _read_stream(parts_dir / _STREAM).to_pandas()
    parts = sorted(parts_dir.glob("part-*.parquet"))
    if not parts:
        raise BadInput(f"no recording at {path} (nor parts in {parts_dir})", field="path")
    return pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True)


_STREAM = "rows.arrows"
_PARQUET = "rows.parquet.tmp"  # the parquet file being written (complete only after finish)


def _read_stream(path: Path):
    """The complete record batches of an Arrow IPC stream as a table (a stream a crash cut
    short: the batches before the cut)."""
    import pyarrow as pa
    import pyarrow.ipc as ipc

    batches = []
    with pa.OSFile(str(path), "rb") as f:
        try:
            reader = ipc.open_stream(f)
        except pa.ArrowInvalid:
            raise BadInput(f"{path}: no complete batch of rows in it", field="path") from None
        while True:
            try:
                batches.append(reader.read_next_batch())
            except (StopIteration, pa.ArrowInvalid, OSError):
                break
        return pa.Table.from_batches(batches, schema=reader.schema)
