# Gains for the KUKA iiwa 7-DOF of pybullet_data (scenario iiwa7), for
#   ros2 run fxtsmc_controller controller --ros-args --params-file config/iiwa7.yaml
# The one place these numbers are written (fxtsmc_controller/robot_gains.py reads them and
# explains the choice): K_s scaled to each joint's inertia and gravity, tiny K_v on
# the light wrist, λ_s = 1.5, a stiffer surface (Λ = 200, K_e = 300) on joints 5-7, k(t) small.
# All meet Theorem 1's conditions on the gains (6), (10), positive definiteness, c0 > 0.
# torque_limit: the controller's saturation (N·m); the URDF's 300 N·m except on the wrist.
fxtsmc_controller:
  ros__parameters:
    joints: [lbr_iiwa_joint_1, lbr_iiwa_joint_2, lbr_iiwa_joint_3, lbr_iiwa_joint_4, lbr_iiwa_joint_5,
             lbr_iiwa_joint_6, lbr_iiwa_joint_7]
    lambda_diag: [100.0, 100.0, 100.0, 100.0, 200.0, 200.0, 200.0]
    k_e: [150.0, 150.0, 150.0, 150.0, 300.0, 300.0, 300.0]
    lambda_e: [3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0]
    lambda_s: [1.5, 1.5, 1.5, 1.5, 1.5, 1.5, 1.5]
    k_s: [20.0, 60.0, 8.0, 30.0, 1.5, 2.0, 0.5]
    k_v: [1.0e-3, 2.0e-3, 1.0e-4, 5.0e-4, 1.0e-5, 1.0e-5, 1.0e-6]
    k_poly: [0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01]
    torque_limit: [300.0, 300.0, 300.0, 300.0, 20.0, 20.0, 2.0]
    # The law and its sampling (fxtsmc_controller/sampled_law.py): the paper's law as printed.
    # inertia_bound: λ_h of the iiwa for every joint (fxtsmc robot --robot iiwa7).
    law: fxtsmc
    switching: explicit
    control_period_s: 0.001
    boundary_width: 0.05
    inertia_bound: [0.00089, 0.00089, 0.00089, 0.00089, 0.00089, 0.00089, 0.00089]
    # α of implicit_integral: min_q m̂_i (H⁻¹)_ii / 4 (fxtsmc_controller/integral_analysis.py).
    integral_gain: [7.387e-05, 6.665e-05, 0.0004283, 0.0004351, 0.01531, 0.02541, 0.2226]
