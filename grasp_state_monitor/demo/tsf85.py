"""``grasp-state-demo --gripper 2f85-tsf85``: a 2F-85 with TSF-85 pads as sold, over DDS.

One grasp from open (:func:`~grasp_state_monitor.sim.sensed_grasp.run_sensed_grasp`: the
unmodified Menagerie 2F-85 under its position servo, a fast closing onto a small sphere by
default, so that the free closing flexes the finger) is recorded as what a real gripper
with TSF-85 pads publishes (:func:`~grasp_state_monitor.validation.tsf85.bag_messages`):
``/joint_states`` with ``right_driver_joint`` alone at gPO's resolution (its effort Ta from
gCU), ``right/tactile/pressure`` (mono16 7 x 4, mN) and ``right/tactile/imu``. The bag is
played into the monitor node, configured from ``config/robotiq_2f85_tsf85.yaml``
(``use_sim_time``), over DDS confined to loopback by the caller. The node never sees
theta1, theta2 or the contact location: it estimates them.

The terminal shows, as the node's diagnostics arrive, the estimated state (mode, theta1 with
its deviation, theta2, k2) beside the true one MuJoCo recorded at the same stamp, every
``--rate``-scaled twentieth of a second of bag time and at every change of mode or outcome,
then the verdict: the monitor's final outcome against MuJoCo's. Units: rad, mm, s.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import math
from pathlib import Path
import sys
import threading
import time
from typing import Any

from grasp_state_monitor.demo.console import format_stamp, print_line
from grasp_state_monitor.demo.run import start_playback, wait_for_matches
from grasp_state_monitor.demo.scenario import PROG
from grasp_state_monitor.ros.run import RosRun
from grasp_state_monitor.supervision.fields import DIAGNOSTIC_KEYS as KEYS

__all__ = ['CONFIG', 'DEFAULT_GRASP', 'SideBySide', 'run_tsf85']

#: The node's parameter file: the 2F-85 with TSF-85 pads.
CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'robotiq_2f85_tsf85.yaml'
#: The grasp: first contact at 0.45 rad of the driver, 20 mm along the pad, a fast closing
#: at rFR 200 (2.0 N m) onto a 1 mm sphere (the config's point contact), the pads' friction.
DEFAULT_GRASP = {'k2': 0.02, 'contact_driver': 0.45, 'force': 200, 'fast': True, 'friction': 0.6}
#: Bag time (s) between two live lines of the same mode and outcome.
LIVE_PERIOD_S = 0.05
FINGER = 'right'


def _number(values: dict[str, str], key: str) -> float:
    try:
        return float(values.get(KEYS[key], 'nan'))
    except ValueError:
        return math.nan


@dataclass
class SideBySide:
    """The terminal's rows: the node's estimated state beside MuJoCo's at the same stamp.

    Attributes:
        truth: ``stamp (s) -> (theta1, theta2, k2 (m))`` of the recorded grasp.
        epoch_s: Offset of the stamps from the start of the run (s).
        rows: Every row printed: ``(t, mode, outcome, estimated (theta1, theta2, k2),
            sigma_theta1, true (theta1, theta2, k2))``.
    """

    truth: dict[float, tuple[float, float, float]]
    epoch_s: float
    l2: float
    rows: list[tuple[float, str, str, tuple[float, float, float], float,
                     tuple[float, float, float]]] = field(default_factory=list)
    _last: tuple[float, str, str] = (-math.inf, '', '')
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def on_diagnostics(self, msg: Any) -> None:
        """Print the finger's status beside the truth (a change, or every live period)."""
        for status in msg.status:
            if status.hardware_id != FINGER:
                continue
            values = {kv.key: kv.value for kv in status.values}
            stamp = _number(values, 'stamp_s')
            true = self.truth.get(round(stamp, 6))
            if true is None:
                continue
            mode = values.get(KEYS['estimate_mode'], '?')
            outcome = values.get(KEYS['outcome'], '?')
            with self._lock:
                t0, mode0, outcome0 = self._last
                if (mode, outcome) == (mode0, outcome0) and stamp - t0 < LIVE_PERIOD_S:
                    continue
                self._last = (stamp, mode, outcome)
                estimated = (_number(values, 'theta1'), _number(values, 'theta2'),
                             _number(values, 'k2_over_l2') * self.l2)
                row = (stamp - self.epoch_s, mode, outcome, estimated,
                       _number(values, 'theta1_sigma'), true)
                self.rows.append(row)
            print_line(format_row(row))


def format_row(row: tuple[float, str, str, tuple[float, float, float], float,
                          tuple[float, float, float]]) -> str:
    """Return one terminal line: the estimate (theta1 +- sigma, theta2, k2) and the truth.

    >>> format_row((0.25, 'contact', 'STABLE_FRICTION', (0.3412, -0.0511, 0.02491),
    ...             0.0016, (0.3449, -0.059, 0.02486)))
    '[  0.250 s] contact        0.341+-0.002 -0.051  24.91 | 0.345 -0.059  24.86  STABLE_FRICTION'
    """
    t, mode, outcome, (e1, e2, ek), sigma, (q1, q2, k2) = row

    def mm(x: float) -> str:
        return f'{1e3 * x:6.2f}' if math.isfinite(x) else '    --'

    return (f'{format_stamp(t)} {mode:<14} {e1:5.3f}+-{sigma:5.3f} {e2:6.3f} {mm(ek)} | '
            f'{q1:5.3f} {q2:6.3f} {mm(k2)}  {outcome}')


def _play(ros: RosRun, bag: Path, rate: float, view: SideBySide) -> Any:
    """Start the node (the TSF-85 config, use_sim_time) and play the bag into it."""
    player, _, _, diagnostics = start_playback(ros, bag, rate, view.on_diagnostics,
                                               {'diagnostics_rate': 50.0})
    wait_for_matches(player, [diagnostics], 10.0)
    return player.play()


def run_tsf85(rate: float, out: Path, domain_id: int,
              grasp: dict[str, Any] | None = None,
              on_rows: Callable[[SideBySide], None] | None = None) -> int:
    """Simulate the grasp, play what the gripper publishes into the node, print both states.

    Args:
        rate: Playback speed factor (bag seconds per wall second).
        out: Output directory (the bag goes to ``out/2f85_tsf85/bag``).
        domain_id: The ROS_DOMAIN_ID the caller confined DDS to (printed).
        grasp: :class:`~grasp_state_monitor.sim.sensed_grasp.SensedStart` fields
            (default :data:`DEFAULT_GRASP`).
        on_rows: Called with the rows once the bag is played (a test reads them).

    Returns:
        The exit status: 0, 1 if no report arrived, or the run's status after a signal.
    """
    from grasp_state_monitor.bags.writer import write_messages
    from grasp_state_monitor.sim.sensed_grasp import run_sensed_grasp, SensedStart
    from grasp_state_monitor.validation.tsf85 import bag_messages, EPOCH_S

    start = SensedStart(**(grasp or DEFAULT_GRASP))
    run = run_sensed_grasp(start)
    target = out / '2f85_tsf85'
    target.mkdir(parents=True, exist_ok=True)
    bag = target / 'bag'
    if bag.exists():
        import shutil

        shutil.rmtree(bag)
    write_messages(bag, bag_messages(run, effort=True))
    truth = {round(t + EPOCH_S, 6): (float(q[0]), float(q[1]), float(k))
             for t, q, k in zip(run.t.tolist(), run.joints, run.k2, strict=True)}
    view = SideBySide(truth, EPOCH_S, 0.04452)
    print_line(f'{PROG} --gripper 2f85-tsf85: a {"fast" if start.fast else "servo"} closing '
               f'from open, first contact at {start.contact_driver:g} rad of the driver, '
               f'{1e3 * start.k2:g} mm on the pad, Ta {start.torque:.2f} N m; MuJoCo: '
               f'{run.outcome} ({len(run.t)} samples at {run.rate:g} Hz -> {bag})')
    print_line(f'  node: {CONFIG.name}, fed /joint_states (right_driver_joint alone), '
               f'right/tactile/pressure and right/tactile/imu; DDS on 127.0.0.1 domain '
               f'{domain_id}; rate {rate:g}')
    print_line(f"{'':11} {'estimated':<14} {'theta1':>12} {'theta2':>6} {'k2 mm':>6} | "
               f"{'true':>5} {'theta2':>6} {'k2 mm':>6}  outcome")
    with RosRun(PROG, CONFIG) as ros:
        stats = _play(ros, bag, rate, view)
        if stats.stopped:
            ros.stopped()
            return ros.exit_status
        time.sleep(0.5)
        ros.completed = True
    if not ros.completed:
        return ros.exit_status
    if on_rows is not None:
        on_rows(view)
    if not view.rows:
        print(f'{PROG}: no report of the monitor was received', file=sys.stderr)
        return 1
    final = view.rows[-1][2]
    print_line(f'  verdict: the monitor predicts {final}; MuJoCo: {run.outcome}')
    return 0
