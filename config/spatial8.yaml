# A spatial 3R3T robot with eight cables (redundancy 2): anchors at the
# corners of a 4 m x 3 m x 2.5 m frame, platform points at the corners of a
# 0.3 m x 0.2 m x 0.15 m platform.  Cables from the lower frame corners go to
# the upper platform corners and vice versa, crossed in x (the layout of
# large spatial cable robots; it keeps a large workspace when the platform
# turns).  Metres.
name: spatial8
motion_pattern: 3R3T
cables:
  - {a: [0.0, 0.0, 0.0], b: [0.15, -0.1, 0.075]}
  - {a: [4.0, 0.0, 0.0], b: [-0.15, -0.1, 0.075]}
  - {a: [4.0, 3.0, 0.0], b: [-0.15, 0.1, 0.075]}
  - {a: [0.0, 3.0, 0.0], b: [0.15, 0.1, 0.075]}
  - {a: [0.0, 0.0, 2.5], b: [0.15, -0.1, -0.075]}
  - {a: [4.0, 0.0, 2.5], b: [-0.15, -0.1, -0.075]}
  - {a: [4.0, 3.0, 2.5], b: [-0.15, 0.1, -0.075]}
  - {a: [0.0, 3.0, 2.5], b: [0.15, 0.1, -0.075]}
# Wrench-feasible workspace: cable forces 10 N to 1000 N, a 10 kg platform (centre of mass at
# the platform origin), standard gravity (the default), clipped to the frame (the floor at z = 0).
forces: {min: 10.0, max: 1000.0}
platform: {mass: 10.0, center_of_mass: [0.0, 0.0, 0.0]}
bounds: {min: [0.0, 0.0, 0.0], max: [4.0, 3.0, 2.5]}
