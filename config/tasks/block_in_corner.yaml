# A rectangular block (80 mm x 60 mm) held by the robot and pushed down and
# to the left into a corner formed by the floor and a 20 mm high step.
# Everything is expressed in the block's frame: origin O at the block's
# centre, x to the right, y up.  Torque is about O: tau = x*fy - y*fx.
#
#   v4 +-----------+ v3        Block vertices: v1 (-0.04, -0.03), v2 (0.04, -0.03),
#      |     O     |                           v3 (0.04, 0.03),   v4 (-0.04, 0.03).
#  T ->|           |           Step: vertical face at x = -0.04 below its top
#   ###|           |           vertex T, nominally at (-0.04, -0.01) on the
#   ###+-----------+ v2        block's left edge; top face at y = -0.01.
#   ###v1 ~~~~~~~~~~~~~~ floor Floor: y = -0.03 at the nominal (seated) pose.
#
# Uncertainty: +-2 mm in position, which gives each vertex contact a 4 mm
# square region; the step's top vertex slides along the block's left edge
# (a segment region).  Friction 0.25 everywhere; static surface normals are
# known to +-0.02 rad in the block's frame (orientation uncertainty).
task: block_in_corner
frame_id: block
description: block pushed into a floor-step corner, 5 basic contacts, 19 situations
basic_contacts:
  v1_floor:        # block vertex v1 on the floor; force on the block points up
    region: [[-0.042, -0.032], [-0.038, -0.032], [-0.038, -0.028], [-0.042, -0.028]]
    normal: 1.5707963267948966
    friction: 0.25
    normal_uncertainty: 0.02
  v2_floor:        # block vertex v2 on the floor
    region: [[0.038, -0.032], [0.042, -0.032], [0.042, -0.028], [0.038, -0.028]]
    normal: 1.5707963267948966
    friction: 0.25
    normal_uncertainty: 0.02
  v1_wall:         # block vertex v1 against the step's vertical face; force points +x
    region: [[-0.042, -0.032], [-0.038, -0.032], [-0.038, -0.028], [-0.042, -0.028]]
    normal: 0.0
    friction: 0.25
    normal_uncertainty: 0.02
  t_left:          # step top vertex T on the block's left edge (edge-vertex contact)
    region: [[-0.04, -0.013], [-0.04, -0.007]]
    normal: 0.0
    friction: 0.25
  v1_step:         # block vertex v1 on the step's top face (the block over the step)
    region: [[-0.042, -0.032], [-0.038, -0.032], [-0.038, -0.028], [-0.042, -0.028]]
    normal: 1.5707963267948966
    friction: 0.25
    normal_uncertainty: 0.02
situations:
  free: []
  v1_on_floor: [v1_floor]
  v2_on_floor: [v2_floor]
  v1_on_wall: [v1_wall]
  left_edge_on_step_top: [t_left]
  v1_on_step: [v1_step]
  bottom_on_floor: [v1_floor, v2_floor]
  v1_in_corner: [v1_floor, v1_wall]
  leaning_on_step: [v1_floor, t_left]
  v2_floor_v1_wall: [v2_floor, v1_wall]
  left_edge_on_wall: [v1_wall, t_left]
  bridging_step: [v2_floor, v1_step]
  v1_on_step_corner: [v1_wall, v1_step]
  bottom_flat_v1_wall: [v1_floor, v2_floor, v1_wall]
  bottom_flat_step_top: [v1_floor, v2_floor, t_left]
  corner_left_flush: [v1_floor, v1_wall, t_left]
  v2_floor_left_flush: [v2_floor, v1_wall, t_left]
  bridging_step_corner: [v2_floor, v1_wall, v1_step]
  seated: [v1_floor, v2_floor, v1_wall, t_left]
