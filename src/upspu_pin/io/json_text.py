"""Strict JSON text: what every JSON result upspu_pin prints or writes goes through.

JSON has no NaN or Infinity; a result that is not finite is a failure,
never printed as if it were one (:func:`json_text`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

from upspu_pin.errors import OutputError


def json_text(payload: Any, *, where: str = "standard output", indent: int | None = None) -> str:
    """``payload`` as strict JSON text (no ``NaN``, no ``Infinity``).

    Args:
        payload: Dicts, lists, strings, numbers, booleans and None.
        where: Where the text goes, for the error (``"standard output"``, a path).
        indent: As for :func:`json.dumps`.

    Raises:
        OutputError: A number is not finite; the reason names it by its key
            path (``tsm.K[0][2] is inf``): JSON cannot hold it, and a result
            that is not finite is a failure, never printed as if it were one.
    """
    bad = _non_finite(payload, "")
    if bad is not None:
        path, value = bad
        raise OutputError(where, f"{path or 'the value'} is {value!r}, not a finite number "
                                 "(JSON has no NaN or Infinity)")
    return json.dumps(payload, allow_nan=False, indent=indent)


def _non_finite(node: Any, path: str) -> tuple[str, float] | None:
    """The key path and value of the first number in ``node`` that is not finite, or None."""
    if isinstance(node, float):
        return None if math.isfinite(node) else (path, node)
    if isinstance(node, Mapping):
        items: Any = ((f"{path}.{k}" if path else str(k), v) for k, v in node.items())
    elif isinstance(node, (list, tuple)):
        items = ((f"{path}[{i}]", v) for i, v in enumerate(node))
    else:
        return None
    for sub, value in items:
        found = _non_finite(value, sub)
        if found is not None:
            return found
    return None
