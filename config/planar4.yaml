# A planar 1R2T robot with four cables: anchors at the corners of a 3 m x 2 m
# frame, platform points at the corners of a 0.3 m x 0.2 m platform, the
# cables crossed in x (each anchor joins the platform corner on the far side),
# which keeps the workspace large when the platform turns.  Metres.
name: planar4
motion_pattern: 1R2T
cables:
  - {a: [0.0, 0.0], b: [0.15, -0.1]}
  - {a: [3.0, 0.0], b: [-0.15, -0.1]}
  - {a: [3.0, 2.0], b: [-0.15, 0.1]}
  - {a: [0.0, 2.0], b: [0.15, 0.1]}
# Wrench-feasible workspace: cable forces 5 N to 500 N, a 2 kg platform in a vertical plane
# (gravity along -y; planar robots give gravity whenever the platform has a mass).
forces: {min: 5.0, max: 500.0}
platform: {mass: 2.0, center_of_mass: [0.0, 0.0]}
gravity: [0.0, -9.81]
bounds: {min: [0.0, 0.0], max: [3.0, 2.0]}   # the frame: below it the platform would hang
