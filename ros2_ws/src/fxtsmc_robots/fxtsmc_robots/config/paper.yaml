# The paper's simulation gains (Arteaga, Moulay & Defoort 2024, section 4), for
#   ros2 run fxtsmc_controller controller --ros-args --params-file config/paper.yaml
# Λ = 100 I, K_e = 150 I, λ_e = 3, λ_s = 2, K_s = diag(200, 100, 35), K_v = diag(150, 30, 10),
# every coefficient c0..c7 of k(t) = 1 (structure of b(t), eq. 15). torque_limit is left out:
# the controller saturates at arm3's URDF effort limits (1000, 800, 500 N·m), as the plant does.
fxtsmc_controller:
  ros__parameters:
    joints: [joint1, joint2, joint3]
    lambda_diag: [100.0, 100.0, 100.0]
    k_e: [150.0, 150.0, 150.0]
    lambda_e: [3.0, 3.0, 3.0]
    lambda_s: [2.0, 2.0, 2.0]
    k_s: [200.0, 100.0, 35.0]
    k_v: [150.0, 30.0, 10.0]
    k_poly: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    # The law and how its switching term is sampled (fxtsmc_controller/sampled_law.py): the
    # paper's law as printed. `fxtsmc bringup` sets control_period_s to 1 / --control-rate.
    law: fxtsmc
    switching: explicit
    control_period_s: 0.001
    boundary_width: 0.05
    # m̂ of the implicit variant, kg·m²: joint 1 is decoupled and m̂_1 = min_q H_11(q) = λ_h; m̂_2,
    # m̂_3 are 0.32 × min_q H_ii(q), so that λ_max(H(q)⁻¹ diag(m̂)) ≤ 1.45 < 2 over the joint
    # space (tests/test_sampled_law.py samples it; with the whole min H_ii it reaches 4.6).
    inertia_bound: [0.0865, 0.4, 0.16]
    # α of implicit_integral (dimensionless; integral time h/α): min_q m̂_i (H⁻¹)_ii / 4, the critically
    # damped (s, x) pair of the slowest mode (fxtsmc_controller/integral_analysis.py, docs/integral.md;
    # tests/test_integral_analysis.py recomputes it from 2000 samples, seed 0).
    integral_gain: [0.005006, 0.04423, 0.07921]
    # The q̇ the law uses (fxtsmc_controller/velocity_estimate.py): the joint state's; with an
    # encoder and no velocity sensor, filtered_difference at velocity_filter_hz (docs/sensing.md).
    velocity_source: measured
    velocity_filter_hz: 250.0
    # The protective stop (fxtsmc_controller/protective_stop.py, docs/reliability.md): past a bound
    # the controller brakes the arm, its status is ERROR, until ~/reset re-arms it. 0: the
    # rule (|e_i| bound: 3 × max|e(0)|, at least 0.25 rad; k bound: 100 × the largest torque limit).
    stop_error_rad: [0.0]
    stop_k_max: 0.0
    stop_torque_rate: [.inf]
    # What a tripped stop commands: brake (τ = −D q̇, D = inertia_bound / (20 control_period_s)) or torque_off.
    stop_hold: brake
    # The status's tracking warnings: WARN while the RMS of e over the last second is above
    # warn_rms_e_rad, or more than warn_rms_rise times the one a second before, or while some
    # |e_i| of the last second came past warn_error_fraction of its stop_error_rad bound.
    warn_rms_e_rad: 0.05
    warn_rms_rise: 10.0
    warn_error_fraction: 0.2
