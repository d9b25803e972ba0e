"""A worker plugin of the local cluster: its workers leave Ctrl-C to the batch's process.

A terminal's Ctrl-C reaches every process of its group, the local workers included. The
local cluster's first workers start with it ignored (they inherit that); this plugin does
the same in a worker that starts later, e.g. after its process died. The batch's process
then stops the tasks and closes the workers itself, without a traceback from each.
"""

from __future__ import annotations

import signal
import threading

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["IgnoreInterrupts"]


class IgnoreInterrupts(WorkerPlugin):
    """Ignore SIGINT in the worker's process."""

    name = "flatpush-batch-ignore-sigint"

    def setup(self, worker: object) -> None:
        """Set SIGINT to be ignored (from the worker's main thread, where signals are set)."""
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
