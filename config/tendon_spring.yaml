# A pulley-tendon finger with a distal spring, as a designer might first draw it: the
# distal pulley r2 = 0.8 r1 (R = -r2/r1 = -0.8, paper eq. 4) for a strong fingertip force,
# a weak spring (0.05 N m/rad, rest angle -0.5 rad: preloaded towards flexion over the
# joint range). Its equilibrium locus (eq. 6) leaves the phalanx near theta2 = 0, so 17 %
# of the plane ejects while closing (paper Fig. 10's region 2); docs/design.md searches
# r2, the stiffness and the rest angle with grasp-state-design.
# Unitless as in the paper (l1 = 1, Ta = 1); joint limits 0 <= theta2 <= pi/2; no friction.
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
          r2: 0.8
        spring: {stiffness: 0.05, rest_angle: -0.5}
        friction: 0.0
        theta2_min: 0.0
        theta2_max: 1.5707963267948966
        actuator: {torque: 1.0, torque_min: 0.5, torque_max: 2.0}
      contact: {shape: point, radius: 0.0, length: 0.0}
