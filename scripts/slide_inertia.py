"""The 2F-85's MuJoCo slides from rest are not quasi-static: their inertia against MuJoCo.

The motion model of the time to event (:mod:`grasp_state_monitor.core.advice.motion`) is
quasi-static: the rate is the generalised force over the damping from the first instant.
The Menagerie 2F-85 has armature on its joints (a geared motor's reflected inertia: 0.005
kg m^2 on the driver, 0.001 on the coupler, the spring link and the follower), so along a
slide ``I(beta) beta'' + C(beta) beta' = Q(beta)`` with ``I = sum armature_j q_j'^2`` and
``C = sum damping_j q_j'^2`` over the chain's four joints (q' = dq/d beta along the model's
contact trajectory: theta1' = -1, theta2', the driver's theta_a' and the coupler's
gamma'), Q the generalised force of the slide
(:func:`~grasp_state_monitor.core.march.kernel.slide_rates`). For each start of
``scripts/motion_calibration.py`` that MuJoCo loses on the driver's limit this integrates
that motion from rest to the model's limit, with MuJoCo's own damping, and adds the peel
(:func:`~grasp_state_monitor.core.march.kernel.peel_time`, the separation of
``--separation``); the baseline in the same run is the same integration without inertia (the
quasi-static model with MuJoCo's damping). Times from the start (s), against MuJoCo's loss.

    .venv/bin/python scripts/slide_inertia.py [--separation 18.6e-6]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import sys
from typing import Any

import numpy as np

#: Step (rad of beta) of the central differences of the chain's angles along a trajectory.
STEP = 1e-6


def _slope(finger: Any, dc: float, phi: float, beta: float, radius: float) -> list[float]:
    """Return d(theta1, theta2, theta_a, gamma)/d beta on trajectory (dc, phi) (unitless)."""
    ends = []
    for b in (beta - STEP, beta + STEP):
        _, th2 = finger.trajectory_state(dc, b, radius)
        theta_a, gamma = finger.transmission.angles(phi - b, float(th2))
        ends.append((phi - b, float(th2), float(theta_a), float(gamma)))
    return [(hi - lo) / (2.0 * STEP) for lo, hi in zip(*ends, strict=True)]


def slide(finger: Any, start: Any, prediction: Any, armature: list[float],
          damping: float) -> float:
    """Return the time (s) from rest to the end of the predicted motion, as the module says."""
    from grasp_state_monitor.core.march import kernel
    from grasp_state_monitor.core.march.layout import vector
    from scipy.integrate import solve_ivp

    c, radius = vector(finger), start.radius
    family_radius = finger.contact_family(radius).radius
    dc, beta0 = (float(v) for v in finger.trajectory(start.k2, start.theta2, radius))
    phi, sb = start.theta1 + beta0, -prediction.theta1_direction
    end = beta0 + sb * prediction.travel
    rate = np.empty(1)

    def rhs(_t: float, y: list[float]) -> list[float]:
        q = _slope(finger, dc, phi, y[0], radius)
        kernel.slide_rates(c, dc, family_radius, phi, start.torque, np.array([y[0]]), 1.0,
                           0.0, rate)
        force = rate[0] * (q[0] ** 2 + q[1] ** 2)   # Q: the rate at unit joint damping
        inertia = sum(a * v * v for a, v in zip(armature, q, strict=True))
        drag = damping * sum(v * v for v in q)
        return [y[1], (force - drag * y[1]) / inertia] if inertia > 0.0 else [
            force / drag, 0.0]

    def reached(_t: float, y: list[float]) -> float:
        return (y[0] - end) * sb

    reached.terminal = True  # type: ignore[attr-defined]
    first = rhs(0.0, [beta0, 0.0])[0] if sum(armature) == 0.0 else 0.0
    out = solve_ivp(rhs, (0.0, 2.0), [beta0, first], events=reached, max_step=1e-3,
                    rtol=1e-8)
    return float(out.t_events[0][0]) if len(out.t_events[0]) else float('inf')


def main(argv: list[str] | None = None) -> int:
    """Print the table (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--separation', type=float, default=18.6e-6,
                        help="the contact's separation of the peel (m)")
    args = parser.parse_args(argv)
    from grasp_state_monitor.core.march import kernel
    from grasp_state_monitor.core.march.layout import vector
    from grasp_state_monitor.core.march.prediction import predict
    from grasp_state_monitor.core.model.contact import ContactShape
    from grasp_state_monitor.core.model.planar import PlanarFinger
    from grasp_state_monitor.sim import gripper_runs as g
    from grasp_state_monitor.sim.scenarios import GRIPPER_CATALOGUE
    from grasp_state_monitor.supervision.parameters import nest_parameters, read_parameters_file
    from motion_calibration import GRIPPER, GRIPPER_MOVES, ROOT

    values = read_parameters_file(ROOT / 'config' / 'robotiq_2f85.yaml')
    mapping = nest_parameters({k[len('right.model.'):]: v for k, v in values.items()
                               if k.startswith('right.model.')})
    finger = PlanarFinger.from_mapping({**mapping, 'friction': 0.0})
    chain, _ = g.gripper_geometry()
    joints = (chain.proximal, chain.distal, chain.actuator, chain.coupler)
    armature = [float(chain.model.dof_armature[chain.model.jnt_dofadr[j]]) for j in joints]
    print(f'armature (theta1, theta2, driver, coupler): {armature} kg m^2')
    print(f'{"start":36s} {"MuJoCo s":>9s} {"inertial":>9s} {"quasi-st.":>9s} {"peel":>7s}')
    for dk, dth in GRIPPER_MOVES:
        start = replace(GRIPPER_CATALOGUE[GRIPPER[1]].start, k2=GRIPPER_CATALOGUE[
            GRIPPER[1]].start.k2 + dk, theta2=GRIPPER_CATALOGUE[GRIPPER[1]].start.theta2 + dth)
        p = predict(finger, ContactShape.circle(start.radius), start.k2, start.theta2,
                    start.torque, start.theta1)
        run = g.run_gripper(start, rate=1000.0)
        if p.outcome.name != 'DISTAL_CONTACT_LOST' or run.time_lost is None:
            continue
        damping = max(g.DAMPING, g.DAMPING_PER_TORQUE * abs(start.torque))
        peel = kernel.peel_time(vector(finger), start.theta1 + p.theta1_direction * p.travel,
                                p.final_k2, p.final_theta2,
                                finger.contact_family(start.radius).radius, damping,
                                args.separation)
        lost = run.time_lost
        inertial = slide(finger, start, p, armature, damping) + peel
        quasi = slide(finger, start, p, [0.0] * 4, damping) + peel
        print(f'{GRIPPER[1]}_{dk:+.3f}_{dth:+.2f} {lost:9.4f} {inertial:9.4f} '
              f'({100 * (inertial / lost - 1):+5.1f} %) {quasi:9.4f} '
              f'({100 * (quasi / lost - 1):+5.1f} %) {peel:7.4f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
