"""The compiled march: every finger's slide, its stops and every contact shape, in numba.

One distal-only state slides along its contact trajectory until an event stops it
(shared/DESIGN.md sect. 1, paper sect. 4.1). This module holds the one implementation of that
march, compiled with numba (``njit``, ``cache=True``, IEEE arithmetic: no fast-math, so no
operation is reordered or fused; ``error_model='numpy'``: a division by zero gives inf or NaN
as numpy does, never an exception):

* :func:`margins_into`: the margins of the eight events at one point of a trajectory (paper
  eq. 1-2 and 9 generalised by virtual work, the equilibrium of eq. 6, the friction band of
  eq. 11, the joint limits, the transmission's stop and the input's travel);
* :func:`march`: the slide of one state: the start test, the samples of the trajectory to
  the fingertip (:data:`SAMPLES`, sub-sampled where theta2 moves fast), the Illinois
  crossing of every event reached in the first interval that stops, the end on the input's
  travel limit resolved by its static balance;
* :func:`grasp`: the prediction of an observed grasp state, two contacts (paper eq. 5) or
  one of any shape (point, circle, line by its two vertices, paper sect. 4.3.1);
* :func:`grasp_many`: :func:`grasp` of many states in one call (the replay, the planes of
  fingers whose answers depend on theta1);
* :func:`fill_table` and :func:`table_states`: the plane of a finger whose answers do not
  depend on theta1, from a table of its trajectories (O(trajectories x samples + states)),
  a range of trajectories and a range of states a call (:func:`line_states` decides a line
  contact from its two vertices classified so), so that no call holds Python's lock long
  (:func:`~grasp_state_monitor.core.plane.classify.classify` takes them in chunks);
* :func:`slide_rates`: the speed of a damped slide along its trajectory (the time to event
  of :mod:`~grasp_state_monitor.core.advice.motion`);
* :func:`inertial_times`: the time along a damped slide with the finger's inertia, from
  its observed rate;
* :func:`peel_time`: the time the springs take to peel the pad off once the input is on its
  limit (the second phase of that time to event).

A finger is one float vector (:mod:`~grasp_state_monitor.core.march.layout` builds it):
the constants at the positions named below, then the transmission's tables. The
transmission is a planar crank (:data:`KIND_CRANK`), a gradient table sampled over
(theta1, theta2) (:data:`KIND_TABLE`), or one of the paper's coaxial transmissions, exact at
every theta2: the four-bar linkage of paper eq. 3 (:data:`KIND_LINKAGE`), the tendon of eq.
4 (:data:`KIND_TENDON`) or an R(theta2) table (:data:`KIND_RTABLE`).

**The direction of motion.** With the distal contact only, the admissible joint velocity
keeps the contact, ``J21 w1 + J22 w2 = 0``, so ``w ~ (J22, -J21)`` and the actuation power
along it is ``tau . w = J11 J22 f1``: theta1 has the sign of f1 and beta moves against it
(shared/DESIGN.md sect. 1). The state rests where f1 changes sign (the equilibrium locus).

**The input at the end of its travel.** A stop of the input's travel acts on the input
only, with a reaction torque lambda that can only push the input back: ``lambda <= 0`` at
``input_max``, ``lambda >= 0`` at ``input_min``. The joint torques become
``tau = (Ta + lambda) grad theta_a + [T1, T2]``: the input no longer drives the finger
with Ta, but the springs still act. By virtual work along the slide's one degree of
freedom w (above), the power is ``P(t) = t (grad theta_a . w) + T . w`` at the input torque
``t = Ta + lambda``. A slide reaches the limit moving into it, ``theta_a`` growing towards
``input_max`` (``grad theta_a . w > 0``) or falling towards ``input_min``; ``P(Ta) > 0``
there, so the stop can cancel the power with a reaction of the admissible sign. With the
input locked and the object fixed, the distal contact (one constraint) and the locked input
(one more) leave the finger **no degree of freedom**: the slide cannot go on with the input
locked, and going back (off the stop, lambda = 0) has the power ``-P(Ta) < 0``. Two cases
remain, told apart by the static balance of the locked finger,
``t grad theta_a + [T1, T2] = f2 (J21, J22)`` (mu = 0; J of
:meth:`~grasp_state_monitor.core.model.planar.PlanarFinger.jacobian`), two equations for the two
unknowns t and f2::

    det = ga1 J22 - ga2 J21
    f2  = (ga1 T2 - ga2 T1) / det
    t   = (J21 T2 - J22 T1) / det

* ``f2 >= 0`` (with lambda = t - Ta of the admissible sign): the finger **rests** on the
  limit, :data:`EVENT_INPUT_LIMIT` (``STABLE_INPUT_LIMIT``);
* ``f2 < 0``: no rest is possible. With the input locked the finger keeps one degree of
  freedom without the object, along ``u`` with ``grad theta_a . u = 0``; the springs' power
  along the direction of u that leaves the object is ``T . u = f2 (J21, J22) . u`` with
  ``(J21, J22) . u < 0``, positive exactly when f2 < 0: **the springs drive the finger
  further, off the object**: :data:`EVENT_LOST`
  (``DISTAL_CONTACT_LOST``). On the Robotiq 2F-85 this is the proximal spring's preload
  closing the spring link once the driver is fully closed, which peels the pad off.

**How long the peel takes** (:func:`peel_time`, the second phase of the time to event of
such a loss). Along that degree of freedom, ``u = (ga2, -ga1)`` up to its sign, the
springs' generalised force is ``Q = T . u`` and the joints' damping ``M = c |u|^2`` (the
locked input does not move: its damping does not act), so the quasi-static rate is ``ds/dt
= Q / M``. The object is fixed; the gap between the pad and the object grows at ``d gap/ds =
-(l1 cos phi2 + k2) u1 - k2 u2`` (phi2 = theta2 + angle2). A rigid contact is gone at once; a
real one (MuJoCo's soft contact, a silicone pad) is pressed in by ``delta`` where the slide
reaches the limit and lasts until the gap has grown by delta, so the peel takes
``integral_0^delta dt/d gap d gap = integral_0^delta c |u|^2 / (Q d gap/ds) d gap``.

With friction, the contact also carries a tangential force ``mu f2``, ``|mu| <= mu_s``
(the balance takes J at mu): the finger rests if the balance holds with f2 >= 0 and lambda
admissible for mu = 0, -mu_s or +mu_s. A state that starts on the limit and whose free
motion (lambda = 0) leaves it slides on with the input free; one whose motion leads into it
is resolved as above (:func:`input_limit_end`).

**The forces at rest on a limit** (:func:`rest_forces`). The contact forces of an observed
state (:func:`forces`) are those of the free finger at Ta. A distal-only state at rest on a
joint limit, on the input's travel limit or on the transmission's stop is not free: the
limit's reaction acts along the gradient n of what it limits (theta1 or theta2 for a joint,
theta_a for the input, the coupler angle gamma for the stop),
``tau + lambda n = f2 (J21, J22)`` with ``tau = Ta grad theta_a + [T1, T2]``, two equations
for f2 and lambda::

    det    = n1 J22 - n2 J21
    f2     = (n1 tau2 - n2 tau1) / det
    lambda = (J21 tau2 - J22 tau1) / det

(for n = grad theta_a, the balance above with t = Ta + lambda; on the distal joint's limit,
n = (0, 1), the proximal joint's balance alone: f2 = tau1 / J21; on the proximal joint's,
f2 = tau2 / J22, the free finger's). The state rests with f1 = 0 (no proximal contact) and
this f2, where f2 >= 0 and lambda pushes back within the range (lambda <= 0 on the upper end,
>= 0 on the lower one). With friction the rest is indeterminate within the band
``|mu| <= mu_s``; the slide that came to rest against the limit left the friction that
resisted it at the band's end, so that end is tried first, then mu = 0, then the other end.
A state held by friction alone (inside the band, on no limit) is determinate too: f1 = 0
with the friction ratio as the second unknown, ``tau = f2 (J21(mu), J22(mu))``
(:func:`friction_rest`). The monitor reports these forces for a state whose slide ends on a
limit or in the band within its ``rest_travel``
(:func:`~grasp_state_monitor.core.march.prediction.rest_force`). The stop's gradient is a
central difference of gamma (:data:`STOP_STEP`).

Every njit function lives in this one file: numba's cache is keyed by the file that holds a
function, so a change to any of them recompiles all of them, never a stale callee. numba
itself is imported on the first call of any of them
(:mod:`~grasp_state_monitor.core.march.loading`): importing this module costs no numba.

Units: m, rad, N m.
"""

from __future__ import annotations

import math
from typing import Any

from grasp_state_monitor.core.march.loading import Kernel
import numpy as np

#: numba on demand (:mod:`~grasp_state_monitor.core.march.loading`): the functions below
#: become the ahead-of-time extension's (:mod:`~grasp_state_monitor.core.march.aot`) or
#: numba's dispatchers on the first call of any of them.
njit = Kernel(globals()).njit

#: The functions that Python calls, with numba's type of their result and the kinds of their
#: arguments (:func:`~grasp_state_monitor.core.march.aot.numba_signature`): what the
#: ahead-of-time extension exports. ``c`` is the finger's vector (f8[:]).
EXPORTS = {
    'grasp': ('Tuple((int64, int64, float64, float64, float64, float64, float64, float64, '
              'int64, int64))', 'f8[:] f8 f8 f8 f8 f8 i8 f8'),
    'grasp_many': ('none', 'f8[:] f8[:] f8[:] f8[:] f8[:] f8[:] i8 f8 i8[:,:]! f8[:,:]!'),
    'march': ('Tuple((int64, float64, float64, float64, float64, int64, int64))',
              'f8[:] f8 f8 f8 f8 f8'),
    'slide_rates': ('none', 'f8[:] f8 f8 f8 f8 f8[:] f8 f8 f8[:]!'),
    'family_coordinates': ('none', 'f8[:] f8[:] f8[:] f8 i8 i8 f8[:]! f8[:]!'),
    'fill_table': ('none', 'f8[:] f8 f8 f8 f8 i8 i8 i1[:,:,:]! i4[:,:]! i4[:,:]! i1[:,:]!'),
    'table_states': ('none', 'f8[:] f8[:] f8[:] f8[:] f8[:] f8 f8 f8 f8 i1[:,:,:] i4[:,:] '
                     'i4[:,:] i1[:,:] i8 i8 i8[:]! i8[:]!'),
    'line_states': ('none', 'f8[:] f8[:] f8[:] f8 f8 i8[:] i8[:] i8 i8 i8[:]! i8[:]! i8[:]!'),
    'line_rules': ('none', 'b1[:] i8[:] b1[:] b1[:] i8[:] i8[:]! i8[:]!'),
    'peel_time': ('f8', 'f8[:] f8 f8 f8 f8 f8 f8'),
    'rest_forces': ('f8', 'f8[:] f8 f8 f8 f8 i8 f8'),
    'locked_peel': ('f8', 'f8[:] f8 f8 f8 f8 f8 f8'),
    'inertial_times': ('none', 'f8[:] f8[:] f8[:] f8 f8 f8 f8 f8 f8[:]!'),
}

__all__ = ['EVENTS', 'EXPORTS', 'HEADER', 'SAMPLES', 'family_coordinates', 'fill_table',
           'forces', 'grasp', 'grasp_many', 'inertial_times', 'line_rule', 'line_states',
           'march', 'margins_into', 'peel_time', 'rest_forces', 'table_states']

#: Positions of the finger's constants in its vector (numba reads module integers as
#: compile-time constants).
(L1, L2, START, ANG2, OFF2, WRAP, MU, K1S, R1S, K2S, R2S, T1MIN, T1MAX, T2MIN, T2MAX,
 INPUT_MIN, INPUT_MAX, STOP_MIN, STOP_MAX, KIND, AX, AY, A2, HALF_AB, NEG_BRANCH, CR, CI,
 LA, LB, LC, LPSI, RCONST, N1, N2, HAS_STOP, HAS_INPUT, LIMIT_TOL) = range(37)
#: Length of the constants; the transmission's tables follow: theta1 samples (N1), theta2
#: samples (N2), then theta_a, ga1, ga2 (N1 x N2 each, row-major by theta1). An R table has
#: N1 = 1 and its R samples in place of theta_a.
HEADER = 40
#: Kinds of transmission.
KIND_CRANK, KIND_TABLE, KIND_LINKAGE, KIND_TENDON, KIND_RTABLE = range(5)

#: Event codes (those of the paper's finger, then the transmission's).
EVENT_NONE, EVENT_FRICTION, EVENT_DEGENERATE, EVENT_LOST, EVENT_BASE = 0, 1, 2, 3, 4
EVENT_LIMIT, EVENT_EQUILIBRIUM, EVENT_EXIT, EVENT_STOP, EVENT_INPUT_LIMIT = 5, 6, 7, 8, 9
#: The event of each margin row, in the order of priority when several hold at once.
EVENTS = (EVENT_LIMIT, EVENT_BASE, EVENT_LOST, EVENT_DEGENERATE, EVENT_FRICTION, EVENT_STOP,
          EVENT_INPUT_LIMIT, EVENT_EQUILIBRIUM)
ROW_LIMIT, ROW_BASE, ROW_LOST, ROW_DEGENERATE, ROW_FRICTION = 0, 1, 2, 3, 4
ROW_STOP, ROW_INPUT, ROW_EQUILIBRIUM = 5, 6, 7
ROWS = 8
#: Beside the margins, :func:`margins_into` writes theta2 and k2 of the point.
AT_THETA2, AT_K2 = 8, 9
WIDTH = 10

#: Samples of a trajectory from the state to the fingertip.
SAMPLES = 128
#: theta2 change (rad) between two samples beyond which an interval that stops is
#: sub-sampled (near the distal joint theta2 moves fast along a trajectory).
FAST_THETA2 = 0.02
#: Sub-samples of such an interval.
SUB_SAMPLES = 64
#: The Illinois iteration stops when a step moves beta by at most this much (rad).
BETA_TOLERANCE = 1e-11
ILLINOIS_STEPS = 60
#: Step (rad of beta) over which the direction of theta2 is differenced, and that tells
#: whether a state on a limit moves off it (its margin grows along the motion).
DIRECTION_STEP = 1e-7
#: Step (rad of theta1, theta2) of the central difference of the coupler angle gamma, the
#: gradient of the stop's reaction (:func:`rest_forces`; about 1e-10 of it in error).
STOP_STEP = 1e-6
#: Relative tolerance on the friction band's edge (mu_s) of a rest held by friction: the
#: end of a slide into the band lies on its edge to the crossing's rounding (about 1e-15).
BAND_EDGE = 1e-9

#: Table steps that :func:`local_stop` walks on a state's own trajectory.
LOCAL_STEPS = 3

#: Line contact rules (paper sect. 4.3.1; :class:`~grasp_state_monitor.core.march.line_contact.
#: LineRule` in order) and which contact decides.
RULE_BOTH_UNSTABLE, RULE_OPPOSITE, RULE_SAME_DIRECTION, RULE_BEYOND_TIP = 0, 1, 2, 3
HELD, VERTEX1, VERTEX2 = 0, 1, 2
#: Contact shapes.
SHAPE_POINT, SHAPE_CIRCLE, SHAPE_LINE = 0, 1, 2

# -- the transmission ------------------------------------------------------------------------


@njit(cache=True, error_model='numpy', nogil=True)
def interp(c: Any, xs: int, ys: int, n: int, x: float) -> float:  # pragma: no cover
    """Interpolate the table at c[xs:xs+n], c[ys:ys+n] linearly at x, held at its ends.

    The value of numpy's ``interp`` on those samples.
    """
    if x != x:
        return x
    if x <= c[xs]:
        return c[ys]
    if x >= c[xs + n - 1]:
        return c[ys + n - 1]
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if c[xs + mid] <= x:
            lo = mid
        else:
            hi = mid
    x0, x1 = c[xs + lo], c[xs + lo + 1]
    return (c[ys + lo + 1] - c[ys + lo]) / (x1 - x0) * (x - x0) + c[ys + lo]


@njit(cache=True, error_model='numpy', nogil=True)
def linkage_r(c: Any, th2: float) -> float:  # pragma: no cover
    """R of the four-bar linkage, ``R = -h / (h + l1)`` (paper eq. 3); NaN off assembly.

    ``R = l1 (P2y - P1y) / (P1 x P2) - 1`` in the proximal frame (shared/DESIGN.md sect. 1),
    as :meth:`~grasp_state_monitor.core.model.transmission.LinkageTransmission.R_at`.
    """
    phi = th2 - c[LPSI]
    p2x = c[L1] + c[LC] * math.cos(phi)
    p2y = c[LC] * math.sin(phi)
    s2 = p2x * p2x + p2y * p2y
    a2 = c[LA] * c[LA]
    x0 = (a2 - c[LB] * c[LB] + s2) / 2.0
    y0sq = a2 * s2 - x0 * x0
    if not y0sq > 0.0:
        return math.nan
    y0s = math.sqrt(y0sq)
    p1y = (x0 * p2y - y0s * p2x) / s2
    return c[L1] * (p2y - p1y) / y0s - 1.0


@njit(cache=True, error_model='numpy', nogil=True)
def crank(c: Any, th1: float, e2r: float, e2i: float
          ) -> tuple[float, float, float, float]:  # pragma: no cover
    """``(theta_a, ga1, ga2, gamma)`` of a planar crank at theta1 and ``e^{i phi2}`` (rad).

    With ``C - D = c_rot e^{i (theta1 + phi2)}`` and ``w = C - A``: ``P1 - A = w (x - i
    ny)``, ``x = (a^2 - b^2) / (2 |w|^2) + 1/2``, ``ny = -branch sqrt(a^2 / |w|^2 - x^2)``
    (NaN where the chain does not assemble); the gradients by virtual work ``ga_i = (C - Q_i)
    x v / (ny |w|^2)`` with ``v = C - P1`` (Q_1 = O, Q_2 = D), paper eq. 9 generalised, and
    the coupler angle ``gamma = arg(conj(P1 - A) v)``.
    """
    l1 = c[L1]
    c1, s1 = math.cos(th1), math.sin(th1)
    tr, ti = c[CR] * c1 - c[CI] * s1, c[CR] * s1 + c[CI] * c1
    cdr, cdi = tr * e2r - ti * e2i, tr * e2i + ti * e2r     # C - D
    cx, cy = l1 * c1 + cdr, l1 * s1 + cdi                  # C - O
    war, wai = cx - c[AX], cy - c[AY]                       # C - A
    s2 = war * war + wai * wai
    x = c[HALF_AB] / s2 + 0.5
    ysq = c[A2] / s2 - x * x
    ny = c[NEG_BRANCH] * math.sqrt(ysq) if ysq >= 0.0 else math.nan
    rr, ri = war * x + wai * ny, wai * x - war * ny         # P1 - A
    vr, vi = war - rr, wai - ri                             # C - P1
    dd = ny * s2
    return (math.atan2(ri, rr), (cx * vi - cy * vr) / dd, (cdr * vi - cdi * vr) / dd,
            math.atan2(dd, x * s2 - c[A2]))


@njit(cache=True, error_model='numpy', nogil=True)
def bilinear(c: Any, table: int, th1: float, th2: float) -> float:  # pragma: no cover
    """Value of a gradient table (0: theta_a, 1: ga1, 2: ga2) at (theta1, theta2), bilinearly.

    Clamped at the table's edges, as :class:`~grasp_state_monitor.core.model.planar.
    GradientTableTransmission`.
    """
    n1, n2 = int(c[N1]), int(c[N2])
    x1, x2 = HEADER, HEADER + n1
    z = HEADER + n1 + n2 + table * n1 * n2
    i = 0
    while i < n1 - 2 and c[x1 + i + 1] < th1:
        i += 1
    j = 0
    while j < n2 - 2 and c[x2 + j + 1] < th2:
        j += 1
    u = min(max((th1 - c[x1 + i]) / (c[x1 + i + 1] - c[x1 + i]), 0.0), 1.0)
    v = min(max((th2 - c[x2 + j]) / (c[x2 + j + 1] - c[x2 + j]), 0.0), 1.0)
    g00, g01 = c[z + i * n2 + j], c[z + i * n2 + j + 1]
    g10, g11 = c[z + (i + 1) * n2 + j], c[z + (i + 1) * n2 + j + 1]
    return ((1 - u) * (1 - v) * g00 + u * (1 - v) * g10 + (1 - u) * v * g01
            + u * v * g11)


@njit(cache=True, error_model='numpy', nogil=True)
def transmission(c: Any, th1: float, th2: float, e2r: float, e2i: float
                 ) -> tuple[float, float, float, float]:  # pragma: no cover
    """``(theta_a, ga1, ga2, gamma)`` of the finger's transmission at one state (rad).

    The coaxial kinds have ``ga1 = 1``, ``ga2 = -R(theta2)`` and neither travel nor stop
    (theta_a and gamma 0, unused).
    """
    kind = int(c[KIND])
    if kind == KIND_CRANK:
        return crank(c, th1, e2r, e2i)
    if kind == KIND_TABLE:
        return (bilinear(c, 0, th1, th2), bilinear(c, 1, th1, th2), bilinear(c, 2, th1, th2),
                0.0)
    if kind == KIND_LINKAGE:
        return 0.0, 1.0, -linkage_r(c, th2), 0.0
    if kind == KIND_TENDON:
        return 0.0, 1.0, -c[RCONST], 0.0
    n2 = int(c[N2])
    return 0.0, 1.0, -interp(c, HEADER + 1, HEADER + 1 + n2, n2, th2), 0.0


# -- one point of a trajectory ---------------------------------------------------------------


@njit(cache=True, error_model='numpy', nogil=True)
def contact(c: Any, beta: float, dc: float, rad: float
            ) -> tuple[float, float, float, float, float]:  # pragma: no cover
    """``(k2, base margin, theta2, cos phi2, sin phi2)`` at position beta of trajectory dc.

    The object's centre seen from the distal joint is ``w = dc e^{i beta} - l1`` in the
    proximal frame (paper eq. 14 for a point, 16-17 for a circle of radius ``rad``; an
    offset pad adds its offset to the radius): ``k2 = sqrt(|w|^2 - rad^2)`` and ``e^{i
    phi2} = w (k2 - i rad) / |w|^2``, ``theta2 = phi2 - angle2``. The base margin is ``k2 -
    start`` on a pad that starts further out, else ``k2`` (``k2^2 - rad^2`` signed, for a
    circle).
    """
    wr, wi = math.cos(beta) * dc - c[L1], math.sin(beta) * dc
    w2 = wr * wr + wi * wi
    start = c[START]
    if rad == 0.0:
        k2 = math.sqrt(w2)
        base = k2 - start if start != 0.0 else k2
        zr, zi, den = wr, wi, k2
    else:
        q = w2 - rad * rad
        k2 = math.sqrt(q) if q > 0.0 else (q if q != q else 0.0)
        base = k2 - start if start != 0.0 else q
        zr, zi, den = wr * k2 + wi * rad, wi * k2 - wr * rad, w2
    th2 = math.atan2(zi, zr) - c[ANG2]
    if c[WRAP] != 0.0:
        th2 = (th2 + math.pi) % (2.0 * math.pi) - math.pi
    return k2, base, th2, zr / den, zi / den


@njit(cache=True, error_model='numpy', nogil=True)
def joint_torques(c: Any, ta: float, ga1: float, ga2: float, th1: float, th2: float
                  ) -> tuple[float, float]:  # pragma: no cover
    """``tau = Ta grad theta_a + [T1, T2]`` (N m): paper eq. 9 by virtual work, the springs'."""
    tau1, tau2 = ta * ga1, ta * ga2
    if c[K1S] != 0.0:
        tau1 = tau1 + c[K1S] * (c[R1S] - th1)
    if c[K2S] != 0.0:
        tau2 = tau2 + c[K2S] * (c[R2S] - th2)
    return tau1, tau2


@njit(cache=True, error_model='numpy', nogil=True)
def two_sided(x: float, lo: float, hi: float) -> float:  # pragma: no cover
    """Margin of x within [lo, hi]: ``min(x - lo, hi - x)`` (0 on a limit, exactly)."""
    return min(x - lo, hi - x)


@njit(cache=True, error_model='numpy', nogil=True)
def margins_into(c: Any, beta: float, dc: float, rad: float, phi: float, ta: float,
                 sb: float, out: Any) -> bool:  # pragma: no cover
    """Write the margins of the :data:`EVENTS` at one beta (rad) into ``out``.

    ``(dc, rad, phi, ta)`` is the trajectory (m, m, rad) at the torque Ta (N m), theta1 =
    phi - beta; ``sb`` is the sign of d beta/dt. The joint torques ``tau = Ta grad theta_a +
    [T1, T2]`` (paper eq. 9 by virtual work), ``D = tau1 - tau2`` (zero at a spring
    degeneracy, eq. 15), ``N = tau2`` (k2 f2, f2 = 0 at hyperflexion), ``g = k2 D - l1 cos(phi2)
    N`` (the sign of f1, zero on the equilibrium locus of eq. 6; the motion's d beta/dt has
    the sign of -g) and the friction band ``|g| <= mu_s |offset2 D + l1 sin(phi2) N|``
    (sect. 4.2.2). Each margin is > 0 before its event; ``out[AT_THETA2]`` and
    ``out[AT_K2]`` receive the point's theta2 and k2. Returns whether a margin is reached
    (not > 0: NaN, where the chain does not assemble, counts as reached).
    """
    k2, base, th2, e2r, e2i = contact(c, beta, dc, rad)
    th1 = phi - beta
    theta_a, ga1, ga2, gamma = transmission(c, th1, th2, e2r, e2i)
    tau1, tau2 = joint_torques(c, ta, ga1, ga2, th1, th2)
    d = tau1 - tau2
    g = k2 * d - c[L1] * e2r * tau2
    mu = c[MU]
    limit = min(two_sided(th1, c[T1MIN], c[T1MAX]), two_sided(th2, c[T2MIN], c[T2MAX]))
    friction = abs(g) - mu * abs(c[OFF2] * d + c[L1] * e2i * tau2) if mu > 0.0 else math.inf
    stop = two_sided(gamma, c[STOP_MIN], c[STOP_MAX]) if c[HAS_STOP] != 0.0 else math.inf
    travel = (two_sided(theta_a, c[INPUT_MIN], c[INPUT_MAX]) if c[HAS_INPUT] != 0.0
              else math.inf)
    equilibrium = -sb * g
    out[ROW_LIMIT], out[ROW_BASE], out[ROW_LOST], out[ROW_DEGENERATE] = limit, base, tau2, d
    out[ROW_FRICTION], out[ROW_STOP], out[ROW_INPUT] = friction, stop, travel
    out[ROW_EQUILIBRIUM], out[AT_THETA2], out[AT_K2] = equilibrium, th2, k2
    return not (limit > 0.0 and base > 0.0 and tau2 > 0.0 and d > 0.0 and friction > 0.0
                and stop > 0.0 and travel > 0.0 and equilibrium > 0.0)


@njit(cache=True, error_model='numpy', nogil=True)
def margin(c: Any, beta: float, dc: float, rad: float, phi: float, ta: float, sb: float,
           row: int, scratch: Any) -> float:  # pragma: no cover
    """Return the margin of one row at beta (see :func:`margins_into`), NaN as 0."""
    margins_into(c, beta, dc, rad, phi, ta, sb, scratch)
    value = scratch[row]
    return 0.0 if value != value else value


@njit(cache=True, error_model='numpy', nogil=True)
def theta2_at(c: Any, beta: float, dc: float, rad: float) -> float:  # pragma: no cover
    """theta2 (rad) at position beta of trajectory dc."""
    return contact(c, beta, dc, rad)[2]


# -- the slide -------------------------------------------------------------------------------


@njit(cache=True, error_model='numpy', nogil=True)
def crossing(c: Any, path: Any, sb: float, row: int, lo: float, hi: float, mlo: float,
             mhi: float, scratch: Any) -> float:  # pragma: no cover
    """Return the beta in [lo, hi] where the margin of ``row`` falls to 0 (Illinois).

    ``mlo > 0 >= mhi`` are the margins at lo and hi (NaN counts as 0). The iteration stops
    when a step moves beta by at most :data:`BETA_TOLERANCE`, or on a zero.
    """
    dc, rad, phi, ta = path[0], path[1], path[2], path[3]
    if mhi != mhi:
        mhi = 0.0
    side = 0
    x = hi
    for _ in range(ILLINOIS_STEPS):
        if mlo == mhi:
            break
        new = hi - mhi * (hi - lo) / (mhi - mlo)
        if not min(lo, hi) < new < max(lo, hi):
            new = 0.5 * (lo + hi)
        step = abs(new - x)
        x = new
        m = margin(c, x, dc, rad, phi, ta, sb, row, scratch)
        if m > 0.0:
            lo, mlo = x, m
            if side == -1:
                mhi *= 0.5
            side = -1
        else:
            hi, mhi = x, m
            if side == 1:
                mlo *= 0.5
            side = 1
        if step <= BETA_TOLERANCE or m == 0.0:
            break
    return x


@njit(cache=True, error_model='numpy', nogil=True)
def span_end(c: Any, path: Any, beta0: float, sb: float) -> tuple[float, int]:  # pragma: no cover
    """Return the beta (rad) where the slide leaves its span, and the event it ends on.

    The fingertip, k2 = l2 (law of cosines in the triangle of O, the distal joint and the
    object's centre: :data:`EVENT_EXIT`), or where theta1 = phi - beta reaches its limit in
    the direction of motion, if that comes first (:data:`EVENT_LIMIT`).
    """
    dc, rad, phi = path[0], path[1], path[2]
    l1 = c[L1]
    if dc <= 0.0:
        end = 0.0
    else:
        cos_b = (dc * dc + l1 * l1 - c[L2] * c[L2] - rad * rad) / (2.0 * dc * l1)
        end = sb * math.acos(min(max(cos_b, -1.0), 1.0))
    cut = phi - (c[T1MIN] if sb > 0.0 else c[T1MAX])
    if sb * (cut - beta0) > 0.0 and sb * (cut - end) < 0.0:
        return cut, EVENT_LIMIT
    return end, EVENT_EXIT


@njit(cache=True, error_model='numpy', nogil=True)
def sub_walk(c: Any, path: Any, sb: float, lo: float, hi: float, th_lo: float,
             scratch: Any) -> tuple[int, float, float, float]:  # pragma: no cover
    """Walk :data:`SUB_SAMPLES` sub-samples of (lo, hi], where theta2 moves fast.

    Returns ``(kind, lo, hi, theta2 at lo)`` of the first sub-interval that stops: kind 1
    where a margin is reached at its end, 2 where theta2 went round +-pi in it (the joint's
    limit there), 0 if none does.
    """
    dc, rad, phi, ta = path[0], path[1], path[2], path[3]
    prev, prev_th2 = lo, th_lo
    for q in range(1, SUB_SAMPLES):
        beta = lo + (hi - lo) * (q / (SUB_SAMPLES - 1))
        reached = margins_into(c, beta, dc, rad, phi, ta, sb, scratch)
        th2 = scratch[AT_THETA2]
        if abs(th2 - prev_th2) > math.pi:
            return 2, prev, beta, prev_th2
        if reached:
            return 1, prev, beta, prev_th2
        prev, prev_th2 = beta, th2
    return 0, prev, hi, prev_th2


@njit(cache=True, error_model='numpy', nogil=True)
def stopping_interval(c: Any, path: Any, sb: float, beta0: float, span: float, count: int,
                      scratch: Any) -> tuple[int, float, float, float]:  # pragma: no cover
    """Walk samples 1..count-1 of ``beta0 + span k / (count - 1)``; find the first that stops.

    An interval where a margin is reached at its end, or where theta2 jumps by more than pi
    (it went round +-pi, or swung fast near the distal joint), is sub-sampled if theta2
    moves more than :data:`FAST_THETA2` in it (:func:`sub_walk`). Returns ``(kind, lo, hi,
    theta2 at lo)``: kind 1 where a margin is reached at hi, 2 where theta2 went round +-pi
    between lo and hi (a joint at +-pi: its limit), 0 if the slide stops nowhere.
    """
    dc, rad, phi, ta = path[0], path[1], path[2], path[3]
    prev_beta, prev_th2 = beta0, theta2_at(c, beta0, dc, rad)
    for k in range(1, count):
        beta = beta0 + span * (k / (count - 1))
        reached = margins_into(c, beta, dc, rad, phi, ta, sb, scratch)
        th2 = scratch[AT_THETA2]
        move = abs(th2 - prev_th2)
        if reached or move > math.pi:
            if move <= FAST_THETA2:
                return 1, prev_beta, beta, prev_th2
            kind, lo, hi, th_lo = sub_walk(c, path, sb, prev_beta, beta, prev_th2, scratch)
            if kind != 0:
                return kind, lo, hi, th_lo
            margins_into(c, beta, dc, rad, phi, ta, sb, scratch)   # the sample's own
        prev_beta, prev_th2 = beta, th2
    return 0, prev_beta, prev_beta, prev_th2


@njit(cache=True, error_model='numpy', nogil=True)
def first_event(c: Any, path: Any, sb: float, lo: float, hi: float, m_lo: Any, m_hi: Any,
                scratch: Any) -> tuple[int, float]:  # pragma: no cover
    """Return the first event crossed in (lo, hi] and its beta.

    Every event whose margin is reached at hi is located by :func:`crossing`; the one met
    first in the direction of motion wins, the first in :data:`EVENTS` on a tie. With
    friction the band ``|g| <= band`` (band >= 0) holds wherever g = 0, so a slide that
    reaches the locus has entered the band before it, even where the band is too thin to
    hold a sample: its entry is located between lo and the locus.
    """
    best_event, best = EVENT_NONE, math.inf
    for row in range(ROWS):
        if m_hi[row] > 0.0:
            continue
        beta = crossing(c, path, sb, row, lo, hi, m_lo[row], m_hi[row], scratch)
        if sb * beta < best:
            best_event, best = EVENTS[row], sb * beta
    if best_event == EVENT_EQUILIBRIUM and c[MU] > 0.0:
        at = sb * best
        band = margin(c, at, path[0], path[1], path[2], path[3], sb, ROW_FRICTION, scratch)
        if band <= 0.0 and at != lo:
            at = crossing(c, path, sb, ROW_FRICTION, lo, at, m_lo[ROW_FRICTION], band, scratch)
        return EVENT_FRICTION, at
    return best_event, sb * best


@njit(cache=True, error_model='numpy', nogil=True)
def start_event(c: Any, theta1: float, k2: float, theta2: float,
                m0: Any) -> int:  # pragma: no cover
    """Return the first event of :data:`EVENTS` (equilibrium aside) a state starts on, or 0.

    The joint limits and the base are judged on the state's own theta1, k2 and theta2 (a
    state on a limit is on it exactly, not to the rounding of its trajectory's parameters);
    the transmission's limits within their tolerance (a state resting on the stop computes
    its margin to rounding).
    """
    for row in range(ROWS - 1):
        if row == ROW_LIMIT:
            value = min(two_sided(theta1, c[T1MIN], c[T1MAX]),
                        two_sided(theta2, c[T2MIN], c[T2MAX]))
        elif row == ROW_BASE:
            value = k2 - c[START]
        else:
            value = m0[row]
        slack = c[LIMIT_TOL] if row in (ROW_STOP, ROW_INPUT) else 0.0
        if not value > slack:
            return EVENTS[row]
    return EVENT_NONE


@njit(cache=True, error_model='numpy', nogil=True)
def input_limit_end(c: Any, ta: float, th1: float, k2: float,
                    th2: float) -> int:  # pragma: no cover
    """End of a slide on the input's travel limit: rest or contact lost.

    The locked finger's static balance ``t grad theta_a + [T1, T2] = f2 (J21, J22)`` for the
    input torque t and f2 (derived in the module docstring):
    it rests (:data:`EVENT_INPUT_LIMIT`) if f2 >= 0 with the stop's reaction ``t - Ta`` of
    the admissible sign, for mu = 0, -mu_s or +mu_s; else its springs pull it off the object
    (:data:`EVENT_LOST`).
    """
    f2 = rest_forces(c, ta, th1, k2, th2, EVENT_INPUT_LIMIT, 0.0)
    return EVENT_INPUT_LIMIT if f2 == f2 else EVENT_LOST


@njit(cache=True, error_model='numpy', nogil=True)
def limit_gradient(c: Any, th1: float, th2: float, event: int
                   ) -> tuple[float, float, bool]:  # pragma: no cover
    """``(n1, n2, upper)``: the gradient of what a limit limits, and which end is nearer.

    theta_a's for :data:`EVENT_INPUT_LIMIT`, the coupler angle gamma's for
    :data:`EVENT_STOP` (a central difference over :data:`STOP_STEP` rad), theta2's or
    theta1's for :data:`EVENT_LIMIT` (the joint nearer its limit, theta2 on a tie, as
    :func:`finish` snaps it); ``upper``: the state lies nearer the range's upper end.
    """
    if event == EVENT_LIMIT:
        if two_sided(th2, c[T2MIN], c[T2MAX]) <= two_sided(th1, c[T1MIN], c[T1MAX]):
            return 0.0, 1.0, c[T2MAX] - th2 <= th2 - c[T2MIN]
        return 1.0, 0.0, c[T1MAX] - th1 <= th1 - c[T1MIN]
    phi2 = th2 + c[ANG2]
    theta_a, ga1, ga2, gamma = transmission(c, th1, th2, math.cos(phi2), math.sin(phi2))
    if event == EVENT_INPUT_LIMIT:
        return ga1, ga2, c[INPUT_MAX] - theta_a <= theta_a - c[INPUT_MIN]
    h = STOP_STEP
    p, q = phi2 + h, phi2 - h
    n1 = (transmission(c, th1 + h, th2, math.cos(phi2), math.sin(phi2))[3]
          - transmission(c, th1 - h, th2, math.cos(phi2), math.sin(phi2))[3]) / (2.0 * h)
    n2 = (transmission(c, th1, th2 + h, math.cos(p), math.sin(p))[3]
          - transmission(c, th1, th2 - h, math.cos(q), math.sin(q))[3]) / (2.0 * h)
    return n1, n2, c[STOP_MAX] - gamma <= gamma - c[STOP_MIN]


@njit(cache=True, error_model='numpy', nogil=True)
def friction_rest(c: Any, k2: float, e2r: float, e2i: float, tau1: float,
                  tau2: float) -> float:  # pragma: no cover
    """f2 (N) of a distal-only state held at rest by friction, NaN if the band cannot.

    ``tau = f2 (J21, J22)`` at the friction ratio mu that the contact carries: two equations
    for f2 and mu, ``mu = (tau2 (k2 + l1 cos phi2) - tau1 k2) / (offset2 (tau2 - tau1) -
    tau2 l1 sin phi2)`` and ``f2 = tau2 / (k2 - mu offset2)``; a rest where |mu| <= mu_s
    (within :data:`BAND_EDGE`: a slide into the band ends on its edge) and f2 >= 0
    (``e^{i phi2}`` = ``(e2r, e2i)``, tau the joint torques, N m).
    """
    den = c[OFF2] * (tau2 - tau1) - tau2 * c[L1] * e2i
    if den == 0.0:
        return math.nan
    mu = (tau2 * (k2 + c[L1] * e2r) - tau1 * k2) / den
    if not abs(mu) <= c[MU] * (1.0 + BAND_EDGE):
        return math.nan
    mu = min(max(mu, -c[MU]), c[MU])
    f2 = tau2 / (k2 - mu * c[OFF2])
    return f2 if f2 >= 0.0 else math.nan


@njit(cache=True, error_model='numpy', nogil=True)
def band_mu(mu_s: float, lead: float, i: int) -> float:  # pragma: no cover
    """Return the i-th friction ratio (of 3) that a rest on a limit tries in ``|mu| <= mu_s``.

    ``lead`` (0 or +-mu_s) first, then 0, then the band's other end; with ``lead`` 0: 0,
    -mu_s, +mu_s.
    """
    if lead == 0.0:
        return 0.0 if i == 0 else (-mu_s if i == 1 else mu_s)
    return lead if i == 0 else (0.0 if i == 1 else -lead)


@njit(cache=True, error_model='numpy', nogil=True)
def rest_forces(c: Any, ta: float, th1: float, k2: float, th2: float, event: int,
                slide: float) -> float:  # pragma: no cover
    """f2 (N) of a distal-only state resting on a limit, NaN where no balance holds it.

    ``event``: :data:`EVENT_INPUT_LIMIT`, :data:`EVENT_STOP` or :data:`EVENT_LIMIT` (a
    joint's), or :data:`EVENT_FRICTION` (:func:`friction_rest`). The balance with the limit's
    reaction (the module docstring's "forces at rest
    on a limit"), with f2 >= 0 and the reaction of the admissible sign, for mu = 0, -mu_s or
    +mu_s: with friction the rest is indeterminate within that band, and the first mu tried
    is the one of a slide that came to rest against the limit (``slide``: the sign of the
    free f1, the direction theta1 moved in; mu_s of that sign, the friction that resisted
    it, then 0, then the other end).
    """
    phi2 = th2 + c[ANG2]
    e2r, e2i = math.cos(phi2), math.sin(phi2)
    _, ga1, ga2, _ = transmission(c, th1, th2, e2r, e2i)
    tau1, tau2 = joint_torques(c, ta, ga1, ga2, th1, th2)
    if event == EVENT_FRICTION:
        return friction_rest(c, k2, e2r, e2i, tau1, tau2)
    n1, n2, upper = limit_gradient(c, th1, th2, event)
    lead = math.copysign(c[MU], slide) if slide != 0.0 else 0.0
    for i in range(3 if c[MU] > 0.0 else 1):
        mu = band_mu(c[MU], lead, i)
        j22 = k2 - mu * c[OFF2]
        j21 = j22 + c[L1] * (e2r + mu * e2i)
        det = n1 * j22 - n2 * j21
        if det == 0.0:
            continue
        f2 = (n1 * tau2 - n2 * tau1) / det
        reaction = (j21 * tau2 - j22 * tau1) / det
        if f2 >= 0.0 and ((reaction <= 0.0) if upper else (reaction >= 0.0)):
            return f2
    return math.nan


@njit(cache=True, error_model='numpy', nogil=True)
def finish(c: Any, path: Any, event: int, beta: float, beta0: float, sb: float,
           theta1: float) -> tuple[int, float, float, float, float, int, int]:  # pragma: no cover
    """Return the march's result at its end beta (see :func:`march`)."""
    dc, rad, phi, ta = path[0], path[1], path[2], path[3]
    k2, _, th2, _, _ = contact(c, beta, dc, rad)
    th2b = theta2_at(c, beta - sb * DIRECTION_STEP, dc, rad)
    direction = 1 if th2 - th2b > 0.0 else -1
    th1 = theta1 - (beta - beta0)
    if event == EVENT_EXIT:
        k2 = c[L2]
    elif event == EVENT_LIMIT and two_sided(th2, c[T2MIN], c[T2MAX]) <= two_sided(
            phi - beta, c[T1MIN], c[T1MAX]):
        th2 = c[T2MIN] if abs(th2 - c[T2MIN]) <= abs(th2 - c[T2MAX]) else c[T2MAX]
    elif event == EVENT_INPUT_LIMIT:
        event = input_limit_end(c, ta, phi - beta, k2, th2)
    return event, th1, k2, th2, abs(beta - beta0), int(-sb), direction


@njit(cache=True, error_model='numpy', nogil=True)
def at_rest(event: int, theta1: float, k2: float, theta2: float
            ) -> tuple[int, float, float, float, float, int, int]:  # pragma: no cover
    """Return the march's result for a state that does not move."""
    return event, theta1, k2, theta2, 0.0, 0, 0


@njit(cache=True, error_model='numpy', nogil=True)
def march(c: Any, theta1: float, k2: float, theta2: float, ta: float,
          rad: float) -> tuple[int, float, float, float, float, int, int]:  # pragma: no cover
    """March one distal-only state along its contact trajectory to the end of its slide.

    Args:
        c: The finger's vector (:mod:`~grasp_state_monitor.core.march.layout`).
        theta1: Proximal joint angle (rad); no answer but the final theta1 depends on it for
            a finger whose transmission does not.
        k2: Distal contact location (m), along the distal surface.
        theta2: Distal joint angle (rad).
        ta: Actuation torque Ta on the input (N m).
        rad: Radius of the object's trajectory family: the distal surface's offset plus the
            object's radius (m; 0 for a point on the paper's phalanx).

    Returns:
        ``(event, final theta1, final k2, final theta2, travel, theta1 direction, theta2
        direction)``: the EVENT_* code that ends the slide (an end on the input's travel
        resolved), the end state (rad, m, rad), |delta theta1| (rad), the sign of f1 (0 at
        rest) and of d theta2/dt at the end.
    """
    m0 = np.empty(WIDTH)
    m1 = np.empty(WIDTH)
    scratch = np.empty(WIDTH)
    path, beta0 = state_path(c, theta1, k2, theta2, ta, rad)
    margins_into(c, beta0, path[0], rad, path[2], ta, 1.0, m0)
    g0 = -m0[ROW_EQUILIBRIUM]
    sb = -1.0 if g0 > 0.0 else 1.0
    start = start_event(c, theta1, k2, theta2, m0)
    limit = start in (EVENT_LIMIT, EVENT_STOP, EVENT_INPUT_LIMIT)
    if g0 == 0.0 or not (start == EVENT_NONE or limit):
        return at_rest(EVENT_EQUILIBRIUM if start == EVENT_NONE else start, theta1, k2, theta2)
    if limit and stays_on_limit(c, path, beta0, sb, start, theta1, theta2, m0, scratch):
        if start == EVENT_INPUT_LIMIT:
            return at_rest(input_limit_end(c, ta, theta1, k2, theta2), theta1, k2, theta2)
        return at_rest(start, theta1, k2, theta2)
    return slide(c, path, beta0, sb, start, theta1, m0, m1, scratch)


@njit(cache=True, error_model='numpy', nogil=True)
def state_path(c: Any, theta1: float, k2: float, theta2: float, ta: float,
               rad: float) -> tuple[tuple[float, float, float, float], float]:  # pragma: no cover
    """Return a state's trajectory ``(dc, rad, phi, ta)`` and its position beta0 on it.

    The object's centre ``C = dc e^{i beta}`` in the proximal frame (paper eq. 14, 16-17),
    theta1 = phi - beta.
    """
    phi2 = theta2 + c[ANG2]
    cx = c[L1] + k2 * math.cos(phi2) - rad * math.sin(phi2)
    cy = k2 * math.sin(phi2) + rad * math.cos(phi2)
    dc, beta0 = math.hypot(cx, cy), math.atan2(cy, cx)
    return (dc, rad, theta1 + beta0, ta), beta0


@njit(cache=True, error_model='numpy', nogil=True)
def stays_on_limit(c: Any, path: Any, beta0: float, sb: float, start: int, theta1: float,
                   theta2: float, m0: Any, scratch: Any) -> bool:  # pragma: no cover
    """Whether a state on a limit or the stop (``start``) rests there.

    It does unless its motion leaves the limit: its margin grows one :data:`DIRECTION_STEP`
    along the motion.
    """
    row = 0
    while EVENTS[row] != start:
        row += 1
    here = (min(two_sided(theta1, c[T1MIN], c[T1MAX]), two_sided(theta2, c[T2MIN], c[T2MAX]))
            if row == ROW_LIMIT else m0[row])
    first = margin(c, beta0 + sb * DIRECTION_STEP, path[0], path[1], path[2], path[3], sb,
                   row, scratch)
    return not first > (0.0 if here != here else here)


@njit(cache=True, error_model='numpy', nogil=True)
def slide(c: Any, path: Any, beta0: float, sb: float, start: int, theta1: float, m0: Any,
          m1: Any, scratch: Any) -> tuple[int, float, float, float, float, int,
                                          int]:  # pragma: no cover
    """March's result of a state that slides: the first event of the first stopping interval.

    ``m0`` holds the margins at beta0; the limit the state starts on (``start``) does not
    stop it there.
    """
    dc, rad, ta = path[0], path[1], path[3]
    end, last = span_end(c, path, beta0, sb)
    kind, lo, hi, th_lo = stopping_interval(c, path, sb, beta0, end - beta0, SAMPLES,
                                            scratch)
    if kind == 0:
        return finish(c, path, last, end, beta0, sb, theta1)
    if kind == 2:   # went round +-pi: the joint's limit there
        result = finish(c, path, EVENT_LIMIT, hi, beta0, sb, theta1)
        return (result[0], result[1], result[2], math.copysign(math.pi, th_lo), result[4],
                result[5], result[6])
    margins_into(c, lo, dc, rad, path[2], ta, sb, m0)
    margins_into(c, hi, dc, rad, path[2], ta, sb, m1)
    if start != EVENT_NONE and lo == beta0:
        for row in range(ROWS):   # the limit the state starts on does not stop it
            if EVENTS[row] == start:
                m0[row] = math.inf
    event, beta = first_event(c, path, sb, lo, hi, m0, m1, scratch)
    return finish(c, path, event, beta, beta0, sb, theta1)


# -- shapes and grasps -----------------------------------------------------------------------


@njit(cache=True, error_model='numpy', nogil=True)
def start_direction(c: Any, k2: float, theta2: float, ta: float,
                    rad: float) -> int:  # pragma: no cover
    """Sign of d theta2/dt when the state starts to slide (+1 flexing, 0 at rest).

    d beta/dt has the sign of -g (:func:`margins_into`); theta2 along the trajectory is
    differenced over :data:`DIRECTION_STEP` either side.
    """
    scratch = np.empty(WIDTH)
    phi2 = theta2 + c[ANG2]
    cx = c[L1] + k2 * math.cos(phi2) - rad * math.sin(phi2)
    cy = k2 * math.sin(phi2) + rad * math.cos(phi2)
    dc, beta0 = math.hypot(cx, cy), math.atan2(cy, cx)
    margins_into(c, beta0, dc, rad, beta0, ta, 1.0, scratch)
    g = -scratch[ROW_EQUILIBRIUM]
    if g == 0.0 or g != g:
        return 0
    dth = theta2_at(c, beta0 + DIRECTION_STEP, dc, rad) - theta2_at(
        c, beta0 - DIRECTION_STEP, dc, rad)
    dth = (dth + math.pi) % (2.0 * math.pi) - math.pi
    if dth == 0.0:
        return 0
    return (1 if dth > 0.0 else -1) * (-1 if g > 0.0 else 1)


@njit(cache=True, error_model='numpy', nogil=True)
def stable(c: Any, event: int) -> bool:  # pragma: no cover
    """Whether a slide ending on ``event`` keeps the object (the outcome's ``is_stable``)."""
    if event == EVENT_BASE:
        return c[START] == 0.0
    return event in (EVENT_FRICTION, EVENT_LIMIT, EVENT_EQUILIBRIUM, EVENT_STOP,
                     EVENT_INPUT_LIMIT)


@njit(cache=True, error_model='numpy', nogil=True)
def line_rule(s1: bool, d1: int, on: bool, s2: bool,
              d2: int) -> tuple[int, int]:  # pragma: no cover
    """``(rule, decider)`` of a line contact from its vertices (paper sect. 4.3.1).

    ``s1``, ``s2``: whether vertex 1 and vertex 2, as point contacts, end stable; ``d1``,
    ``d2``: the signs of d theta2/dt as they start; ``on``: whether vertex 2 lies on the
    phalanx. :mod:`~grasp_state_monitor.core.march.line_contact` states the rules.
    """
    s2 = s2 and on
    if not on:
        return RULE_BEYOND_TIP, (HELD if s1 else VERTEX1)
    if not s1 and not s2:
        return RULE_BOTH_UNSTABLE, VERTEX2
    if d1 * d2 <= 0:
        return RULE_OPPOSITE, HELD
    return RULE_SAME_DIRECTION, VERTEX2


@njit(cache=True, error_model='numpy', nogil=True)
def line(c: Any, theta1: float, k2: float, theta2: float, ta: float, length: float
         ) -> tuple[int, int, float, float, float, float, int, int]:  # pragma: no cover
    """March a line contact from its two vertices, each a point (paper sect. 4.3.1).

    Vertex 1 at k2, vertex 2 at k2 + L (:mod:`~grasp_state_monitor.core.march.line_contact` gives
    the rules). Returns ``(rule, event, final theta1, final k2, final theta2, travel,
    theta1 direction, theta2 direction)``; a held line is :data:`EVENT_EQUILIBRIUM` at rest.
    """
    rad = c[OFF2]
    k2b = k2 + length
    on = k2b <= c[L2]
    v1 = march(c, theta1, k2, theta2, ta, rad)
    v2 = march(c, theta1, k2b, theta2, ta, rad) if on else v1
    d1 = start_direction(c, k2, theta2, ta, rad)
    d2 = start_direction(c, min(k2b, c[L2]), theta2, ta, rad)
    rule, decider = line_rule(stable(c, v1[0]), d1, on, stable(c, v2[0]), d2)
    if decider == HELD:
        return rule, EVENT_EQUILIBRIUM, theta1, k2, theta2, 0.0, 0, 0
    v = v1 if decider == VERTEX1 else v2
    return rule, v[0], v[1], v[2], v[3], v[4], v[5], v[6]


@njit(cache=True, error_model='numpy', nogil=True)
def forces(c: Any, k1: float, k2: float, theta1: float, theta2: float,
           ta: float) -> tuple[float, float]:  # pragma: no cover
    """Return the normal contact forces ``(f1, f2)`` (N), frictionless, at k1, k2 (m), Ta.

    ``f2 = tau2 / J22``, ``f1 = (tau1 J22 - J21 tau2) / (J11 J22)`` with ``J11 = k1``, ``J22
    = k2``, ``J21 = k2 + l1 cos(theta2 + angle2)`` (paper eq. 1-2 with offset pads) and
    ``tau = Ta grad theta_a + [T1, T2]`` (eq. 9 by virtual work).
    """
    phi2 = theta2 + c[ANG2]
    e2r, e2i = math.cos(phi2), math.sin(phi2)
    _, ga1, ga2, _ = transmission(c, theta1, theta2, e2r, e2i)
    tau1 = ta * ga1 - c[K1S] * (theta1 - c[R1S])
    tau2 = ta * ga2 - c[K2S] * (theta2 - c[R2S])
    j21 = k2 + c[L1] * e2r
    return (tau1 * k2 - j21 * tau2) / (k1 * k2), tau2 / k2


@njit(cache=True, error_model='numpy', nogil=True)
def grasp(c: Any, k1: float, k2: float, theta1: float, theta2: float, ta: float, shape: int,
          size: float) -> tuple[int, int, float, float, float, float, float, float, int,
                                int]:  # pragma: no cover
    """Predict an observed grasp state: two contacts (paper eq. 5) or a slide of any shape.

    Args:
        c: The finger's vector.
        k1: Proximal contact location (m), NaN without a proximal contact.
        k2: Distal contact location (m), > 0.
        theta1: Proximal joint angle (rad).
        theta2: Distal joint angle (rad).
        ta: Actuation torque Ta (N m).
        shape: :data:`SHAPE_POINT`, :data:`SHAPE_CIRCLE` or :data:`SHAPE_LINE`.
        size: The circle's radius or the line's length (m).

    Returns:
        ``(event, rule, f1, f2, final theta1, final k2, final theta2, travel, theta1
        direction, theta2 direction)``: the EVENT_* code (:data:`EVENT_NONE` for a two-contact
        grasp held with f1, f2 >= 0; ``EVENT_LOST`` at rest for f2 < 0), the line rule (-1
        for the other shapes), the forces (N; l1/2 stands in for a missing k1, only the sign
        of f1 matters then: the free finger's, see :func:`rest_forces` for a rest on a
        limit) and the end of the slide as :func:`march` gives it.
    """
    two = k1 == k1
    f1, f2 = forces(c, k1 if two else 0.5 * c[L1], k2, theta1, theta2, ta)
    if two or not (f2 == f2 and abs(f2) != math.inf):
        if not f2 >= 0.0:
            return EVENT_LOST, -1, f1, f2, theta1, k2, theta2, 0.0, 0, 0
        if f1 >= 0.0:
            return EVENT_NONE, -1, f1, f2, theta1, k2, theta2, 0.0, 0, 0
    if shape == SHAPE_LINE:
        r = line(c, theta1, k2, theta2, ta, size)
        return r[1], r[0], f1, f2, r[2], r[3], r[4], r[5], r[6], r[7]
    m = march(c, theta1, k2, theta2, ta, c[OFF2] + (size if shape == SHAPE_CIRCLE else 0.0))
    return m[0], -1, f1, f2, m[1], m[2], m[3], m[4], m[5], m[6]


@njit(cache=True, error_model='numpy', nogil=True)
def grasp_many(c: Any, k1: Any, k2: Any, theta1: Any, theta2: Any, ta: Any, shape: int,
               size: float, ints: Any, floats: Any) -> None:  # pragma: no cover
    """:func:`grasp` of many states; writes the results into two arrays.

    ``k1 ... ta`` are float arrays of one length n (NaN in k1: no proximal contact);
    ``ints`` (n, 4) receives event, rule, theta1 direction, theta2 direction and
    ``floats`` (n, 6) f1, f2, final theta1, final k2, final theta2, travel.
    """
    for i in range(k2.shape[0]):
        r = grasp(c, k1[i], k2[i], theta1[i], theta2[i], ta[i], shape, size)
        ints[i, 0], ints[i, 1], ints[i, 2], ints[i, 3] = r[0], r[1], r[8], r[9]
        floats[i, 0], floats[i, 1], floats[i, 2] = r[2], r[3], r[4]
        floats[i, 3], floats[i, 4], floats[i, 5] = r[5], r[6], r[7]


# -- the damped slide's rate (the time to event) ----------------------------------------------


@njit(cache=True, error_model='numpy', nogil=True)
def slide_rates(c: Any, dc: float, rad: float, phi: float, ta: float, betas: Any,
                joint: float, actuator: float, out: Any) -> None:  # pragma: no cover
    """Write d beta/dt (rad/s) of the damped quasi-static slide at each of ``betas`` to ``out``.

    The model of :mod:`~grasp_state_monitor.core.advice.motion`: on trajectory ``(dc, rad,
    phi)`` (m, m, rad; theta1 = phi - beta) at the torque Ta (N m), ``q' = (-1, theta2')``
    with theta2' = d phi2/d beta of the trajectory (paper eq. 14, 16-17), ``theta_a' = -ga1
    + ga2 theta2'`` (eq. 9 generalised), the generalised force ``Q = tau . q' = -tau1 + tau2
    theta2'`` (the joint torques of :func:`margins_into`), reduced with friction by the band
    of sect. 4.2.2 in the proportion ``(|g| - band)/|g|``, and the damping ``M = joint (1 +
    theta2'^2) + actuator theta_a'^2`` (N m s/rad): ``d beta/dt = Q / M``.
    """
    l1, mu = c[L1], c[MU]
    for i in range(betas.shape[0]):
        beta = betas[i]
        k2, _, th2, e2r, e2i = contact(c, beta, dc, rad)
        th1 = phi - beta
        _, ga1, ga2, _ = transmission(c, th1, th2, e2r, e2i)
        tau1, tau2 = joint_torques(c, ta, ga1, ga2, th1, th2)
        wr, wi = math.cos(beta) * dc - l1, math.sin(beta) * dc
        dth2 = (wr * (wr + l1) + wi * wi) / (wr * wr + wi * wi)
        if rad != 0.0 and k2 != 0.0:   # the circle's tangent turns with k2 (eq. 16-17)
            dth2 += rad * (wi * l1 / k2) / (rad * rad + k2 * k2)
        q = -tau1 + tau2 * dth2
        if mu > 0.0:
            d = tau1 - tau2
            g = abs(k2 * d - l1 * e2r * tau2)
            band = mu * abs(c[OFF2] * d + l1 * e2i * max(tau2, 0.0))
            q = q * (max(g - band, 0.0) / max(g, 1e-300))
        da = -ga1 + ga2 * dth2
        out[i] = q / (joint * (1.0 + dth2 * dth2) + actuator * da * da)


#: Newton steps of :func:`inertial_times` per interval (each kept in its bracket), and the
#: relative change of the interval's time at which they stop.
INERTIAL_STEPS = 60
INERTIAL_TOLERANCE = 1e-12


@njit(cache=True, error_model='numpy', nogil=True)
def inertial_times(dist: Any, inv_joint: Any, inv_input: Any, joint: float, actuator: float,
                   joint_inertia: float, actuator_inertia: float, rate0: float,
                   out: Any) -> None:  # pragma: no cover
    """Write the time (s) to reach each of ``dist`` of a slide with inertia, from ``rate0``.

    Along the slide's trajectory (the one degree of freedom of the distal contact) the
    motion is Lagrange's equation of one coordinate with viscous damping, ``I beta'' + C
    beta' = Q``, the generalised inertia and damping by virtual work
    (:func:`slide_rates`): ``I = joint_inertia |q'|^2 + actuator_inertia theta_a'^2``
    (kg m^2), ``C = joint |q'|^2 + actuator theta_a'^2`` (N m s/rad). ``inv_joint`` and
    ``inv_input`` are ``|q'|^2 / Q`` and ``theta_a'^2 / Q`` at the samples ``dist`` (rad of
    beta from the state, ascending from 0, along the motion): the inverse rates of
    :func:`slide_rates` at unit damping on the joints only and on the input only. Divided by
    Q the equation is ``m v' + n v = 1`` (v = |d beta/dt|, rad/s) with ``m = I/Q``, ``n =
    C/Q`` (``1/n`` the quasi-static rate). On each interval m and n are the means of their
    ends' values and the equation is solved exactly: ``v(t) = u + (v0 - u) e^(-t/tau)``,
    ``u = 1/n``, ``tau = m/n``, and the time to cover the interval is the root of
    ``u t + (v0 - u) tau (1 - e^(-t/tau)) = d`` (Newton in its bracket). Without inertia
    (m = 0) that is the trapezoidal rule of ``n`` that :mod:`~grasp_state_monitor.core.advice.
    motion` applies. The term ``I'(beta) beta'^2 / 2`` of a varying inertia is left out
    (-0.6 to -1.1 % of the time of the 2F-85's losses from rest, docs/motion_calibration.md).
    ``rate0`` (rad/s, >= 0) is the state's rate along the motion. Where Q vanishes or
    points the other way (an inverse rate not finite or not positive) the time is inf from
    there on.
    """
    out[0] = 0.0
    v = rate0
    for i in range(dist.shape[0] - 1):
        aj = (inv_joint[i] + inv_joint[i + 1]) * 0.5
        aa = (inv_input[i] + inv_input[i + 1]) * 0.5
        n = joint * aj + actuator * aa
        m = joint_inertia * aj + actuator_inertia * aa
        d = dist[i + 1] - dist[i]
        if not (inv_joint[i] > 0.0 and inv_joint[i + 1] > 0.0 and math.isfinite(n)
                and n > 0.0 and out[i] < math.inf):
            out[i + 1] = math.inf
            continue
        if not m > 0.0:
            out[i + 1], v = out[i] + d * n, 1.0 / n
            continue
        dt, v = interval_time(d, 1.0 / n, n / m, v)
        out[i + 1] = out[i] + dt


@njit(cache=True, error_model='numpy', nogil=True)
def interval_time(d: float, u: float, b: float, v0: float
                  ) -> tuple[float, float]:  # pragma: no cover
    """Time (s) and exit rate (rad/s) of ``v' = b (u - v)`` from ``v0`` over a distance d.

    ``x(t) = u t + (v0 - u) (1 - e^(-b t)) / b`` grows with t (u > 0, v0 >= 0); its root
    of ``x = d`` (rad) lies between ``d / max(u, v0)`` and ``d / u + 1/b``.
    """
    lo, hi = d / max(u, v0), d / u + (1.0 / b if v0 < u else 0.0)
    t = min(max(d / u, lo), hi)
    for _ in range(INERTIAL_STEPS):
        decay = math.exp(-b * t)
        f = u * t - (v0 - u) * math.expm1(-b * t) / b - d
        if f > 0.0:
            hi = t
        else:
            lo = t
        rate = u + (v0 - u) * decay
        step = t - f / rate if rate > 0.0 else 0.5 * (lo + hi)
        if not lo < step < hi:
            step = 0.5 * (lo + hi)
        if abs(step - t) <= INERTIAL_TOLERANCE * t:
            t = step
            break
        t = step
    return t, u + (v0 - u) * math.exp(-b * t)


# -- the input on its travel limit: the springs peel the pad off (the time to event) ---------

#: Steps of the locked-input motion (:func:`peel_time`) over the contact's separation.
PEEL_STEPS = 32
#: Distance (rad) of theta_a to its travel limit within which a slide's end is on it (the
#: march resolves the limit's crossing to :data:`BETA_TOLERANCE` of beta).
INPUT_END_TOLERANCE = 1e-6


@njit(cache=True, error_model='numpy', nogil=True)
def peel_slope(c: Any, th1: float, th2: float, k2: float, gap: float, rad: float,
               sign: float, joint: float
               ) -> tuple[float, float, float, float]:  # pragma: no cover
    """Return d(theta1, theta2, k2, t)/d gap of the locked-input motion (rad/m, 1, s/m).

    With the input locked the finger moves along ``u = sign (ga2, -ga1)`` (``grad theta_a . u
    = 0``, module docstring), driven by the springs' generalised force ``Q = T . u`` and held
    by the joints' damping ``M = joint |u|^2`` (N m s/rad; the input does not move, its
    damping does not act): ``ds/dt = Q / M`` (virtual work, as :func:`slide_rates`). The
    object is fixed; the gap between it and the pad (m) and the pad's point facing it, at k2
    (m), change as ``d gap/ds = -(l1 cos phi2 + k2) u1 - k2 u2`` and ``d k2/ds = (rad + gap -
    l1 sin phi2) u1 + (rad + gap) u2`` (phi2 = theta2 + angle2; ``rad`` the object's radius
    plus the pad's offset, m). NaN where the springs do not drive the finger off the object.
    """
    phi2 = th2 + c[ANG2]
    e2r, e2i = math.cos(phi2), math.sin(phi2)
    _, ga1, ga2, _ = transmission(c, th1, th2, e2r, e2i)
    u1, u2 = sign * ga2, -sign * ga1
    q = -c[K1S] * (th1 - c[R1S]) * u1 - c[K2S] * (th2 - c[R2S]) * u2
    dg = -(c[L1] * e2r + k2) * u1 - k2 * u2
    if not (q > 0.0 and dg > 0.0):
        return math.nan, math.nan, math.nan, math.nan
    dk = (rad + gap - c[L1] * e2i) * u1 + (rad + gap) * u2
    return u1 / dg, u2 / dg, dk / dg, joint * (u1 * u1 + u2 * u2) / (q * dg)


@njit(cache=True, error_model='numpy', nogil=True)
def peel_time(c: Any, th1: float, k2: float, th2: float, rad: float, joint: float,
              separation: float) -> float:  # pragma: no cover
    """Time (s) for the springs to peel the pad off the object, the input on its limit.

    The second phase of :data:`EVENT_LOST` on the input's travel limit (module docstring):
    :func:`locked_peel` from the end of the slide (theta1 (rad), k2 (m), theta2 (rad);
    ``rad``: the object's radius plus the pad's offset, m). 0 without separation (m), joint
    damping (N m s/rad) or input travel, and where theta_a is not on its travel limit
    (within :data:`INPUT_END_TOLERANCE`).
    """
    if not (separation > 0.0 and joint > 0.0 and c[HAS_INPUT] != 0.0):
        return 0.0
    phi2 = th2 + c[ANG2]
    theta_a = transmission(c, th1, th2, math.cos(phi2), math.sin(phi2))[0]
    if not two_sided(theta_a, c[INPUT_MIN], c[INPUT_MAX]) <= INPUT_END_TOLERANCE:
        return 0.0   # the slide did not end on the input's limit
    return locked_peel(c, th1, k2, th2, rad, joint, separation)


@njit(cache=True, error_model='numpy', nogil=True)
def locked_peel(c: Any, th1: float, k2: float, th2: float, rad: float, joint: float,
                separation: float) -> float:  # pragma: no cover
    """Time (s) of the locked-input motion from (theta1, k2, theta2) until the contact is gone.

    The finger moves with the input locked (:func:`peel_slope`) until the pad has left the
    object by ``separation`` (m: the contact's compression where the slide ended, which the
    rigid model does not hold), or the pad's point facing the object has left the pad (k2
    outside [start, l2]). The time is ``integral of (dt/d gap) d gap`` by the midpoint rule
    over :data:`PEEL_STEPS` equal steps; inf where the springs do not drive the finger off
    the object. Angles rad, lengths m (``rad``: the object's radius plus the pad's offset),
    ``joint`` N m s/rad.
    """
    sign = 1.0 if peel_slope(c, th1, th2, k2, 0.0, rad, 1.0, joint)[3] > 0.0 else -1.0
    h = separation / PEEL_STEPS
    total = gap = 0.0
    for _ in range(PEEL_STEPS):
        a1, a2, ak, _ = peel_slope(c, th1, th2, k2, gap, rad, sign, joint)
        b1, b2, bk, bt = peel_slope(c, th1 + 0.5 * h * a1, th2 + 0.5 * h * a2,
                                    k2 + 0.5 * h * ak, gap + 0.5 * h, rad, sign, joint)
        if not bt > 0.0:
            return math.inf
        th1, th2, k2, gap, total = th1 + h * b1, th2 + h * b2, k2 + h * bk, gap + h, total + h * bt
        if k2 < c[START] or k2 > c[L2]:
            break
    return total

# -- the plane of a finger whose answers do not depend on theta1 ---------------------------


@njit(cache=True, error_model='numpy', nogil=True)
def beta_limit(c: Any, dc: float, rad: float) -> float:  # pragma: no cover
    """Largest |beta| (rad) for which trajectory dc stays on the phalanx, k2 <= l2."""
    if dc <= 0.0:
        return 0.0
    l1 = c[L1]
    cos_b = (dc * dc + l1 * l1 - c[L2] * c[L2] - rad * rad) / (2.0 * dc * l1)
    return math.acos(min(max(cos_b, -1.0), 1.0))


@njit(cache=True, error_model='numpy', nogil=True)
def beta_base(c: Any, dc: float, rad: float) -> float:  # pragma: no cover
    """Smallest |beta| (rad) at which trajectory dc is on the phalanx, k2 >= 0.

    0 for a point. A circle of radius Rc reaches k2 = 0 where ``|w| = Rc``; nearer beta = 0
    it would lie behind the distal joint (the two arcs of the trajectory on the phalanx are
    ``beta_base <= |beta| <= beta_limit``).
    """
    if dc <= 0.0 or rad == 0.0:
        return 0.0
    l1 = c[L1]
    cos_b = (dc * dc + l1 * l1 - rad * rad) / (2.0 * dc * l1)
    return math.acos(min(max(cos_b, -1.0), 1.0))


@njit(cache=True, error_model='numpy', nogil=True)
def table_beta(u: float, base: float, top: float) -> float:  # pragma: no cover
    """Beta (rad) of the table coordinate u in [-1, 1]: ``sign(u) (base + |u| (top - base))``.

    The table samples the arcs of a trajectory on the phalanx, base <= |beta| <= top, not the
    gap between them.
    """
    b = base + abs(u) * (top - base)
    return b if u >= 0.0 else -b


@njit(cache=True, error_model='numpy', nogil=True)
def table_u(beta: float, base: float, top: float) -> float:  # pragma: no cover
    """Return the table coordinate of beta (rad): :func:`table_beta` inverted, clamped."""
    if not top > base:
        return 0.0
    u = (abs(beta) - base) / (top - base)
    u = min(max(u, 0.0), 1.0)
    return u if beta >= 0.0 else -u


@njit(cache=True, error_model='numpy', nogil=True)
def sample_code(c: Any, beta: float, dc: float, rad: float, ta: float,
                scratch: Any) -> tuple[int, float]:  # pragma: no cover
    """Return ``(event, g)`` at one sample of a table.

    The event is the first of :data:`EVENTS` reached (the equilibrium aside: it depends on
    the direction); g has the sign of -d beta/dt.
    """
    margins_into(c, beta, dc, rad, 0.0, ta, 1.0, scratch)
    for row in range(ROWS - 1):
        if not scratch[row] > 0.0:
            return EVENTS[row], -scratch[ROW_EQUILIBRIUM]
    return EVENT_NONE, -scratch[ROW_EQUILIBRIUM]


@njit(cache=True, error_model='numpy', nogil=True)
def goes_round(c: Any, lo: float, hi: float, th_lo: float, dc: float,
               rad: float) -> bool:  # pragma: no cover
    """Whether theta2 goes round +-pi between lo and hi, rather than swinging fast.

    Near the distal joint theta2 swings fast along a trajectory: a jump of more than pi
    between two samples is a wrap only if it stays one between :data:`SUB_SAMPLES`
    sub-samples.
    """
    prev = th_lo
    for q in range(1, SUB_SAMPLES):
        th2 = theta2_at(c, lo + (hi - lo) * (q / (SUB_SAMPLES - 1)), dc, rad)
        if abs(th2 - prev) > math.pi:
            return True
        prev = th2
    return False


@njit(cache=True, error_model='numpy', nogil=True)
def first_crossed(c: Any, dc: float, rad: float, ta: float, a: float, b: float,
                  scratch: Any) -> int:  # pragma: no cover
    """Return the event first crossed from beta = a (none reached) to b (several), or 0."""
    m_b = np.empty(WIDTH)
    margins_into(c, a, dc, rad, 0.0, ta, 1.0, scratch)
    margins_into(c, b, dc, rad, 0.0, ta, 1.0, m_b)
    path = (dc, rad, 0.0, ta)
    reached, best_event, best = 0, EVENT_NONE, math.inf
    for row in range(ROWS - 1):
        if m_b[row] > 0.0:
            continue
        reached += 1
        mlo = scratch[row]
        beta = crossing(c, path, 1.0, row, a, b, mlo, m_b[row], np.empty(WIDTH))
        if abs(beta - a) < best:
            best_event, best = EVENTS[row], abs(beta - a)
    return best_event if reached > 1 else EVENT_NONE


@njit(cache=True, error_model='numpy', nogil=True)
def local_stop(c: Any, dc: float, rad: float, beta0: float, sb: float, step: float,
               ta: float) -> int:  # pragma: no cover
    """Return the event a state meets within :data:`LOCAL_STEPS` table steps ahead, or 0.

    The state's own trajectory is walked a table step at a time; the first event crossed in
    the first step that reaches one is found as by the march (:func:`first_event`).
    """
    m0 = np.empty(WIDTH)
    m1 = np.empty(WIDTH)
    scratch = np.empty(WIDTH)
    path = (dc, rad, beta0, ta)
    margins_into(c, beta0, dc, rad, beta0, ta, sb, m0)
    lo = beta0
    for q in range(1, LOCAL_STEPS + 1):
        hi = beta0 + sb * step * q
        if margins_into(c, hi, dc, rad, beta0, ta, sb, m1):
            return first_event(c, path, sb, lo, hi, m0, m1, scratch)[0]
        lo = hi
        m0[:] = m1
    return EVENT_NONE


@njit(cache=True, error_model='numpy', nogil=True)
def family_coordinates(c: Any, k2: Any, theta2: Any, rad: float, s0: int, s1: int, dcs: Any,
                       betas: Any) -> None:  # pragma: no cover
    """Write the trajectory dc (m) and the angle beta (rad) on it of the states s0 to s1 - 1.

    The object's centre seen from the proximal joint, ``l1 + (k2 - i rad) e^{i phi2}`` (paper
    eq. 14, 16-17), is ``dc e^{i beta}``.
    """
    for s in range(s0, s1):
        phi2 = theta2[s] + c[ANG2]
        cx = c[L1] + k2[s] * math.cos(phi2) - rad * math.sin(phi2)
        cy = k2[s] * math.sin(phi2) + rad * math.cos(phi2)
        dcs[s], betas[s] = math.hypot(cx, cy), math.atan2(cy, cx)


@njit(cache=True, error_model='numpy', nogil=True)
def fill_table(c: Any, lo: float, span: float, rad: float, ta: float, j0: int, j1: int,
               code: Any, nxt: Any, prv: Any, ends: Any) -> None:  # pragma: no cover
    """Tabulate the trajectories j0 to j1 - 1 and their stops (see :func:`table_states`).

    Trajectory j of the table's ``trajectories`` has ``dc = lo + span j / (trajectories -
    1)`` (m); each is tabulated on its own, so the table can be filled a range of rows at a
    time. ``code[j, i, 0]`` is the event that stops a motion with beta increasing at sample
    i of trajectory j, ``code[j, i, 1]`` one with beta decreasing: the same but where
    several events are reached at a sample next to one that reaches none, where each is the
    event crossed first coming from that side (:func:`first_crossed`). ``nxt[j, i]``
    (``prv[j, i]``) is the first sample at or after (at or before) i where a motion with
    beta increasing (decreasing) stops, ``samples`` (-1) if none; ``ends[j, 0]`` and
    ``ends[j, 1]`` are the signs of d theta2/dt leaving the trajectory's two ends.
    """
    trajectories, samples = nxt.shape
    scratch = np.empty(WIDTH)
    for j in range(j0, j1):
        dc = lo + span * (j / (trajectories - 1))
        top, base = beta_limit(c, dc, rad), beta_base(c, dc, rad)
        prev_th2 = prev_beta = 0.0
        th2_0 = th2_1 = 0.0
        for i in range(samples):
            beta = table_beta(2.0 * i / (samples - 1) - 1.0, base, top)
            event, g = sample_code(c, beta, dc, rad, ta, scratch)
            th2 = scratch[AT_THETA2]
            if i > 0 and abs(th2 - prev_th2) > math.pi and goes_round(
                    c, prev_beta, beta, prev_th2, dc, rad):
                event = EVENT_LIMIT   # the joint went round: its limit
            if i == 0:
                th2_0 = th2
            elif i == 1:
                th2_1 = th2
            code[j, i, 0] = code[j, i, 1] = event
            nxt[j, i] = i if (event != EVENT_NONE or g >= 0.0) else samples
            prv[j, i] = i if (event != EVENT_NONE or g <= 0.0) else -1
            if i == samples - 1:
                d = (th2 - prev_th2 + math.pi) % (2.0 * math.pi) - math.pi
                ends[j, 0] = 1 if d > 0.0 else (-1 if d < 0.0 else 0)
            prev_th2, prev_beta = th2, beta
        d = (th2_0 - th2_1 + math.pi) % (2.0 * math.pi) - math.pi
        ends[j, 1] = 1 if d > 0.0 else (-1 if d < 0.0 else 0)
        for i in range(samples):
            if code[j, i, 0] == EVENT_NONE:
                continue
            beta = table_beta(2.0 * i / (samples - 1) - 1.0, base, top)
            if i > 0 and code[j, i - 1, 0] == EVENT_NONE:
                before = table_beta(2.0 * (i - 1) / (samples - 1) - 1.0, base, top)
                first = first_crossed(c, dc, rad, ta, before, beta, scratch)
                if first != EVENT_NONE:
                    code[j, i, 0] = first
            if i < samples - 1 and code[j, i + 1, 1] == EVENT_NONE:
                after = table_beta(2.0 * (i + 1) / (samples - 1) - 1.0, base, top)
                first = first_crossed(c, dc, rad, ta, after, beta, scratch)
                if first != EVENT_NONE:
                    code[j, i, 1] = first
        for i in range(samples - 2, -1, -1):
            nxt[j, i] = min(nxt[j, i], nxt[j, i + 1])
        for i in range(1, samples):
            prv[j, i] = max(prv[j, i], prv[j, i - 1])


@njit(cache=True, error_model='numpy', nogil=True)
def table_states(c: Any, k2: Any, theta2: Any, dcs: Any, betas: Any, ta: float, rad: float,
                 lo: float, span: float, code: Any, nxt: Any, prv: Any, ends: Any, s0: int,
                 s1: int, event: Any, direction: Any) -> None:  # pragma: no cover
    """Classify the states s0 to s1 - 1 of a finger whose answers do not depend on theta1.

    Every distal-only state lies on one trajectory of the object's family (``dcs``,
    ``betas``: :func:`family_coordinates`). The events are computed once on a table of
    trajectories x samples spanning the states' dc from ``lo`` over ``span`` (m)
    (:func:`fill_table`); each state is mapped to its nearest trajectory and position, and
    the first stop in its direction of motion is read from cumulative index tables
    (:func:`table_event`). A state that starts on an event is that event; one on a joint
    limit whose motion leaves it is marched (:func:`march`). Near a frontier the answer may
    differ from the exact march by about one table step. Each state is classified on its
    own, so the states can be taken a range at a time.

    Writes the EVENT_* code ending each state's slide into ``event`` and the sign of d
    theta2/dt at its end into ``direction`` (for an exit: +1 closing, -1 opening).
    """
    scratch = np.empty(WIDTH)
    for s in range(s0, s1):
        margins_into(c, betas[s], dcs[s], rad, betas[s], ta, 1.0, scratch)
        g0 = -scratch[ROW_EQUILIBRIUM]
        start = start_event(c, 0.0, k2[s], theta2[s], scratch)
        if start in (EVENT_LIMIT, EVENT_STOP, EVENT_INPUT_LIMIT):
            m = march(c, 0.0, k2[s], theta2[s], ta, rad)
            event[s], direction[s] = m[0], m[6]
        elif start != EVENT_NONE or g0 == 0.0:
            event[s] = EVENT_EQUILIBRIUM if start == EVENT_NONE else start
            direction[s] = 0
        else:
            event[s], direction[s] = table_event(c, dcs[s], betas[s], g0 < 0.0, rad, ta, lo,
                                                 span, code, nxt, prv, ends)


@njit(cache=True, error_model='numpy', nogil=True)
def table_event(c: Any, dc: float, beta: float, rising: bool, rad: float, ta: float,
                lo: float, span: float, code: Any, nxt: Any, prv: Any,
                ends: Any) -> tuple[int, int]:  # pragma: no cover
    """Return the event ending a slide from (dc, beta) and the sign of d theta2/dt there.

    Read from :func:`fill_table`'s tables (dc from ``lo`` over ``span``, m): the state's
    nearest trajectory and position, then the first stop in its direction of motion
    (``rising``: beta increasing), or a stop on its own trajectory within
    :data:`LOCAL_STEPS` samples of it.
    """
    trajectories, samples = nxt.shape
    j = round((dc - lo) / span * (trajectories - 1))
    j = min(max(j, 0), trajectories - 1)
    # The state's place along its own arc on the phalanx (beta_base to beta_limit), on
    # the nearest trajectory of the table.
    top, base = beta_limit(c, dc, rad), beta_base(c, dc, rad)
    pos = (table_u(beta, base, top) + 1.0) * 0.5 * (samples - 1)
    pos = min(max(pos, 0.0), samples - 1.0)
    i_lo = math.floor(pos)
    i_hi = min(i_lo + 1, samples - 1)
    side = 0 if rising else 1
    if side == 0:
        k = nxt[j, i_hi]
        gone = k >= samples
    else:
        k = prv[j, i_lo]
        gone = k < 0
    direction = int(ends[j, side])
    # Samples from the state to the table's stop (or to the end of the trajectory).
    ahead = ((samples if gone else k) - i_hi) if side == 0 else (i_lo - (-1 if gone else k))
    if ahead <= LOCAL_STEPS:
        # The table's stop is within a few samples: on the state's own trajectory (a
        # neighbour's stop may lie on either side of the state) the event the state
        # meets first within those samples, if any, is its end.
        sb = 1.0 if side == 0 else -1.0
        near = local_stop(c, dc, rad, beta, sb, 2.0 * (top - base) / (samples - 1), ta)
        if near != EVENT_NONE:
            return int(near), direction
    if gone:
        return EVENT_EXIT, direction
    hit = code[j, k, side]
    # A stop where only g changes sign is the locus; with friction the band (|g| <=
    # band, band >= 0) is always entered first, even where it is thinner than a step.
    if hit != EVENT_NONE:
        return int(hit), direction
    return (EVENT_FRICTION if c[MU] > 0.0 else EVENT_EQUILIBRIUM), direction


@njit(cache=True, error_model='numpy', nogil=True)
def line_states(c: Any, vertex_k2: Any, theta2: Any, ta: float, length: float,
                vertex_event: Any, vertex_direction: Any, s0: int, s1: int, event: Any,
                direction: Any, rule: Any) -> None:  # pragma: no cover
    """Decide the line contacts s0 to s1 - 1 from their vertices (paper sect. 4.3.1).

    Of ``n`` line contacts of length ``length`` (m) at ``theta2``, ``vertex_k2`` holds the
    ``n`` vertices 1 (k2, m), then the ``n`` vertices 2 (k2 + length, at most l2; on the
    phalanx if k2 + length <= l2), and ``vertex_event`` and ``vertex_direction`` their ends
    as points classified on one table (:func:`table_states`). The rules of
    :func:`line_rule` decide; writes the rule into ``rule`` and the end into ``event`` and
    ``direction`` (a held line: :data:`EVENT_EQUILIBRIUM`, direction 0).
    """
    n = theta2.shape[0]
    rad = c[OFF2]
    for s in range(s0, s1):
        d1 = start_direction(c, vertex_k2[s], theta2[s], ta, rad)
        d2 = start_direction(c, vertex_k2[n + s], theta2[s], ta, rad)
        on = vertex_k2[s] + length <= c[L2]
        r, decider = line_rule(stable(c, vertex_event[s]), d1, on,
                               stable(c, vertex_event[n + s]), d2)
        rule[s] = r
        if decider == HELD:
            event[s], direction[s] = EVENT_EQUILIBRIUM, 0
        elif decider == VERTEX1:
            event[s], direction[s] = vertex_event[s], vertex_direction[s]
        else:
            event[s], direction[s] = vertex_event[n + s], vertex_direction[n + s]


@njit(cache=True, error_model='numpy', nogil=True)
def line_rules(s1: Any, d1: Any, on: Any, s2: Any, d2: Any, rule: Any,
               decider: Any) -> None:  # pragma: no cover
    """Apply :func:`line_rule` to many vertex pairs (1-d arrays of one length)."""
    for i in range(s1.shape[0]):
        rule[i], decider[i] = line_rule(s1[i], d1[i], on[i], s2[i], d2[i])
