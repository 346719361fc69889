# Robotiq FT 300, in the xy plane (force.x, force.y, torque.z).
# Output steps: 0.01 N on forces, 0.001 N*m on torques, at 100 Hz.
# Source: Robotiq FT 300 force torque sensor, specifications and instruction
#   manual (https://robotiq.com/products/ft-300-force-torque-sensor).
#
# epsilon is the half-width of the box each true value lies in. The output
# step is only a lower bound: the FT 300's noise is several times larger, and
# epsilon must cover noise and drift as well as the step. Measure them with
# `contact_state_tune estimate` on a no-contact recording before relying on these.
/**:
  ros__parameters:
    epsilon:
      fx: 0.01     # N
      fy: 0.01     # N
      tau: 0.001   # N*m
    plane: xy
