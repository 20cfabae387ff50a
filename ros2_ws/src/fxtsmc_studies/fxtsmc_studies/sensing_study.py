"""`fxtsmc compare --scenario NAME --sensing [--json]`: every switching variant of the paper's law
under realistic sensing (issue 19; docs/sensing.md).

Each variant of `sampled_law.SWITCHING_VARIANTS` runs in-process at --control-rate /
--physics-rate (1 kHz / 10 kHz by default) under each of SENSING_CONDITIONS:

    ideal              exact q and q̇, as every other table of the suite
    encoder            q quantised by an encoder of ENCODER_COUNTS_PER_REV counts (Δ = 6.0e-6 rad),
                       the plant's q̇ (the quantisation alone)
    encoder+fd100      that q, and q̇ estimated from it by filtered differences, f_c = 100 Hz
    encoder+fd250      the same at f_c = 250 Hz (the controller's default)
    friction           exact sensing, Coulomb friction of FRICTION_OF_EFFORT_LIMIT of each effort limit
    encoder+fd250+friction   all of it: what a joint with an encoder and a gearbox gives

Reported per variant and condition: the position RMSE per joint over [2, 10] s of the true error
(q − q_d, not the encoder's), the settling time (every |e_i| < 1e-3 rad from then on), the
chattering index (compare.chattering_index, max over joints) and, where q̇ is estimated, the RMS
of the estimate's error q̇_sensed − q̇ over the same window.
"""

from __future__ import annotations

import time

import numpy as np

from fxtsmc_controller.laws import PAPER_LAW, law_for_robot
from fxtsmc_controller.sampled_law import SWITCHING_VARIANTS, Switching
from fxtsmc_sim.metrics import RMSE_WINDOW_S, tape_metrics
from fxtsmc_studies.closed_loop import run_closed_loop
from fxtsmc_studies.compare import chattering_index

ENCODER_COUNTS_PER_REV = 2**20  # Δ = 2π/2^20 = 5.99e-6 rad
FRICTION_OF_EFFORT_LIMIT = 0.01  # F_c,i = 1 % of the effort limit: 10, 8, 5 N·m for arm3
FILTERS_HZ = (100.0, 250.0)


def sensing_conditions(robot) -> dict[str, dict]:
    """{name: run_closed_loop's sensing keywords} for `robot` (its effort limits set F_c)."""
    friction = (FRICTION_OF_EFFORT_LIMIT * np.asarray(robot.effort_limits, dtype=float)).tolist()
    encoder = {"encoder_counts_per_rev": ENCODER_COUNTS_PER_REV}
    return {
        "ideal": {},
        "encoder": encoder,
        **{f"encoder+fd{f:g}": {**encoder, "velocity_filter_hz": f} for f in FILTERS_HZ},
        "friction": {"coulomb_friction": friction},
        f"encoder+fd{FILTERS_HZ[-1]:g}+friction": {**encoder, "velocity_filter_hz": FILTERS_HZ[-1],
                                                    "coulomb_friction": friction},
    }


def sensing_study(scenario, control_rate_hz: float, physics_rate_hz: float, variants=None) -> dict:
    """Every switching variant (default SWITCHING_VARIANTS) under every sensing condition; the
    result dictionary (the JSON of --json)."""
    conditions = sensing_conditions(scenario.robot)
    result = {"scenario": scenario.name, "control_rate_hz": control_rate_hz, "physics_rate_hz": physics_rate_hz,
              "encoder_counts_per_rev": ENCODER_COUNTS_PER_REV,
              "encoder_resolution_rad": 2 * np.pi / ENCODER_COUNTS_PER_REV, "conditions": conditions,
              "variants": {}}
    for variant in SWITCHING_VARIANTS if variants is None else variants:
        rows = result["variants"][variant] = {}
        for name, sensing in conditions.items():
            start = time.perf_counter()
            controller = law_for_robot(scenario.robot, PAPER_LAW,
                                       switching=Switching(variant, period_s=1.0 / control_rate_hz))
            tape = run_closed_loop(scenario=scenario, control_rate_hz=control_rate_hz,
                                   physics_rate_hz=physics_rate_hz, controller=controller, **sensing)
            metrics = tape_metrics(tape).as_dict()
            window = (tape.t >= RMSE_WINDOW_S[0] - 1e-9) & (tape.t <= RMSE_WINDOW_S[1] + 1e-9)
            velocity_error = tape.q_dot_sensed[window] - tape.q_dot[window]
            rows[name] = {"rmse_position_rad": metrics["rmse_position_rad"],
                          "settling_time_s": metrics["settling_time_s"],
                          "chattering_index_nm_per_s": chattering_index(tape.t, tape.tau),
                          "velocity_estimate_rms_error_rad_s": np.sqrt(np.mean(velocity_error ** 2, axis=0)).tolist(),
                          "wall_time_s": time.perf_counter() - start}
    return result


def sensing_table(result: dict, *, title: str) -> str:
    """One line per variant and condition: RMSE per joint, settling, chattering index, estimate error."""
    n = len(next(iter(next(iter(result["variants"].values())).values()))["rmse_position_rad"])
    width = max(len(name) for name in result["conditions"]) + 2
    variant_width = max(len("variant"), *(len(variant) for variant in result["variants"])) + 2
    lines = [title, "", f"position RMSE of the true error [rad] on [2, 10] s per joint; settling [s]; chattering "
             f"index [N·m/s], max over joints; RMS error of the q̇ given to the law [rad/s], max over joints"]
    lines.append(f"  {'variant':<{variant_width}s}{'sensing':<{width}s}" + "".join(f"{f'e{i + 1}':>10s}" for i in range(n))
                 + f"{'settles':>9s}{'TV/s':>10s}{'q̇ err':>10s}")
    for variant, rows in result["variants"].items():
        for name, row in rows.items():
            settle = row["settling_time_s"]
            lines.append(f"  {variant:<{variant_width}s}{name:<{width}s}" + "".join(f"{v:>10.2e}" for v in row["rmse_position_rad"])
                         + f"{'never' if settle is None else f'{settle:.3f}':>9s}"
                         + f"{max(row['chattering_index_nm_per_s']):>10.2e}"
                         + f"{max(row['velocity_estimate_rms_error_rad_s']):>10.2e}")
    return "\n".join(lines)
