# The corner task with an ATI Mini45 mounted at the block's centre, axes aligned.
# Run:  contact_state_estimator --ros-args --params-file config/params/block_in_corner_mini45.yaml
# (or `ros2 run contact_state_estimator contact_state_estimator --ros-args --params-file ...`).
# A relative task_file is looked up in the working directory, then in the
# installed share/contact_state_estimator/config/tasks.
/**:
  ros__parameters:
    task_file: block_in_corner.yaml
    epsilon:
      fx: 0.0625
      fy: 0.0625
      tau: 0.000665
    sensor_pose: [0.0, 0.0, 0.0]   # x, y (m), yaw (rad) of the sensor frame in the block frame
    reaction_sign: 1
    plane: xy
    frame_id: ''
    # For real-time use beside the F/T driver (README, "CPU wake-up latency"): idle CPUs keep polling
    # while the node runs. System-wide, costs power, needs write access to /dev/cpu_dma_latency.
    # realtime:
    #   cpu_wakeup_latency_us: 0
