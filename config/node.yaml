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
    workers: 0                    # identifications at the same time (0: one per core), published in order
    diagnostics_period_s: 1.0     # period of /diagnostics [s]
    shutdown_grace_s: 10.0        # on Ctrl-C, time left to queued identifications [s]
    segmenter:                    # tests are in units of the measured joint noise; absolute values are floors/caps
      joint_names: [shoulder, elbow]  # JointState names of the two joints (order free)
      speed_window: 0.1           # centred smoothing window [s] ...
      min_window_samples: 5       # ... widened to hold this many samples at low rates
      onset_sigmas: 6.0           # onset: smoothed posture this many noise std away from the rest posture
      still_sigmas: 3.0           # at rest: every joint's slope within this many noise std
      settle_window: 0.4          # cap of the trailing window of the stillness test (slow movements) [s]
      rest_window: 0.5            # rest posture: mean over at most this trailing time [s]
      onset_speed: 2.0            # cap: a smoothed speed above this always counts as motion [rad/s]
      offset_speed: 0.45          # cap: not at rest while the smoothed speed is above this [rad/s]
      offset_hold: 0.075          # a movement ends after this long at rest [s] (30 Hz: 150 ms pauses; a movement fast
                                  # for the noise also counts one sampling interval: 3 still samples at 30 Hz,
                                  # and, until it has held this long, its still run outlasts one non-still sample
                                  # and keeps samples within 1.5x still_sigmas)
      creep_sigmas: 4.0           # the final rest must not creep: its first and last thirds differ by < this many noise sd
      rest_speed: 0.03            # fallback refinement: "near zero" speed floor [rad/s] ...
      rest_fraction: 0.03         # ... or this fraction of the peak speed, if larger
      precise_rest_noise: 0.001   # clean angles (3 noise std below this): boundaries exact on the angles [rad]
      noise_floor_deg: 0.01       # floor of the measured noise used by the tests [deg]
      min_rest: 0.05              # floor: rest required before an onset [s] (after a movement that came to rest, its still time counts);
                                  # with less, or while the previous one never settled within 0.5 s with the posture moving in between (0.4 s if its final rest was one sample),
                                  # the new movement continues the previous one if that one neither started nor ended on the bar
                                  # and peaked at most 12x the speed the still test resolves (a fast movement seen still has stopped)
      min_duration: 0.2           # floor: shorter movements are rejected [s]
      max_duration: 4.0           # cap: longer movements are rejected; one still open after 2x this is given up [s]
      max_gap: 0.25               # a larger gap in the stream restarts segmentation [s]
      pointing_factor: 4.0        # pointing: final rest's mean fingertip x within this x its std of bar_x,
      pointing_floor: 0.003       # ... floored at this [m]
      bar_tolerance: 0.015        # ... and capped at this less 2 std [m]
      boundary_shape: minimum_jerk  # shape the published onset/offset prefer where the noise cannot tell (small or slow
                                  # movements): minimum_jerk, or doc (DOC-like, front-loaded: for people who move like the
                                  # model; small DOC movements 45 -> 18 ms, joint-space minimum-jerk ones 15 -> 48 ms)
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
    pool:                         # the person's pooled weights over movements (crate::ioc::pool::PoolSettings)
      window: 10                  # most movements in one pooled fit (the latest consistent ones)
      policy: restart             # an inconsistent movement: restart (new estimate, estimate_id + 1) | exclude
      significance: 0.01          # level of the consistency F test (p below it: inconsistent)
      min_reference: 4            # no consistency test before the estimate holds this many movements (or a full window)
      first_segment_id: 0         # segment id of the first movement after start (updates in id order from it)
      # state_file: subject.json  # optional: the estimate is saved here after each update and loaded at start
      # noise_std_deg: 0.3        # optional: joint noise [deg] flooring the covariance; unset = the rests' spread
