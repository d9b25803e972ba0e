"""Reading a refined plan's attempts (``plan.stats['refine']['attempts']``) for the benchmark tables."""

from __future__ import annotations

from typing import Any

from flatpush.planning.planner import Plan

__all__ = ["attempt_label", "refine_attempts"]


def refine_attempts(result: Plan | None) -> list[dict[str, Any]]:
    """The refinement attempts of a plan, in order; none without a refinement."""
    return [] if result is None else list(result.stats.get("refine", {}).get("attempts", []))


def attempt_label(attempt: dict[str, Any]) -> str:
    """An attempt's level, with 'lean' for the last solve without the separating lines' extra gap."""
    return f"{attempt['level']}{' lean' if attempt.get('lean_lines') else ''}"
