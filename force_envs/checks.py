"""Argument checks shared by the env and the task files: one clear error naming the argument and what it accepts.

Each check returns the value in its canonical type (``float``, ``bool``, a float array) so callers store that, and
raises ``TypeError`` for a value of the wrong kind (a string, a bool where a number is wanted) and ``ValueError``
for one of the right kind outside its range (NaN included).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Collection, Mapping
from typing import Any

import numpy as np


def check_bool(name: str, value: Any) -> bool:
    """``value`` if it is a bool (Python or numpy), else ``TypeError``: ``"no"`` is not ``False``."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def check_real(
    name: str, value: Any, low: float = -math.inf, high: float = math.inf, *, low_open: bool = False, unit: str = ""
) -> float:
    """``value`` as a float if it is a finite real number in ``[low, high]`` (``(low, high]`` with ``low_open``).

    Bools and strings are refused (``TypeError``); NaN, infinities and values out of range raise ``ValueError``.
    ``unit`` is only for the message.
    """
    lo = "(" if low_open else "["
    wanted = f"a finite number in {lo}{low}, {high}]{' ' + unit if unit else ''}"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be {wanted}, got {value!r}")
    x = float(value)
    if not (math.isfinite(x) and (x > low if low_open else x >= low) and x <= high):
        raise ValueError(f"{name} must be {wanted}, got {value!r}")
    return x


def check_vector(name: str, value: Any, size: int, bound: float = math.inf, *, unit: str = "") -> np.ndarray:
    """``value`` as a float array of ``size`` finite numbers, each within ``[-bound, bound]`` (``ValueError``)."""
    wanted = f"{size} finite numbers within +-{bound}{' ' + unit if unit else ''}"
    try:
        x = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be {wanted}, got {value!r}") from exc
    if x.shape != (size,) or not (np.abs(x) <= bound).all():  # NaN fails the comparison
        raise ValueError(f"{name} must be {wanted}, got {value!r}")
    return x


def check_options(owner: str, options: Mapping[str, Any], accepted: Collection[str]) -> None:
    """Refuse reset ``options`` keys that ``owner`` does not know (a typo must not silently draw at random)."""
    unknown = sorted(set(options) - set(accepted))
    if unknown:
        raise ValueError(f"{owner}: unknown reset option(s) {unknown}; accepted: {sorted(accepted)}")
