# Parameters of cdpr_workspace_node, every one with its default (the table is
# cdpr_workspace/ros/parameters.py; test/ros/test_params_file.py keeps both equal).
# Use: cdpr-workspace-node --ros-args --params-file config/node_params.yaml
#  or: ros2 launch cdpr_workspace cdpr_workspace.launch.py params_file:=<copy of this file>
cdpr_workspace_node:
  ros__parameters:
    # Robot YAML file; empty = the bundled ipanema1.yaml; changing it at run time swaps the robot.
    robot_file: ""
    # Hull centre [x, y(, z)] in metres; [0.0] (one value) = automatic.
    center: [0.0]
    # Octahedron subdivisions of the hull. Range [0, 6].
    subdivisions: 4
    # Kind of workspace: 'closure' (wrench closure) or 'feasible' (wrench feasibility: cable force limits, weight and wrench set; needs `forces` in the robot file). One of closure, feasible.
    workspace: "closure"
    # Frame of the anchors and of every output; poses in another frame are dropped.
    frame_id: "world"
    # Hull mesh colour, three values in [0, 1].
    mesh_rgb: [0.2, 0.6, 1.0]
    # Hull mesh opacity. Range [0, 1].
    mesh_alpha: 0.4
    # Rate of workspace_distance in timer mode. Range [1, 5000].
    control_rate_hz: 500.0
    # Republish the hull this often (s) for volatile subscribers such as RViz's default; 0 = only on change. Range
    # [0, 3600].
    hull_republish_s: 1.0
    # 'timer': at control_rate_hz from the newest pose; 'on_pose': answer every pose as it arrives (no control
    # timer). One of: timer, on_pose.
    publish_mode: "timer"
    # How a new orientation's model is built: 'thread' or 'process': by a worker thread or process while the old
    # model answers (flagged stale) until the swap; 'inline': before answering. One of: thread, process, inline.
    # Read at start-up only.
    recompute: "thread"
    # Recompute the model when the orientation moved more than this. Range [0, 0.5].
    orientation_tolerance_rad: 0.001
    # The node clock, or the stamps of two poses in a row, going back by more than this (s) restart the out-of-order
    # guard (bag loop, simulation reset). Range [0, 1e+06].
    jump_back_s: 1.0
    # An answer to a pose older than this (node clock) is stale. Range [0, 3600].
    pose_timeout_s: 0.1
    # At most this many hull publications per second on change. Range [0.01, 100].
    hull_max_rate_hz: 5.0
    # Keep-last depth of the platform_pose subscription (best effort); 0 = by the start-up publish_mode: 100 for
    # on_pose (every pose answered through scheduling stalls), 10 for timer (the newest pose, not a backlog). Range
    # [0, 1000]. Read at start-up only.
    pose_queue_depth: 0
    # Which rclpy executor spins the node: 'events' (rclpy's experimental EventsExecutor: about half the CPU per
    # message of the other) or 'single_threaded' (rclpy's SingleThreadedExecutor, which rebuilds its wait set in
    # Python at every spin). One of: single_threaded, events. Read at start-up only.
    executor: "events"
    # 0: normal scheduling; 1 to 99: every thread of the node SCHED_FIFO at this priority, so other work on the
    # machine cannot delay the answers. Range [0, 99]. Read at start-up only.
    realtime_priority: 0
