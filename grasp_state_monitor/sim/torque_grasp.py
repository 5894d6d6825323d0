"""A MuJoCo model's finger driven by a torque on its input, against a fixed sphere.

The physics check of the planar finger (issue: real grippers): the model is loaded as it is
(the Menagerie 2F-85, XML and meshes unmodified) and only the run is set up:

* the model's actuators and joint equalities (the 2F-85's servo and the coupling of its two
  drivers) are removed and a motor of gear 1 on the input joint applies the torque Ta;
* gravity is off (the paper's statics has none), timestep 0.2 ms, implicitfast;
* a sphere (or a cylinder: a capsule along the joint axes) fixed in the world touches the
  distal pad; only the distal body's collision boxes (the pads) collide with it,
  frictionless (condim 1) unless told otherwise (then condim 3, an elliptic friction cone
  and impratio 100, so that a contact that static friction holds does not creep);
* the finger's joint damping may be raised so that a frictionless slide settles where the
  statics put it (damping does not change where the finger rests).

This module does not import the numerical core. Lengths m, angles rad, torques N m.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from grasp_state_monitor.sim.mjcf_finger import planar_chain, PlanarChain, solve_loop
import mujoco
import numpy as np

__all__ = ['Settled', 'loop_joints', 'place', 'settle', 'torque_model']

OBJECT = 'grasp_object'


def torque_model(path: str | Path, joints: tuple[str, str, str], centre: np.ndarray,
                 radius: float, *, damping: float | None = None,
                 friction: float = 0.0, axis: np.ndarray | None = None) -> mujoco.MjModel:
    """Compile the model with a motor on the input and a fixed sphere (module docstring).

    Args:
        path: MJCF file.
        joints: Names of the proximal, distal and input joints.
        centre: World position of the sphere's centre (m).
        radius: Sphere radius (m).
        damping: Damping of the chain's four joints (N m s/rad), if given.
        friction: Sliding friction of the pad-sphere contacts (0: frictionless, condim 1).
        axis: World direction of a cylinder's axis (a capsule of that radius, 0.1 m long,
            in place of the sphere), or None for the sphere.
    """
    spec = mujoco.MjSpec.from_file(str(path))
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for eq in list(spec.equalities):
        if eq.type == mujoco.mjtEq.mjEQ_JOINT:
            spec.delete(eq)
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.timestep = 2e-4
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    chain = planar_chain(spec.compile(), *joints)
    names = {mujoco.mj_id2name(chain.model, mujoco.mjtObj.mjOBJ_JOINT, j)
             for j in (chain.proximal, chain.distal, chain.actuator, chain.coupler)}
    pads = _pad_names(chain)
    condim = 1 if friction == 0.0 else 3
    if friction > 0.0:
        # MuJoCo's default soft friction (pyramidal cone, impratio 1) lets a contact that
        # static friction holds creep (0.01-0.04 rad/s on the 2F-85's pad, noslip
        # iterations or not); an elliptic cone with impratio 100 holds it (< 1e-3 rad/s).
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        spec.option.impratio = 100.0
    for joint in spec.joints:
        if damping is not None and joint.name in names:
            joint.damping = [damping, 0.0, 0.0]
    for geom in spec.geoms:
        # Bit 2 is the object's: only the pads have it; nothing else changes.
        if geom.name in pads:
            geom.contype, geom.conaffinity = geom.contype | 2, geom.conaffinity | 2
            geom.condim, geom.friction = condim, [friction, 0.0, 0.0]
    body = spec.worldbody.add_body(name=OBJECT, pos=[float(v) for v in centre])
    if axis is None:
        body.add_geom(name=OBJECT, type=mujoco.mjtGeom.mjGEOM_SPHERE,
                      size=[radius, 0.0, 0.0], contype=2, conaffinity=2, condim=condim,
                      friction=[friction, 0.0, 0.0])
    else:
        half = 0.05 * np.asarray(axis, dtype=float) / np.linalg.norm(axis)
        body.add_geom(name=OBJECT, type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                      size=[radius, 0.0, 0.0], fromto=[*(-half), *half], contype=2,
                      conaffinity=2, condim=condim, friction=[friction, 0.0, 0.0])
    spec.add_actuator(name='input_torque', target=joints[2], trntype=mujoco.mjtTrn.mjTRN_JOINT,
                      gainprm=[1.0] + [0.0] * 9)
    return spec.compile()


def _pad_names(chain: PlanarChain) -> set[str]:
    m = chain.model
    root = int(m.jnt_bodyid[chain.distal])
    bodies = {b for b in range(m.nbody) if _descends(m, b, root)}
    return {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in range(m.ngeom)
            if m.geom_bodyid[g] in bodies and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX}


def _descends(m: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(m.body_parentid[body])
    return False


@dataclass(frozen=True)
class Settled:
    """Where the run ended.

    Attributes:
        theta1: Proximal joint coordinate (rad).
        theta2: Distal joint coordinate (rad).
        q_input: Input joint coordinate (rad).
        q_coupler: Coupler joint coordinate (rad).
        contacts: Number of contacts with the sphere at the end.
        speed: Largest joint speed of the chain at the end (rad/s).
    """

    theta1: float
    theta2: float
    q_input: float
    q_coupler: float
    contacts: int
    speed: float


def loop_joints(chain: PlanarChain) -> tuple[int, int, int, int]:
    """Return the chain's joints in the order of :func:`place`: q1, q2, input, coupler."""
    return (chain.proximal, chain.distal, chain.actuator, chain.coupler)


def place(model: mujoco.MjModel, chain: PlanarChain, q1: float, q2: float,
          torque: float) -> mujoco.MjData:
    """Return a new state of ``model``: the chain at (q1, q2) (rad), its loop closed.

    The input and coupler angles come from
    :func:`~grasp_state_monitor.sim.mjcf_finger.solve_loop`; the motor ``input_torque``
    applies ``torque`` (N m). Nothing is computed yet (no ``mj_forward``).
    """
    data = mujoco.MjData(model)
    for joint, q in zip(loop_joints(chain), (q1, q2, *solve_loop(chain, q1, q2)), strict=True):
        data.qpos[chain.qpos_address(joint)] = q
    data.ctrl[model.actuator('input_torque').id] = torque
    return data


def settle(model: mujoco.MjModel, joints: tuple[str, str, str], q1: float, q2: float,
           torque: float, seconds: float = 3.0, rest_speed: float = 1e-4) -> Settled:
    """Start the finger at the joint coordinates (q1, q2), loop closed, and run it.

    The input torque is ``torque`` (N m) from t = 0. The run stops after ``seconds``, once
    every joint of the chain stayed slower than ``rest_speed`` (rad/s) for 0.05 s, or 0.04 s
    after the sphere lost its last contact.
    """
    chain = planar_chain(model, *joints)
    data = place(model, chain, q1, q2, torque)
    chain_joints = loop_joints(chain)
    geom, dt = model.geom(OBJECT).id, model.opt.timestep
    dofs = [model.jnt_dofadr[j] for j in chain_joints]
    free = still = 0
    for _ in range(int(seconds / dt)):
        mujoco.mj_step(model, data)
        free = 0 if _touching(data, geom) else free + 1
        still = still + 1 if np.abs(data.qvel[dofs]).max() < rest_speed else 0
        if free * dt > 0.04 or still * dt > 0.05:
            break
    theta1, theta2, q_input, q_coupler = (float(data.qpos[chain.qpos_address(j)])
                                          for j in chain_joints)
    speed = float(np.abs(data.qvel[dofs]).max())
    return Settled(theta1, theta2, q_input, q_coupler, _touching(data, geom), speed)


def _touching(data: mujoco.MjData, geom: int) -> int:
    return sum(1 for c in data.contact[:data.ncon] if geom in (c.geom1, c.geom2))
