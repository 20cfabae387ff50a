"""The one validator of joint vectors (and other flat float vectors) for every package.

`joint_vector` turns a value into a 1-D float array or raises ValueError naming the value and
the rule it breaks; its options cover every user (messages, plant, laws, gains). `float_list`
is its fast route for the per-message and per-step paths: an (n,) float64 array or a list of
n floats, all finite, becomes a list of Python floats with one sum instead of numpy checks,
and anything else goes through `joint_vector`, so the rules and the messages are the same.

Pure numpy; the lowest package, so that every package can import it.
"""

from __future__ import annotations

import numpy as np


def joint_vector(name: str, value, n: int | None = None, *, finite: bool = True,
                 at_least: float | None = None, above: float | None = None, broadcast: bool = False,
                 nonempty: bool = False, read_only: bool = False) -> np.ndarray:
    """`value` as a float array of shape (n,) (any length when n is None); ValueError otherwise.

    finite     every entry finite (else NaN is refused only by a bound below)
    at_least   every entry >= at_least;   above: every entry > above (NaN fails both)
    broadcast  a single number stands for n equal entries (needs n)
    nonempty   at least one entry (for n None)
    read_only  a copy, made read-only (for frozen dataclasses; else no copy when possible)

    Messages: "<name>: must be a list of real numbers, got ..." (strings, complex, objects),
    "<name>: expected shape (n,), got (m,)" (or "must be a flat list ..." when n is None),
    "<name>: every entry must be finite, got [...]", "<name>: every entry must be >= x, got
    [...]" (or "> x").
    """
    if isinstance(value, (str, bytes)) or (
            value.dtype.kind == "c" if type(value) is np.ndarray else np.iscomplexobj(value)):
        raise ValueError(f"{name}: must be a list of real numbers, got {value!r}")
    try:
        array = np.array(value, dtype=float) if read_only else np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a list of real numbers, got {value!r}") from None
    if broadcast and array.size == 1 and n is not None:
        array = np.full(n, array.reshape(-1)[0])
    if array.ndim != 1 or (n is not None and array.size != n):
        if n is None:
            raise ValueError(f"{name}: must be a flat list (one value per entry), got shape {array.shape}")
        raise ValueError(f"{name}: expected shape ({n},), got {array.shape}")
    if nonempty and array.size == 0:
        raise ValueError(f"{name}: expected at least one value, got none")
    if finite and not _all_finite(array):
        raise ValueError(f"{name}: every entry must be finite, got {array.tolist()}")
    if at_least is not None and not np.all(array >= at_least):
        raise ValueError(f"{name}: every entry must be >= {at_least:g}, got {array.tolist()}")
    if above is not None and not np.all(array > above):
        raise ValueError(f"{name}: every entry must be > {above:g}, got {array.tolist()}")
    if read_only:
        array.setflags(write=False)
    return array


def _all_finite(array: np.ndarray) -> bool:
    """np.all(np.isfinite(array)); for a few entries one Python `sum` decides (a numpy call
    costs more than the arithmetic), an inf, a NaN or an overflowing sum taking the exact check."""
    if array.size <= 64:
        total = sum(array.tolist())
        if total - total == 0.0:
            return True
    return bool(np.all(np.isfinite(array)))


def float_list(name: str, values, n: int | None = None) -> list:
    """`values` as a list of finite Python floats of length n: `joint_vector`'s rules and
    ValueError, on a fast route for an (n,) float64 array or a list of floats (one `sum`
    tells finite from not; an inf or NaN, or only an overflowing sum, takes the exact check)."""
    if type(values) is np.ndarray and values.dtype == np.float64 and values.ndim == 1 and (
            n is None or values.shape[0] == n):
        values = values.tolist()
    elif not (type(values) is list and (n is None or len(values) == n) and all(type(x) is float for x in values)):
        return joint_vector(name, values, n).tolist()
    total = sum(values)
    if total - total != 0.0:
        joint_vector(name, values, n)
    return values
