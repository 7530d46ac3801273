"""Range checks of config numbers, shared by the config dataclasses (no latcosim imports, so
every module defining a config table can use it)."""

from __future__ import annotations

MAX_NUMBER = 1e12
"""No config number is larger in magnitude (every one must also be finite: no nan, no inf)."""

MAX_INTEGER = 2**31 - 1
"""No config integer is larger in magnitude (SUMO's seed is a 32-bit integer)."""


def check_range(name: str, value: float, low: float, high: float, unit: str = "",
                low_open: bool = False, high_open: bool = False) -> None:
    """Raise ``ValueError`` naming ``name`` and its range unless ``low <= value <= high``
    (``low < value`` with ``low_open``, ``value < high`` with ``high_open``)."""
    inside = ((value > low if low_open else value >= low)
              and (value < high if high_open else value <= high))
    if not inside:
        opening, closing = "(" if low_open else "[", ")" if high_open else "]"
        low, high = (f"{v}" if isinstance(v, int) else f"{v:g}" for v in (low, high))
        raise ValueError(f"{name} must be in {opening}{low}, {high}{closing}"
                         f"{' ' + unit if unit else ''}, got {value!r}")
