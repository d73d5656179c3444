"""What a streamed case keeps while its rows go to disk: metric columns in files, a thinned copy.

A case whose record would not fit comfortably in memory (:data:`STREAM_BYTES`) and whose
results go to a directory is run with ``Master.run(keep=False)``: the rows go block by block
to ``timeseries.csv`` and this module's sink. That sink appends the time and the metric
signals (output, reference, effort) to one raw float64 file per column in the output's
staging directory, read back block by block for the metrics (so nothing grows in memory
with the run's length), and keeps every ``k``-th row (at most :data:`PLOT_ROWS`, and the last
row) for the figure and ``Result.frames``.
"""

from __future__ import annotations

import contextlib
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from twodof.errors import ResultWriteError

__all__ = ["PLOT_ROWS", "STREAM_BYTES", "FileColumn", "StreamedCase"]

#: Cases whose record (Master.record_bytes) exceeds this are streamed when writing to disk.
STREAM_BYTES = 256 * 2**20

#: Rows a streamed case keeps for its figure and its in-memory frame.
PLOT_ROWS = 20_000


class FileColumn:
    """A float64 column in a raw file, read on indexing (``len``, ``c[i]``, ``c[a:b]``).

    Reads go through ``numpy.fromfile`` with an offset, not a memory map, so scanning the
    column leaves nothing resident.
    """

    def __init__(self, path: Path, length: int):
        self.path = path
        self.length = length

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, index: int | slice) -> Any:
        if isinstance(index, slice):
            start, stop, stride = index.indices(self.length)
            if stride != 1:
                raise IndexError("FileColumn reads contiguous slices only")
            count = max(0, stop - start)
            return np.fromfile(self.path, dtype=np.float64, count=count, offset=8 * start)
        i = index + self.length if index < 0 else index
        if not 0 <= i < self.length:
            raise IndexError(index)
        return float(np.fromfile(self.path, dtype=np.float64, count=1, offset=8 * i)[0])


class StreamedCase:
    """The sink and the keepings of one streamed case.

    Parameters
    ----------
    name : str
        The case name (for file names).
    record_columns : sequence of str
        The master's recorded columns (the rows the sink receives).
    metric_signals : sequence of str
        The signals its metrics read (output, reference, effort), kept whole on disk.
    rows : int
        Rows the run will record at most.
    directory : Path
        Where the column files go (the output's staging directory); removed by
        :meth:`close`.
    """

    def __init__(self, name: str, record_columns: list[str], metric_signals: list[str],
                 rows: int, directory: Path):
        self.names = list(record_columns)
        self.metric_signals = list(metric_signals)
        self._index = [self.names.index(s) for s in self.metric_signals]
        self.every = max(1, math.ceil(rows / PLOT_ROWS))
        self.paths = [directory / f".stream_{name}_{i}.f64"
                      for i in range(1 + len(self.metric_signals))]
        self._files = [p.open("wb") for p in self.paths]
        self._kept_t: list[np.ndarray] = []
        self._kept: list[np.ndarray] = []
        self._last: tuple[float, np.ndarray] | None = None
        self.count = 0

    def sink(self, times: np.ndarray, rows: np.ndarray) -> None:
        """Append a block: metric columns to their files, every ``every``-th row kept.

        A failed write (a full disk) is one :class:`~twodof.errors.ResultWriteError`; the
        rows counted stay those of the complete blocks (a column file is read only up to
        :attr:`count`, so a partly written block is ignored).
        """
        try:
            self._files[0].write(np.ascontiguousarray(times, dtype=np.float64).tobytes())
            for fh, j in zip(self._files[1:], self._index, strict=True):
                fh.write(np.ascontiguousarray(rows[:, j], dtype=np.float64).tobytes())
        except OSError as exc:
            raise ResultWriteError(self.paths[0].parent, exc.strerror or str(exc)) from None
        keep = (np.arange(self.count, self.count + len(times)) % self.every) == 0
        self._kept_t.append(times[keep].copy())
        self._kept.append(rows[keep].copy())
        if len(times):
            self._last = (float(times[-1]), rows[-1].copy())
        self.count += len(times)

    def columns(self) -> dict[str, FileColumn]:
        """Return the time and metric signals as file columns (after the run)."""
        try:
            for fh in self._files:
                fh.flush()
        except OSError as exc:
            raise ResultWriteError(self.paths[0].parent, exc.strerror or str(exc)) from None
        return {name: FileColumn(path, self.count)
                for name, path in zip(["time", *self.metric_signals], self.paths, strict=True)}

    def frame(self) -> pd.DataFrame:
        """Return the kept rows (every ``every``-th, and the last) with a ``time`` column."""
        times = np.concatenate(self._kept_t) if self._kept_t else np.zeros(0)
        rows = np.concatenate(self._kept) if self._kept else np.zeros((0, len(self.names)))
        if self._last is not None and (self.count - 1) % self.every:
            times = np.append(times, self._last[0])
            rows = np.vstack([rows, self._last[1]])
        frame = pd.DataFrame(rows, columns=self.names)
        frame.insert(0, "time", times)
        frame.attrs["thinned"] = self.every
        return frame

    def close(self) -> None:
        """Close and remove the column files (a failed flush of scratch data is moot)."""
        for fh in self._files:
            with contextlib.suppress(OSError):
                fh.close()
        for path in self.paths:
            path.unlink(missing_ok=True)
