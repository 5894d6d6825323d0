# "Soft Gripper" row of Table 1 (Birglen & Gosselin 2006): pulley-tendon finger with
# r1 = a = 1 and r2 = c = 1/3, so R = -r2/r1 = -1/3 (paper eq. 4).
# Unitless as in the paper (l1 = 1); joint limits 0 <= theta2 <= pi/2; no spring, no friction.
grasp_state_monitor:
  ros__parameters:
    fingers: [finger]
    finger:
      model:
        l1: 1.0
        l2: 1.0
        transmission:
          type: tendon
          r1: 1.0
          r2: 0.3333333333333333
        spring: {stiffness: 0.0, rest_angle: 0.0}
        friction: 0.0
        theta2_min: 0.0
        theta2_max: 1.5707963267948966
        actuator: {torque: 1.0, torque_min: 0.5, torque_max: 2.0}
      contact: {shape: point, radius: 0.0, length: 0.0}
