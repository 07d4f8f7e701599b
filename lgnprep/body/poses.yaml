# The pose library: 7 named poses of the anny body.
# Each pose maps an anny bone label to a rotation vector in degrees, in anny's "local-ref"
# parameterization (the bone's reference frame). Measured effects on the anny rig:
#   upperarm01.L: y -47 lifts the arm from the rest A-pose (47 deg below horizontal) to
#                 horizontal; upperarm01.R: y +47 does the same on the right.
#   upperarm01.*: x < 0 swings the arm forward.
#   upperleg01.*: x < 0 flexes the hip (leg forward); lowerleg01.*: x > 0 bends the knee.
#   spine0*:      z turns the torso about the vertical axis.
#   lowerarm01.*: x < 0 bends the elbow.
rest: {}
t_pose:
  upperarm01.L: [0, -47, 0]
  upperarm01.R: [0, 47, 0]
arms_forward:
  upperarm01.L: [-65, -15, 0]
  upperarm01.R: [-65, 15, 0]
walk:
  upperleg01.L: [-25, 0, 0]
  lowerleg01.L: [10, 0, 0]
  upperleg01.R: [15, 0, 0]
  lowerleg01.R: [25, 0, 0]
  upperarm01.L: [15, 0, 0]
  upperarm01.R: [-15, 0, 0]
knee_bent:
  upperleg01.L: [-50, 0, 0]
  lowerleg01.L: [70, 0, 0]
elbows_bent:
  upperarm01.L: [10, -12, 0]
  upperarm01.R: [10, 12, 0]
  lowerarm01.L: [-70, 0, 0]
  lowerarm01.R: [-70, 0, 0]
turn:
  spine03: [0, 0, 12]
  spine01: [0, 0, 10]
