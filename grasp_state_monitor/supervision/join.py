"""The join by header stamp of a finger's three input streams, and when a finger is STALE.

A finger has one joint stream and two contact streams (proximal, distal), each a history of
accepted samples in stamp order, kept for :func:`history_span` s. The state is evaluated at
the newest stamp that the joint stream and every live contact stream have reached, with each
stream's newest sample at or before that time (never a later one), so a contact message
arriving before the joint message of the same instant does not pair with the previous joint
angles. A stream without a sample of that instant (a lost message) contributes its newest
earlier one: sample-and-hold, for at most ``contact_timeout``, and the report gives the age
of each contact used (``proximal_contact_age``, ``distal_contact_age``). A contact stream
whose newest sample is more than ``contact_timeout`` older than the finger's newest sample
counts as lost.

Times in s (header stamps; the caller's clock ``now_s``), angles in rad, rates in rad/s,
contact locations in m (or the finger's length unit).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
import math
from typing import TypeVar

from grasp_state_monitor.supervision.observer import Estimate
from grasp_state_monitor.supervision.settings import FingerSettings, MonitorSettings
import numpy as np

__all__ = ['HISTORY', 'MISSING_SAMPLE', 'NO_SAMPLE', 'ContactSample', 'Joined', 'JointSample',
           'at', 'history_span', 'join', 'join_columns', 'retained_start', 'stale_columns',
           'stale_reason', 'trim']

#: Most samples kept per input stream (a bound on memory whatever the rates; at 1 kHz it
#: holds 4 s, more than :func:`history_span` with the default timeouts).
HISTORY = 4096


@dataclass(frozen=True)
class JointSample:
    """An accepted joint sample.

    Attributes:
        stamp_s: Header stamp (s).
        theta1: Proximal joint angle (rad).
        theta2: Distal joint angle (rad).
        rate: Measured or estimated d theta1/dt at this sample (rad/s); None if unknown.
        estimate: The observer's estimate these angles come from (a finger read from its
            actuator and a tactile pad), None for measured joints.
    """

    stamp_s: float
    theta1: float
    theta2: float
    rate: float | None
    estimate: Estimate | None = None


@dataclass(frozen=True)
class ContactSample:
    """An accepted contact sample.

    Attributes:
        stamp_s: Header stamp (s).
        x: Contact location along the phalanx from its own joint (m); NaN = no contact.
    """

    stamp_s: float
    x: float


_S = TypeVar('_S', JointSample, ContactSample)

#: A joined instant: ``(t, joints, proximal, distal)``: the time (s) of the join, the joint
#: sample, and the contact samples present at it (None: stream lost or no contact (NaN)).
Joined = tuple[float, JointSample, ContactSample | None, ContactSample | None]
#: What :func:`join` gives for a sample that a stream does not have (see :func:`at`).
_MISSING = ContactSample(math.nan, math.nan)


def history_span(monitor: MonitorSettings) -> float:
    """Time (s) a stream's samples are kept behind its newest one, for the join.

    The joined time is at most ``contact_timeout`` behind the newest contact of a live
    stream, and a joint stream older than ``joint_timeout`` makes the finger STALE: a span of
    both covers every joined time that can occur.
    """
    return monitor.contact_timeout + monitor.joint_timeout


def trim(samples: deque[_S], span_s: float) -> None:
    """Drop the samples stamped more than ``span_s`` (s) before the newest one."""
    oldest = samples[-1].stamp_s - span_s
    while samples[0].stamp_s < oldest:
        samples.popleft()


def at(samples: deque[_S], t: float) -> _S | None:
    """Return the newest sample stamped at or before ``t``, None if every one is later.

    >>> s = deque([ContactSample(1.0, 0.1), ContactSample(2.0, 0.2)])
    >>> at(s, 1.5).x, at(s, 9.0).x, at(s, 0.0)
    (0.1, 0.2, None)
    """
    newest = samples[-1]
    if newest.stamp_s <= t:
        return newest
    for sample in reversed(samples):
        if sample.stamp_s <= t:
            return sample
    return None


def stale_reason(settings: FingerSettings, monitor: MonitorSettings,
                 joints: Sequence[JointSample], proximal: Sequence[ContactSample],
                 distal: Sequence[ContactSample], now_s: float) -> str | None:
    """Say why the finger is STALE at clock time ``now_s`` (s), or None if it is not.

    It is STALE without a joint state, when the newest one is more than ``joint_timeout``
    older than ``now_s``, before the first message on each contact stream, and when a
    contact stream's newest sample is more than ``contact_timeout`` older than ``now_s``:
    a sensor that went silent (or whose frames are all refused) is not an object gone,
    which the sensor says with a message of its own (NaN, or a pad without pressure).
    """
    tactile = settings.tactile
    if not joints:
        names = (settings.actuator_joint if tactile is not None else
                 f'{settings.proximal_joint}, {settings.distal_joint}')
        return f'no input yet: no joint state for {names}'
    age = now_s - joints[-1].stamp_s
    if age > monitor.joint_timeout:
        return f'joint state is {age:.2f} s old (joint_timeout {monitor.joint_timeout:g} s)'
    if not proximal or not distal:
        missing = [tactile.topic] if tactile is not None else [
            settings.topic(w) or w for w, buf in (('proximal', proximal), ('distal', distal))
            if not buf]
        return f"no input yet: no contact message on {', '.join(missing)}"
    return _silent(settings, monitor, proximal[-1].stamp_s, distal[-1].stamp_s, now_s)


def _silent(settings: FingerSettings, monitor: MonitorSettings, proximal_s: float,
            distal_s: float, now_s: float) -> str | None:
    """Say which contact stream went silent: newest stamp (s) ``contact_timeout`` behind."""
    for which, stamp_s in (('proximal', proximal_s), ('distal', distal_s)):
        age = now_s - stamp_s
        if age > monitor.contact_timeout:
            tactile = settings.tactile
            what = (f'usable pressure frame on {tactile.topic}' if tactile is not None else
                    f'contact message on {settings.topic(which) or which}')
            return (f'no {what} for {age:.2f} s (contact_timeout '
                    f'{monitor.contact_timeout:g} s)')
    return None


def join(joints: deque[JointSample], proximal: deque[ContactSample],
         distal: deque[ContactSample], contact_timeout: float) -> Joined | None:
    """Join the three non-empty streams by stamp (see the module docstring).

    Args:
        joints: The joint stream, oldest first.
        proximal: The proximal contact stream, oldest first.
        distal: The distal contact stream, oldest first.
        contact_timeout: A contact stream this much (s) behind the newest sample is lost.

    Returns:
        ``(t, joints, proximal, distal)`` (see :data:`Joined`), or None if a stream holds no
        sample at or before the joined time (its history starts later).
    """
    newest = joints[-1]
    t_joint = newest.stamp_s
    t_prox, t_dist = proximal[-1].stamp_s, distal[-1].stamp_s
    t_newest = max(t_joint, t_prox, t_dist)
    prox_live = t_newest - t_prox <= contact_timeout
    dist_live = t_newest - t_dist <= contact_timeout
    t = t_joint
    if prox_live and t_prox < t:
        t = t_prox
    if dist_live and t_dist < t:
        t = t_dist
    joint = newest if t_joint <= t else at(joints, t)
    # Inline (this is the per-sample hot path): the sample at t, None if lost or NaN.
    prox = (proximal[-1] if t_prox <= t else at(proximal, t) or _MISSING) if prox_live else None
    dist = (distal[-1] if t_dist <= t else at(distal, t) or _MISSING) if dist_live else None
    if joint is None or prox is _MISSING or dist is _MISSING:
        return None
    if prox is not None and prox.x != prox.x:
        prox = None
    if dist is not None and dist.x != dist.x:
        dist = None
    return t, joint, prox, dist


# -- the same join over whole columns (the batch replay) -------------------------------------

#: Index of "no sample" in :func:`join_columns`: the stream is lost or its contact is NaN.
NO_SAMPLE = -1
#: Index of "no sample at or before the joined time" (the join gives None).
MISSING_SAMPLE = -2


def retained_start(stamps: np.ndarray, span_s: float) -> np.ndarray:
    """Return, after each sample of a stream, the index of its oldest kept sample.

    The stream keeps :data:`HISTORY` samples at most and :func:`trim` drops those stamped
    more than ``span_s`` (s) before the newest; ``stamps`` (s) must not decrease.

    >>> retained_start(np.array([0.0, 1.0, 2.0, 3.5]), 1.5).tolist()
    [0, 0, 1, 2]
    """
    start = np.searchsorted(stamps, stamps - span_s, 'left')
    return np.maximum(start, np.arange(len(stamps)) - (HISTORY - 1))


def _at_columns(stamps: np.ndarray, start: np.ndarray, newest: np.ndarray,
                t: np.ndarray) -> np.ndarray:
    """Vector :func:`at`: the newest kept sample at or before ``t``, MISSING_SAMPLE if none."""
    k = np.minimum(np.searchsorted(stamps, t, 'right') - 1, newest)
    safe = np.maximum(newest, 0)
    return np.where(k >= start[safe], k, MISSING_SAMPLE)


def stale_columns(monitor: MonitorSettings, stamps: tuple[np.ndarray, np.ndarray, np.ndarray],
                  joints: np.ndarray, proximal: np.ndarray, distal: np.ndarray,
                  now: np.ndarray) -> np.ndarray:
    """Return where :func:`stale_reason` finds the finger STALE, at each clock time ``now``.

    Args:
        monitor: Timing (``joint_timeout``, ``contact_timeout``).
        stamps: Stamps (s) of the accepted (joint, proximal, distal) samples, in order.
        joints: Number of joint samples accepted at each instant.
        proximal: Number of proximal contact samples accepted at each instant.
        distal: The same for the distal contacts.
        now: Clock time (s) of each instant.
    """
    def newest(stream: np.ndarray, count: np.ndarray) -> np.ndarray:
        return stream[np.maximum(count - 1, 0)] if len(stream) else np.full(len(now), now)

    stale = (joints == 0) | (now - newest(stamps[0], joints) > monitor.joint_timeout) | (
        proximal == 0) | (distal == 0)
    for stream, count in ((stamps[1], proximal), (stamps[2], distal)):
        stale |= (count > 0) & (now - newest(stream, count) > monitor.contact_timeout)
    return stale


def join_columns(stamps: tuple[np.ndarray, np.ndarray, np.ndarray],
                 counts: tuple[np.ndarray, np.ndarray, np.ndarray],
                 contact_x: tuple[np.ndarray, np.ndarray], monitor: MonitorSettings
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`join` at many instants, each on the streams as they were then.

    Args:
        stamps: Stamps (s) of the accepted (joint, proximal, distal) samples, in order
            (not decreasing).
        counts: Number of samples of each stream accepted at each instant (>= 1).
        contact_x: Contact locations (m) of the accepted (proximal, distal) samples.
        monitor: Timing (``contact_timeout``; the history span).

    Returns:
        ``(t, joint, proximal, distal)`` per instant: the joined time (s) and the index of
        each stream's sample (:data:`NO_SAMPLE`: None in :func:`join`;
        :data:`MISSING_SAMPLE`: the join gives None).
    """
    span = history_span(monitor)
    (tj, tp, td), (cj, cp, cd) = stamps, counts
    nj, np_, nd = cj - 1, cp - 1, cd - 1
    t_joint, t_prox, t_dist = tj[nj], tp[np_], td[nd]
    t_newest = np.maximum(np.maximum(t_joint, t_prox), t_dist)
    prox_live = t_newest - t_prox <= monitor.contact_timeout
    dist_live = t_newest - t_dist <= monitor.contact_timeout
    t = t_joint.copy()
    t = np.where(prox_live & (t_prox < t), t_prox, t)
    t = np.where(dist_live & (t_dist < t), t_dist, t)
    joint = np.where(t_joint <= t, nj, _at_columns(tj, retained_start(tj, span), nj, t))
    picked = []
    for ts, newest, t_s, live, x in ((tp, np_, t_prox, prox_live, contact_x[0]),
                                     (td, nd, t_dist, dist_live, contact_x[1])):
        k = np.where(t_s <= t, newest, _at_columns(ts, retained_start(ts, span), newest, t))
        k = np.where(live, k, NO_SAMPLE)
        nan = (k >= 0) & np.isnan(x[np.maximum(k, 0)])
        picked.append(np.where(nan, NO_SAMPLE, k))
    return t, joint, picked[0], picked[1]
