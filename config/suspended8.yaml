# A suspended 3R3T robot with eight cables, in the layout of large suspended robots:
# every anchor is about 5.5 m high, two pulleys at each corner of a 15 m x 11 m rectangle
# (the upper one 5.875 m high and 0.15 m further out, the lower one 5.125 m high), and the
# platform is a 1 m cube whose four top corners hang from the upper pulleys and four bottom
# corners from the lower ones.  Its wrench-closure workspace is a thin slab (about 0.25 m) around
# the pulleys' height, where the top of the platform rises above the upper pulleys; below it the
# robot relies on gravity (see the wrench-feasible workspace).  Metres.
name: suspended8
motion_pattern: 3R3T
cables:
  - {a: [7.5, 5.5, 5.125], b: [0.5, 0.5, -0.5]}
  - {a: [7.65, 5.5, 5.875], b: [0.5, 0.5, 0.5]}
  - {a: [-7.5, 5.5, 5.125], b: [-0.5, 0.5, -0.5]}
  - {a: [-7.65, 5.5, 5.875], b: [-0.5, 0.5, 0.5]}
  - {a: [-7.5, -5.5, 5.125], b: [-0.5, -0.5, -0.5]}
  - {a: [-7.65, -5.5, 5.875], b: [-0.5, -0.5, 0.5]}
  - {a: [7.5, -5.5, 5.125], b: [0.5, -0.5, -0.5]}
  - {a: [7.65, -5.5, 5.875], b: [0.5, -0.5, 0.5]}
# Wrench-feasible workspace: a 100 kg platform (centre of mass at its centre) hanging in cables
# that hold 100 N to 10000 N each, standard gravity (the default).
forces: {min: 100.0, max: 10000.0}
platform: {mass: 100.0, center_of_mass: [0.0, 0.0, 0.0]}
bounds: {min: [-7.65, -5.5, 0.0], max: [7.65, 5.5, 5.875]}   # the floor and the pulleys' box
