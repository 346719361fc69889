# ATI Nano17, calibration SI-12-0.12, in the xy plane (force.x, force.y, torque.z).
# Resolution: Fx, Fy 1/320 N; Tz 1/64 N*mm.
# Source: ATI Industrial Automation, Nano17 F/T sensor specifications
#   (https://www.ati-ia.com/products/ft/ft_models.aspx?id=Nano17), calibration SI-12-0.12.
#   Check against your sensor's calibration certificate.
#
# epsilon is the half-width of the box each true value lies in. The datasheet
# resolution is only a lower bound: epsilon must also cover the sensor's noise
# and its drift (temperature, bias) over a task. At this resolution, noise
# dominates in practice.
/**:
  ros__parameters:
    epsilon:
      fx: 0.003125      # N   (1/320 N)
      fy: 0.003125      # N   (1/320 N)
      tau: 0.000015625  # N*m (1/64 N*mm)
    plane: xy
