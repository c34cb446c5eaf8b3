# WireX's default IPAnema 1 design (the public reference of issue 13): eight cables, a frame of
# 4 m x 3 m x 2 m centred on the origin with z in [0, 2], and a 0.12 m x 0.12 m square platform
# whose four corners each carry a top cable (to the frame corner above it) and a bottom cable
# (to the frame corner below it).  Cable forces 1 N to 10 N, no load (massless platform).
# WireX's sufficient-only closed-form force distribution gives 5.7314 m^3 at 3 subdivisions
# from centre (0, 0, 1); the exact wrench-feasible workspace contains that region.  Metres.
name: ipanema1_wirex8
motion_pattern: 3R3T
cables:
  - {a: [-2.0, 1.5, 2.0], b: [-0.06, 0.06, 0.0]}
  - {a: [2.0, 1.5, 2.0], b: [0.06, 0.06, 0.0]}
  - {a: [2.0, -1.5, 2.0], b: [0.06, -0.06, 0.0]}
  - {a: [-2.0, -1.5, 2.0], b: [-0.06, -0.06, 0.0]}
  - {a: [-2.0, 1.5, 0.0], b: [-0.06, 0.06, 0.0]}
  - {a: [2.0, 1.5, 0.0], b: [0.06, 0.06, 0.0]}
  - {a: [2.0, -1.5, 0.0], b: [0.06, -0.06, 0.0]}
  - {a: [-2.0, -1.5, 0.0], b: [-0.06, -0.06, 0.0]}
forces: {min: 1.0, max: 10.0}
platform: {mass: 0.0}
