"""The in-process closed loop: plant, reference, perturbation and law for one scenario.

The control law is sampled at the control rate and its torque held (zero-order hold) over
the physics steps in between; τ_p acts at every physics step. No ROS: the ROS graph wires
the same parts through messages.

Realistic sensing (issue 19), as the plant and controller nodes do it: the controller is given
the plant's measured state (q quantised by the encoder, fxtsmc_sim.plant) and, with a velocity
filter, its own estimate of q̇ from those positions (fxtsmc_controller.velocity_estimate, the
stamps the plant node would put on them); the tape keeps the true q, q̇ beside what the
controller was given (q_sensed, q_dot_sensed).
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from fxtsmc_controller.gains import Gains
from fxtsmc_controller.law import LawTerms
from fxtsmc_controller.laws import law_for_robot
from fxtsmc_controller.robot_gains import controller_config
from fxtsmc_controller.velocity_estimate import FilteredDifference
from fxtsmc_msgs_py.sim_time import time_to_ns
from fxtsmc_sim.perturbation import perturbation_table
from fxtsmc_sim.plant import PyBulletPlant, physics_steps_per_control_step
from fxtsmc_sim.reference import ReferenceSample, SinusoidSum
from fxtsmc_sim.scenarios import Scenario

TAPE_SIGNALS = ("q", "q_dot", "q_d", "q_dot_d", "tau", "tau_p", "s")

# q (rad), q̇ (rad/s), the reference sample at that time -> the torque and the law's terms
Controller = Callable[[np.ndarray, np.ndarray, ReferenceSample], LawTerms]

MEMORY_BUDGET_BYTES = 4 * 2**30  # what one in-process run may hold: its tape and tables


class RunTooLarge(ValueError):
    """A run whose tape would not fit MEMORY_BUDGET_BYTES; the message says what would fit."""


def memory_bytes(n_joints: int, control_steps: float, physics_steps: float) -> float:
    """About what run_closed_loop holds at its peak: 300 + 250 n bytes per control step (the
    tape, the reference samples) and 200 + 40 n per physics step (the τ_p table, as Python
    floats for the step loop). Peak RSS above the interpreter's, measured on arm3 and iiwa7
    (n = 3, 7) over 10-40 s at 1-20 kHz, rounded up."""
    return control_steps * (300 + 250 * n_joints) + physics_steps * (200 + 40 * n_joints)


def check_memory(n_joints: int, duration_s: float, control_rate_hz: float,
                 physics_rate_hz: float | None = None) -> None:
    """RunTooLarge if a run of `duration_s` would hold more than MEMORY_BUDGET_BYTES;
    physics_rate_hz None: a tape without physics steps (the continuous run's)."""
    per_second = memory_bytes(n_joints, control_rate_hz, physics_rate_hz or 0.0)
    if duration_s * per_second > MEMORY_BUDGET_BYTES:
        physics = "" if physics_rate_hz is None else f", physics {physics_rate_hz:g} Hz"
        rates = f"control {control_rate_hz:g} Hz{physics}"
        raise RunTooLarge(
            f"{duration_s:g} s at {rates} would hold about {duration_s * per_second / 2**30:.3g} GiB in memory, "
            f"more than the in-process run's budget of {MEMORY_BUDGET_BYTES / 2**30:g} GiB; at these rates "
            f"at most {MEMORY_BUDGET_BYTES / per_second:.4g} s fit")


@dataclasses.dataclass(frozen=True, eq=False)
class Tape:
    """One sample per control step k at t_k = k / control_rate_hz.

    t (m,) s; q, q_d (m, n) rad; q_dot, q_dot_d, s (m, n) rad/s; tau (applied, after
    saturation), tau_p (m, n) N·m; k (m,) N·m.
    """

    scenario: str
    control_rate_hz: float
    physics_rate_hz: float
    t: np.ndarray
    q: np.ndarray
    q_dot: np.ndarray
    q_d: np.ndarray
    q_dot_d: np.ndarray
    tau: np.ndarray
    tau_p: np.ndarray
    s: np.ndarray
    k: np.ndarray
    q_sensed: np.ndarray | None = None
    q_dot_sensed: np.ndarray | None = None

    @property
    def e(self) -> np.ndarray:
        return self.q - self.q_d

    @property
    def e_dot(self) -> np.ndarray:
        return self.q_dot - self.q_dot_d


def reference_table(reference, times: np.ndarray) -> list[ReferenceSample]:
    """`reference.sample(t)` for each t in `times`: all at once for a SinusoidSum (its
    `sample_many`, the same floats), else sample by sample."""
    if not isinstance(reference, SinusoidSum):
        return [reference.sample(t) for t in times.tolist()]
    return [ReferenceSample(*row) for row in zip(*reference.sample_many(times))]


def control_steps(duration_s: float, control_rate_hz: float) -> int:
    """The number of samples of a run: t_k = k / control_rate_hz for k < round(duration_s · control_rate_hz)."""
    return int(round(duration_s * control_rate_hz))


def command_delays(command_delay_steps, m: int) -> list[int]:
    """One delay (physics steps, int >= 0) per control step; ValueError saying what is wrong."""
    try:
        delays = ([command_delay_steps] * m if isinstance(command_delay_steps, (int, np.integer))
                  else list(command_delay_steps))
    except TypeError:  # neither an int nor a sequence
        delays = []
    if len(delays) != m or any(isinstance(d, bool) or not isinstance(d, (int, np.integer)) or d < 0 for d in delays):
        raise ValueError(f"command_delay_steps: expected an int >= 0 or {m} of them (one per control step), got "
                         f"{command_delay_steps!r}"[:300])
    return [int(d) for d in delays]


def run_closed_loop(
    *,
    scenario: Scenario,
    control_rate_hz: float,
    physics_rate_hz: float,
    gains: Gains | None = None,
    duration_s: float | None = None,
    controller: Controller | None = None,
    command_delay_steps=0,
    encoder_counts_per_rev: int = 0,
    coulomb_friction=None,
    velocity_filter_hz: float | None = None,
) -> Tape:
    """Run `scenario` and return its tape (deterministic). The controller is the paper's law
    with `gains` and the torque limit of the robot's controller configuration
    (fxtsmc_controller.robot_gains; the paper's gains and the effort limits for arm3), unless
    `controller` is given: any `controller(q, q_dot, reference_sample) -> LawTerms`.

    command_delay_steps: physics steps from a state to the step its command takes effect at
    (an int, or one per control step: a latency that varies), as a graph's latency delays it;
    until then the torque held is the last command that took effect (zero at first), and
    commands take effect in the order they arrive. 0 is the lockstep loop.

    encoder_counts_per_rev, coulomb_friction: the plant's (fxtsmc_sim.plant: 0 and None, none);
    velocity_filter_hz: the controller's q̇ is estimated from the positions it is given by
    filtered differences at this cutoff (velocity_estimate.FilteredDifference; None: the
    plant's velocity, as the controller's velocity_source `measured`)."""
    # The robot's configuration (its params file) only where the default controller needs it: a
    # robot row without a params file runs with a `controller` of its own.
    config = controller_config(scenario.robot) if controller is None else None
    gains = config.gains if gains is None and config is not None else gains
    if gains is not None and gains.n_joints != scenario.robot.n_joints:
        raise ValueError(f"gains are for {gains.n_joints} joints, the robot has {scenario.robot.n_joints}")
    substeps = physics_steps_per_control_step(control_rate_hz, physics_rate_hz)
    duration_s = scenario.duration_s if duration_s is None else duration_s
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration_s!r}")
    m, n = control_steps(duration_s, control_rate_hz), scenario.robot.n_joints
    check_memory(n, duration_s, control_rate_hz, physics_rate_hz)  # before anything is allocated
    delays = command_delays(command_delay_steps, m)
    robot = scenario.robot
    if controller is None:  # the paper's law, explicit (law_for_robot's default)
        torque_limit = np.asarray(config.torque_limit, dtype=float)  # the controller's (≤ the actuators')
        controller = law_for_robot(robot, gains=gains, torque_limit=torque_limit)
    estimator = None if velocity_filter_hz is None else FilteredDifference(velocity_filter_hz, n)
    signals = {name: np.empty((m, n)) for name in (*TAPE_SIGNALS, "q_sensed", "q_dot_sensed")}
    k_gain = np.empty(m)
    reference, perturbation = scenario.reference, scenario.perturbation
    with PyBulletPlant.of_robot(robot, physics_rate_hz, encoder_counts_per_rev=encoder_counts_per_rev,
                                coulomb_friction=coulomb_friction) as plant:
        plant.reset(scenario.q0, scenario.q_dot0)
        tau_p = perturbation_table(perturbation, m * substeps, plant.time_step)
        signals["tau_p"][:] = tau_p[::substeps]  # τ_p at each control step's first physics step
        tau_p_rows = tau_p.tolist()
        references = reference_table(reference, np.arange(m) * substeps * plant.time_step)
        arrivals = {}  # physics step -> the command that takes effect there (the last to arrive)
        for i in range(m):
            state, sensed = plant.state(), plant.measured_state()
            q_dot_sensed = sensed.q_dot if estimator is None else estimator.update(time_to_ns(plant.time), sensed.q)
            ref = references[i]
            terms = controller(sensed.q, q_dot_sensed, ref)
            arrivals[i * substeps + delays[i]] = terms.tau
            for j, row in enumerate(tau_p_rows[i * substeps:(i + 1) * substeps]):
                command = arrivals.pop(i * substeps + j, None)
                if command is not None:
                    plant.set_torque(command)
                if j == 0:
                    signals["tau"][i] = plant.applied_torque  # held over this control step's first physics step
                plant.step(row)
            signals["q"][i], signals["q_dot"][i] = state.q, state.q_dot
            signals["q_sensed"][i], signals["q_dot_sensed"][i] = sensed.q, q_dot_sensed
            signals["q_d"][i], signals["q_dot_d"][i] = ref.q_d, ref.q_dot_d
            signals["s"][i], k_gain[i] = terms.s, terms.k
    return Tape(
        scenario=scenario.name, control_rate_hz=float(control_rate_hz),
        physics_rate_hz=float(physics_rate_hz), t=np.arange(m) / control_rate_hz, k=k_gain, **signals,
    )
