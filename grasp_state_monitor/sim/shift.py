"""A shift of work in MuJoCo: grasps of one finger recorded back to back, each end known.

A bag of real work holds many grasps. :func:`record_shift` joins MuJoCo runs of one finger
(:class:`ShiftRun`, from :func:`simulate_grasp` for the paper's fingers or
:func:`gripper_grasp` for the Robotiq 2F-85) into one recording, with ``gap_s`` between
two runs in which the hand moves from the end of one grasp to the start of the next
without touching anything (contacts absent, the joints interpolated, the effort opening
then closing). Each grasp's end is what MuJoCo did (:func:`known_end`, in the names of
:data:`~grasp_state_monitor.conventions.GRASP_ENDS`):

* ``released``: the run opened the finger (a regrasp command, its opening simulated) and
  the contact left the phalanx; :func:`released_at_rest` asks for it once the grasp rests;
* ``lost_tip``: MuJoCo's contact reached the fingertip (an ejection);
* ``lost_separated``: MuJoCo's contact disappeared away from the tip;
* ``bag_end``: the run ended at rest with the object held (only the last run of a shift
  should, since the next gap would otherwise take the object away unseen).

The end time (:attr:`KnownGrasp.end_s`) is MuJoCo's: the time of the tip crossing, or of
the last contact before a separation or a release. Like the rest of :mod:`~grasp_state_monitor.sim`
this module does not import the numerical core. Times s, angles rad, torques in the run's
torque unit.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace
import math
from typing import Any

from grasp_state_monitor.conventions import BAG_END, LOST_SEPARATED, LOST_TIP, RELEASED
from grasp_state_monitor.sim.gripper_runs import GripperStart, run_gripper
from grasp_state_monitor.sim.simulate import Command, Controller, Samples, Scenario, simulate
import numpy as np

__all__ = ['KnownGrasp', 'ShiftRun', 'gripper_grasp', 'known_end', 'record_shift',
           'released_at_rest', 'simulate_grasp']

#: Joint speed (rad/s) under which :func:`released_at_rest` counts the finger at rest.
REST_SPEED = 0.01

#: The end of a MuJoCo run by its termination (simulate) or outcome (a gripper run).
_ENDS = {'released': RELEASED, 'RELEASED': RELEASED, 'tip': LOST_TIP,
         'EJECTION_CLOSING': LOST_TIP, 'EJECTION_OPENING': LOST_TIP,
         'separated': LOST_SEPARATED, 'DISTAL_CONTACT_LOST': LOST_SEPARATED}


def known_end(termination: str) -> str:
    """Return the grasp end of a run's termination or gripper outcome ('bag_end' if held).

    >>> known_end('tip'), known_end('DISTAL_CONTACT_LOST'), known_end('rest')
    ('lost_tip', 'lost_separated', 'bag_end')
    """
    return _ENDS.get(termination, BAG_END)


@dataclass(frozen=True)
class ShiftRun:
    """One MuJoCo grasp of a shift.

    Attributes:
        samples: Its samples, from t = 0.
        end: Its end (:func:`known_end`).
        end_s: MuJoCo's time of the end in the run (s), None for ``bag_end``.
        outcome: MuJoCo's outcome of the grasp (None when it was released).
    """

    samples: Samples
    end: str
    end_s: float | None
    outcome: str | None


@dataclass(frozen=True)
class KnownGrasp:
    """One grasp of a recorded shift, in the shift's time (s).

    Attributes:
        start_s: Its first sample.
        end_s: MuJoCo's time of its end (None for ``bag_end``).
        end: Its end.
        outcome: MuJoCo's outcome.
    """

    start_s: float
    end_s: float | None
    end: str
    outcome: str | None


def released_at_rest(hold_s: float = 0.05, speed: float = REST_SPEED) -> Controller:
    """Return a controller that opens the finger (a regrasp) once it has rested ``hold_s`` s.

    At rest: both joint speeds of the samples below ``speed`` (rad/s). ``hold_s`` must be
    shorter than the runs' own rest hold (0.15 s), or the run ends at rest first.
    """
    since: list[float | None] = [None]

    def control(t: float, sample: Mapping[str, float]) -> Command | None:
        still = max(abs(sample['omega1']), abs(sample['omega2'])) < speed
        since[0] = (since[0] if since[0] is not None else t) if still else None
        if since[0] is not None and t - since[0] >= hold_s:
            return Command(regrasp=True)
        return None

    return control


def _last_contact(samples: Samples) -> float | None:
    """Time (s) of the run's last sample with a distal contact, None if none."""
    present = np.flatnonzero(np.isfinite(samples.k2))
    return float(samples.t[present[-1]]) if len(present) else None


def simulate_grasp(scenario: Scenario, *, release: bool = False, rate: float = 200.0,
                   noise_std: float = 0.0, seed: int = 0) -> ShiftRun:
    """Run a paper finger's scenario; with ``release``, open the finger once it rests.

    The noise (rad; contacts ``noise_std * l1``) is that of
    :func:`~grasp_state_monitor.sim.simulate.simulate`.
    """
    result = simulate(scenario, rate=rate, noise_std=noise_std, seed=seed,
                      controller=released_at_rest() if release else None)
    truth = result.truth
    end = known_end(truth.termination)
    end_s = (truth.released_time if end == RELEASED else
             truth.time_lost if end in (LOST_TIP, LOST_SEPARATED) else None)
    return ShiftRun(result.samples, end, end_s, truth.outcome)


def gripper_grasp(start: GripperStart, *, release: bool = False, rate: float = 200.0,
                  seconds: float = 4.0) -> ShiftRun:
    """Run a 2F-85 start (:func:`~grasp_state_monitor.sim.gripper_runs.run_gripper`).

    With ``release`` the finger is opened once it rests: the gripper run stops at the
    command with the object on the pad, and the opening is the gap that follows it in the
    shift (:func:`record_shift`), so the end time is that of the run's last sample.
    """
    run = run_gripper(start, rate=rate, seconds=seconds,
                      controller=released_at_rest() if release else None)
    end = known_end(str(run.outcome))
    end_s = (run.time_lost if end in (LOST_SEPARATED, LOST_TIP) else
             _last_contact(run.samples) if end == RELEASED else None)
    return ShiftRun(run.samples, end, end_s, run.outcome)


#: The array fields of :class:`~grasp_state_monitor.sim.simulate.Samples`.
_ARRAYS = tuple(f.name for f in fields(Samples) if f.type in ('np.ndarray', np.ndarray))
#: The joint fields interpolated across a gap (velocities follow from them).
_MOVED = (('theta1', 'omega1'), ('theta2', 'omega2'),
          ('actuator_position', 'actuator_velocity'))


def _gap(a: Samples, b: Samples, gap_s: float) -> dict[str, np.ndarray]:
    """Return the samples between the end of run ``a`` and the start of ``b`` (no contact)."""
    period = 1.0 / a.rate
    n = max(round(gap_s / period) - 1, 1)
    u = np.arange(1, n + 1) / (n + 1)
    out: dict[str, np.ndarray] = {'t': a.t[-1] + period * np.arange(1, n + 1)}
    for angle, speed in _MOVED:
        x0, x1 = float(getattr(a, angle)[-1]), float(getattr(b, angle)[0])
        out[angle] = x0 + (x1 - x0) * u
        out[speed] = np.full(n, (x1 - x0) / ((n + 1) * period))
    torque = float(np.nanmax(np.abs(a.effort))) if len(a.effort) else 0.0
    out['effort'] = np.where(u < 0.5, -torque, torque)
    for name in ('k1', 'k2'):
        out[name] = np.full(n, math.nan)
    for name in ('f1', 'f2'):
        out[name] = np.zeros(n)
    for name in ('joint_valid', 'proximal_valid', 'distal_valid'):
        out[name] = np.ones(n, dtype=bool)
    return out


def record_shift(runs: Sequence[ShiftRun], gap_s: float = 0.6, noise_std: float = 0.0,
                 seed: int = 0) -> tuple[Samples, list[KnownGrasp]]:
    """Join the runs of one finger into one recording, ``gap_s`` (s) apart (module docstring).

    Every run must have the same sample rate, scales and names. The gap's samples get the
    joint noise ``noise_std`` (rad) from a generator seeded with ``seed`` (the runs carry
    their own).

    Returns:
        The samples of the shift and its grasps, in order.

    Raises:
        ValueError: without runs, or with runs of different rates.
    """
    if not runs:
        raise ValueError('record_shift: no runs')
    if len({r.samples.rate for r in runs}) != 1:
        raise ValueError('record_shift: the runs have different sample rates')
    rng = np.random.default_rng(seed)
    parts: list[dict[str, np.ndarray]] = []
    grasps: list[KnownGrasp] = []
    offset = 0.0
    for k, run in enumerate(runs):
        s = run.samples
        part = {name: getattr(s, name).copy() for name in _ARRAYS}
        part['t'] = part['t'] + offset
        parts.append(part)
        grasps.append(KnownGrasp(offset + float(s.t[0]),
                                 None if run.end_s is None else offset + run.end_s, run.end,
                                 run.outcome))
        if k + 1 < len(runs):
            gap = _gap(replace(s, t=part['t']), runs[k + 1].samples, gap_s)
            for angle in ('theta1', 'theta2'):
                gap[angle] = gap[angle] + rng.normal(0.0, noise_std, len(gap['t'])) * (
                    noise_std > 0)
            parts.append(gap)
            offset = float(gap['t'][-1]) + 1.0 / s.rate - float(runs[k + 1].samples.t[0])
    joined: dict[str, Any] = {name: np.concatenate([p[name] for p in parts])
                              for name in _ARRAYS}
    return replace(runs[0].samples, **joined), grasps
