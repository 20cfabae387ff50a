"""Text tables in the manner of the paper's Tables 1-2, from a metrics dictionary."""

from __future__ import annotations

from fxtsmc_sim.metrics import SETTLING_TOLERANCE_RAD

# Section 4, Tables 1-2, column "Control (8)": scenario (68) in Simulink, step <= 1e-4 s.
PAPER_TABLE_1_RAD = (8.9358e-8, 4.6283e-8, 9.2335e-8)
PAPER_TABLE_2_RAD_S = (3.3078e-5, 4.9426e-5, 8.4852e-5)


def metrics_table(metrics: dict, *, title: str, paper_columns: bool) -> str:
    """Tables 1-2 (RMSE of e and ė over [2, 10] s), peak torques and settling time (at the
    metrics' `settling_tolerance_rad`, 1e-3 rad where they name none)."""
    n = len(metrics["rmse_position_rad"])
    lines = [title]
    tables = (
        ("Table 1  position RMSE, t in [2, 10] s", "e", "[rad]", "rmse_position_rad", PAPER_TABLE_1_RAD),
        ("Table 2  velocity RMSE, t in [2, 10] s", "ė", "[rad/s]", "rmse_velocity_rad_s", PAPER_TABLE_2_RAD_S),
    )
    for heading, symbol, unit, key, paper_values in tables:
        lines += ["", heading, f"  {'joint':<8s}{symbol + ' ' + unit:<13s}" + ("paper (8)" if paper_columns else "")]
        for i, value in enumerate(metrics[key]):
            paper = f"{paper_values[i]:.4e}" if paper_columns and i < len(paper_values) else ""
            lines.append(f"  {symbol + str(i + 1):<8s}{value:<13.4e}{paper}".rstrip())
    lines.append("")
    lines.append("peak |τ| [N·m]      " + "".join(f"{'joint' + str(i + 1):>10s}" for i in range(n)))
    lines.append("  t in [0, 0.1] s   " + "".join(f"{v:10.2f}" for v in metrics["peak_torque_start_nm"]))
    lines.append("  t in [9.5, 9.6] s " + "".join(f"{v:10.2f}" for v in metrics["peak_torque_steady_nm"]))
    settle = metrics["settling_time_s"]
    settle_text = "never (still outside at the end)" if settle is None else f"{settle:.4f} s"
    tolerance = metrics.get("settling_tolerance_rad", SETTLING_TOLERANCE_RAD)
    lines.append(f"settling time (every |e_i| < {tolerance:g} rad from then on): {settle_text}")
    return "\n".join(lines)


def column_table(header: list[str], rows: list[list[str]]) -> str:
    """Rows of strings under a header, each column as wide as its widest cell, right-aligned
    but for the first."""
    widths = [max(len(cell) for cell in column) for column in zip(header, *rows)]
    return "\n".join("  ".join(cell.ljust(w) if i == 0 else cell.rjust(w) for i, (cell, w) in enumerate(zip(line, widths)))
                     for line in [header, *rows])
