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
