"""The suite's one set of helpers: tests import these, never another test module.

- waiting: wait_until (a condition, polled), spin_until (an rclpy executor spun until a condition);
- processes: terminate / stop_nodes (end processes), start_node (a node module as a process with
  its log), run_node / stop_node (a node through `ros2 run`, in its own process group);
- cli: FXTSMC (the command line of `fxtsmc`), fxtsmc (run it to the end), fxtsmc_process (start it);
- domains: fresh_domain_id (a ROS domain no other test process on this host uses);
- numbers: half_unit, assert_printed (a figure the docs print), refusal (a check's reason);
- graph: the three nodes driven by a probe (start/stop, warm-up, a lockstep run, a controller driver).
"""
