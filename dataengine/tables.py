"""Reading a dataset's parquet files: a damaged or missing file is an EngineError that names it (one line
at the CLI), not a pyarrow traceback."""

from __future__ import annotations

from pathlib import Path

from .errors import EngineError


def read_table(path: Path, columns: list[str] | None = None):
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        return pq.read_table(path, columns=columns)
    except FileNotFoundError:
        raise EngineError(f"{path}: missing") from None
    except (OSError, pa.ArrowException) as e:
        raise EngineError(f"{path}: unreadable parquet ({type(e).__name__}: {e})") from None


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
