# A rectangular block (80 mm x 60 mm) held by the robot and pushed down and
# to the left into a corner formed by the floor and a 20 mm high step.
# Geometric form: the basic contacts are derived from the polygons and the
# uncertainty (docs/geometric.md).  `contact_state_explicit` writes the
# equivalent explicit form (config/tasks/block_in_corner_explicit.yaml).
#
# Task frame: the block's, origin O at its centre, x right, y up.  The static
# parts are drawn where they are when the block is seated in the corner.
#
#   v4 +-----------+ v3      moving (block): v1 (-0.04,-0.03), v2 (0.04,-0.03),
#      |     O     |                         v3 (0.04, 0.03),  v4 (-0.04, 0.03)
#  T ->|           |         edges: 0 bottom, 1 right, 2 top, 3 left
#  ####|           |         step:  its vertical face is edge 1, its top face edge 2,
#  ####+-----------+ v2             and its top vertex T = (-0.04, -0.01) is vertex 2
#  ####v1 ~~~~~~~~~~~~~~~~   floor: its top face (y = -0.03) is edge 2
#
# Every situation below can happen: one pose within the bounds makes all its
# contacts hold at once without the parts overlapping (the loader checks it,
# and `contact_state_situations` lists the same 16 from the parts alone).  v1
# cannot reach the step's top face: that needs 7x these bounds.
task: block_in_corner
frame_id: block
description: block pushed into a floor-step corner, 4 basic contacts, 16 situations
moving:
  polygon: [[-0.04, -0.03], [0.04, -0.03], [0.04, 0.03], [-0.04, 0.03]]
static:
  floor:
    polygon: [[-0.04, -0.1], [0.2, -0.1], [0.2, -0.03], [-0.04, -0.03]]
  step:
    polygon: [[-0.2, -0.1], [-0.04, -0.1], [-0.04, -0.01], [-0.2, -0.01]]
uncertainty:
  position: 0.002      # m, each axis, of the static parts relative to the block
  orientation: 0.02    # rad
friction: 0.25
basic_contacts:
  v1_floor: {vertex: [moving, 0], edge: [floor, 2]}    # block vertex v1 on the floor
  v2_floor: {vertex: [moving, 1], edge: [floor, 2]}    # block vertex v2 on the floor
  v1_wall: {vertex: [moving, 0], edge: [step, 1]}      # v1 against the step's vertical face
  t_left: {vertex: [step, 2], edge: [moving, 3]}       # step top vertex T on the block's left edge
situations:
  free: []
  v1_on_floor: [v1_floor]
  v2_on_floor: [v2_floor]
  v1_on_wall: [v1_wall]
  left_edge_on_step_top: [t_left]
  bottom_on_floor: [v1_floor, v2_floor]
  v1_in_corner: [v1_floor, v1_wall]
  leaning_on_step: [v1_floor, t_left]
  v2_floor_v1_wall: [v2_floor, v1_wall]
  left_edge_on_wall: [v1_wall, t_left]
  tipped_on_v2_and_step: [v2_floor, t_left]
  bottom_flat_v1_wall: [v1_floor, v2_floor, v1_wall]
  bottom_flat_step_top: [v1_floor, v2_floor, t_left]
  corner_left_flush: [v1_floor, v1_wall, t_left]
  v2_floor_left_flush: [v2_floor, v1_wall, t_left]
  seated: [v1_floor, v2_floor, v1_wall, t_left]
