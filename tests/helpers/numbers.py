"""Figures as the docs print them, and the reason a check refuses."""

from __future__ import annotations

from decimal import Decimal


def half_unit(printed: str) -> float:
    """Half a unit of the last digit of a number as printed ("0.086530" -> 5e-7, "4.0e-5" -> 5e-7)."""
    return 0.5 * 10.0 ** Decimal(printed).as_tuple().exponent


def assert_printed(measured: float, printed: str, what: str = "") -> None:
    """`measured` equals a figure the README or docs print, to its printed digits (half a unit of
    the last digit, as "%.3g"-style rounding would print it)."""
    assert abs(measured - float(printed)) <= half_unit(printed) * (1 + 1e-9), f"{what}: {measured!r} vs {printed}"


def refusal(check, *args) -> str:
    """The reason a raising check (a ParameterError or ValueError) gives for `args`; fails if it accepts."""
    try:
        accepted = check(*args)
    except ValueError as error:
        return str(error)
    raise AssertionError(f"{check.__name__}{args!r} accepted it: {accepted!r}")
