# A realistic two-phalanx linkage finger in SI units (metres, radians, N m), with a return
# spring, rubber-like friction and actuator limits. Every field is explained; the node reads
# this file with `--ros-args --params-file config/example_finger.yaml`.
grasp_state_monitor:
  ros__parameters:
    fingers: [finger]                # names of the fingers this node follows
    finger:
      model:
        l1: 0.05                     # proximal phalanx length |O O1| (m)
        l2: 0.035                    # distal phalanx length (m)
        transmission:
          type: linkage              # linkage | tendon | table
          a: 0.05                    # input link |O P1| (m)
          b: 0.05                    # coupler |P1 P2| (m)
          c: 0.0167                  # distal link |O1 P2| (m)
          psi: 1.5707963267948966    # angle of link c on the distal phalanx (rad)
        spring:
          stiffness: 0.02            # distal return spring K (N m/rad); T2 = -K (theta2 - rest)
          rest_angle: 0.0            # rest angle (rad), at the lower joint limit: opposes flexion
          stiffness_min: 0.0         # range the advisor may recommend (N m/rad)
          stiffness_max: 0.1
          rest_angle_adjustable: false
        friction: 0.5                # static friction coefficient mu_s at the distal contact
        theta2_min: 0.0              # distal joint limits (rad)
        theta2_max: 1.5707963267948966
        actuator:
          torque: 0.3                # actuation torque Ta (N m)
          torque_min: 0.05           # range the advisor may recommend (N m)
          torque_max: 0.6
      contact:
        shape: circle                # local object shape: point | circle | line
        radius: 0.02                 # circle radius Rc (m)
        length: 0.0                  # line length L (m), for shape: line
      motion:                        # damping of the time to event's motion model; 0 and 0:
        joint_damping: 0.002         #   travel / observed rate. At each joint (N m s/rad)
        actuator_damping: 0.0001     # at the actuator input (N m s/rad)
        joint_inertia: 0.0           # inertia at each joint (kg m^2); 0 and 0: quasi-static
        actuator_inertia: 0.0        # at the actuator input (kg m^2, a motor's reflected one)
      noise:                         # sensor noise for loss_probability; 0: exact sensors
        contact: 0.0005              # standard deviation of the contact location (m)
        joint: 0.002                 # standard deviation of the joint angles (rad)
