"""The demo's terminal: the monitor's changes as they arrive, the plane images, the verdict.

No rclpy import: the callbacks take the messages (DiagnosticArray, Image) as the
subscriptions of :mod:`grasp_state_monitor.demo.run` deliver them. The verdict is
:func:`grasp_state_monitor.supervision.analysis.judge` of the changes against MuJoCo's
ground truth (bag seconds).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math
import os
from pathlib import Path
import sys
import threading
import time
from typing import Any

from grasp_state_monitor.supervision.analysis import judge
from grasp_state_monitor.supervision.fields import DIAGNOSTIC_KEYS as KEYS
from grasp_state_monitor.supervision.supervisor import Level
import numpy as np

__all__ = ['Change', 'Console', 'format_stamp', 'live_text', 'print_line', 'print_png',
           'print_verdict']

_LEVELS = tuple(level.name for level in Level)
_TERMINATIONS = {'tip': 'the object left at the fingertip',
                 'separated': 'the distal contact separated',
                 'rest': 'the finger came to rest', 'timeout': 'no rest and no loss'}


@dataclass(frozen=True)
class Change:
    """A change of a finger's level or outcome, as the monitor reported it.

    Attributes:
        t: Time of the report (s): bag time since the start of the run, or wall-clock time
            since the start of the demo with ``--scripted``; None before the first input.
        level: 'OK', 'WARN', 'ERROR' or 'STALE'.
        outcome: An :class:`~grasp_state_monitor.core.outcome.Outcome` value, NO_CONTACT or STALE.
        message: The monitor's message.
    """

    t: float | None
    level: str
    outcome: str
    message: str


def _save_png(msg: Any, path: Path) -> None:
    from PIL import Image as PilImage

    array = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.width, 3)
    tmp = path.with_name(path.name + '.tmp.png')
    PilImage.fromarray(array, 'RGB').save(tmp)
    os.replace(tmp, path)


def print_line(text: str) -> None:
    """Print ``text`` and its newline in one write: lines of several threads never mix."""
    sys.stdout.write(text + '\n')
    sys.stdout.flush()


def format_stamp(t: float | None) -> str:
    """Return the time column of a console line: ``[  1.234 s]``, or dashes if unknown."""
    return '[     -- s]' if t is None else f'[{t:7.3f} s]'


def live_text(values: dict[str, str]) -> str:
    """Return the live state of a diagnostics status's values, as the terminal shows it.

    Without a distal contact (k2/l2 NaN) there is no grasp state: only theta2 (rad) is
    shown; a time to event is shown where one is known.

    >>> live_text({KEYS['k2_over_l2']: 'nan', KEYS['theta2']: '0.7456'})
    'no contact, theta2 = 0.7456 rad'
    >>> live_text({KEYS['k2_over_l2']: '0.5', KEYS['theta2']: '0.2',
    ...            KEYS['time_to_event']: '0.14'})
    'k2/l2 = 0.5, theta2 = 0.2 rad, time to event 0.14 s'
    """
    k2 = values.get(KEYS['k2_over_l2'], '?')
    theta2 = f"theta2 = {values.get(KEYS['theta2'], '?')} rad"
    if k2 == 'nan':
        return f'no contact, {theta2}'
    event = values.get(KEYS['time_to_event'], 'nan')
    return f'k2/l2 = {k2}, {theta2}' + ('' if event == 'nan' else f', time to event {event} s')


class Console:
    """Print one finger's /diagnostics changes and live state; save the plane images.

    Args:
        finger: Finger name (the status' hardware id).
        out: Directory of the PNG files.
        clock: Time (s) of a status from its key-values (None if unknown).
        live_period_s: Wall-clock seconds between two lines of live state.
    """

    def __init__(self, finger: str, out: Path, clock: Callable[[dict[str, str]], float | None],
                 live_period_s: float) -> None:
        self.finger = finger
        self.out = out
        self.clock = clock
        self.live_period_s = live_period_s
        self.changes: list[Change] = []
        self.outcome = ''
        self.images = 0
        self._shown: tuple[int, str] | None = None
        self._saved: set[str] = set()
        self._next_live = math.inf
        self._lock = threading.Lock()

    def on_diagnostics(self, msg: Any) -> None:
        """Print a status of the finger if its level or outcome changed, or live state."""
        for status in msg.status:
            if status.hardware_id != self.finger:
                continue
            values = {kv.key: kv.value for kv in status.values}
            outcome = values.get(KEYS['outcome'], '?')
            code = status.level[0]
            level = _LEVELS[code] if code < len(_LEVELS) else str(code)
            t = self.clock(values)
            head = f'{format_stamp(t)} {self.finger:<8} {level:<5} {outcome:<20}'
            with self._lock:
                wall = time.monotonic()
                if self._shown != (code, outcome):
                    self._shown = (code, outcome)
                    self._next_live = wall + self.live_period_s
                    self.changes.append(Change(t, level, outcome, status.message))
                    print_line(f'{head} {status.message}')
                elif wall >= self._next_live:
                    self._next_live = wall + self.live_period_s
                    print_line(f'{head}   live: {live_text(values)}')
                self.outcome = outcome  # after its line: a reader sees it printed

    def on_image(self, msg: Any) -> None:
        """Save the plane image, and a snapshot for an outcome not seen in an image yet."""
        _save_png(msg, self.out / 'grasp_plane.png')
        self.images += 1
        outcome = self.outcome
        if outcome and outcome not in self._saved:
            self._saved.add(outcome)
            _save_png(msg, self.out / f'grasp_plane_{outcome}.png')


def print_png(out: Path) -> None:
    """Print where the plane image was saved, or that none was received."""
    png = out / 'grasp_plane.png'
    if png.is_file():
        print(f'plane image: {png}', flush=True)
    else:
        print('no plane image was received', flush=True)


def print_verdict(changes: list[Change], truth: Any, rate: float) -> None:
    """Print the monitor's prediction next to MuJoCo's ground truth (bag seconds)."""
    lost = truth.time_lost
    v = judge([(c.t, c.level, c.outcome, c.message) for c in changes if c.t is not None], lost)
    agree = v.agrees_with(truth.outcome)
    print(f'verdict: {"the monitor agrees with MuJoCo" if agree else "MISMATCH"}', flush=True)
    if v.predicted_outcome is None:
        print('  predicted outcome:  none (no grasp state was reported)')
    else:
        print(f'  predicted outcome:  {v.predicted_outcome} '
              f'(since t = {v.predicted_outcome_s:.3f} s)')
    ended = _TERMINATIONS.get(truth.termination, truth.termination)
    print(f'  ground truth:       {truth.outcome} (MuJoCo: {ended})')
    if v.first_warning_s is None:
        print('  first warning:      none')
    else:
        print(f'  first warning:      t = {v.first_warning_s:.3f} s ({v.first_warning_level} '
              f'{v.first_warning_outcome})')
    if lost is None:
        print('  observed loss:      none (the object is held)')
    else:
        print(f'  observed loss:      t = {lost:.3f} s (ground truth)')
    if v.lead_time_s is not None:
        print(f'  lead time:          {v.lead_time_s:.3f} s ({v.lead_time_s / rate:.2f} s on '
              f'the terminal at rate {rate:g})')
    else:
        print('  lead time:          -')
    sys.stdout.flush()
