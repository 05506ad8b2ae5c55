"""The HDF5 result store (layout and crash safety: ``reader`` module docstring, docs/pipeline.md).

Layers: ``base`` (layout constants, errors, the catalogue opener) under ``table``, ``lock`` and
``publish``; ``catalogue`` (the base plus its append-only log) on those; ``reader`` and ``writer`` build
on those and not on each other; ``ResultStore`` joins them.
"""

from .base import COMPLETE, DEFAULT_STORE, STORE_FORMAT, StoreError, StoreLocked, StoreWriteError
from .reader import SeriesNotStored, StoreReader
from .result_store import ResultStore
from .table import META_FIELDS, METRIC_COLUMNS, Table, flatten, index_row
from .writer import StoreWriter

__all__ = ["COMPLETE", "DEFAULT_STORE", "META_FIELDS", "METRIC_COLUMNS", "STORE_FORMAT", "ResultStore",
           "SeriesNotStored", "StoreError", "StoreLocked", "StoreReader", "StoreWriteError", "StoreWriter", "Table",
           "flatten", "index_row"]
