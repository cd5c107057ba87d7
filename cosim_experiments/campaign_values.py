"""Reading a campaign's statistics for the report's text: a case's mean over its seeds, a number or a dash."""
from __future__ import annotations

import math

__all__ = ["mean_of", "fixed"]


def mean_of(campaign, key: str, metric: str) -> float:
    """The mean over the seeds of ``metric`` of case ``key`` (NaN when the campaign has none)."""
    found = campaign.statistics.get(key, {}).get(metric)
    return found.mean if found else math.nan


def fixed(value: float, digits: int = 2) -> str:
    """``value`` with ``digits`` decimals, or ``-`` when it is not finite."""
    return f"{value:.{digits}f}" if math.isfinite(value) else "-"
