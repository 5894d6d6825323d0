# Robotiq 2F-85 with Robotiq TSF-85 tactile fingertips, as sold: the monitor reads what the
# gripper and its pads report, not the simulator's joints.
#
#   /joint_states         sensor_msgs/JointState with right_driver_joint alone (gPO as an angle,
#                         0..0.8 rad; velocity and effort may be empty; an effort, if any, is
#                         Ta through estimator.effort_to_torque)
#   right/tactile/pressure sensor_msgs/Image mono16 7 x 4, mN per taxel, row 0 at the pad's
#                         inner end (nearest the distal joint), header.stamp the sample's time
#
# The spring-link and follower angles (theta1, theta2), which no real 2F-85 publishes, are
# estimated (grasp_state_monitor.supervision.observer; docs/real_2f85.md): the rigid
# pre-contact mode from the driver, then the contact trajectory of the first contact fitted to
# the driver angle and the pad's location. The finger itself is that of
# config/robotiq_2f85.yaml (same derivation; see there):
grasp_state_monitor:
  ros__parameters:
    fingers: [right]
    right:
      model:
        l1: 0.05748912941
        l2: 0.04452
        transmission:
          type: crank
          pivot_x: 0.006610235777
          pivot_y: -0.01717716741
          a: 0.03176570478
          b: 0.04798516226
          c: 0.01913765921
          psi: 1.218142602
          branch: -1
          input_min: -1.00103483
          input_max: -0.2010348302
          stop_min: 0.002783000522
          stop_max: 1.572783001
        springs:
          proximal: {stiffness: 0.05, rest_angle: 2.62}
          distal: {stiffness: 0.0, rest_angle: 0.0}
        surfaces:
          proximal: {offset: 0.005999840518, angle: 0.0}
          distal: {offset: 0.0075, angle: 0.6991925897, start: 0.00702}
        friction: 0.6
        theta1_min: -0.2967059728
        theta1_max: 0.8
        theta2_min: -0.872664
        theta2_max: 0.872664
        actuator: {torque: 1.25, torque_min: 0.025, torque_max: 2.5}
        joint_map:
          proximal: {sign: 1, offset: 0.0}
          distal: {sign: 1, offset: 0.0}
          input: {sign: 1, offset: -1.00103483}
      contact: {shape: point, radius: 0.0, length: 0.0}
      # The pads meet in the hand's mid-plane when it closes on nothing: a contact there is
      # the other pad, not an object (derivation: config/robotiq_2f85.yaml).
      hand: {mirror_plane: [0.6435999, -0.7653621, 0.0132], touch_gap: 0.0015,
             touch_span: 0.003}
      joints:
        actuator: right_driver_joint
      inputs: driver_tactile
      topics:
        tactile: right/tactile/pressure
        imu: right/tactile/imu   # the pad's IMU (sensor_msgs/Imu, rad/s): '' without one
      # The TSF-85's taxel rows along the pad, m in the contact-location convention above.
      # A STATED geometry: 7 equal rows over the pad's face from 7.02 mm to 44.52 mm, i.e.
      # centres at 7.02 + (i + 1/2) 5.357 mm. A user with the sensor's drawing replaces it.
      tactile:
        rows: [0.0096986, 0.0150557, 0.0204129, 0.02577, 0.0311271, 0.0364843, 0.0418414]
        columns: 4
        force_scale: 0.001       # N per count: the frame holds mN (a calibrated force map)
        threshold_on: 0.2        # N of total pad force: a contact appears ...
        threshold_off: 0.1       # ... and disappears below this (hysteresis)
        saturation: 65535
        interpolation_sigma: 0.0003
        # m: a point contact's pressure along the pad (the elastomer's spread). A STATED
        # value, the simulated pad's: calibrate it by pressing at known places near a row's
        # edge (the ratio of two rows' forces gives it).
        spread: 0.002
        # The joint axes in the IMU's frame, positive where the fingertip flexes: the
        # simulated pad's (its frame is the follower's). A STATED axis: take the IMU's
        # orientation in the fingertip from the sensor's drawing, or calibrate it (the
        # gyroscope during a slow free closing is gyro_axis x d(theta1 + theta2)/dt).
        gyro_axis: [1.0, 0.0, 0.0]
      estimator:
        precontact: coupler_stop # free closing: the spring holds the coupler on its stop
        input_step: 0.003137254902  # gPO: 256 steps over the driver's 0..0.8 rad
        rigid_rate_max: 3.0      # rad/s of the driver: faster free closings flex the finger
        flex_per_rate: 0.012     # rad of theta1 per rad/s above it (Menagerie, constant Ta)
        model_sigma: 0.001
        residual_gate: 4.0
        proximal_contact: infer
        stall_time: 0.1
        lost_hold: 0.3
        gyro_sigma: 0.005        # rad/s: the gyroscope's white noise about the joint axes
        gyro_bias: 0.002         # rad/s: its bias, integrated into a flexed state's sigma
        effort_to_torque: 1.0    # the effort, when given, is Ta in N m (or map a current)
