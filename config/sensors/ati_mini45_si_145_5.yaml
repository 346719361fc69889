# ATI Mini45, calibration SI-145-5, in the xy plane (force.x, force.y, torque.z).
# Resolution: Fx, Fy 1/16 N; Tz 1/1504 N*m.
# Source: ATI Industrial Automation, Mini45 F/T sensor specifications
#   (https://www.ati-ia.com/products/ft/ft_models.aspx?id=Mini45), calibration SI-145-5.
#   Check against your sensor's calibration certificate.
#
# epsilon is the half-width of the box each true value lies in. The datasheet
# resolution is only a lower bound: epsilon must also cover the sensor's noise
# and its drift (temperature, bias) over a task. Measure them with
# `contact_state_tune estimate` on a no-contact recording, or widen these values.
/**:
  ros__parameters:
    epsilon:
      fx: 0.0625      # N   (1/16 N)
      fy: 0.0625      # N   (1/16 N)
      tau: 0.000665   # N*m (1/1504 N*m)
    plane: xy
