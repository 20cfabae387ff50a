# Test gains for pybullet_data's Franka Panda (franka_panda/panda.urdf, its seven arm joints),
# for the tests that run it through the graph and in process (tests/test_urdf_graph.py,
# tests/test_urdf_cli.py). They are config/iiwa7.yaml's hand-scaled gains of the paper's form on
# the Panda's joints, with its URDF effort limits (87 N·m, 12 N·m on the wrist) as the torque
# limit: the bit-for-bit equality of the lockstep graph and the in-process loop holds for any
# gains, so these are not tuned for the Panda and say nothing about how well it tracks (its wrist
# does not settle with them; `fxtsmc design --urdf FILE` proposes gains for a robot).
fxtsmc_controller:
  ros__parameters:
    joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
    lambda_diag: [100.0, 100.0, 100.0, 100.0, 200.0, 200.0, 200.0]
    k_e: [150.0, 150.0, 150.0, 150.0, 300.0, 300.0, 300.0]
    lambda_e: [3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0]
    lambda_s: [1.5, 1.5, 1.5, 1.5, 1.5, 1.5, 1.5]
    k_s: [20.0, 60.0, 8.0, 30.0, 1.5, 2.0, 0.5]
    k_v: [1.0e-3, 2.0e-3, 1.0e-4, 5.0e-4, 1.0e-5, 1.0e-5, 1.0e-6]
    k_poly: [0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01]
    torque_limit: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
    law: fxtsmc
    switching: explicit
    control_period_s: 0.001
    boundary_width: 0.05
    inertia_bound: [0.001, 0.001, 0.001, 0.001, 0.001, 0.001, 0.001]
    # Not tuned, they do not track: joints 5 and 7 swing by up to 1.08 and 1.28 rad in the 10 s
    # scenario, past the protective stop's rule (3 e(0) = 0.52 rad), which stops the graph at
    # t = 0.40 s (joint 5). The tests that run them compare floats with the in-process loop, so the
    # stop's bound is set to π rad here.
    stop_error_rad: [3.14159]
