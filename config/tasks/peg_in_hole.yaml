# A rectangular peg (20 mm x 60 mm) held by the robot and inserted into a
# hole 1 mm wider than it, down to near its bottom.  Tilted, the peg jams
# in two-point contact: a bottom vertex on one wall, the opposite edge on the
# hole's opposite top corner.  Geometric form (docs/geometric.md): every
# situation with up to three contacts that the parts allow is listed (the
# loader checks each): 29, and free.
#
# Task frame: the peg's, origin O at its centre, x right, y up.  The static
# parts are drawn with the peg centred in the hole, 0.5 mm clear of each
# wall and of the bottom.
#
#        v3 +----+ v2           moving (peg): v0 (-0.01,-0.03), v1 (0.01,-0.03),
#           |    |                            v2 (0.01, 0.03),  v3 (-0.01, 0.03)
#           | O  |              edges: 0 bottom, 1 right, 2 top, 3 left
#   ####TL  |    |  TR####      left wall: its right face is edge 1, its top-right corner TL vertex 2
#   ####    |    |    ####      right wall: its left face is edge 3, its top-left corner TR vertex 3
#   ####    +----+    ####      bottom: its top face (y = -0.0305) is edge 2
#   ####  v0 ~~~~~ v1 ####
#   ######################
#
# Contacts: bl_wall / br_wall, a bottom vertex on its wall; tl_edge / tr_edge,
# a hole's top corner on the peg's side edge; bl_floor / br_floor, a bottom
# vertex on the bottom.  jam_left (bl_wall + tr_edge) and jam_right
# (br_wall + tl_edge) are the two-point jams.
task: peg_in_hole
frame_id: peg
description: tilted peg in a hole, 6 basic contacts, 30 situations (two-point jams)
moving:
  polygon: [[-0.01, -0.03], [0.01, -0.03], [0.01, 0.03], [-0.01, 0.03]]
static:
  left:
    polygon: [[-0.05, -0.05], [-0.0105, -0.05], [-0.0105, -0.01], [-0.05, -0.01]]
  right:
    polygon: [[0.0105, -0.05], [0.05, -0.05], [0.05, -0.01], [0.0105, -0.01]]
  bottom:
    polygon: [[-0.0105, -0.05], [0.0105, -0.05], [0.0105, -0.0305], [-0.0105, -0.0305]]
uncertainty:
  position: 0.001      # m, each axis, of the hole relative to the peg
  orientation: 0.06    # rad: enough tilt for the two-point jams (about 1 mm of clearance over 20 mm)
friction: 0.2
basic_contacts:
  bl_wall: {vertex: [moving, 0], edge: [left, 1]}      # peg vertex v0 on the left wall
  br_wall: {vertex: [moving, 1], edge: [right, 3]}     # peg vertex v1 on the right wall
  tl_edge: {vertex: [left, 2], edge: [moving, 3]}      # the hole's top-left corner on the peg's left edge
  tr_edge: {vertex: [right, 3], edge: [moving, 1]}     # the hole's top-right corner on the peg's right edge
  bl_floor: {vertex: [moving, 0], edge: [bottom, 2]}   # v0 on the bottom
  br_floor: {vertex: [moving, 1], edge: [bottom, 2]}   # v1 on the bottom
situations:
  free: []
  bl_wall: [bl_wall]
  tl_edge: [tl_edge]
  br_wall: [br_wall]
  tr_edge: [tr_edge]
  bl_floor: [bl_floor]
  br_floor: [br_floor]
  flush_left: [bl_wall, tl_edge]
  jam_left: [bl_wall, tr_edge]
  bl_wall+bl_floor: [bl_wall, bl_floor]
  bl_wall+br_floor: [bl_wall, br_floor]
  jam_right: [tl_edge, br_wall]
  tl_edge+bl_floor: [tl_edge, bl_floor]
  tl_edge+br_floor: [tl_edge, br_floor]
  flush_right: [br_wall, tr_edge]
  br_wall+bl_floor: [br_wall, bl_floor]
  br_wall+br_floor: [br_wall, br_floor]
  tr_edge+bl_floor: [tr_edge, bl_floor]
  tr_edge+br_floor: [tr_edge, br_floor]
  flat_bottom: [bl_floor, br_floor]
  bl_wall+tl_edge+bl_floor: [bl_wall, tl_edge, bl_floor]
  bl_wall+tl_edge+br_floor: [bl_wall, tl_edge, br_floor]
  jam_left_on_floor: [bl_wall, tr_edge, br_floor]
  bl_wall+bl_floor+br_floor: [bl_wall, bl_floor, br_floor]
  jam_right_on_floor: [tl_edge, br_wall, bl_floor]
  tl_edge+bl_floor+br_floor: [tl_edge, bl_floor, br_floor]
  br_wall+tr_edge+bl_floor: [br_wall, tr_edge, bl_floor]
  br_wall+tr_edge+br_floor: [br_wall, tr_edge, br_floor]
  br_wall+bl_floor+br_floor: [br_wall, bl_floor, br_floor]
  tr_edge+bl_floor+br_floor: [tr_edge, bl_floor, br_floor]
