"""The continuous-time reference run: the analytic model (1) integrated by an ODE solver with
the law (8) evaluated at every right-hand-side call (no sampling, no hold). Pure numpy/scipy.

State x = (q, q̇); ẋ = (q̇, H(q)⁻¹(τ(x, t) + τ_p(t) − C(q, q̇)q̇ − Dq̇ − g(q))), with τ from
`control_torque` saturated to the robot's effort limits (as the plant saturates it).

Solvers (the paper ran Simulink, "automatic solver selection" with a maximal step of 1e-4 s):

- ``rk45``: Dormand–Prince 5(4) (scipy's RK45 = MATLAB/Simulink ode45) with Simulink's
  default error control: RelTol 1e-3, AbsTol "auto" (1e-6 at the start, then per state
  RelTol · max |x_i| seen so far), the error measured in the max norm as ode45 does, and
  MaxStep ``max_step_s``. ``zero_crossing=True`` adds what Simulink's Sign block does by
  default: sign(s_i) is a mode held over each step, crossings of s_i = 0 are located and the
  mode is switched there, and more than 1000 consecutive crossings (closer than
  10·128·eps·t) stop the run with an error, as Simulink's default diagnostic does.
- ``rk4``: classical fixed-step Runge–Kutta (Simulink's ode4) with h = ``max_step_s``, the law
  evaluated in every stage.

The result is a closed-loop `Tape` sampled on a uniform grid (dense output for rk45, the
step nodes for rk4), so `metrics.tape_metrics` gives Tables 1-2 as for the sampled loop.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from fxtsmc_controller.gains import Gains
from fxtsmc_controller.law import LawTerms, control_torque, sliding_surface
from fxtsmc_robots.arm3 import Arm3Model
from fxtsmc_sim.scenarios import Scenario
from fxtsmc_studies.closed_loop import TAPE_SIGNALS, Tape
from fxtsmc_studies.scipy_internals import MaxNormRK45  # ode45's max-norm error test

SOLVERS = ("rk45", "rk4")
SIMULINK_MAX_STEP_S = 1e-4  # the paper's set-up
SIMULINK_RELTOL = 1e-3  # Simulink's default Relative tolerance
SIMULINK_MAX_CONSECUTIVE_ZCS = 1000  # default "Number of consecutive zero crossings"
SIMULINK_ZC_TIME_TOLERANCE = 10 * 128 * np.finfo(float).eps  # default "Time tolerance"


class SolverStalled(RuntimeError):
    """The solver exceeded its budget of right-hand-side evaluations, or Simulink's
    consecutive-zero-crossing limit; the message carries the step statistics so far."""


@dataclasses.dataclass(frozen=True)
class SolverOptions:
    """How to integrate. solver: 'rk45' or 'rk4'; max_step_s: MaxStep of rk45 or the fixed
    step h of rk4 [s]; rtol: rk45's relative tolerance; atol: rk45's absolute tolerance, None
    for Simulink's "auto"; zero_crossing: rk45 with Simulink's sign-block zero crossings;
    sample_rate_hz: the tape's uniform grid [Hz]; max_rhs_evals: budget, SolverStalled beyond."""

    solver: str = "rk45"
    max_step_s: float = SIMULINK_MAX_STEP_S
    rtol: float = SIMULINK_RELTOL
    atol: float | None = None
    zero_crossing: bool = False
    sample_rate_hz: float = 10_000.0
    max_rhs_evals: int = 20_000_000

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise ValueError(f"solver: expected one of {', '.join(SOLVERS)}, got {self.solver!r}")
        for name in ("max_step_s", "rtol", "sample_rate_hz"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ValueError(f"{name}: expected a positive finite number, got {value!r}")
        if self.atol is not None and not (isinstance(self.atol, (int, float)) and np.isfinite(self.atol)
                                          and self.atol > 0):
            raise ValueError(f"atol: expected a positive finite number or None (Simulink's auto), "
                             f"got {self.atol!r}")
        if self.rtol < 100 * np.finfo(float).eps or self.rtol >= 1:
            raise ValueError(f"rtol: expected a value in [{100 * np.finfo(float).eps:.1e}, 1), "
                             f"got {self.rtol!r}")
        if not (isinstance(self.max_rhs_evals, int) and self.max_rhs_evals > 0):
            raise ValueError(f"max_rhs_evals: expected a positive integer, got {self.max_rhs_evals!r}")
        if self.zero_crossing and self.solver != "rk45":
            raise ValueError("zero_crossing: only the variable-step rk45 locates zero crossings "
                             "(Simulink's fixed-step solvers do not either)")
        if self.solver == "rk4":
            steps_per_sample = 1.0 / (self.max_step_s * self.sample_rate_hz)
            whole = abs(steps_per_sample - round(steps_per_sample)) <= 1e-9 * steps_per_sample
            if steps_per_sample < 1 - 1e-9 or not whole:
                raise ValueError(f"max_step_s: rk4's step ({self.max_step_s:g} s) must divide the sample "
                                 f"period (1/{self.sample_rate_hz:g} Hz) a whole number of times")


@dataclasses.dataclass(frozen=True)
class SolverStats:
    """Cost of a run: right-hand-side evaluations, accepted and rejected steps, smallest
    accepted step [s], zero crossings located, wall time [s]."""

    solver: str
    rhs_evals: int
    accepted_steps: int
    rejected_steps: int
    min_step_s: float
    zero_crossings: int
    wall_time_s: float

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


class ArmClosedLoopODE:
    """ẋ = f(t, x) of the closed loop on `scenario` with the paper's law and `gains`.

    `mode` (None or (n,) of ±1) replaces sign(s_i) in τ_s (9) by a held mode, as a Simulink
    Sign block with zero-crossing detection does within a step.
    """

    def __init__(self, scenario: Scenario, gains: Gains, model: Arm3Model | None = None) -> None:
        self.model = Arm3Model() if model is None else model
        if gains.n_joints != self.model.n_joints:
            raise ValueError(f"gains are for {gains.n_joints} joints, the model has {self.model.n_joints}")
        self.scenario, self.gains, self.n = scenario, gains, self.model.n_joints
        self.torque_limit = np.asarray(scenario.robot.effort_limits, dtype=float)
        self.mode: np.ndarray | None = None
        self.evals = 0

    def law(self, t: float, x: np.ndarray) -> tuple[LawTerms, np.ndarray]:
        """The law's terms at (t, x) and τ_p(t)."""
        n = self.n
        ref = self.scenario.reference.sample(t)
        if self.mode is None:
            terms = control_torque(x[:n], x[n:], ref.q_d, ref.q_dot_d, self.gains, self.torque_limit)
        else:
            terms = self._held_mode_torque(x[:n], x[n:], ref.q_d, ref.q_dot_d)
        return terms, self.scenario.perturbation.torque(t)

    def _held_mode_torque(self, q, q_dot, q_d, q_dot_d) -> LawTerms:
        # (8) with sign(s_i) sampled as the held mode_i: τ_s,i = mode_i |s_i|^{λ_s tanh(s_i²)}.
        return control_torque(q, q_dot, q_d, q_dot_d, self.gains, self.torque_limit, sampler=self._held_mode)

    def _held_mode(self, s, tau_c, magnitude) -> np.ndarray:
        """The switching sampler of law.torque_from_surface: ζ = the held mode (±1 per joint)."""
        return self.mode

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        self.evals += 1
        n = self.n
        terms, tau_p = self.law(t, x)
        q_ddot = self.model.forward_dynamics(x[:n], x[n:], terms.tau + tau_p)  # eq. (1)
        return np.concatenate([x[n:], q_ddot])

    def surface(self, t: float, x: np.ndarray) -> np.ndarray:
        """s (7) at (t, x), rad/s."""
        ref = self.scenario.reference.sample(t)
        return sliding_surface(x[:self.n] - ref.q_d, x[self.n:] - ref.q_dot_d, self.gains)


def run_continuous(
    *,
    scenario: Scenario,
    options: SolverOptions | None = None,
    gains: Gains | None = None,
    duration_s: float | None = None,
) -> tuple[Tape, SolverStats]:
    """Integrate `scenario` in continuous time; return its tape on the uniform grid
    t_k = k / sample_rate_hz, k = 0..m−1 (as the sampled loop's), and the solver's statistics.
    Raises ValueError for bad options, SolverStalled when the evaluation budget runs out."""
    options = SolverOptions() if options is None else options
    gains = Gains() if gains is None else gains
    duration_s = scenario.duration_s if duration_s is None else duration_s
    if not (isinstance(duration_s, (int, float)) and np.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration_s!r}")
    ode = ArmClosedLoopODE(scenario, gains)
    m = int(round(duration_s * options.sample_rate_hz))
    grid = np.arange(m) / options.sample_rate_hz
    x0 = np.concatenate([scenario.q0, scenario.q_dot0]).astype(float)
    start = time.perf_counter()
    if options.solver == "rk4":
        states, counts = _integrate_rk4(ode, x0, grid, options)
    else:
        states, counts = _integrate_rk45(ode, x0, grid, options)
    wall = time.perf_counter() - start
    ode.mode = None  # the tape records the law (8) itself at the grid states
    tape = _tape_from_states(ode, scenario.name, grid, states, options)
    stats = SolverStats(solver=options.solver + ("+zc" if options.zero_crossing else ""), wall_time_s=wall,
                        **counts)
    return tape, stats


def _integrate_rk4(ode, x0, grid, options):
    h = options.max_step_s
    substeps = int(round(1.0 / (h * options.sample_rate_hz)))
    states = np.empty((grid.size, x0.size))
    x, k = x0.copy(), 0
    for i, t_sample in enumerate(grid):
        states[i] = x
        for j in range(substeps):
            t = t_sample + j * h
            k1 = ode(t, x)
            k2 = ode(t + h / 2, x + h / 2 * k1)
            k3 = ode(t + h / 2, x + h / 2 * k2)
            k4 = ode(t + h, x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            k += 1
        if not np.all(np.isfinite(x)):
            raise SolverStalled(f"rk4: the state became non-finite at t = {grid[i] + h * substeps:g} s")
    counts = dict(rhs_evals=ode.evals, accepted_steps=k, rejected_steps=0, min_step_s=h, zero_crossings=0)
    return states, counts


def _integrate_rk45(ode, x0, grid, options):
    """Dormand–Prince with Simulink's error control; optionally Simulink's held sign modes and
    zero-crossing location (bisection on the dense output to Simulink's time tolerance)."""
    t_end = grid[-1]
    rtol = options.rtol
    auto_atol = options.atol is None
    # Simulink's AbsTol auto: RelTol·1e-3 for RelTol ≤ 1e-3, else 1e-6; then RelTol·max|x_i|.
    atol0 = (rtol * 1e-3 if rtol <= 1e-3 else 1e-6) if auto_atol else options.atol
    x_max = np.abs(x0)

    def atol():
        return np.maximum(atol0, rtol * x_max) if auto_atol else atol0

    def new_solver(t, x):
        return MaxNormRK45(ode, t, x, t_end, max_step=options.max_step_s, rtol=rtol, atol=atol())

    if options.zero_crossing:
        ode.mode = np.where(ode.surface(0.0, x0) >= 0, 1.0, -1.0)
    solver = new_solver(0.0, x0)
    states = np.empty((grid.size, x0.size))
    states[0], filled = x0, 1
    attempts = accepted = crossings = consecutive = 0
    min_step, last_crossing = np.inf, -np.inf
    while filled < grid.size:
        if ode.evals > options.max_rhs_evals:
            raise SolverStalled(
                f"rk45: {ode.evals} right-hand-side evaluations reached t = {solver.t:.6g} s of {t_end:g} s "
                f"({accepted} accepted steps, {attempts + solver.attempts - accepted} rejected, smallest "
                f"step {min_step:.3g} s, {crossings} zero crossings)")
        t_old = solver.t
        message = solver.step()
        if solver.status == "failed":
            raise SolverStalled(f"rk45 failed at t = {t_old:.6g} s: {message}")
        accepted += 1
        min_step = min(min_step, solver.t - t_old)
        dense = solver.dense_output()
        t_new, x_new = solver.t, solver.y
        if options.zero_crossing:
            s_new = ode.surface(t_new, x_new)
            crossed = np.sign(s_new) == -ode.mode
            if np.any(crossed):
                # Locate the first crossing: bisection on the dense output to a few ulps of t.
                left, right = t_old, t_new
                tolerance = 4 * np.spacing(t_new)
                while right - left > tolerance:
                    middle = 0.5 * (left + right)
                    if np.any(np.sign(ode.surface(middle, dense(middle))) == -ode.mode):
                        right = middle
                    else:
                        left = middle
                t_new, x_new = right, dense(right)
                crossings += 1
                # Simulink: consecutive when dt < TimeTolerance · t
                close = right - last_crossing < SIMULINK_ZC_TIME_TOLERANCE * right
                consecutive = consecutive + 1 if close else 0
                last_crossing = right
                if consecutive >= SIMULINK_MAX_CONSECUTIVE_ZCS:
                    raise SolverStalled(
                        f"rk45+zc: at t = {right:.12g} s the simulation hits ({consecutive}) consecutive "
                        f"zero crossings of s (Simulink's default diagnostic stops here); {crossings} "
                        f"crossings, {accepted} accepted steps, smallest step {min_step:.3g} s")
                s_right = ode.surface(t_new, x_new)
                ode.mode = np.where(s_right > 0, 1.0, np.where(s_right < 0, -1.0, -ode.mode))
        while filled < grid.size and grid[filled] <= t_new:
            states[filled] = dense(grid[filled]) if grid[filled] < solver.t else solver.y
            filled += 1
        np.maximum(x_max, np.abs(x_new), out=x_max)
        if options.zero_crossing and t_new < solver.t:
            attempts += solver.attempts
            solver = new_solver(t_new, x_new)  # restart on the next piece with the new mode
        elif auto_atol:
            solver.atol = atol()  # Simulink raises AbsTol with the largest |x_i| so far
    attempts += solver.attempts
    counts = dict(rhs_evals=ode.evals, accepted_steps=accepted, rejected_steps=attempts - accepted,
                  min_step_s=float(min_step), zero_crossings=crossings)
    return states, counts


def _tape_from_states(ode, name, grid, states, options) -> Tape:
    n = ode.n
    signals = {key: np.empty((grid.size, n)) for key in TAPE_SIGNALS}
    k_gain = np.empty(grid.size)
    for i, t in enumerate(grid):
        terms, tau_p = ode.law(t, states[i])
        ref = ode.scenario.reference.sample(t)
        signals["q"][i], signals["q_dot"][i] = states[i, :n], states[i, n:]
        signals["q_d"][i], signals["q_dot_d"][i] = ref.q_d, ref.q_dot_d
        signals["tau"][i], signals["tau_p"][i] = terms.tau, tau_p
        signals["s"][i], k_gain[i] = terms.s, terms.k
    return Tape(scenario=name, control_rate_hz=float(options.sample_rate_hz),
                physics_rate_hz=1.0 / options.max_step_s, t=grid, k=k_gain, **signals)
