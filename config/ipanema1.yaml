# IPAnema 1 with seven cables, exactly as in Pott and Kraus, Table I.
# Frame anchors a_i in the robot frame, platform points b_i in the platform
# frame, metres.  All b_i lie on one line (two distinct points), so the
# rotation about that line is uncontrollable: the 6 x 7 structure matrix has
# rank 5 at every pose and every 6 x 6 minor vanishes identically.  The robot
# is therefore a 2R3T robot; its workspace uses the 5 x 5 minors of the
# structure matrix projected onto the complement of that rotation.
name: ipanema1
motion_pattern: 2R3T
cables:
  - {a: [0.0, 0.0, 0.0], b: [-0.125, 0.0, 0.0]}
  - {a: [4.0, 0.0, 0.0], b: [-0.125, 0.0, 0.0]}
  - {a: [4.0, 3.0, 0.0], b: [0.0, 0.25, 0.0]}
  - {a: [0.0, 3.0, 0.0], b: [0.0, 0.25, 0.0]}
  - {a: [0.0, 0.0, 2.0], b: [-0.125, 0.0, 0.0]}
  - {a: [4.0, 0.0, 2.0], b: [-0.125, 0.0, 0.0]}
  - {a: [2.0, 3.0, 2.0], b: [0.0, 0.25, 0.0]}
