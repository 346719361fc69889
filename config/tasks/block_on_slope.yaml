# A block (60 mm x 40 mm) held by the robot on a slope, pushed down the
# slope against a stop whose face leans back (it is not square to the
# slope).  Drawn in the block's frame, in which the slope is the floor:
# gravity does not enter the model, so only the parts' relative shapes
# matter.  Geometric form (docs/geometric.md): all 8 situations the parts
# allow.
#
# Task frame: the block's, origin O at its centre, x along the slope, y up
# from it.  The stop's face runs from (-0.03, -0.02) to (-0.036, 0.005).
#
#    ####  v3 +------------+ v2     moving (block): v0 (-0.03,-0.02), v1 (0.03,-0.02),
#     ###     |     O      |                        v2 (0.03, 0.02),  v3 (-0.03, 0.02)
#      ###    |            |        stop: its leaning face is edge 1
#       ## v0 +------------+ v1     slope: its top face (y = -0.02) is edge 2
#   ~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~
task: block_on_slope
frame_id: block
description: block on a slope against a leaning stop, 3 basic contacts, 8 situations
moving:
  polygon: [[-0.03, -0.02], [0.03, -0.02], [0.03, 0.02], [-0.03, 0.02]]
static:
  slope:
    polygon: [[-0.08, -0.06], [0.1, -0.06], [0.1, -0.02], [-0.08, -0.02]]
  stop:
    polygon: [[-0.08, -0.02], [-0.03, -0.02], [-0.036, 0.005], [-0.08, 0.005]]
uncertainty:
  position: 0.0015     # m, each axis
  orientation: 0.03    # rad
friction: 0.3
basic_contacts:
  v0_slope: {vertex: [moving, 0], edge: [slope, 2]}   # block vertex v0 on the slope
  v1_slope: {vertex: [moving, 1], edge: [slope, 2]}   # block vertex v1 on the slope
  v0_stop: {vertex: [moving, 0], edge: [stop, 1]}     # v0 against the stop's face
situations:
  free: []
  v0_on_slope: [v0_slope]
  v1_on_slope: [v1_slope]
  at_stop: [v0_stop]
  flat_on_slope: [v0_slope, v1_slope]
  v0_in_corner: [v0_slope, v0_stop]
  v1_slope_at_stop: [v1_slope, v0_stop]
  seated: [v0_slope, v1_slope, v0_stop]
