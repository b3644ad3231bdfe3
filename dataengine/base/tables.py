"""Reading a dataset's parquet files: a damaged or missing file is an EngineError that names it (one line
at the CLI), not a pyarrow traceback."""

from __future__ import annotations

from pathlib import Path

from dataengine.base.errors import EngineError


def read_table(path: Path, columns: list[str] | None = None):
    import pyarrow as pa

    try:
        return read_columns(path, columns)
    except FileNotFoundError:
        raise EngineError(f"{path}: missing") from None
    except (OSError, pa.ArrowException) as e:
        raise EngineError(f"{path}: unreadable parquet ({type(e).__name__}: {e})") from None


def read_columns(path: Path, columns: list[str] | None = None):
    """pq.read_table without its import of pyarrow.dataset (about 0.05 s per process), through ParquetFile,
    which drops a missing column silently: refused here, as pq.read_table does. Errors are pyarrow's."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    pf = pq.ParquetFile(path)
    if columns is not None:
        missing = [c for c in columns if c not in pf.schema_arrow.names]
        if missing:
            raise pa.ArrowInvalid(f"no column {', '.join(map(repr, missing))}")
    return pf.read(columns=columns)


def schema_names(path: Path) -> list[str]:
    """The column names of a parquet file, from its footer."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        return pq.ParquetFile(path).schema_arrow.names
    except FileNotFoundError:
        raise EngineError(f"{path}: missing") from None
    except (OSError, pa.ArrowException) as e:
        raise EngineError(f"{path}: unreadable parquet ({type(e).__name__}: {e})") from None
