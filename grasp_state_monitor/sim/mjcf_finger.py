"""Read a planar two-phalanx finger out of a MuJoCo model (the Robotiq 2F-85 of the Menagerie).

The finger is found from three hinge joints: the proximal joint (theta1), the distal joint
(theta2) and the actuated input (theta_a). The input must drive the distal phalanx through
one coupler: a body hinged on the input's body and joined to the distal body by an
``<equality connect>`` (the four-bar of the 2F-85). The result is the plain ``model``
mapping of a planar finger (``type: crank`` transmission), for the numerical core's
``PlanarFinger.from_mapping``; this module does not import the core, so that MuJoCo's own
kinematics (:func:`input_gradient`) stays an independent check of it.

Derivation, at the model's qpos0 (where the Menagerie closes the loop; the joint angles
there are theta1 = theta2 = 0):

* plane: every hinge of the chain must turn about one axis z (the proximal joint's, whose
  positive direction is taken as flexion); the palm frame has its origin at the proximal
  joint E and its x axis along E->D (D: the distal joint), y = z x x;
* ``l1 = |E D|``; crank pivot A = the input joint; ``a = |A P1|`` with P1 the coupler's
  joint; ``b = |P1 C|`` with C the connect anchor; ``c = |D C|`` and ``psi`` the angle of
  D->C below the x axis; the branch is the side of A->C on which P1 lies;
* ``theta_a = sign q_input + offset``: the offset is the crank's palm-frame angle at qpos0,
  the input's travel is its joint range mapped so; the stop is the coupler joint's range,
  as the coupler angle ``gamma`` (direction of P1->C minus theta_a);
* springs from the joints' ``stiffness`` and ``springref`` (``T = -k (q - springref)``);
  joint limits from the joint ranges (angles in radians; MJCF ranges in degrees are
  converted by MuJoCo's compiler);
* the distal contact surface is the face of the distal body's collision boxes whose outward
  normal points most to the object side (+y); its offset from D, its angle and its far end
  (``l2``, as a contact location from the point nearest D) follow. The proximal surface is
  the support line, parallel to E->D, of the proximal body's collision geoms on the +y side.

Lengths in metres, angles in radians, torques in N m.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any

from grasp_state_monitor.sim.mjcf import SimConfigError
import mujoco
import numpy as np
from numpy.typing import NDArray

__all__ = [
    'ModelFingerError',
    'PlanarChain',
    'finger_mapping',
    'input_gradient',
    'load_model',
    'planar_chain',
    'solve_loop',
]

FloatArray = NDArray[np.float64]

#: Joint axes closer to parallel than this (|sin| of the angle) count as one axis.
AXIS_TOLERANCE = 1e-9
#: Distance (m) from the chain's plane within which a joint or anchor counts as in it.
PLANE_TOLERANCE = 1e-6
#: Loop residual (m) the Newton solve of :func:`solve_loop` reaches.
LOOP_TOLERANCE = 1e-13


class ModelFingerError(SimConfigError):
    """The MuJoCo model holds no finger this package can describe; the message says why."""


def load_model(path: str | Path) -> mujoco.MjModel:
    """Load an MJCF file (meshes relative to it), with errors naming the file.

    Raises:
        ModelFingerError: if MuJoCo cannot load it.
    """
    if Path(path).is_dir():
        raise ModelFingerError(f'{path}: is a directory, not an MJCF file')
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except (ValueError, OSError) as exc:
        raise ModelFingerError(f'{path}: MuJoCo cannot load the model: {exc}') from None


@dataclass(frozen=True)
class PlanarChain:
    """The joints of one finger in a MuJoCo model, and its plane.

    Attributes:
        model: The MuJoCo model.
        proximal: Joint id of theta1.
        distal: Joint id of theta2.
        actuator: Joint id of the actuated input.
        coupler: Joint id of the coupler (hinged on the input's body).
        equality: Id of the ``<equality connect>`` that closes the loop.
        origin: Proximal joint E at qpos0 (world, m).
        ex: Palm-frame x axis (world unit vector, along E->D at qpos0).
        ey: Palm-frame y axis (world unit vector, the object side).
        signs: Sign of each joint's axis against the proximal joint's axis, by joint id.
    """

    model: mujoco.MjModel
    proximal: int
    distal: int
    actuator: int
    coupler: int
    equality: int
    origin: FloatArray
    ex: FloatArray
    ey: FloatArray
    signs: dict[int, float]

    def plane(self, point: FloatArray) -> FloatArray:
        """Palm-frame coordinates (m) of a world point (m)."""
        w = np.asarray(point, dtype=float) - self.origin
        return np.array([w @ self.ex, w @ self.ey])

    def world(self, point: FloatArray) -> FloatArray:
        """World point (m) of palm-frame coordinates (m), in the chain's plane at qpos0."""
        return self.origin + float(point[0]) * self.ex + float(point[1]) * self.ey

    def qpos_address(self, joint: int) -> int:
        """Index of a joint's coordinate in qpos."""
        return int(self.model.jnt_qposadr[joint])


def _joint(model: mujoco.MjModel, name: str, role: str) -> int:
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if jid < 0:
        raise ModelFingerError(f'{role} joint {name!r}: no such joint in the model')
    if model.jnt_type[jid] != mujoco.mjtJoint.mjJNT_HINGE:
        raise ModelFingerError(f'{role} joint {name!r}: must be a hinge (not planar)')
    return jid


def _coupler_and_equality(model: mujoco.MjModel, distal: int, actuator: int) -> tuple[int, int]:
    """Find the connect equality joining the distal body to a body hinged on the input's."""
    distal_body, input_body = model.jnt_bodyid[distal], model.jnt_bodyid[actuator]
    for eq in range(model.neq):
        if model.eq_type[eq] != mujoco.mjtEq.mjEQ_CONNECT:
            continue
        pair = (int(model.eq_obj1id[eq]), int(model.eq_obj2id[eq]))
        if distal_body not in pair:
            continue
        other = pair[1] if pair[0] == distal_body else pair[0]
        joints = [j for j in range(model.njnt) if model.jnt_bodyid[j] == other]
        if model.body_parentid[other] == input_body and len(joints) == 1:
            return joints[0], eq
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, actuator)
    raise ModelFingerError(
        f'actuator joint {name!r}: unsupported transmission: the input must drive the distal '
        'phalanx through one coupler, a body hinged on the input body and joined to the '
        'distal body by an <equality connect>')


def _check_carried(model: mujoco.MjModel, proximal: int, distal: int) -> None:
    """Refuse a distal joint whose body does not hang on the proximal joint's (two fingers)."""
    root, body = int(model.jnt_bodyid[proximal]), int(model.jnt_bodyid[distal])
    while body not in (root, 0):
        body = int(model.body_parentid[body])
    if body != root:
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in (distal,
                                                                                  proximal)]
        raise ModelFingerError(f'distal joint {names[0]!r}: its body does not hang on the '
                               f'proximal joint {names[1]!r} (they are not the phalanges of '
                               'one finger)')


def _check_single_input(model: mujoco.MjModel, chain_joints: tuple[int, ...],
                        actuator: int) -> None:
    """No actuator may act on a chain joint other than the input (one input per finger)."""
    for act in range(model.nu):
        target = int(model.actuator_trnid[act, 0])
        kind = model.actuator_trntype[act]
        if kind == mujoco.mjtTrn.mjTRN_JOINT:
            driven = {target}
        elif kind == mujoco.mjtTrn.mjTRN_TENDON:
            adr, num = model.tendon_adr[target], model.tendon_num[target]
            driven = {int(model.wrap_objid[w]) for w in range(adr, adr + num)
                      if model.wrap_type[w] == mujoco.mjtWrap.mjWRAP_JOINT}
        else:
            continue
        extra = driven & (set(chain_joints) - {actuator})
        if extra:
            names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in extra]
            act_name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, act)
            raise ModelFingerError(
                f'actuator {act_name!r} drives {", ".join(sorted(names))}: more than one '
                'actuated input per finger is not supported')


def planar_chain(model: mujoco.MjModel, proximal: str, distal: str,
                 actuator: str) -> PlanarChain:
    """Find the finger's chain and check that it is planar with one actuated input.

    Raises:
        ModelFingerError: naming the joint and the rule (hinge, one axis, one plane, one
            input, a coupler closing the loop).
    """
    ids = (_joint(model, proximal, 'proximal'), _joint(model, distal, 'distal'),
           _joint(model, actuator, 'actuator'))
    _check_carried(model, ids[0], ids[1])
    coupler, eq = _coupler_and_equality(model, ids[1], ids[2])
    joints = (*ids, coupler)
    _check_single_input(model, joints, ids[2])
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    z = data.xaxis[ids[0]] / np.linalg.norm(data.xaxis[ids[0]])
    signs = {}
    for j in joints:
        axis = data.xaxis[j] / np.linalg.norm(data.xaxis[j])
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
        if np.linalg.norm(np.cross(axis, z)) > AXIS_TOLERANCE:
            raise ModelFingerError(f'joint {name!r}: axis not parallel to the proximal '
                                   f"joint's axis (not planar)")
        if abs((data.xanchor[j] - data.xanchor[ids[0]]) @ z) > PLANE_TOLERANCE:
            raise ModelFingerError(f'joint {name!r}: not in the plane of the proximal joint')
        signs[j] = float(np.sign(axis @ z))
    origin = data.xanchor[ids[0]].copy()
    ex = data.xanchor[ids[1]] - origin
    ex /= np.linalg.norm(ex)
    return PlanarChain(model, *ids, coupler, eq, origin, ex, np.cross(z, ex), signs)


# -- loop closure in MuJoCo ------------------------------------------------------------------


def _connect_points(chain: PlanarChain, data: mujoco.MjData) -> tuple[FloatArray, FloatArray]:
    """World positions (m) of the connect anchor on each of its two bodies."""
    m, eq = chain.model, chain.equality
    out = []
    for body, anchor in ((m.eq_obj1id[eq], m.eq_data[eq, 0:3]),
                         (m.eq_obj2id[eq], m.eq_data[eq, 3:6])):
        out.append(data.xpos[body] + data.xmat[body].reshape(3, 3) @ anchor)
    return out[0], out[1]


def _residual(chain: PlanarChain, data: mujoco.MjData, qpos: FloatArray) -> FloatArray:
    data.qpos[:] = qpos
    mujoco.mj_kinematics(chain.model, data)
    p1, p2 = _connect_points(chain, data)
    return np.array([(p1 - p2) @ chain.ex, (p1 - p2) @ chain.ey])


def solve_loop(chain: PlanarChain, q1: float, q2: float,
               guess: tuple[float, float] = (0.0, 0.0)) -> tuple[float, float]:
    """Input and coupler joint coordinates (rad) that close the loop at (q1, q2) (rad).

    Newton's method on the planar residual of the model's ``<equality connect>``, evaluated
    with ``mj_kinematics`` (Jacobian by forward differences of 1e-7 rad).

    Raises:
        ModelFingerError: if the loop does not close (the chain cannot be assembled).
    """
    m = chain.model
    data = mujoco.MjData(m)
    qpos = m.qpos0.copy()
    qpos[chain.qpos_address(chain.proximal)] = q1
    qpos[chain.qpos_address(chain.distal)] = q2
    adr = [chain.qpos_address(chain.actuator), chain.qpos_address(chain.coupler)]
    x = np.array(guess, dtype=float)
    for _ in range(60):
        qpos[adr] = x
        r = _residual(chain, data, qpos)
        if np.abs(r).max() < LOOP_TOLERANCE:
            return float(x[0]), float(x[1])
        jac = np.empty((2, 2))
        for i in range(2):
            q = qpos.copy()
            q[adr[i]] += 1e-7
            jac[:, i] = (_residual(chain, data, q) - r) / 1e-7
        x = x - np.linalg.lstsq(jac, r, rcond=None)[0]
    raise ModelFingerError(f'loop does not close at q1 = {q1:.4g}, q2 = {q2:.4g} rad')


def input_gradient(chain: PlanarChain, q1: float, q2: float,
                   step: float = 1e-5) -> tuple[float, float]:
    """``(d q_input/d q1, d q_input/d q2)`` from MuJoCo: central differences of :func:`solve_loop`.

    In the joints' own coordinates (multiply by the axis signs for the palm frame's angles).
    """
    guess = solve_loop(chain, q1, q2)
    grads = []
    for dq in ((step, 0.0), (0.0, step)):
        hi = solve_loop(chain, q1 + dq[0], q2 + dq[1], guess)[0]
        lo = solve_loop(chain, q1 - dq[0], q2 - dq[1], guess)[0]
        grads.append((hi - lo) / (2.0 * step))
    return grads[0], grads[1]


# -- the finger's mapping --------------------------------------------------------------------


def _angle(v: FloatArray) -> float:
    return math.atan2(float(v[1]), float(v[0]))


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _range(chain: PlanarChain, joint: int, offset: float = 0.0) -> tuple[float, float]:
    """Joint range mapped to palm-frame angles ``sign q + offset`` (rad), sorted."""
    lo, hi = (chain.signs[joint] * float(q) + offset for q in chain.model.jnt_range[joint])
    if not chain.model.jnt_limited[joint]:
        return -math.pi, math.pi
    return min(lo, hi), max(lo, hi)


def _spring(chain: PlanarChain, joint: int) -> dict[str, float]:
    m, adr = chain.model, chain.qpos_address(joint)
    return {'stiffness': float(m.jnt_stiffness[joint]),
            'rest_angle': chain.signs[joint] * float(m.qpos_spring[adr])}


def _points(chain: PlanarChain, data: mujoco.MjData) -> dict[str, FloatArray]:
    """Palm-frame points of the chain at qpos0: E, D, A, P1, C (m)."""
    c_distal, _ = _connect_points(chain, data)
    return {'E': chain.plane(data.xanchor[chain.proximal]),
            'D': chain.plane(data.xanchor[chain.distal]),
            'A': chain.plane(data.xanchor[chain.actuator]),
            'P1': chain.plane(data.xanchor[chain.coupler]), 'C': chain.plane(c_distal)}


def _transmission(chain: PlanarChain, p: dict[str, FloatArray]) -> tuple[dict[str, Any], float]:
    """Return the crank transmission's mapping and the crank angle at qpos0 (rad)."""
    ac, ap = p['C'] - p['A'], p['P1'] - p['A']
    theta_a0 = _angle(ap)
    input_min, input_max = _range(chain, chain.actuator, theta_a0)
    gamma0 = _wrap(_angle(p['C'] - p['P1']) - theta_a0)
    stop_min, stop_max = _range(chain, chain.coupler, gamma0)
    mapping = {
        'type': 'crank', 'pivot_x': float(p['A'][0]), 'pivot_y': float(p['A'][1]),
        'a': float(np.linalg.norm(ap)), 'b': float(np.linalg.norm(p['C'] - p['P1'])),
        'c': float(np.linalg.norm(p['C'] - p['D'])), 'psi': -_angle(p['C'] - p['D']),
        'branch': 1 if ac[0] * ap[1] - ac[1] * ap[0] > 0.0 else -1,
        'input_min': input_min, 'input_max': input_max,
        'stop_min': stop_min, 'stop_max': stop_max,
    }
    return mapping, theta_a0


def _geom_points(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> FloatArray:
    """World points (m) spanning a box or mesh geom: its corners or its vertices."""
    pos, mat = data.geom_xpos[geom], data.geom_xmat[geom].reshape(3, 3)
    if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_BOX:
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        local = signs * model.geom_size[geom]
    elif model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        adr, num = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        local = model.mesh_vert[adr:adr + num]
    else:
        return np.empty((0, 3))
    return pos + local @ mat.T


def _collision_geoms(model: mujoco.MjModel, bodies: set[int]) -> list[int]:
    return [g for g in range(model.ngeom) if model.geom_bodyid[g] in bodies
            and (model.geom_contype[g] or model.geom_conaffinity[g])]


def _subtree(model: mujoco.MjModel, root: int) -> set[int]:
    out = {root}
    for b in range(root + 1, model.nbody):
        if model.body_parentid[b] in out:
            out.add(b)
    return out


def _distal_surface(chain: PlanarChain, data: mujoco.MjData,
                    d: FloatArray) -> tuple[dict[str, float], float, float]:
    """Return the distal pad (the +y-most face of the distal collision boxes), l2 (m), mu_s.

    The pad's extent along its face gives ``start`` (its inner end, m from the point of the
    face nearest the distal joint axis) and l2 (its tip). mu_s is the smallest sliding
    friction of the boxes (the friction band is then conservative where the pad's parts
    differ).
    """
    m = chain.model
    boxes = [g for g in _collision_geoms(m, _subtree(m, int(m.jnt_bodyid[chain.distal])))
             if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX]
    if not boxes:
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, chain.distal)
        raise ModelFingerError(f'distal joint {name!r}: its body has no collision box to '
                               'take the contact surface (the pad) from')
    mat = data.geom_xmat[boxes[0]].reshape(3, 3)
    normals = [s * mat[:, i] for i in range(3) for s in (1.0, -1.0)]
    normal = max(normals, key=lambda v: float(v @ chain.ey))
    n2 = np.array([normal @ chain.ex, normal @ chain.ey])
    n2 /= np.linalg.norm(n2)
    u2 = np.array([n2[1], -n2[0]])
    pts = np.concatenate([_geom_points(m, data, g) for g in boxes])
    planar = np.array([chain.plane(q) for q in pts]) - d
    offset = float(np.max(planar @ n2))
    friction = float(min(m.geom_friction[g, 0] for g in boxes))
    along = planar @ u2
    surface = {'offset': offset, 'angle': _wrap(_angle(n2) - math.pi / 2)}
    if float(np.min(along)) > 0.0:
        surface['start'] = float(np.min(along))
    return surface, float(np.max(along)), friction


def _proximal_surface(chain: PlanarChain, data: mujoco.MjData) -> dict[str, float]:
    """Support line, parallel to E->D, of the proximal body's collision geoms (+y side)."""
    m = chain.model
    geoms = _collision_geoms(m, {int(m.jnt_bodyid[chain.proximal])})
    parts = [_geom_points(m, data, g) for g in geoms]
    pts = np.concatenate(parts) if parts else np.empty((0, 3))
    offset = max((float(chain.plane(q)[1]) for q in pts), default=0.0)
    return {'offset': offset, 'angle': 0.0}


def _actuator_torque(chain: PlanarChain) -> dict[str, float]:
    """Largest input torque (N m) from the force range of the actuator driving the input."""
    m, best = chain.model, 0.0
    for act in range(m.nu):
        if not m.actuator_forcelimited[act]:
            continue
        target, kind = int(m.actuator_trnid[act, 0]), m.actuator_trntype[act]
        coef = 0.0
        if kind == mujoco.mjtTrn.mjTRN_JOINT and target == chain.actuator:
            coef = 1.0
        elif kind == mujoco.mjtTrn.mjTRN_TENDON:
            adr, num = m.tendon_adr[target], m.tendon_num[target]
            coef = sum(float(m.wrap_prm[w]) for w in range(adr, adr + num)
                       if m.wrap_type[w] == mujoco.mjtWrap.mjWRAP_JOINT
                       and m.wrap_objid[w] == chain.actuator)
        force = float(np.max(np.abs(m.actuator_forcerange[act])))
        best = max(best, abs(coef * m.actuator_gear[act, 0]) * force)
    top = float(best) if best > 0.0 else 1.0
    return {'torque': top / 2.0, 'torque_min': top / 100.0, 'torque_max': top}


def finger_mapping(chain: PlanarChain) -> dict[str, Any]:
    """Return the planar finger's ``model`` mapping, derived at qpos0 (see the module doc).

    Raises:
        ModelFingerError: if the loop is not closed at qpos0.
    """
    m = chain.model
    data = mujoco.MjData(m)
    mujoco.mj_kinematics(m, data)
    p = _points(chain, data)
    if np.linalg.norm(p['C'] - chain.plane(_connect_points(chain, data)[1])) > PLANE_TOLERANCE:
        raise ModelFingerError('the loop is not closed at qpos0: the connect anchors differ')
    transmission, theta_a0 = _transmission(chain, p)
    distal, l2, friction = _distal_surface(chain, data, p['D'])
    t1, t2 = _range(chain, chain.proximal), _range(chain, chain.distal)
    return {
        'l1': float(np.linalg.norm(p['D'] - p['E'])), 'l2': l2,
        'transmission': transmission,
        'springs': {'proximal': _spring(chain, chain.proximal),
                    'distal': _spring(chain, chain.distal)},
        'surfaces': {'proximal': _proximal_surface(chain, data), 'distal': distal},
        'friction': friction,
        'theta1_min': t1[0], 'theta1_max': t1[1], 'theta2_min': t2[0], 'theta2_max': t2[1],
        'actuator': _actuator_torque(chain),
        'joint_map': {
            'proximal': {'sign': 1, 'offset': 0.0},
            'distal': {'sign': int(chain.signs[chain.distal]), 'offset': 0.0},
            'input': {'sign': int(chain.signs[chain.actuator]), 'offset': theta_a0},
        },
    }
