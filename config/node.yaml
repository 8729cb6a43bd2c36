# Parameters of the `rioc` ROS 2 node (ROS 2 parameter-file format). Compiled into rioc and
# used by `rioc node` and `rioc replay` when no --params-file is given
# (`rioc config print node` writes it out); override single values with
# `rioc node --ros-args -p segmenter.onset_speed:=0.4`. These values are the defaults.
rioc:
  ros__parameters:
    arm_config: arm.yaml          # arm model, limits, cost scales, DOC solver; relative to
                                  # this file; "" = the built-in config/arm.yaml
    bar_x: 0.55                   # x of the vertical bar pointing movements end on [m]
    method: rioc                  # identification: rioc | bilevel
    frame_id: ""                  # header frame_id of the published messages
    queue_capacity: 8             # segments waiting for identification; more are rejected
    diagnostics_period_s: 1.0     # period of /diagnostics [s]
    shutdown_grace_s: 10.0        # on Ctrl-C, time left to queued identifications [s]
    segmenter:
      joint_names: [shoulder, elbow]  # JointState names of the two joints (order free)
      speed_window: 0.25          # centred window of the joint-speed estimate [s]
      onset_speed: 0.3            # a movement starts above this joint speed [rad/s]
      offset_speed: 0.15          # ... and ends below this one (hysteresis) [rad/s]
      offset_hold: 0.15           # for at least this long [s]
      rest_speed: 0.03            # "near zero" speed floor for the onset/offset refinement [rad/s]
      rest_fraction: 0.03         # ... or this fraction of the peak speed, if larger
      precise_rest_noise: 0.001   # clean angles (3 std at rest below this): boundaries on the angles [rad]
      min_rest: 0.2               # rest required before an onset [s]
      min_duration: 0.4           # shorter movements are rejected [s]
      max_duration: 4.0           # longer movements are rejected [s]
      max_gap: 0.25               # a larger gap in the stream restarts segmentation [s]
      bar_tolerance: 0.02         # pointing: final fingertip x within this of bar_x [m]
    ioc:                          # identification (crate::ioc::IocSettings; others default;
                                  # the DOC solver is the `solver` section of arm_config)
      nodes: 50                   # DOC grid intervals N
      max_iterations: 50          # outer-loop iterations per segment
      max_wall_time_s: 30.0       # wall-time budget per segment [s]
      multistart: true            # also start from the inverse-KKT estimate, keep the best
    fit:                          # fit verdict (crate::ioc::FitSettings)
      model_tolerance_deg: 5.0    # RMSE above this (and the noise bound) is poor_fit [deg]; the
                                  # seed paper's model fits real pointing to 4.2 +- 2.2 deg
      noise_level: 0.999          # level of the within-noise chi-square test
      noise_floor_deg: 0.01       # floor of the per-joint noise in that test [deg]
