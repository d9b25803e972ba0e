"""Many scenarios at once: ``flatpush batch`` and :func:`flatpush.batch`, on Dask.

The package has one module per part: :mod:`.inputs` (files, folders and generated fields,
read in the process that runs the batch), :mod:`.options`, :mod:`.task` (one input, as a
worker runs it), :mod:`.rows` (the records and the table), :mod:`.runner` (the cluster,
the tasks and the progress) and :mod:`.plugin` (the local workers' handling of Ctrl-C). It sits at the edge of flatpush with the command line: it
writes the same files as ``flatpush plan`` and ``flatpush execute`` (:mod:`flatpush.io`).
Dask, pyarrow and tqdm come with the ``batch`` extra and are imported when a batch runs.
"""

from __future__ import annotations

from .inputs import GENERATOR_FORM, BatchInput, parse_generator, resolve_inputs
from .options import BatchOptions
from .rows import COLUMNS, EXECUTION_COLUMNS, BatchRow
from .runner import EXTRA_MESSAGE, BatchInterrupted, BatchReport, batch, require_extra, run_batch

__all__ = [
    "COLUMNS",
    "EXECUTION_COLUMNS",
    "EXTRA_MESSAGE",
    "GENERATOR_FORM",
    "BatchInput",
    "BatchInterrupted",
    "BatchOptions",
    "BatchReport",
    "BatchRow",
    "batch",
    "parse_generator",
    "require_extra",
    "resolve_inputs",
    "run_batch",
]
