"""The delay study (`fxtsmc compare --delay-study`): how much command latency each law tolerates.

The in-process loop with the command of each state taking effect d physics steps after the
state (run_closed_loop's command_delay_steps), as a free-running graph delays it: d = 0 (the
lockstep loop) to 2 control periods. For the paper's law in each sampling of its switching
term and for each comparison law (their exact model of arm3): position RMSE over [2, 10] s,
max |e| there, and whether the run diverged (max |e| > DIVERGED_RAD). The latency budget of a
free-running graph is the largest d every law it should run tracks at.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

# physics steps at 10 kHz: 0 to 2 control periods of 1 kHz
DELAYS_STEPS = (0, 2, 5, 7, 10, 15, 20)
CASES = (("fxtsmc", "explicit"), ("fxtsmc", "boundary_layer"), ("fxtsmc", "implicit"),
         ("computed_torque", None), ("boundary_layer_smc", None), ("ntsm", None))  # (law, switching)
DIVERGED_RAD = 0.1  # max |e| over the metric window past this: the run did not track


def case_name(law: str, switching: str | None) -> str:
    return law if switching is None else f"{law} ({switching})"


def delay_study(scenario, control_rate_hz: float = 1000.0, physics_rate_hz: float = 10000.0,
                delays=DELAYS_STEPS, cases=CASES) -> dict:
    """{"rows": [{law, switching, delay_steps, delay_periods, rmse_position_rad, max_abs_e_rad,
    diverged}], ...} for every case and delay (deterministic)."""
    from fxtsmc_controller.sampled_law import Switching
    from fxtsmc_sim.metrics import RMSE_WINDOW_S, in_window, rmse
    from fxtsmc_tools.cli import law_for_scenario
    from fxtsmc_tools.closed_loop import run_closed_loop

    substeps = round(physics_rate_hz / control_rate_hz)
    rows = []
    for law, variant in cases:
        switching = Switching(variant or "explicit", period_s=1.0 / control_rate_hz)
        for d in delays:
            with np.errstate(all="ignore"):  # a diverging run may overflow on its way
                tape = run_closed_loop(scenario=scenario, control_rate_hz=control_rate_hz,
                                       physics_rate_hz=physics_rate_hz, command_delay_steps=int(d),
                                       controller=law_for_scenario(law, scenario, switching))
                e = tape.e[in_window(tape.t, RMSE_WINDOW_S)]  # the paper's metric window, [2, 10] s
                error_rmse = rmse(e).tolist()
            max_abs_e = float(np.max(np.abs(e))) if np.all(np.isfinite(e)) else float("inf")
            rows.append({"law": law, "switching": variant, "delay_steps": int(d), "delay_periods": d / substeps,
                         "rmse_position_rad": error_rmse, "max_abs_e_rad": max_abs_e,
                         "diverged": not max_abs_e <= DIVERGED_RAD})
    return {"scenario": scenario.name, "control_rate_hz": control_rate_hz, "physics_rate_hz": physics_rate_hz,
            "diverged_rad": DIVERGED_RAD, "window_s": list(RMSE_WINDOW_S), "rows": rows}


def delay_table(result: dict, *, title: str) -> str:
    """One line per case: the largest joint RMSE at each delay, "diverged" where it did."""
    delays = sorted({row["delay_steps"] for row in result["rows"]})
    substeps = result["physics_rate_hz"] / result["control_rate_hz"]
    lines = [title, f"  max over joints of the position RMSE [rad] on t in [{result['window_s'][0]:g}, "
             f"{result['window_s'][1]:g}] s; delay in physics steps (control periods); diverged: max |e| > "
             f"{result['diverged_rad']:g} rad",
             f"  {'law':30s}" + "".join(f"{f'{d} ({d / substeps:g})':>12s}" for d in delays)]
    for law, variant in dict.fromkeys((row["law"], row["switching"]) for row in result["rows"]):
        cells = {row["delay_steps"]: row for row in result["rows"]
                 if (row["law"], row["switching"]) == (law, variant)}
        lines.append(f"  {case_name(law, variant):30s}" + "".join(
            f"{'diverged' if cells[d]['diverged'] else f'{max(cells[d]['rmse_position_rad']):.2e}':>12s}"
            for d in delays))
    return "\n".join(lines)


def write_delay_figure(result: dict, directory: Path) -> Path:
    """RMSE (max over joints) against the delay in control periods, one line per case; a
    diverged run drawn at the top of the axis with a cross."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory.mkdir(parents=True, exist_ok=True)
    figure, axis = plt.subplots(figsize=(7.0, 4.2))
    top = 1.0
    for law, variant in dict.fromkeys((row["law"], row["switching"]) for row in result["rows"]):
        rows = [row for row in result["rows"] if (row["law"], row["switching"]) == (law, variant)]
        x = [row["delay_periods"] for row in rows]
        y = [top if row["diverged"] else max(row["rmse_position_rad"]) for row in rows]
        line, = axis.semilogy(x, y, marker="o", label=case_name(law, variant))
        for xi, row in zip(x, rows):
            if row["diverged"]:
                axis.plot([xi], [top], marker="x", markersize=10, color=line.get_color())
    axis.set_xlabel("command delay [control periods]")
    axis.set_ylabel("position RMSE, max over joints [rad]")
    axis.set_title(f"{result['scenario']}: control {result['control_rate_hz']:g} Hz, physics "
                   f"{result['physics_rate_hz']:g} Hz (x: diverged)")
    axis.grid(True, which="both", alpha=0.3)
    axis.legend(fontsize=8)
    figure.tight_layout()
    path = directory / "delay_study.png"
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
