"""`fxtsmc compare --scenario NAME [--control-rate HZ] [--physics-rate HZ] [--json] [--plots DIR]`:
the paper's law and every comparison law on one scenario, side by side (section 4).

Each law runs in-process (PyBullet plant, zero-order hold at the control rate, the same
reference and perturbation). The paper's law ("fxtsmc", eq. 8, paper's gains) uses no model;
the comparison laws of `fxtsmc_controller.comparison_laws` get the exact model of the arm.
Reported per law and joint: Tables 1-2 (RMSE of e and ė over [2, 10] s), peak |τ| in
[0, 0.1] s and [9.5, 9.6] s, the settling time, a chattering index and the control energy:

    chattering index  Σ_k |τ_i(t_{k+1}) − τ_i(t_k)| over samples in [2, 10] s, divided by 8 s:
                      the total variation of the applied τ_i per second, N·m/s
    control energy    ∫_0^T τ_i(t)² dt per joint over the whole run, N²·m²·s (exact for the
                      held torque: Σ_k τ_i(t_k)² / f_control)

With --plots DIR, overlay figures in the manner of the paper's Figures 2, 3 and 5.

`fxtsmc compare --scenario NAME --rate-curve [--plots DIR] [--json]` instead runs the paper's
law with each sampled-data variant of its switching term (explicit, boundary_layer,
implicit, implicit_integral; fxtsmc_controller.sampled_law.SWITCHING_VARIANTS) at control rates from 250 Hz to 10 kHz (physics at
--physics-rate) and tabulates the position RMSE and chattering index against the rate; with
--plots, rate_curve.png.

`fxtsmc compare --scenario NAME --delay-study [--jitter FILE [--seed S]] [--plots DIR] [--json]`
instead runs every law with its command taking effect 0..2 control periods late, and with
--jitter with the delays of a free-running bring-up's --json replayed (fxtsmc_studies.delay_study).

`fxtsmc compare --scenario NAME --sensing [--json]` instead runs every switching variant under
realistic sensing: an encoder, velocity from filtered differences, Coulomb friction
(fxtsmc_studies.sensing_study, docs/sensing.md).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from fxtsmc_controller.laws import LAW_NAMES, PAPER_LAW, law_for_robot
from fxtsmc_controller.sampled_law import SWITCHING_VARIANTS, Switching
from fxtsmc_sim.metrics import START_WINDOW_S, STEADY_WINDOW_S, tape_metrics
from fxtsmc_studies.closed_loop import run_closed_loop
from fxtsmc_studies.tables import PAPER_TABLE_1_RAD, PAPER_TABLE_2_RAD_S

CHATTERING_WINDOW_S = (2.0, 10.0)  # the window of Tables 1-2
_SLACK_S = 1e-9


def chattering_index(t: np.ndarray, tau: np.ndarray, window=CHATTERING_WINDOW_S) -> list[float]:
    """Total variation of τ_i per second over the samples in `window`, per joint, N·m/s."""
    inside = (t >= window[0] - _SLACK_S) & (t <= window[1] + _SLACK_S)
    variation = np.sum(np.abs(np.diff(tau[inside], axis=0)), axis=0)
    return (variation / (window[1] - window[0])).tolist()


def control_energy(tau: np.ndarray, control_rate_hz: float) -> list[float]:
    """∫ τ_i² dt per joint for a torque held over each control period, N²·m²·s."""
    return (np.sum(np.square(tau), axis=0) / control_rate_hz).tolist()


def run_law(name: str, scenario, control_rate_hz: float, physics_rate_hz: float, switching=None):
    """The tape of law `name` on `scenario` (the paper's law for "fxtsmc", sampled as
    `switching` says, explicit by default)."""
    switching = Switching(period_s=1.0 / control_rate_hz) if switching is None else switching
    return run_closed_loop(scenario=scenario, control_rate_hz=control_rate_hz, physics_rate_hz=physics_rate_hz,
                           controller=law_for_robot(scenario.robot, name, switching=switching))


def compare(scenario, control_rate_hz: float, physics_rate_hz: float, plots: Path | None = None) -> dict:
    """Run every law; the result dictionary (the JSON of `--json`)."""
    result = {"scenario": scenario.name, "control_rate_hz": control_rate_hz, "physics_rate_hz": physics_rate_hz,
              "duration_s": scenario.duration_s, "laws": {}}
    tapes = {}

    for name in LAW_NAMES:
        start = time.perf_counter()
        tape = run_law(name, scenario, control_rate_hz, physics_rate_hz)
        wall = time.perf_counter() - start
        result["laws"][name] = {
            **tape_metrics(tape).as_dict(),
            "chattering_index_nm_per_s": chattering_index(tape.t, tape.tau),
            "control_energy_n2m2s": control_energy(tape.tau, control_rate_hz),
            "max_abs_error_after_2s_rad": np.max(np.abs(tape.e[tape.t >= 2.0 - _SLACK_S]), axis=0).tolist(),
            "wall_time_s": wall,
        }
        tapes[name] = tape
    if plots is not None:
        result["figures"] = [str(path) for path in write_overlay_figures(tapes, plots, title=scenario.name)]
    return result


RATE_CURVE_HZ = (250.0, 500.0, 1000.0, 2000.0, 5000.0, 10000.0)


def rate_curve(scenario, physics_rate_hz: float, rates=RATE_CURVE_HZ, plots: Path | None = None) -> dict:
    """Position RMSE and chattering index of every switching variant at every control rate."""
    result = {"scenario": scenario.name, "physics_rate_hz": physics_rate_hz, "rates_hz": list(rates),
              "variants": {}}
    for variant in SWITCHING_VARIANTS:
        rows = result["variants"][variant] = []
        for rate in rates:
            start = time.perf_counter()
            tape = run_law(PAPER_LAW, scenario, rate, physics_rate_hz, Switching(variant, period_s=1.0 / rate))
            metrics = tape_metrics(tape)
            rows.append({"control_rate_hz": rate, "rmse_position_rad": metrics.as_dict()["rmse_position_rad"],
                         "chattering_index_nm_per_s": chattering_index(tape.t, tape.tau),
                         "settling_time_s": metrics.as_dict()["settling_time_s"],
                         "wall_time_s": time.perf_counter() - start})
    if plots is not None:
        result["figures"] = [str(write_rate_curve_figure(result, plots))]
    return result


def rate_curve_table(result: dict, *, title: str) -> str:
    lines = [title, "", "position RMSE [rad] on [2, 10] s, per joint; chattering index [N·m/s], max over joints"]
    width = max(len("variant"), *(len(variant) for variant in result["variants"])) + 1
    lines.append(f"  {'variant':<{width}s}{'rate [Hz]':>10s}" + "".join(f"{f'e{i + 1}':>11s}" for i in range(3))
                 + f"{'TV/s':>11s}{'settles [s]':>13s}")
    for variant, rows in result["variants"].items():
        for row in rows:
            settle = row["settling_time_s"]
            lines.append(f"  {variant:<{width}s}{row['control_rate_hz']:>10.0f}"
                         + "".join(f"{v:>11.2e}" for v in row["rmse_position_rad"])
                         + f"{max(row['chattering_index_nm_per_s']):>11.2e}"
                         + f"{'never' if settle is None else f'{settle:.3f}':>13s}")
    return "\n".join(lines)


def write_rate_curve_figure(result: dict, directory: Path) -> Path:
    """rate_curve.png: RMSE of e_i against the control rate, log-log, one panel per joint."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory.mkdir(parents=True, exist_ok=True)
    n = len(next(iter(result["variants"].values()))[0]["rmse_position_rad"])
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.6), squeeze=False)
    fig.suptitle(f"{result['scenario']}: position RMSE on [2, 10] s against the control rate "
                 f"(physics {result['physics_rate_hz']:g} Hz)")
    for variant, rows in result["variants"].items():
        rates = [row["control_rate_hz"] for row in rows]
        for i in range(n):
            axes[0, i].loglog(rates, [row["rmse_position_rad"][i] for row in rows], marker="o", label=variant)
    for i in range(n):
        axes[0, i].set_title(f"joint {i + 1}")
        axes[0, i].set_xlabel("control rate [Hz]")
        axes[0, i].grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("RMSE of e [rad]")
    axes[0, -1].legend(fontsize=8)
    fig.tight_layout()
    path = directory / "rate_curve.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def comparison_table(result: dict, *, title: str) -> str:
    """Tables 1-2 and the torque measures, one column per law (the paper's column for paper68)."""
    laws = result["laws"]
    names = list(laws)
    width = max(14, *(len(name) + 2 for name in names))
    paper = result["scenario"] == "paper68"
    n = len(next(iter(laws.values()))["rmse_position_rad"])

    def header(label: str, extra: str = "") -> str:
        return f"  {label:<10s}" + "".join(f"{name:>{width}s}" for name in names) + extra

    lines = [title]
    rows = (
        ("Table 1  position RMSE [rad], t in [2, 10] s", "e", "rmse_position_rad", ".4e",
         PAPER_TABLE_1_RAD if paper else None),
        ("Table 2  velocity RMSE [rad/s], t in [2, 10] s", "ė", "rmse_velocity_rad_s", ".4e",
         PAPER_TABLE_2_RAD_S if paper else None),
        ("max |e| [rad], t in [2, 10] s", "e", "max_abs_error_after_2s_rad", ".3e", None),
        ("peak |τ| [N·m], t in [0, 0.1] s", "τ", "peak_torque_start_nm", ".2f", None),
        ("peak |τ| [N·m], t in [9.5, 9.6] s", "τ", "peak_torque_steady_nm", ".2f", None),
        ("chattering index: total variation of τ per second [N·m/s], t in [2, 10] s", "τ",
         "chattering_index_nm_per_s", ".4g", None),
        ("control energy ∫ τ_i² dt [N²·m²·s], t in [0, 10] s", "τ", "control_energy_n2m2s", ".4g", None),
    )
    for heading, symbol, key, fmt, paper_values in rows:
        lines += ["", heading, header("joint", f"{'paper (8)':>14s}" if paper_values else "")]
        for i in range(n):
            cells = "".join(f"{format(laws[name][key][i], fmt):>{width}s}" for name in names)
            extra = f"{paper_values[i]:>14.4e}" if paper_values else ""
            lines.append(f"  {symbol + str(i + 1):<10s}{cells}{extra}")
    lines += ["", "settling time [s] (every |e_i| < 1e-3 rad from then on)", header("")]
    settle = [laws[name]["settling_time_s"] for name in names]
    lines.append("  " + " " * 10 + "".join(f"{'never' if s is None else f'{s:.4f}':>{width}s}" for s in settle))
    lines.append("  wall [s]  " + "".join(f"{laws[name]['wall_time_s']:>{width}.2f}" for name in names))
    return "\n".join(lines)


def write_overlay_figures(tapes: dict, directory: Path, *, title: str = "") -> list[Path]:
    """compare_fig2_errors.png, compare_fig3_velocity_errors.png, compare_fig5_torques.png:
    every law on the same axes, Figures 2-3 with a [9.5, 9.6] s zoom, Figure 5 in [0, 0.1] s
    and [9.5, 9.6] s."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory.mkdir(parents=True, exist_ok=True)
    styles = ("-", ":", "--", "-.", (0, (5, 1, 1, 1)))
    n = next(iter(tapes.values())).e.shape[1]
    written = []

    def inside(t, window):
        return (t >= window[0] - _SLACK_S) & (t <= window[1] + _SLACK_S)

    def figure(signal: str, unit: str, name: str, heading: str, windows) -> None:
        columns = len(windows)
        fig, axes = plt.subplots(n, columns, figsize=(5.5 * columns, 1.9 * n + 1.0), squeeze=False)
        fig.suptitle(f"{title}  {heading}".strip())
        for law_index, (law, tape) in enumerate(tapes.items()):
            values = getattr(tape, signal)
            stride = max(1, tape.t.size // 5000)  # full-horizon panels: about 5000 points
            for i in range(n):
                for column, window in enumerate(windows):
                    ax = axes[i, column]
                    if window is None:
                        t, v = tape.t[::stride], values[::stride, i]
                    else:
                        mask = inside(tape.t, window)
                        t, v = tape.t[mask], values[mask, i]
                        ax.set_xlim(*window)
                    ax.plot(t, v, lw=0.8, ls=styles[law_index % len(styles)], label=law,
                            drawstyle="steps-post" if signal == "tau" else "default")  # τ is held
        for i in range(n):
            axes[i, 0].set_ylabel(f"joint {i + 1} [{unit}]")
            for column in range(columns):
                axes[i, column].grid(alpha=0.3)
        for column in range(columns):
            axes[-1, column].set_xlabel("t [s]")
        axes[0, -1].legend(loc="upper right", fontsize=7)
        fig.tight_layout()
        path = directory / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    figure("e", "rad", "compare_fig2_errors.png", "Fig. 2: tracking errors e (right: [9.5, 9.6] s)",
           (None, STEADY_WINDOW_S))
    figure("e_dot", "rad/s", "compare_fig3_velocity_errors.png",
           "Fig. 3: velocity errors ė (right: [9.5, 9.6] s)", (None, STEADY_WINDOW_S))
    figure("tau", "N·m", "compare_fig5_torques.png", "Fig. 5: input torques τ (left: [0, 0.1] s, right: [9.5, 9.6] s)",
           (START_WINDOW_S, STEADY_WINDOW_S))
    return written
