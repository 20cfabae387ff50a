"""The controller's protective stop: the bounds a run may not pass, and the trip (pure numpy).

A real controller has one: JointTrajectoryController aborts a goal past its path tolerance, a
drive trips on following error. At every control step the controller node checks what the law
computed for the state it answers, in this order:

    |e_i|                          > error bound_i        rad, per joint
    k(t)                           > k bound              N·m (eq. 15's gain)
    |τ_i − τ_i'| / (t − t')        > torque-rate bound_i  N·m/s, per joint, against the step answered before
    τ_i not finite                                        (only with an infinite torque limit)

The first breach trips the stop. It is latched (`tripped`, a `Trip` naming the quantity, the
joint, the value and the bound) until `arm()`, and counted (`trips`); a new run of the plant does
not clear it (a fault is acknowledged, not outrun). From then on the node commands the stop's
hold for every state (`hold_torque`, docs/reliability.md "The protective stop" says why):

- "brake" (default): τ_i = −D_i q̇_i, saturated at the torque limit, D_i = m̂_i / (BRAKE_PERIODS h)
  with m̂ the implicit variant's inertia bound and h the control period. Damping alone injects no
  energy, needs no model and no reference, and brings the arm to rest where gravity takes it.
  Sampled and delayed, v_{k+1} = v_k − a v_{k−d} with a = h λ(H⁻¹ D) ≤ 2/BRAKE_PERIODS = 0.1
  (m̂ keeps λ_max(H⁻¹ diag(m̂)) < 2) is stable for delays d up to 15 control periods
  (a < 2 cos(dπ/(2d+1))): the very delays that trip the stop do not destabilise the brake.
- "torque_off": zero torque (stop category 0, the plant's watchdog's state); also the brake's
  fallback when the inertia bound has not one entry per joint.

Bounds (`StopLimits`, the node's `stop_*` parameters), each given or by rule:
- error: per joint; 0 for a joint means the rule STOP_ERROR_FACTOR × max_i |e_i| of the first
  state checked since arming (a run's e(0), or the error when re-armed), at least
  STOP_ERROR_FLOOR_RAD. The node is model-free: this is the scenario's size as the node sees it.
  inf: no bound for that joint.
- k: 0 means the rule STOP_K_FACTOR × the largest finite torque limit (none when every limit is
  inf): k is a torque added to every joint's switching gain, and a hundred times what any
  actuator gives is a runaway, not a gain.
- torque rate: per joint; inf (the default): none. The explicit sampling switches τ by 2 K_s
  every period by design (2e5–2e7 N·m/s on arm3), so no default bound separates chattering
  from a runaway; a drive with a slew limit (1000 N·m/s on a Franka arm) sets its own.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

STOP_ERROR_FACTOR = 3.0  # × max_i |e_i(0)|: paper69's worst |e| is 1.71 e(0), Monte-Carlo at 100° 1.80 e(0)
STOP_ERROR_FLOOR_RAD = 0.25  # the rule's bound never below this (a run that starts on its path)
STOP_K_FACTOR = 100.0  # × the largest finite torque limit: paper69's peak k is 6590 N·m, 0.066 × 1e5
BY_RULE = 0.0  # an error or k bound of 0: the rule's
BRAKE_PERIODS = 20.0  # the brake's D = m̂ / (BRAKE_PERIODS h): h D / m̂ = 0.05
HOLDS = ("brake", "torque_off")
UNCHANGED = object()  # ProtectiveStop.configure: keep the damping

# The quantity a trip names: (what, units, the parameter that bounds it)
QUANTITIES = {
    "e": ("|e|", "rad", "stop_error_rad"),
    "k": ("k(t)", "N·m", "stop_k_max"),
    "torque_rate": ("|dτ/dt|", "N·m/s", "stop_torque_rate"),
    "tau": ("|τ|", "N·m", "torque_limit"),
}


@dataclasses.dataclass(frozen=True)
class StopLimits:
    """The bounds as given (see module): error_rad and torque_rate one entry (every joint) or one
    per joint; 0 in error_rad and k_max: the rule's."""

    error_rad: tuple[float, ...] = (BY_RULE,)
    k_max: float = BY_RULE
    torque_rate: tuple[float, ...] = (math.inf,)
    hold: str = HOLDS[0]


@dataclasses.dataclass(frozen=True)
class Trip:
    """What tripped the stop: at the state stamped t_ns, `quantity` (a key of QUANTITIES) of
    `joint` (None for k) was `value`, past `bound`."""

    t_ns: int
    quantity: str
    joint: str | None
    value: float
    bound: float

    def message(self) -> str:
        what, units, parameter = QUANTITIES[self.quantity]
        of = f" of {self.joint}" if self.joint is not None else ""
        return (f"protective stop at t = {self.t_ns / 1e9:.6f} s: {what}{of} = {self.value:.4g} {units} "
                f"> {self.bound:.4g} {units} ({parameter})")

    def values(self) -> dict:
        """The status's key/values of the trip."""
        return {"stop_t": self.t_ns / 1e9, "stop_quantity": self.quantity, "stop_joint": self.joint or "none",
                "stop_value": self.value, "stop_bound": self.bound}


def trip_from_values(values: dict[str, str]) -> Trip | None:
    """The trip of a controller status's key/value strings (Trip.values read back), or None when
    its stop is armed (or the status has none)."""
    if values.get("protective_stop") != "tripped":
        return None
    joint = values["stop_joint"]
    return Trip(round(float(values["stop_t"]) * 1e9), values["stop_quantity"], None if joint == "none" else joint,
                float(values["stop_value"]), float(values["stop_bound"]))


def error_bound_rule(first_error_rad: float) -> float:
    """The error bound by rule, from max_i |e_i| of the first state checked since arming."""
    return max(STOP_ERROR_FACTOR * first_error_rad, STOP_ERROR_FLOOR_RAD)


def k_bound_rule(torque_limit) -> float:
    """The k bound by rule: STOP_K_FACTOR × the largest finite torque limit (inf when none is)."""
    finite = [float(x) for x in np.ravel(torque_limit) if math.isfinite(x)]
    return STOP_K_FACTOR * max(finite) if finite else math.inf


def brake_damping(inertia_bound, period_s: float, n_joints: int) -> np.ndarray | None:
    """The brake's D per joint (N·m·s/rad), m̂_i / (BRAKE_PERIODS h); None unless the inertia bound
    has one entry per joint."""
    inertia_bound = np.asarray(inertia_bound, dtype=float)
    return inertia_bound / (BRAKE_PERIODS * period_s) if inertia_bound.size == n_joints else None


def _per_joint(values: tuple[float, ...], n_joints: int) -> np.ndarray:
    return np.full(n_joints, float(values[0])) if len(values) == 1 else np.array(values, dtype=float)


class ProtectiveStop:
    """The stop of one controller (see module): `check` each control step's e, k, τ; `arm()` to
    clear a trip; `new_run()` when the plant starts a new run; `configure` for new limits or a
    new torque limit (in force from the next check)."""

    def __init__(self, joints: tuple[str, ...], limits: StopLimits, torque_limit, damping=None) -> None:
        self.joints = tuple(joints)
        self.tripped: Trip | None = None
        self.trips = 0
        self.first_error_rad: float | None = None  # max_i |e_i| of the first state checked since arming
        self._previous = None  # (t_ns, τ) of the last state checked
        self.configure(limits, torque_limit, damping)

    def configure(self, limits: StopLimits | None = None, torque_limit=None, damping=UNCHANGED) -> None:
        """New limits, torque limit (None: unchanged) or brake damping (brake_damping's: an array,
        or None for none)."""
        if damping is not UNCHANGED:
            self.damping = damping
        if limits is not None:
            self.limits = limits
            self._given_error = _per_joint(limits.error_rad, len(self.joints))
            rate = _per_joint(limits.torque_rate, len(self.joints))
            self._torque_rate = None if np.all(np.isinf(rate)) else rate
        if torque_limit is not None:
            self._torque_limit = np.asarray(torque_limit, dtype=float)
            self._k_rule = k_bound_rule(torque_limit)
            self._torque_may_overflow = not np.all(np.isfinite(torque_limit))  # a saturated τ is finite
        self.k_bound = self.limits.k_max if self.limits.k_max != BY_RULE else self._k_rule
        self._set_error_bound(None if self.first_error_rad is None else self._bounds_from(self.first_error_rad))

    def _set_error_bound(self, bound: np.ndarray | None) -> None:
        self._error_bound = bound
        self._error_bound_list = None if bound is None else bound.tolist()  # floats: the per-step check's

    @property
    def hold(self) -> str:
        """The hold in force: the limits', or torque_off when the brake has no damping."""
        return "torque_off" if self.damping is None else self.limits.hold

    def hold_torque(self, q_dot: np.ndarray) -> np.ndarray:
        """What the node commands while tripped (module: "brake" or "torque_off")."""
        if self.hold == "torque_off":
            return np.zeros(len(self.joints))
        return np.clip(-self.damping * q_dot, -self._torque_limit, self._torque_limit)

    def _bounds_from(self, first_error_rad: float) -> np.ndarray:
        given = self._given_error
        return np.where(given == BY_RULE, error_bound_rule(first_error_rad), given)

    @property
    def error_bound(self) -> np.ndarray | None:
        """The error bound per joint in force (rad), or None before the first state since arming
        when some joint's is the rule's."""
        if self._error_bound is None and np.all(self._given_error != BY_RULE):
            return self._given_error
        return self._error_bound

    def arm(self) -> Trip | None:
        """Clear a trip (the trip cleared, or None); the error rule starts again from the next state."""
        cleared, self.tripped = self.tripped, None
        self.new_run()
        return cleared

    def new_run(self) -> None:
        """A new run: the rule's first error and the previous torque are forgotten; a trip stays."""
        self.first_error_rad, self._previous = None, None
        self._set_error_bound(None)

    def check(self, t_ns: int, e: np.ndarray, k: float, tau: np.ndarray) -> Trip | None:
        """The trip when this step trips the stop (latched from now on), else None; nothing is
        checked while tripped. On Python floats: a few microseconds a step."""
        if self.tripped is not None:
            return None
        e_list = e.tolist()
        if self._error_bound is None:
            self.first_error_rad = max(map(abs, e_list))
            self._set_error_bound(self._bounds_from(self.first_error_rad))
        trip = None
        if not all(abs(x) <= bound for x, bound in zip(e_list, self._error_bound_list)):  # NaN trips too
            trip = self._worst(t_ns, "e", np.abs(e), self._error_bound)
        elif not k <= self.k_bound:
            trip = Trip(t_ns, "k", None, float(k), float(self.k_bound))
        elif self._torque_rate is not None and self._previous is not None:
            t_last, tau_last = self._previous
            rate = np.abs(tau - tau_last) * (1e9 / (t_ns - t_last))
            if not np.all(rate <= self._torque_rate):
                trip = self._worst(t_ns, "torque_rate", rate, self._torque_rate)
        if trip is None and self._torque_may_overflow and not np.all(np.isfinite(tau)):
            j = int(np.flatnonzero(~np.isfinite(tau))[0])
            trip = Trip(t_ns, "tau", self.joints[j], float(abs(tau[j])), math.inf)
        self._previous = (t_ns, tau)
        if trip is not None:
            self.tripped = trip
            self.trips += 1
        return trip

    def _worst(self, t_ns: int, quantity: str, values: np.ndarray, bounds: np.ndarray) -> Trip:
        """The trip of the joint furthest past its bound (relative to it; a NaN first)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            excess = np.where(np.isnan(values), np.inf, values / bounds)
        j = int(np.argmax(excess))
        return Trip(t_ns, quantity, self.joints[j], float(values[j]), float(bounds[j]))
