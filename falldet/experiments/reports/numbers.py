"""The one number formatter of every report table: fixed decimals, and one mark for a value that is missing."""

from __future__ import annotations

import math
from numbers import Real
from typing import Any

#: What a table shows for a missing value (None, NaN, infinite): an en dash, as in the paper's tables.
MISSING = "–"


def number(value: Any, digits: int = 3) -> str:
    """``value`` with ``digits`` decimals, or :data:`MISSING` when it is None or not a finite number."""
    if value is None or not isinstance(value, Real) or not math.isfinite(float(value)):
        return MISSING
    return f"{float(value):.{digits}f}"
