"""The first line of every results file: what ran, at which revision, on what, and when."""

from __future__ import annotations

import os
import platform
import subprocess
import time
from pathlib import Path

__all__ = ["machine", "measured_by", "revision"]

ROOT = Path(__file__).resolve().parents[1]


def machine() -> str:
    """The machine and the Python that ran, e.g. ``x86_64 (2 cores), Python 3.11.7``."""
    return f"{platform.machine()} ({os.cpu_count()} cores), Python {platform.python_version()}"


def revision() -> str:
    """The git revision of the checkout, marked where src/ has uncommitted changes."""
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "src"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + (" (with changes in src)" if dirty else "")


def measured_by(command: str) -> str:
    """``Measured by `COMMAND` at revision R on MACHINE, DATE.``"""
    return f"Measured by `{command}` at revision `{revision()}` on {machine()}, {time.strftime('%Y-%m-%d')}."
