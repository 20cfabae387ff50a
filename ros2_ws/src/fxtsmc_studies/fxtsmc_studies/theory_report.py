"""`fxtsmc theory`: the guarantees of Theorem 1 for our arm and the configured gains, and the
checks of the paper's statements against runs.

    fxtsmc theory [--gains FILE] [--json] [--samples N] [--margin M] [--tolerance EPS]
                  [--measure [--control-rate HZ] [--physics-rate HZ] [--duration S]
                             [--rate-run-hz HZ] [--rate-run-duration S]] [--plots DIR]

FILE is YAML: either the gains at top level ({k_s: [...], ...}) or a ROS parameters file
({fxtsmc_controller: {ros__parameters: {...}}}); gains it omits keep the paper's values.
The robot's λ_h, λ_H, k_c, k_g are sampled from the analytic model and widened by the stated
margin (Remark 1); v_d, a_d are the exact bounds of the reference; δ is the perturbation's
bound (Assumption 1). --measure runs paper68 and paper69 and measures the settling of s and e
and the exponential rate of e in the sliding phase; --plots writes docs/theory_*.png.
Formulas: fxtsmc_controller.theory. Exit 2 on unknown or invalid gains, without a traceback.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import yaml

from fxtsmc_controller import theory
from fxtsmc_controller.gains import GainError, Gains
from fxtsmc_robots.arm3 import ARM3, Arm3Model, sample_property_bounds
from fxtsmc_sim.perturbation import PAPER_PERTURBATION
from fxtsmc_sim.reference import PAPER_REFERENCE
from fxtsmc_sim.scenarios import get_scenario
from fxtsmc_studies.closed_loop import run_closed_loop

#: Controller parameters that are not gains and that theory does not need (accepted, ignored).
NON_GAIN_PARAMETERS = {"joints", "torque_limit"}
GAIN_NAMES = tuple(f.name for f in dataclasses.fields(Gains))
DEFAULT_MARGIN = 0.05
#: s is "settled" once max_i |s_i| stays below this (rad/s): about 2.5 times the chattering
#: amplitude of the 10 kHz loop (max |s_i| ≈ 0.02 rad/s on [5, 10] s).
S_SETTLED_RAD_S = 0.05
E_SETTLED_RAD = 1e-3  # as fxtsmc_sim.metrics: the [−1e-3, 1e-3] rad scale of Figure 2


class UsageError(Exception):
    """A problem with the user's input; printed as one line, exit status 2."""


# --------------------------------------------------------------------------------------------
# Input


def load_gains(path: str | None) -> Gains:
    """The paper's gains updated with those in the YAML file at `path` (see the module doc)."""
    if path is None:
        return Gains()

    try:
        text = Path(path).read_text()
    except OSError as error:
        raise UsageError(f"--gains: cannot read {path}: {error.strerror}") from None
    except UnicodeDecodeError:
        raise UsageError(f"--gains: {path} is not a text file") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise UsageError(f"--gains: {path} is not valid YAML: {error}") from None
    if not isinstance(data, dict):
        raise UsageError(f"--gains: {path} must hold a mapping of gains, got {type(data).__name__}")
    nested = [value for value in data.values() if isinstance(value, dict) and "ros__parameters" in value]
    if nested:
        if len(data) != 1:
            raise UsageError(f"--gains: {path} must hold one node's ros__parameters, found {', '.join(data)}")
        data = nested[0]["ros__parameters"]
        if not isinstance(data, dict):
            raise UsageError(f"--gains: ros__parameters in {path} must be a mapping")
    unknown = sorted(set(data) - set(GAIN_NAMES) - NON_GAIN_PARAMETERS)
    if unknown:
        raise UsageError(f"--gains: unknown gain {', '.join(map(repr, unknown))} in {path}; "
                         f"known: {', '.join(GAIN_NAMES)}")
    values = {}
    for name in GAIN_NAMES:
        if name in data:
            value = data[name]
            if isinstance(value, bool) or not isinstance(value, list) or any(
                    isinstance(v, (bool, str)) or v is None for v in value):
                raise UsageError(f"--gains: {name}: must be a list of real numbers, got {value!r}")
            values[name] = value
    try:
        return Gains().replace(**values)
    except GainError as error:
        raise UsageError(f"--gains: {error}") from None


def arm_inputs(samples: int, margin: float):
    """(RobotBounds with margin, the sampled bounds, ReferenceBounds, δ) for arm3 and the paper
    scenarios' reference and perturbation."""
    model = Arm3Model(ARM3)
    sampled = sample_property_bounds(model, n_samples=samples, seed=0)
    robot = theory.RobotBounds(
        lambda_h=sampled.lambda_h, lambda_H=sampled.lambda_H, k_c=sampled.k_c, k_g=sampled.k_g,
        lambda_D=float(np.max(np.linalg.eigvalsh(model.damping_matrix()))), n_joints=model.n_joints,
    ).with_margin(margin)
    reference = theory.sinusoid_sum_bounds(PAPER_REFERENCE.amplitude, PAPER_REFERENCE.frequency)
    return robot, sampled, reference, PAPER_PERTURBATION.bound


# --------------------------------------------------------------------------------------------
# Measurement


def settled_from(t: np.ndarray, x: np.ndarray, threshold: float) -> float | None:
    """First sample time after which x (m,) stays below `threshold`; None if the last sample
    is not below it."""
    outside = np.flatnonzero(~(x < threshold))
    if outside.size == 0:
        return float(t[0])
    return None if outside[-1] == t.size - 1 else float(t[outside[-1] + 1])


def fit_decay_rate(t: np.ndarray, e: np.ndarray, s: np.ndarray, steady_from: float,
                   min_samples: int = 20) -> dict:
    """The sliding-phase decay rate of one joint's error, from ln|e_i − ē_i| against t, 1/s.

    ē_i and the chattering levels come from t ≥ steady_from (the loop chatters, so e_i settles
    on a small offset ē_i with noise σ_i, and s_i on a band). The window starts when |s_i| stays
    below twice its steady peak (s ≈ 0: the sliding phase (54)) and ends after two decades of
    decay or when |e_i − ē_i| first drops below 100 σ_i (ē_i drifts slowly with the trajectory,
    so the last decade above the noise is biased). The fit needs `min_samples` samples and a
    tenfold decay; otherwise the result says why there is none (rate None).
    """
    steady = t >= steady_from
    offset, noise = float(np.mean(e[steady])), float(np.std(e[steady]))
    band = 2.0 * float(np.max(np.abs(s[steady])))
    start = settled_from(t, np.abs(s), band)
    result = {"rate_per_s": None, "offset_rad": offset, "noise_rad": noise, "s_band_rad_s": band,
              "window_s": None, "samples": 0, "reason": ""}
    if start is None:
        result["reason"] = "s_i never settles"
        return result
    begin = int(np.searchsorted(t, start))
    deviation = np.abs(e - offset)
    below = np.flatnonzero(deviation[begin:] < max(100.0 * noise, deviation[begin] / 100.0))
    end = begin + (int(below[0]) if below.size else t.size - begin)
    if end - begin < min_samples or deviation[begin] < 10.0 * deviation[end - 1] or np.any(deviation[begin:end] == 0):
        result["reason"] = (f"e_i already near its floor when s_i settled (|e_i − ē_i| = {deviation[begin]:.2g} rad "
                            f"at t = {t[begin]:.4f} s)")
        return result
    slope, intercept = np.polyfit(t[begin:end], np.log(deviation[begin:end]), 1)
    result.update(rate_per_s=float(-slope), intercept=float(intercept), window_s=[float(t[begin]), float(t[end - 1])],
                  samples=int(end - begin), e_start_rad=float(deviation[begin]), e_end_rad=float(deviation[end - 1]))
    return result


def measure_sliding_rate(name: str, gains: Gains, rate_hz: float, duration_s: float):
    """A short run of `name` at `rate_hz` (control = physics), fitting the sliding-phase decay
    rate of every joint (fit_decay_rate; the last quarter of the run is the steady part)."""
    tape = run_closed_loop(scenario=get_scenario(name), control_rate_hz=rate_hz, physics_rate_hz=rate_hz,
                           gains=gains, duration_s=duration_s)
    steady_from = 0.75 * duration_s
    fits = [fit_decay_rate(tape.t, tape.e[:, i], tape.s[:, i], steady_from) for i in range(tape.e.shape[1])]
    summary = {"scenario": name, "rate_hz": rate_hz, "duration_s": duration_s, "fits": fits,
               "predicted_per_s": theory.sliding_phase_rate(gains.lambda_diag, gains.k_e).tolist(),
               "if_a37_per_s": theory.sliding_phase_rate_if_a37(gains.lambda_diag, gains.k_e).tolist()}
    return summary, tape


def lumped_torque_along(tape, gains: Gains, reference):
    """τ_a of (13) along a tape, from the analytic model (N·m, shape (m, n))."""
    model = Arm3Model(ARM3)
    q_ddot_d = np.array([reference.sample(t).q_ddot_d for t in tape.t])
    q_dot_r, q_ddot_r = theory.reference_velocity(tape.e, tape.e_dot, tape.q_dot_d, q_ddot_d, gains)
    tau_a = theory.lumped_torque(model.mass_matrix(tape.q), model.coriolis_matrix(tape.q, tape.q_dot),
                                 model.damping_matrix(), model.gravity_torque(tape.q), q_dot_r, q_ddot_r)
    return tau_a


def measure_scenario(name: str, gains: Gains, report: theory.TheoryReport, control_rate_hz: float,
                     physics_rate_hz: float, duration_s: float | None = None):
    """Run one scenario and measure what the theory predicts (`measure_tape`). Returns (summary
    dict, tape, per-sample extras)."""
    tape = run_closed_loop(scenario=get_scenario(name), control_rate_hz=control_rate_hz,
                           physics_rate_hz=physics_rate_hz, gains=gains, duration_s=duration_s)
    summary, extras = measure_tape(tape, gains, report)
    return summary, tape, extras


def measure_tape(tape, gains: Gains, report: theory.TheoryReport):
    """What the theory predicts, measured on the tape of a run of scenario `tape.scenario` with
    `gains`: when V(s) of (26) stays ≤ 1, when s and e settle (S_SETTLED_RAD_S, E_SETTLED_RAD),
    sliding-phase fits, ‖τ_a‖ (13) against b(t) (15) and against what (16)-(17) ask.
    Returns (summary dict, per-sample extras)."""
    scenario = get_scenario(tape.scenario)
    name, control_rate_hz, physics_rate_hz = tape.scenario, tape.control_rate_hz, tape.physics_rate_hz
    t, e, s = tape.t, tape.e, tape.s
    model = Arm3Model(ARM3)
    lyapunov = np.einsum("ti,tij,tj->t", s, model.mass_matrix(tape.q), s) / report.robot.lambda_h  # (26)
    s_inf, e_inf = np.max(np.abs(s), axis=1), np.max(np.abs(e), axis=1)
    steady = t >= t[-1] / 2
    e_floor = float(np.max(np.abs(e[steady])))
    t_s = settled_from(t, s_inf, S_SETTLED_RAD_S)
    rates = [fit_decay_rate(t, e[:, i], s[:, i], t[-1] / 2) for i in range(e.shape[1])]
    tau_a_vector = lumped_torque_along(tape, gains, scenario.reference)
    tau_a = np.linalg.norm(tau_a_vector, axis=1)
    per_joint_ok = ((tape.k[:, None] + gains.k_s) * report.mu_s >= np.abs(tau_a_vector) + np.abs(tape.tau_p))
    b_t = report.lemma1.evaluate(np.linalg.norm(e, axis=1), np.linalg.norm(tape.e_dot, axis=1))
    in_band = lyapunov <= 1.0
    mus, ks_min = report.mu_s, float(np.min(gains.k_s))
    summary = {
        "scenario": name, "control_rate_hz": control_rate_hz, "physics_rate_hz": physics_rate_hz,
        "duration_s": float(t[-1] + 1.0 / control_rate_hz),
        "V_le_1_from_s": settled_from(t, lyapunov, 1.0 + 1e-12),
        "s_settled_from_s": t_s, "s_settled_threshold_rad_s": S_SETTLED_RAD_S,
        "s_steady_max_rad_s": float(np.max(np.abs(s[steady]))),
        "s_steady_rms_rad_s": np.sqrt(np.mean(s[steady] ** 2, axis=0)).tolist(),
        "e_settled_from_s": settled_from(t, e_inf, E_SETTLED_RAD), "e_settled_threshold_rad": E_SETTLED_RAD,
        "e_steady_max_rad": e_floor,
        "sliding_rate_fits": rates,
        "sliding_rate_predicted_per_s": report.sliding_rate_per_joint.tolist(),
        "tau_a_max_nm": float(np.max(tau_a)),
        "tau_a_over_b_max": float(np.max(tau_a / b_t)),
        "fraction_16_with_actual_tau_a": float(np.mean(tape.k * mus >= tau_a)),
        "fraction_combined_after_V_le_1": (float(np.mean(((tape.k + ks_min) * mus >= tau_a + report.delta)[in_band]))
                                           if in_band.any() else None),
        "fraction_per_joint_after_V_le_1": (per_joint_ok[in_band].mean(axis=0).tolist() if in_band.any() else None),
        "torque_saturated_fraction": float(np.mean(np.any(
            np.abs(tape.tau) >= np.asarray(scenario.robot.effort_limits) * (1 - 1e-9), axis=1))),
    }
    extras = {"lyapunov": lyapunov, "tau_a": tau_a, "b": b_t}
    return summary, extras


# --------------------------------------------------------------------------------------------
# Plots


def write_plots(directory: Path, report: theory.TheoryReport, runs: dict, rate_run=None) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory.mkdir(parents=True, exist_ok=True)
    written = []
    # g∞: partial sums three ways.
    n = np.arange(1, 121)
    exact, naive = theory.g_partial_sums(120), theory.g_partial_sums(120, naive=True)
    dec = theory.g_partial_sums_decimal((10, 20, 40, 60, 80, 100, 120))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    ax1.plot(n, naive, label="float64 as printed (A8): plateau 35.21798")
    ax1.plot(n, exact, label="expm1 (no cancellation)")
    ax1.plot(list(dec), [float(v) for v in dec.values()], "o", label="decimal arithmetic")
    ax1.plot(n, n * theory.LN2 - report.g_series.offset, ":", label=f"n ln2 − {report.g_series.offset:.4f}")
    ax1.axhline(theory.PAPER_G_INFINITY, color="grey", lw=0.8)
    ax1.set(xlabel="n", ylabel="G_n = Σ g(i), i ≤ n", title="g∞ of (A7): the partial sums diverge")
    ax1.legend(fontsize=8)
    ax2.plot(n, [theory.g_term_naive(i) for i in n], label="float64 as printed")
    ax2.plot(n, [theory.g_term(i) for i in n], "--", label="expm1")
    ax2.axhline(theory.LN2, color="grey", lw=0.8)
    ax2.set(xlabel="i", ylabel="g(i)", title="terms: → ln 2, not 0 (float64 rounds them to 0 from i = 52)")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    written.append(directory / "theory_g_series.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)
    if not runs:
        return written
    # Settling of s and e against the bounds.
    bounds = report.bounds
    fig, axes = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    for name, (summary, tape, extras) in runs.items():
        axes[0].semilogy(tape.t, np.max(np.abs(tape.s), axis=1), lw=0.7, label=f"{name}: max|s_i|")
        axes[1].semilogy(tape.t, np.max(np.abs(tape.e), axis=1), lw=0.7, label=f"{name}: max|e_i|")
    for ax, level, label in ((axes[0], S_SETTLED_RAD_S, "s settled band"), (axes[1], E_SETTLED_RAD, "e tolerance")):
        ax.axhline(level, color="k", ls=":", lw=0.8, label=label)
    for ax in axes:
        ax.axvline(bounds.T_s_max, color="r", ls="--", lw=1, label=f"T_s,max (19) = {bounds.T_s_max:.2f} s")
    axes[1].axvline(bounds.T_e_tolerance, color="m", ls="-.", lw=1,
                    label=f"bound for |e_i| ≤ {bounds.tolerance:g} = {bounds.T_e_tolerance:.2f} s")
    axes[1].axvline(bounds.T_e_max_paper_g, color="g", ls="--", lw=1,
                    label=f"T_e,max (22) with g∞ = 35.218: {bounds.T_e_max_paper_g:.2f} s (true g∞: ∞)")
    axes[0].set(ylabel="rad/s", title="measured settling vs the bounds of Theorem 1 (our arm, paper's gains)")
    axes[1].set(ylabel="rad", xlabel="t [s]")
    axes[1].set_xlim(0, max(14.0, bounds.T_e_max_paper_g * 1.05))
    for ax in axes:
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    written.append(directory / "theory_settling.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)
    # Sliding-phase decay of e against the predicted rate (the short high-rate run).
    if rate_run is not None:
        summary, tape = rate_run
        fits = summary["fits"]
        predicted = summary["predicted_per_s"]
        fig, axes = plt.subplots(1, len(fits), figsize=(4.2 * len(fits), 3.8), squeeze=False)
        for i, (ax, fit) in enumerate(zip(axes[0], fits)):
            if fit["window_s"] is None:
                ax.set_title(f"joint {i + 1}: no fit")
                continue
            t0, t1 = fit["window_s"]
            window = (tape.t >= t0 - 0.004) & (tape.t <= t1 + 0.01)
            ax.semilogy(tape.t[window], np.abs(tape.e[window, i] - fit["offset_rad"]), lw=0.8,
                        label=f"|e_{i + 1} − ē_{i + 1}|, ē = {fit['offset_rad']:.2g} rad")
            tt = np.array([t0, t1])
            ax.semilogy(tt, np.exp(fit["intercept"] - fit["rate_per_s"] * tt), "k--", lw=1.2,
                        label=f"fit: {fit['rate_per_s']:.1f}/s")
            start = np.exp(fit["intercept"] - fit["rate_per_s"] * t0)
            ax.semilogy(tt, start * np.exp(-predicted[i] * (tt - t0)), "r:", lw=1.5,
                        label=f"λ + k_e/tanh 1 = {predicted[i]:.1f}/s")
            ax.semilogy(tt, start * np.exp(-summary["if_a37_per_s"][i] * (tt - t0)), "g:", lw=1.2,
                        label=f"(A37): λ + k_e = {summary['if_a37_per_s'][i]:.0f}/s")
            ax.axvspan(t0, t1, color="0.9")
            ax.set(title=f"joint {i + 1}, sliding phase", xlabel="t [s]", ylabel="rad")
            ax.legend(fontsize=7)
        fig.suptitle(f"{summary['scenario']} at {summary['rate_hz']:g} Hz: e decays exponentially once s ≈ 0", fontsize=10)
        fig.tight_layout()
        written.append(directory / "theory_sliding_rate.png")
        fig.savefig(written[-1], dpi=110)
        plt.close(fig)
    # ‖τ_a‖ against b(t) and μ_s k(t): conditions (15)-(16) along paper68.
    name, (summary, tape, extras) = next(iter(runs.items()))
    fig, ax = plt.subplots(figsize=(11, 4))
    ax.semilogy(tape.t, extras["tau_a"], lw=0.7, label="‖τ_a‖ (13), from the model")
    ax.semilogy(tape.t, extras["b"], lw=0.7, label="b(t) (15), coefficients from the appendix")
    ax.semilogy(tape.t, report.mu_s * tape.k, lw=0.7, label="μ_s k(t) (16), paper's k(t)")
    ax.semilogy(tape.t, report.mu_s * (tape.k + float(np.min(report.gains.k_s))) - report.delta, lw=0.7,
                label="μ_s (k(t) + λ_min(K_s)) − δ")
    ax.set(xlabel="t [s]", ylabel="N·m", title=f"{name}: what (16) asks, ‖τ_a‖ ≤ μ_s k(t), and what b(t) gives")
    ax.legend(fontsize=8)
    fig.tight_layout()
    written.append(directory / "theory_tau_a.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)
    return written


# --------------------------------------------------------------------------------------------
# Output


def _format(value) -> str:
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, float):
        return "inf" if math.isinf(value) else f"{value:.6g}"
    if isinstance(value, list):
        return "[" + ", ".join(_format(v) for v in value) + "]"
    return str(value)


def _percent(value) -> str:
    if value is None:
        return "—"
    if isinstance(value, list):
        return "[" + ", ".join(_percent(v) for v in value) + "]"
    return f"{value:.3%}"


def _fits(fits: list[dict]) -> str:
    return "[" + ", ".join("—" if f["rate_per_s"] is None else f"{f['rate_per_s']:.1f}" for f in fits) + "] 1/s"


def print_report(report: theory.TheoryReport, sampled, margin: float, measured: list[dict], rate_run=None) -> None:
    g = report.gains
    print("fxtsmc theory: Theorem 1 of Arteaga, Moulay & Defoort (2024) for arm3 and these gains")
    print(f"  gains: {json.dumps(g.as_dict())}")
    print(f"  λ_h, λ_H, k_c, k_g sampled at {sampled.n_samples} states (seed {sampled.seed}), "
          f"widened by {margin:.0%} (Remark 1); v_d, a_d exact for the reference; δ = ‖amplitudes‖ of τ_p")
    for name, symbol, value, unit, equation in report.quantities():
        print(f"  {equation:>28s}  {symbol:32s} = {_format(value)} {unit}".rstrip())
    gs = report.g_series
    print("  g∞ of (A7)-(A8): g(i) → ln 2 = 0.693147, so the series diverges "
          f"(G_n ≈ n ln 2 − {gs.offset:.6f}); G_60 = {gs.exact[60]:.4f}, G_1000 = {gs.exact[1000]:.4f}.")
    print(f"    Summed as printed in float64 the terms are exactly 0 from i = {gs.first_zero_naive_term} "
          f"(2^(1/2^(i+1)) rounds to 1.0) and G_n stops at {gs.naive_float64[1000]:.6f}: the paper's 35.2180.")
    print("    Hence T_e2 (67) and T_e,max (22) are infinite; the proof of Lemma 4 stopped after N halvings "
          f"gives the finite bound for |e_i| ≤ ε above (N = {report.bounds.halvings}).")
    print(f"  (A37) says τ_e,i/e_i → 1 at 0; it tends to 1/tanh(1) = {theory.TAU_E_SLOPE_AT_ZERO:.6f}. "
          "So once s ≡ 0, (54) is exponential, rate λ_i + k_e,i/tanh(1), not finite-time.")
    if np.any(np.isnan(report.lemma1.b)):
        print(f"  λ_e = {report.lemma1.lambda_e:g} ≤ 1/tanh(1): outside (6) and Lemma 1, so there is no b(t) and (16) "
              "cannot be decided.")
    elif not report.lemma1.is_global:
        print(f"  Lemma 1 assumes (14) λ_e = {theory.LAMBDA_E_LEMMA1:.4f}; with λ_e = {report.lemma1.lambda_e:g}, "
              f"|τ_e| grows like |e|^{report.lemma1.tau_e_growth:.4f} > |e|², so no b(t) of the form (15) holds for "
              f"all e; b above holds for ‖e‖ ≤ {report.lemma1.error_radius:.4f} rad.")
    for m in measured:
        print(f"  measured, {m['scenario']} at {m['control_rate_hz']:g} Hz (physics {m['physics_rate_hz']:g} Hz):")
        print(f"    V(s) ≤ 1 (26) from t = {_format(m['V_le_1_from_s'])} s (the T_s1 step (45): bound "
              f"{report.bounds.T_s1:.4g} s)")
        print(f"    max|s_i| < {m['s_settled_threshold_rad_s']} rad/s from t = {_format(m['s_settled_from_s'])} s "
              f"(T_s,max = {report.bounds.T_s_max:.4g} s); steady max|s_i| = {m['s_steady_max_rad_s']:.3g} rad/s "
              "(the sampled loop chatters: s never becomes 0)")
        print(f"    max|e_i| < {m['e_settled_threshold_rad']} rad from t = {_format(m['e_settled_from_s'])} s "
              f"(bound for ε = {report.bounds.tolerance:g}: {report.bounds.T_e_tolerance:.4g} s); steady max|e_i| = "
              f"{m['e_steady_max_rad']:.3g} rad")
        print(f"    sliding-phase rate of |e_i − ē_i| (fit of the log): {_fits(m['sliding_rate_fits'])}, "
              f"predicted {_format(m['sliding_rate_predicted_per_s'])} 1/s (— : the chattering floor leaves "
              "less than a decade to fit; see the high-rate run below)")
        print(f"    sup‖τ_a‖ = {m['tau_a_max_nm']:.4g} N·m, max ‖τ_a‖/b(t) = {m['tau_a_over_b_max']:.3g}; "
              f"μ_s k(t) ≥ ‖τ_a‖ on {m['fraction_16_with_actual_tau_a']:.1%} of samples; "
              f"μ_s (k + λ_min K_s) ≥ ‖τ_a‖ + δ on {_percent(m['fraction_combined_after_V_le_1'])} of those with V ≤ 1; "
              f"torque at a limit on {m['torque_saturated_fraction']:.1%}")
        print(f"    per joint, μ_s (k + k_s,i) ≥ |τ_a,i| + |τ_p,i| on {_percent(m['fraction_per_joint_after_V_le_1'])} "
              "of the samples with V ≤ 1")
    if rate_run is not None:
        print(f"  sliding-phase rate, {rate_run['scenario']} at {rate_run['rate_hz']:g} Hz for {rate_run['duration_s']:g} s "
              f"(chattering floor 10 times lower): {_fits(rate_run['fits'])}; predicted (54): "
              f"{_format(rate_run['predicted_per_s'])} 1/s; if (A37) held: {_format(rate_run['if_a37_per_s'])} 1/s")
        for i, fit in enumerate(rate_run["fits"]):
            if fit["rate_per_s"] is None:
                print(f"    joint {i + 1}: no fit, {fit['reason']}")
            else:
                print(f"    joint {i + 1}: window {fit['window_s'][0]:.5f}-{fit['window_s'][1]:.5f} s, |e − ē| "
                      f"{fit['e_start_rad']:.3g} → {fit['e_end_rad']:.3g} rad, {fit['samples']} samples")


def jsonable(value):
    if isinstance(value, float) and not math.isfinite(value):
        return "inf" if value > 0 else ("-inf" if value < 0 else "nan")
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return jsonable(value.item())
    return value
