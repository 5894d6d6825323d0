# Parameter set 2 of Table 1 (Birglen & Gosselin 2006): four-bar linkage finger.
# Unitless as in the paper (l1 = 1); joint limits 0 <= theta2 <= pi/2; no spring, no friction.
grasp_state_monitor:
  ros__parameters:
    fingers: [finger]
    finger:
      model:
        l1: 1.0
        l2: 0.6666666666666666
        transmission:
          type: linkage
          a: 0.6666666666666666
          b: 1.0
          c: 0.3333333333333333
          psi: 1.5707963267948966      # 90 deg
        spring: {stiffness: 0.0, rest_angle: 0.0}
        friction: 0.0
        theta2_min: 0.0
        theta2_max: 1.5707963267948966
        actuator: {torque: 1.0, torque_min: 0.5, torque_max: 2.0}
      contact: {shape: point, radius: 0.0, length: 0.0}
