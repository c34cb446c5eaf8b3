# The 7-cable benchmark robot of issue 5 (compared with WireX); metres.
# Identity orientation, hull centre (2, 1.5, 1).
name: r7
motion_pattern: 3R3T
cables:
  - {a: [0.0, 0.0, 0.0], b: [-0.15, -0.1, -0.05]}
  - {a: [4.0, 0.0, 0.0], b: [0.15, -0.1, -0.05]}
  - {a: [4.0, 3.0, 0.0], b: [0.15, 0.1, -0.05]}
  - {a: [0.0, 3.0, 0.0], b: [-0.15, 0.1, -0.05]}
  - {a: [0.0, 0.0, 2.0], b: [-0.15, -0.1, 0.05]}
  - {a: [4.0, 0.0, 2.0], b: [0.15, -0.1, 0.05]}
  - {a: [2.0, 3.0, 2.0], b: [0.0, 0.1, 0.05]}
