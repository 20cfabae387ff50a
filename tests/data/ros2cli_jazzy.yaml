# Jazzy's ros2cli (ros2cli 0.32.2 rosidl_runtime_py 0.13.1, from source, branch jazzy), recorded by
#   ROS_DOMAIN_ID=152 python tests/ros2cli_jazzy.py --ros2 REAL_ROS2 --out tests/data/ros2cli_jazzy.yaml
# (tests/ros2cli_jazzy.py says how); each step is `ros2 ARGV` ({data}: tests/data), its daemon running.
# Re-recorded 2026-12-22 (the controller's stop_*/warn_* parameters); the three topic_hz steps kept from the
# first recording: this time the real `ros2 topic hz` exited 1 (a pybind11 conversion error) or 2 at
# its SIGINT, on a loaded machine, where the first recording's had exited 15.
steps:
- id: run_missing_package
  argv:
  - run
  - no_such_package
  - plant
  kind: exact
  exit: 1
  stdout: ''
  stderr: 'Package ''no_such_package'' not found

    '
- id: run_missing_executable
  argv:
  - run
  - fxtsmc_tools
  - no_such_executable
  kind: exact
  exit: 1
  stdout: ''
  stderr: 'No executable found

    '
- id: node_list
  argv:
  - node
  - list
  kind: listing
  exit: 0
  stdout: '/demo_node

    /fxtsmc_controller

    '
  stderr: ''
- id: node_list_count
  argv:
  - node
  - list
  - --count-nodes
  kind: listing
  exit: 0
  stdout: '2

    '
  stderr: ''
- id: param_get_double_array
  argv:
  - param
  - get
  - /demo_node
  - gains
  kind: exact
  exit: 0
  stdout: 'Double values are: [300.0, 100.0, 35.0]

    '
  stderr: ''
- id: param_get_integer
  argv:
  - param
  - get
  - /demo_node
  - count
  kind: exact
  exit: 0
  stdout: 'Integer value is: 3

    '
  stderr: ''
- id: param_get_string
  argv:
  - param
  - get
  - /demo_node
  - robot_name
  kind: exact
  exit: 0
  stdout: 'String value is: arm3

    '
  stderr: ''
- id: param_get_bool
  argv:
  - param
  - get
  - /demo_node
  - enabled
  kind: exact
  exit: 0
  stdout: 'Boolean value is: True

    '
  stderr: ''
- id: param_get_string_array
  argv:
  - param
  - get
  - /demo_node
  - joints
  kind: exact
  exit: 0
  stdout: 'String values are: [''j1'', ''j2'', ''j3'']

    '
  stderr: ''
- id: param_get_integer_array
  argv:
  - param
  - get
  - /demo_node
  - limits
  kind: exact
  exit: 0
  stdout: 'Integer values are: [10, 20]

    '
  stderr: ''
- id: param_get_hide_type
  argv:
  - param
  - get
  - /demo_node
  - gains
  - --hide-type
  kind: exact
  exit: 0
  stdout: '[300.0, 100.0, 35.0]

    '
  stderr: ''
- id: param_get_relative_name
  argv:
  - param
  - get
  - demo_node
  - count
  - --hide-type
  kind: exact
  exit: 0
  stdout: '3

    '
  stderr: ''
- id: param_get_double
  argv:
  - param
  - get
  - /fxtsmc_controller
  - control_period_s
  kind: exact
  exit: 0
  stdout: 'Double value is: 0.001

    '
  stderr: ''
- id: param_get_controller_gains
  argv:
  - param
  - get
  - /fxtsmc_controller
  - k_s
  kind: exact
  exit: 0
  stdout: 'Double values are: [200.0, 100.0, 35.0]

    '
  stderr: ''
- id: param_get_not_set
  argv:
  - param
  - get
  - /demo_node
  - no_such_parameter
  kind: exact
  exit: 1
  stdout: ''
  stderr: 'Parameter not set

    '
- id: param_get_missing_node
  argv:
  - param
  - get
  - /no_such_node
  - gains
  - --timeout
  - '1'
  kind: exact
  exit: 1
  stdout: ''
  stderr: 'Node not found

    '
- id: param_list_node
  argv:
  - param
  - list
  - /demo_node
  kind: exact
  exit: 0
  stdout: "  count\n  enabled\n  gains\n  joints\n  limits\n  robot_name\n  start_type_description_service\n\
    \  use_sim_time\n"
  stderr: ''
- id: param_list_types
  argv:
  - param
  - list
  - /demo_node
  - --param-type
  kind: exact
  exit: 0
  stdout: "  count (type: integer)\n  enabled (type: boolean)\n  gains (type: double array)\n  joints\
    \ (type: string array)\n  limits (type: integer array)\n  robot_name (type: string)\n  start_type_description_service\
    \ (type: boolean)\n  use_sim_time (type: boolean)\n"
  stderr: ''
- id: param_list_prefixes
  argv:
  - param
  - list
  - /demo_node
  - --param-prefixes
  - g
  - co
  kind: exact
  exit: 0
  stdout: ''
  stderr: ''
- id: param_list_filter
  argv:
  - param
  - list
  - /demo_node
  - --filter
  - (g|co).*
  kind: exact
  exit: 0
  stdout: "  count\n  gains\n"
  stderr: ''
- id: param_list_all
  argv:
  - param
  - list
  kind: listing
  exit: 0
  stdout: "/demo_node:\n  count\n  enabled\n  gains\n  joints\n  limits\n  robot_name\n  start_type_description_service\n\
    \  use_sim_time\n/fxtsmc_controller:\n  boundary_width\n  control_period_s\n  inertia_bound\n  integral_gain\n\
    \  joints\n  k_e\n  k_poly\n  k_s\n  k_v\n  lambda_diag\n  lambda_e\n  lambda_s\n  law\n  start_type_description_service\n\
    \  stop_error_rad\n  stop_hold\n  stop_k_max\n  stop_torque_rate\n  switching\n  torque_limit\n  use_sim_time\n\
    \  velocity_filter_hz\n  velocity_source\n  warn_error_fraction\n  warn_rms_e_rad\n  warn_rms_rise\n"
  stderr: ''
- id: param_describe
  argv:
  - param
  - describe
  - /demo_node
  - gains
  - robot_name
  - count
  kind: exact
  exit: 0
  stdout: "Parameter name: gains\n  Type: double array\n  Description: demo gains\n  Constraints:\n  \
    \  Min value: 0.0\n    Max value: 1000.0\nParameter name: robot_name\n  Type: string\n  Constraints:\n\
    \    Read only: true\nParameter name: count\n  Type: integer\n  Constraints:\n"
  stderr: ''
- id: param_describe_controller
  argv:
  - param
  - describe
  - /fxtsmc_controller
  - k_s
  - switching
  kind: exact
  exit: 0
  stdout: "Parameter name: k_s\n  Type: double array\n  Description: diagonal of K_s in the law (8)\n\
    \  Constraints:\n    Additional constraints: every entry in [0, inf]; units N·m\nParameter name: switching\n\
    \  Type: string\n  Description: sampling of the switching term of (8): explicit | boundary_layer |\
    \ implicit | implicit_integral\n  Constraints:\n"
  stderr: ''
- id: param_dump
  argv:
  - param
  - dump
  - /demo_node
  kind: exact
  exit: 0
  stdout: "/demo_node:\n  ros__parameters:\n    count: 3\n    enabled: true\n    gains:\n    - 300.0\n\
    \    - 100.0\n    - 35.0\n    joints:\n    - j1\n    - j2\n    - j3\n    limits:\n    - 10\n    -\
    \ 20\n    robot_name: arm3\n    start_type_description_service: true\n    use_sim_time: false\n\n"
  stderr: ''
- id: param_dump_controller
  argv:
  - param
  - dump
  - /fxtsmc_controller
  kind: exact
  exit: 0
  stdout: "/fxtsmc_controller:\n  ros__parameters:\n    boundary_width: 0.05\n    control_period_s: 0.001\n\
    \    inertia_bound:\n    - 0.0865\n    - 0.4\n    - 0.16\n    integral_gain:\n    - 0.005006\n   \
    \ - 0.04423\n    - 0.07921\n    joints:\n    - joint1\n    - joint2\n    - joint3\n    k_e:\n    -\
    \ 150.0\n    - 150.0\n    - 150.0\n    k_poly:\n    - 1.0\n    - 1.0\n    - 1.0\n    - 1.0\n    -\
    \ 1.0\n    - 1.0\n    - 1.0\n    - 1.0\n    k_s:\n    - 200.0\n    - 100.0\n    - 35.0\n    k_v:\n\
    \    - 150.0\n    - 30.0\n    - 10.0\n    lambda_diag:\n    - 100.0\n    - 100.0\n    - 100.0\n  \
    \  lambda_e:\n    - 3.0\n    - 3.0\n    - 3.0\n    lambda_s:\n    - 2.0\n    - 2.0\n    - 2.0\n  \
    \  law: fxtsmc\n    start_type_description_service: true\n    stop_error_rad:\n    - 0.0\n    stop_hold:\
    \ brake\n    stop_k_max: 0.0\n    stop_torque_rate:\n    - .inf\n    switching: explicit\n    torque_limit:\n\
    \    - 1000.0\n    - 800.0\n    - 500.0\n    use_sim_time: false\n    velocity_filter_hz: 250.0\n\
    \    velocity_source: measured\n    warn_error_fraction: 0.2\n    warn_rms_e_rad: 0.05\n    warn_rms_rise:\
    \ 10.0\n\n"
  stderr: ''
- id: param_set
  argv:
  - param
  - set
  - /demo_node
  - gains
  - '[1.0, 2.0]'
  kind: exact
  exit: 0
  stdout: 'Set parameter successful

    '
  stderr: ''
- id: param_get_after_set
  argv:
  - param
  - get
  - /demo_node
  - gains
  kind: exact
  exit: 0
  stdout: 'Double values are: [1.0, 2.0]

    '
  stderr: ''
- id: param_set_refused
  argv:
  - param
  - set
  - /demo_node
  - gains
  - '[-1.0, 2.0]'
  kind: exact
  exit: 0
  stdout: ''
  stderr: 'Setting parameter failed: gains must be non-negative

    '
- id: param_set_read_only
  argv:
  - param
  - set
  - /demo_node
  - robot_name
  - other
  kind: exact
  exit: 0
  stdout: ''
  stderr: 'Setting parameter failed: Trying to set a read-only parameter: robot_name.

    '
- id: param_set_wrong_type
  argv:
  - param
  - set
  - /demo_node
  - gains
  - '[1, 2]'
  kind: exact
  exit: 0
  stdout: ''
  stderr: 'Setting parameter failed: Wrong parameter type, expected ''Type.DOUBLE_ARRAY'' got ''Type.INTEGER_ARRAY''

    '
- id: param_set_pairs
  argv:
  - param
  - set
  - /demo_node
  - gains
  - '[5.0]'
  - count
  - '8'
  kind: exact
  exit: 2
  stdout: ''
  stderr: "usage: ros2 [-h] [--use-python-default-buffering]\n            Call `ros2 <command> -h` for\
    \ more detailed usage. ...\nros2: error: unrecognized arguments: count 8\n"
- id: param_set_odd
  argv:
  - param
  - set
  - /demo_node
  - gains
  kind: exact
  exit: 2
  stdout: ''
  stderr: "usage: ros2 param set [-h] [--spin-time SPIN_TIME] [-s] [--no-daemon]\n                   \
    \   [--include-hidden-nodes] [--timeout N]\n                      node_name parameter_name value\n\
    ros2 param set: error: the following arguments are required: value\n"
- id: param_set_controller
  argv:
  - param
  - set
  - /fxtsmc_controller
  - k_s
  - '[300.0, 100.0, 35.0]'
  kind: exact
  exit: 0
  stdout: 'Set parameter successful

    '
  stderr: ''
- id: param_set_controller_refused
  argv:
  - param
  - set
  - /fxtsmc_controller
  - k_s
  - '[-1.0, 100.0, 35.0]'
  kind: exact
  exit: 0
  stdout: ''
  stderr: 'Setting parameter failed: k_s: every entry must be >= 0, got [-1.0, 100.0, 35.0]

    '
- id: param_set_count
  argv:
  - param
  - set
  - /demo_node
  - count
  - '8'
  kind: exact
  exit: 0
  stdout: 'Set parameter successful

    '
  stderr: ''
- id: param_load_no_wildcard
  argv:
  - param
  - load
  - /demo_node
  - '{data}/ros2cli_demo_params.yaml'
  - --no-use-wildcard
  kind: exact
  exit: 0
  stdout: 'Set parameter gains successful

    '
  stderr: 'Set parameter robot_name failed: Trying to set a read-only parameter: robot_name.

    '
- id: param_get_after_no_wildcard
  argv:
  - param
  - get
  - /demo_node
  - count
  kind: exact
  exit: 0
  stdout: 'Integer value is: 8

    '
  stderr: ''
- id: param_load
  argv:
  - param
  - load
  - /demo_node
  - '{data}/ros2cli_demo_params.yaml'
  kind: exact
  exit: 0
  stdout: 'Set parameter count successful

    Set parameter gains successful

    '
  stderr: 'Set parameter robot_name failed: Trying to set a read-only parameter: robot_name.

    '
- id: param_get_after_load
  argv:
  - param
  - get
  - /demo_node
  - gains
  kind: exact
  exit: 0
  stdout: 'Double values are: [4.0, 2.0]

    '
  stderr: ''
- id: param_load_wildcard
  argv:
  - param
  - load
  - /demo_node
  - '{data}/ros2cli_demo_params.yaml'
  - --use-wildcard
  kind: exact
  exit: 2
  stdout: ''
  stderr: "usage: ros2 [-h] [--use-python-default-buffering]\n            Call `ros2 <command> -h` for\
    \ more detailed usage. ...\nros2: error: unrecognized arguments: --use-wildcard\n"
- id: param_get_after_wildcard
  argv:
  - param
  - get
  - /demo_node
  - count
  kind: exact
  exit: 0
  stdout: 'Integer value is: 11

    '
  stderr: ''
- id: topic_list
  argv:
  - topic
  - list
  kind: listing
  exit: 0
  stdout: '/demo

    /demo_array

    /demo_mixed

    /demo_pose

    /demo_state

    /diagnostics

    /effort_controller/commands

    /fxtsmc_controller/diagnostics

    /fxtsmc_plant/epoch

    /joint_states

    /parameter_events

    /reference

    /rosout

    '
  stderr: ''
- id: topic_list_types
  argv:
  - topic
  - list
  - -t
  kind: listing
  exit: 0
  stdout: '/demo [std_msgs/msg/Float64]

    /demo_array [std_msgs/msg/Float64MultiArray]

    /demo_mixed [std_msgs/msg/String]

    /demo_pose [geometry_msgs/msg/PoseWithCovariance]

    /demo_state [sensor_msgs/msg/JointState]

    /diagnostics [diagnostic_msgs/msg/DiagnosticArray]

    /effort_controller/commands [std_msgs/msg/Float64MultiArray]

    /fxtsmc_controller/diagnostics [std_msgs/msg/Float64MultiArray]

    /fxtsmc_plant/epoch [std_msgs/msg/UInt32]

    /joint_states [sensor_msgs/msg/JointState]

    /parameter_events [rcl_interfaces/msg/ParameterEvent]

    /reference [trajectory_msgs/msg/JointTrajectory]

    /rosout [rcl_interfaces/msg/Log]

    '
  stderr: ''
- id: topic_list_count
  argv:
  - topic
  - list
  - -c
  kind: listing
  exit: 0
  stdout: '13

    '
  stderr: ''
- id: topic_list_verbose
  argv:
  - topic
  - list
  - -v
  kind: listing
  exit: 0
  stdout: "Published topics:\n * /demo [std_msgs/msg/Float64] 1 publisher\n * /demo_array [std_msgs/msg/Float64MultiArray]\
    \ 1 publisher\n * /demo_mixed [std_msgs/msg/String] 2 publishers\n * /demo_pose [geometry_msgs/msg/PoseWithCovariance]\
    \ 1 publisher\n * /demo_state [sensor_msgs/msg/JointState] 1 publisher\n * /diagnostics [diagnostic_msgs/msg/DiagnosticArray]\
    \ 1 publisher\n * /effort_controller/commands [std_msgs/msg/Float64MultiArray] 1 publisher\n * /fxtsmc_controller/diagnostics\
    \ [std_msgs/msg/Float64MultiArray] 1 publisher\n * /parameter_events [rcl_interfaces/msg/ParameterEvent]\
    \ 3 publishers\n * /rosout [rcl_interfaces/msg/Log] 3 publishers\n\nSubscribed topics:\n * /fxtsmc_plant/epoch\
    \ [std_msgs/msg/UInt32] 1 subscriber\n * /joint_states [sensor_msgs/msg/JointState] 1 subscriber\n\
    \ * /reference [trajectory_msgs/msg/JointTrajectory] 1 subscriber\n\n"
  stderr: ''
- id: topic_echo
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  kind: exact
  exit: 0
  stdout: "header:\n  stamp:\n    sec: 12\n    nanosec: 500000000\n  frame_id: base\nname:\n- j1\n- j2\n\
    - j3\nposition:\n- 0.5\n- -1.0\n- 0.25\nvelocity: []\neffort:\n- 1.5\n- 0.0\n- -2.0\n---\n"
  stderr: ''
- id: topic_echo_type
  argv:
  - topic
  - echo
  - /demo_state
  - sensor_msgs/msg/JointState
  - --once
  kind: exact
  exit: 0
  stdout: "header:\n  stamp:\n    sec: 12\n    nanosec: 500000000\n  frame_id: base\nname:\n- j1\n- j2\n\
    - j3\nposition:\n- 0.5\n- -1.0\n- 0.25\nvelocity: []\neffort:\n- 1.5\n- 0.0\n- -2.0\n---\n"
  stderr: ''
- id: topic_echo_field_float64_sequence
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --field
  - position
  kind: exact
  exit: 0
  stdout: 'array(''d'', [0.5, -1.0, 0.25])

    ---

    '
  stderr: ''
- id: topic_echo_field_empty_sequence
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --field
  - velocity
  kind: exact
  exit: 0
  stdout: 'array(''d'')

    ---

    '
  stderr: ''
- id: topic_echo_field_strings
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --field
  - name
  kind: exact
  exit: 0
  stdout: '[''j1'', ''j2'', ''j3'']

    ---

    '
  stderr: ''
- id: topic_echo_field_message
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --field
  - header
  kind: exact
  exit: 0
  stdout: "stamp:\n  sec: 12\n  nanosec: 500000000\nframe_id: base\n---\n"
  stderr: ''
- id: topic_echo_field_integer
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --field
  - header.stamp.sec
  kind: exact
  exit: 0
  stdout: '12

    ---

    '
  stderr: ''
- id: topic_echo_field_string
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --field
  - header.frame_id
  kind: exact
  exit: 0
  stdout: 'base

    ---

    '
  stderr: ''
- id: topic_echo_csv
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --csv
  kind: exact
  exit: 0
  stdout: '12,500000000,base,j1,j2,j3,0.5,-1.0,0.25,,1.5,0.0,-2.0

    '
  stderr: ''
- id: topic_echo_flow_style
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --flow-style
  kind: exact
  exit: 0
  stdout: "header:\n  stamp:\n    sec: 12\n    nanosec: 500000000\n  frame_id: base\nname: [j1, j2, j3]\n\
    position: [0.5, -1.0, 0.25]\nvelocity: []\neffort: [1.5, 0.0, -2.0]\n---\n"
  stderr: ''
- id: topic_echo_truncate
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - -l
  - '2'
  kind: exact
  exit: 0
  stdout: "header:\n  stamp:\n    sec: 12\n    nanosec: 500000000\n  frame_id: ba...\nname:\n- j1\n- j2\n\
    - '...'\nposition:\n- 0.5\n- -1.0\n- '...'\nvelocity: []\neffort:\n- 1.5\n- 0.0\n- '...'\n---\n"
  stderr: ''
- id: topic_echo_nested_messages
  argv:
  - topic
  - echo
  - /demo_array
  - --once
  kind: exact
  exit: 0
  stdout: "layout:\n  dim:\n  - label: joints\n    size: 3\n    stride: 3\n  data_offset: 0\ndata:\n-\
    \ 1.0\n- 2.5\n- -3.0\n---\n"
  stderr: ''
- id: topic_echo_field_message_sequence
  argv:
  - topic
  - echo
  - /demo_array
  - --once
  - --field
  - layout.dim
  kind: exact
  exit: 0
  stdout: '[std_msgs.msg.MultiArrayDimension(label=''joints'', size=3, stride=3)]

    ---

    '
  stderr: ''
- id: topic_echo_field_nested_message
  argv:
  - topic
  - echo
  - /demo_array
  - --once
  - --field
  - layout
  kind: exact
  exit: 0
  stdout: "dim:\n- label: joints\n  size: 3\n  stride: 3\ndata_offset: 0\n---\n"
  stderr: ''
- id: topic_echo_field_data
  argv:
  - topic
  - echo
  - /demo_array
  - --once
  - --field
  - data
  kind: exact
  exit: 0
  stdout: 'array(''d'', [1.0, 2.5, -3.0])

    ---

    '
  stderr: ''
- id: topic_echo_array_csv
  argv:
  - topic
  - echo
  - /demo_array
  - --once
  - --csv
  kind: exact
  exit: 0
  stdout: 'joints,3,3,0,1.0,2.5,-3.0

    '
  stderr: ''
- id: topic_echo_no_arrays
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --no-arr
  kind: exact
  exit: 0
  stdout: "header:\n  stamp:\n    sec: 12\n    nanosec: 500000000\n  frame_id: base\nname: '<sequence\
    \ type: string, length: 3>'\nposition: '<sequence type: double, length: 3>'\nvelocity: '<sequence\
    \ type: double, length: 0>'\neffort: '<sequence type: double, length: 3>'\n---\n"
  stderr: ''
- id: topic_echo_no_strings
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --no-str
  kind: exact
  exit: 0
  stdout: "header:\n  stamp:\n    sec: 12\n    nanosec: 500000000\n  frame_id: '<string length: <4>>'\n\
    name:\n- '<string length: <2>>'\n- '<string length: <2>>'\n- '<string length: <2>>'\nposition:\n-\
    \ 0.5\n- -1.0\n- 0.25\nvelocity: []\neffort:\n- 1.5\n- 0.0\n- -2.0\n---\n"
  stderr: ''
- id: topic_echo_filter
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --field
  - header.stamp
  - --filter
  - m.sec == 12 and m.nanosec > 0
  kind: exact
  exit: 0
  stdout: 'sec: 12

    nanosec: 500000000

    ---

    '
  stderr: ''
- id: topic_echo_csv_truncate
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --csv
  - -l
  - '2'
  kind: exact
  exit: 0
  stdout: '12,500000000,ba...,j1,j2,...,0.5,-1.0,...,,1.5,0.0,...

    '
  stderr: ''
- id: topic_echo_csv_no_arrays
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --csv
  - --no-arr
  - --no-str
  kind: exact
  exit: 0
  stdout: '12,500000000,<string length: <4>>,<sequence type: string, length: 3>,<sequence type: double,
    length: 3>,<sequence type: double, length: 0>,<sequence type: double, length: 3>

    '
  stderr: ''
- id: topic_echo_fixed_array
  argv:
  - topic
  - echo
  - /demo_pose
  - --once
  - -l
  - '4'
  kind: exact
  exit: 0
  stdout: "pose:\n  position:\n    x: 1.25\n    y: 0.0\n    z: 0.0\n  orientation:\n    x: 0.0\n    y:\
    \ 0.0\n    z: 0.0\n    w: 1.0\ncovariance:\n- 0.0\n- 0.5\n- 1.0\n- 1.5\n- '...'\n---\n"
  stderr: ''
- id: topic_echo_fixed_array_no_arr
  argv:
  - topic
  - echo
  - /demo_pose
  - --once
  - --no-arr
  kind: exact
  exit: 0
  stdout: "pose:\n  position:\n    x: 1.25\n    y: 0.0\n    z: 0.0\n  orientation:\n    x: 0.0\n    y:\
    \ 0.0\n    z: 0.0\n    w: 1.0\ncovariance: '<array type: double[36]>'\n---\n"
  stderr: ''
- id: topic_echo_field_fixed_array
  argv:
  - topic
  - echo
  - /demo_pose
  - --once
  - --field
  - covariance
  kind: exact
  exit: 0
  stdout: "[ 0.   0.5  1.   1.5  2.   2.5  3.   3.5  4.   4.5  5.   5.5  6.   6.5\n  7.   7.5  8.   8.5\
    \  9.   9.5 10.  10.5 11.  11.5 12.  12.5 13.  13.5\n 14.  14.5 15.  15.5 16.  16.5 17.  17.5]\n---\n"
  stderr: ''
- id: topic_echo_nested_no_arr
  argv:
  - topic
  - echo
  - /demo_array
  - --once
  - --no-arr
  kind: exact
  exit: 0
  stdout: "layout:\n  dim: '<sequence type: std_msgs/msg/MultiArrayDimension, length: 1>'\n  data_offset:\
    \ 0\ndata: '<sequence type: double, length: 3>'\n---\n"
  stderr: ''
- id: topic_echo_raw
  argv:
  - topic
  - echo
  - /demo_array
  - --once
  - --raw
  kind: exact
  exit: 0
  stdout: 'b''\x00\x01\x00\x00\x01\x00\x00\x00\x07\x00\x00\x00joints\x00\x00\x03\x00\x00\x00\x03\x00\x00\x00\x00\x00\x00\x00\x03\x00\x00\x00\x00\x00\x00\x00\x00\x00\xf0?\x00\x00\x00\x00\x00\x00\x04@\x00\x00\x00\x00\x00\x00\x08\xc0''

    ---

    '
  stderr: ''
- id: topic_echo_qos
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --qos-reliability
  - reliable
  - --qos-depth
  - '5'
  - --field
  - header.frame_id
  kind: exact
  exit: 0
  stdout: 'base

    ---

    '
  stderr: ''
- id: topic_echo_mixed_qos
  argv:
  - topic
  - echo
  - /demo_mixed
  - --once
  - --field
  - data
  - --filter
  - m == 'best effort'
  kind: exact
  exit: 0
  stdout: 'Some, but not all, publishers are offering QoSReliabilityPolicy.RELIABLE. Falling back to QoSReliabilityPolicy.BEST_EFFORT
    as it will connect to all publishers

    best effort

    ---

    '
  stderr: ''
- id: topic_echo_invalid_field
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --field
  - nope
  kind: exact
  exit: 1
  stdout: ''
  stderr: 'Invalid field ''nope'': ''JointState'' object has no attribute ''nope''

    '
- id: topic_echo_empty_field
  argv:
  - topic
  - echo
  - /demo_state
  - --once
  - --field
  - .
  kind: exact
  exit: 1
  stdout: ''
  stderr: 'Invalid field value ''.''

    '
- id: topic_echo_invalid_type
  argv:
  - topic
  - echo
  - /demo_state
  - no_such_pkg/msg/Nothing
  - --once
  kind: exact
  exit: 1
  stdout: ''
  stderr: 'The passed message type is invalid

    '
- id: topic_echo_missing_topic
  argv:
  - topic
  - echo
  - /no_such_topic
  - --timeout
  - '1'
  kind: exact
  exit: 1
  stdout: 'WARNING: topic [/no_such_topic] does not appear to be published yet

    '
  stderr: 'Could not determine the type for the passed topic

    '
- id: topic_hz
  argv:
  - topic
  - hz
  - /demo
  kind: interrupted
  exit: 15
  stdout: "average rate: 50.014\n\tmin: 0.014s max: 0.025s std dev: 0.00161s window: 51\naverage rate:\
    \ 50.001\n\tmin: 0.014s max: 0.025s std dev: 0.00165s window: 101\n"
  stderr: ''
- id: topic_hz_window
  argv:
  - topic
  - hz
  - /demo
  - --window
  - '5'
  kind: interrupted
  exit: 15
  stdout: "average rate: 47.498\n\tmin: 0.019s max: 0.026s std dev: 0.00246s window: 5\naverage rate:\
    \ 49.969\n\tmin: 0.018s max: 0.023s std dev: 0.00159s window: 5\n"
  stderr: ''
- id: topic_hz_filter
  argv:
  - topic
  - hz
  - /demo
  - --filter
  - m.data > 0
  kind: interrupted
  exit: 15
  stdout: "WARNING: topic [/demo] does not appear to be published yet\naverage rate: 49.982\n\tmin: 0.017s\
    \ max: 0.023s std dev: 0.00142s window: 51\naverage rate: 50.000\n\tmin: 0.014s max: 0.025s std dev:\
    \ 0.00168s window: 102\n"
  stderr: ''
