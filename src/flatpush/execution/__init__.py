"""Execution of planned pushes: simulators, feedback controllers and the run loop."""

from __future__ import annotations

from .base import ModelSimulator, PushSimulator, body_coordinates

__all__ = ["ModelSimulator", "PushSimulator", "body_coordinates"]
