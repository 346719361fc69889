# A plain block pushed into a corner: a floor and a wall, no step.  For
# `contact_state_situations`, which lists every reachable basic contact and
# feasible situation from the parts alone (basic contacts are generated).
task: block_in_plain_corner
frame_id: block
moving:
  polygon: [[-0.04, -0.03], [0.04, -0.03], [0.04, 0.03], [-0.04, 0.03]]
static:
  floor:
    polygon: [[-0.04, -0.1], [0.2, -0.1], [0.2, -0.03], [-0.04, -0.03]]
  wall:
    polygon: [[-0.2, -0.1], [-0.04, -0.1], [-0.04, 0.1], [-0.2, 0.1]]
uncertainty:
  position: 0.002
  orientation: 0.02
friction: 0.25
