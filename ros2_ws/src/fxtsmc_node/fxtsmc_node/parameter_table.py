"""One table of ROS parameters per node (generate_parameter_library style), and the one way the
suite's nodes declare, check and refuse them.

A node's table is a tuple of `ParameterSpec` rows: name, type, default, units, range,
description, read-only, and for a string the values it may take. `descriptor` builds the rcl
ParameterDescriptor of a row, `declare_table` declares every row, `check_value` is the pure
type/range/choice check of one value (an error string naming the parameter and the rule, or
None), `check_values` checks and converts a node's values or raises `ParameterError`, what a
node raises on a bad parameter at start-up (`node_main.spin_node` prints its one line and exits
with 2) and what its on-set callback turns into a refusal with the reason.

Every row uses dynamic typing, and the range is stated in the descriptor's
additional_constraints, not as a FloatingPointRange: rclpy's own type and range checks run
before the node's on-set callback and neither names the rule the way ours do (its type check
does not even name the parameter), so the node's callback is the one judge, and an integer
given for a float ("-p rate:=1000") is read as that float. Read-only rows are refused by rclpy
itself ("Trying to set a read-only parameter: NAME.").
"""

from __future__ import annotations

import array
import dataclasses
import math

TYPES = ("double", "double_array", "integer", "bool", "string", "string_array")


class ParameterError(ValueError):
    """A node parameter refused at start-up; the message names the parameter and the rule."""


@dataclasses.dataclass(frozen=True)
class ParameterSpec:
    name: str
    type: str  # one of TYPES
    default: tuple | float | int | bool | str
    units: str
    range: tuple[float, float] | None  # the value (every entry of an array) within [low, high]
    description: str
    read_only: bool = False  # True where a change could not take effect while the node runs
    choices: tuple[str, ...] | None = None  # the values a string may take
    exclusive_low: bool = False  # the range is (low, high]: low itself refused

    def __post_init__(self) -> None:
        if self.type not in TYPES:
            raise ValueError(f"{self.name}: type must be one of {', '.join(TYPES)}, got {self.type!r}")


def range_rule(spec: ParameterSpec) -> str:
    """The range of a row in words: "> 0", ">= 0" or "in [a, b]"."""
    low, high = spec.range
    if high == math.inf:
        return f"{'>' if spec.exclusive_low else '>='} {low:g}"
    return f"in {'(' if spec.exclusive_low else '['}{low:g}, {high:g}]"


def descriptor(spec: ParameterSpec):
    """The rcl_interfaces ParameterDescriptor of one table row."""
    from rcl_interfaces.msg import ParameterDescriptor, ParameterType

    constraints = []
    if spec.range is not None:
        low, high = spec.range
        interval = f"{'(' if spec.exclusive_low else '['}{low:g}, {high:g}]"
        constraints.append(f"every entry in {interval}" if spec.type.endswith("_array") else f"in {interval}")
    if spec.choices is not None:
        constraints.append(f"one of {', '.join(spec.choices)}")
    if spec.units:
        constraints.append(f"units {spec.units}")
    if spec.read_only:
        constraints.append("read-only: set at start-up (--ros-args -p NAME:=VALUE)")
    types = {"double": ParameterType.PARAMETER_DOUBLE, "double_array": ParameterType.PARAMETER_DOUBLE_ARRAY,
             "integer": ParameterType.PARAMETER_INTEGER, "bool": ParameterType.PARAMETER_BOOL,
             "string": ParameterType.PARAMETER_STRING, "string_array": ParameterType.PARAMETER_STRING_ARRAY}
    return ParameterDescriptor(
        name=spec.name, type=types[spec.type], description=spec.description,
        additional_constraints="; ".join(constraints), read_only=spec.read_only, dynamic_typing=True,
    )


def declare_table(node, table) -> dict:
    """Declare every row on `node` (default, descriptor); {name: value} as the node starts
    (the defaults with any --ros-args overrides), unchecked."""
    for spec in table:
        default = list(spec.default) if spec.type.endswith("_array") else spec.default
        node.declare_parameter(spec.name, default, descriptor(spec))
    return {spec.name: node.get_parameter(spec.name).value for spec in table}


def _real(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _in_range(spec: ParameterSpec, number: float) -> bool:
    low, high = spec.range
    return (number > low if spec.exclusive_low else number >= low) and number <= high  # NaN fails


def check_value(spec: ParameterSpec, value) -> str | None:
    """The error string naming the parameter and the rule that `value` breaks, or None when it
    fits its row (an integer fits a double row: `converted` makes it a float). Doubles must be
    finite; an array's entries may be inf only where the range reaches inf."""
    name = spec.name
    if spec.type == "double":
        if not _real(value):
            return f"{name}: must be a real number, got {value!r}"
        if not math.isfinite(value) or (spec.range is not None and not _in_range(spec, value)):
            rule = f" {range_rule(spec)}" if spec.range is not None else ""
            return f"{name}: must be a finite number{rule}{f' {spec.units}' if spec.units else ''}, got {value!r}"
    elif spec.type == "integer":
        if not isinstance(value, int) or isinstance(value, bool):
            return f"{name}: must be an integer, got {value!r}"
        if spec.range is not None and not _in_range(spec, value):
            return f"{name}: must be an integer {range_rule(spec)}, got {value!r}"
    elif spec.type == "bool":
        if not isinstance(value, bool):
            return f"{name}: must be true or false, got {value!r}"
    elif spec.type == "string":
        if not isinstance(value, str):
            return f"{name}: must be a string, got {value!r}"
        if spec.choices is not None and value not in spec.choices:
            return f"{name}: must be one of {', '.join(spec.choices)}, got {value!r}"
    elif isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple, array.array)):
        return f"{name}: must be a list ({spec.type.replace('_', ' ')}), got {value!r}"
    elif spec.type == "string_array":
        if not all(isinstance(v, str) for v in value):
            return f"{name}: must be a list of strings, got {list(value)!r}"
    elif not all(_real(v) for v in value):
        return f"{name}: must be a list of real numbers (double array), got {list(value)!r}"
    elif spec.range is not None and not all(_in_range(spec, v) for v in value):  # NaN fails
        return f"{name}: every entry must be {range_rule(spec)}, got {[float(v) for v in value]!r}"
    return None


def converted(spec: ParameterSpec, value):
    """A value that passed `check_value` as the node uses it: a float for a double row, a tuple
    (of floats) for an array row."""
    if spec.type == "double":
        return float(value)
    if spec.type == "double_array":
        return tuple(float(v) for v in value)
    if spec.type == "string_array":
        return tuple(value)
    return value


def check_values(table, values: dict) -> dict:
    """Every row's value in `values` ({name: value}, names outside the table ignored) checked:
    {name: converted value}; ParameterError with the first row's reason otherwise."""
    checked = {}
    for spec in table:
        if spec.name in values:
            error = check_value(spec, values[spec.name])
            if error is not None:
                raise ParameterError(error)
            checked[spec.name] = converted(spec, values[spec.name])
    return checked


def integers_as_floats(table, parameters: list) -> list:
    """A pre-set callback's work: an integer (or integer list) set on a double (or double
    array) row becomes that float (list), so `ros2 param set NODE rate 1000` stores 1000.0."""
    from rclpy.parameter import Parameter

    specs = {spec.name: spec for spec in table}
    converted = []
    for p in parameters:
        spec = specs.get(p.name)
        if spec is not None and spec.type == "double_array" and p.type_ == Parameter.Type.INTEGER_ARRAY:
            p = Parameter(p.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in p.value])
        elif spec is not None and spec.type == "double" and p.type_ == Parameter.Type.INTEGER:
            p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
        converted.append(p)
    return converted
