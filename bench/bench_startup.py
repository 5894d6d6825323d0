"""Startup of the live node: time from its start to its first answer, cold or warm.

What is measured (the ``run()`` rows of ``bench/run_all.py``): the node's process is
started as deployed (``python -m grasp_state_monitor.ros.node --ros-args --params-file
config/set2.yaml``, its default 200 x 200 plane) while this process publishes a distal-only
instant (the two contacts, then the JointState, one header stamp) every 10 ms; the time
from the start of the process to the arrival here of its first ``~/finger/grasp_state``
(an answered instant) is the row's value. Each start is a process of its own:

* ``first_answer[cold plane]``: no plane cached (the node computes it), the march the
  ahead-of-time kernel that the install built (:mod:`grasp_state_monitor.core.march.aot`);
* ``first_answer[warm]``: the plane cached, as every later start of the same
  configuration. Target: 2 s;
* the same with numba's kernel (``GSM_KERNEL=jit``), the baseline of the same run:
  ``numba JIT, cold`` (numba's cache empty, ``NUMBA_CACHE_DIR`` a new folder: the node
  compiles the march, as a package built without the extension does on its first start),
  ``numba JIT, warm march, cold plane`` and ``numba JIT, warm``.

The warm rows are the median of :data:`REPEAT` starts (all are listed: a start whose
participants discover each other late, a DDS matter, waits up to about 3 s more). The
baseline of each row is the time to the node's ``ready`` log line (median).
DDS is confined to 127.0.0.1 (domain ``BENCH_STARTUP_DOMAIN_ID``, default 33).

Run: ``python bench/bench_startup.py`` (about a minute), or
``python bench/run_all.py startup``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from grasp_state_monitor.ros.loopback import confine_dds_to_loopback  # noqa: E402

DOMAIN_ID = int(os.environ.get('BENCH_STARTUP_DOMAIN_ID', '33'))
CONFIG = ROOT / 'config' / 'set2.yaml'
PERIOD_S = 0.01
TIMEOUT_S = 300.0
WARM_TARGET_S = 2.0
#: Starts of each warm kind (the median is the row; DDS discovery alone sometimes adds 3 s).
REPEAT = 3


def _start(env: dict[str, str], cache: Path, log: Path) -> tuple[subprocess.Popen[bytes], float]:
    """Start the node; return the process and its start time (perf_counter, s)."""
    cmd = [sys.executable, '-m', 'grasp_state_monitor.ros.node', '--ros-args',
           '--params-file', str(CONFIG), '-p', f'plane.cache_dir:={cache}']
    out = open(log, 'wb')  # noqa: SIM115 (closed with the process)
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, cwd=str(ROOT),
                            env={**os.environ, **env})
    out.close()
    return proc, start


def first_answer(env: dict[str, str], cache: Path, tmp: Path) -> tuple[float, float]:
    """Return (s to the first answer, s to the ready log line) of one start of the node."""
    from geometry_msgs.msg import PointStamped
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    log = tmp / f'node-{time.monotonic_ns()}.log'
    rclpy.init()
    node = rclpy.create_node('bench_startup_probe')
    got = threading.Event()
    arrived: list[float] = []

    def on_answer(_msg: Any) -> None:
        if not arrived:
            arrived.append(time.perf_counter())
            got.set()

    node.create_subscription(Float64MultiArray, '/grasp_state_monitor/finger/grasp_state',
                             on_answer, 10)
    joints = node.create_publisher(JointState, '/joint_states', qos_profile_sensor_data)
    contacts = {w: node.create_publisher(PointStamped, f'/finger/contact/{w}',
                                         qos_profile_sensor_data)
                for w in ('proximal', 'distal')}
    proc, start = _start(env, cache, log)
    try:
        deadline = start + TIMEOUT_S
        while not got.is_set() and time.perf_counter() < deadline and proc.poll() is None:
            stamp = node.get_clock().now().to_msg()
            for which, x in (('proximal', math.nan), ('distal', 0.4)):
                msg = PointStamped()
                msg.header.stamp, msg.point.x = stamp, x
                msg.header.frame_id = f'finger_{which}_link'   # the file's default frames
                contacts[which].publish(msg)
            msg = JointState(name=['finger_joint_1', 'finger_joint_2'], position=[0.3, 0.5])
            msg.header.stamp = stamp
            joints.publish(msg)
            rclpy.spin_once(node, timeout_sec=PERIOD_S)
    finally:
        proc.send_signal(2)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        node.destroy_node()
        rclpy.shutdown()
    if not arrived:
        raise RuntimeError(f'no answer within {TIMEOUT_S:g} s: {log.read_text()[-2000:]}')
    return arrived[0] - start, _ready_s(log, start)


def _ready_s(log: Path, start: float) -> float:
    """Seconds from the start to the 'ready' log line (its ROS time stamp), NaN if absent."""
    for line in log.read_text(errors='replace').splitlines():
        if 'ready: fingers' in line and '[' in line:
            stamp = float(line.split('[', 2)[2].split(']', 1)[0])
            return stamp - (time.time() - (time.perf_counter() - start))
    return math.nan


def run(domain_id: int = DOMAIN_ID) -> list[dict[str, Any]]:
    """Return the benchmark rows (see the module docstring)."""
    confine_dds_to_loopback(domain_id)
    rows = []
    with tempfile.TemporaryDirectory(prefix='bench_startup_') as name:
        tmp = Path(name)
        numba_cache = tmp / 'numba'
        numba_cache.mkdir()
        jit = {'NUMBA_CACHE_DIR': str(numba_cache), 'GSM_KERNEL': 'jit'}
        runs: dict[str, list[tuple[float, float]]] = {}
        runs['numba JIT, cold'] = [first_answer(jit, _fresh(tmp), tmp)]
        runs['numba JIT, warm march, cold plane'] = [first_answer(jit, _fresh(tmp), tmp)
                                                     for _ in range(REPEAT)]
        runs['cold plane'] = [first_answer({}, _fresh(tmp), tmp) for _ in range(REPEAT)]
        planes = _fresh(tmp)
        first_answer({}, planes, tmp)   # caches the plane
        runs['numba JIT, warm'] = [first_answer(jit, planes, tmp) for _ in range(REPEAT)]
        runs['warm'] = [first_answer({}, planes, tmp) for _ in range(REPEAT)]
    for label, found in runs.items():
        answers = sorted(a for a, _ in found)
        answer = answers[len(answers) // 2]
        ready = sorted(r for _, r in found)[len(found) // 2]
        listed = ', '.join(f'{a:.2f} (ready {r:.2f})' for a, r in sorted(found))
        row = {'name': f'first_answer[{label}]', 'value': answer, 'unit': 's',
               'baseline': f'node ready log line (median; each start: answer {listed} s)',
               'baseline_value': ready, 'ratio': answer / ready if ready > 0 else math.nan}
        if label == 'warm':
            row['target'] = f'< {WARM_TARGET_S:g}'
        rows.append(row)
    return rows


def _fresh(tmp: Path) -> Path:
    """Return a new, empty plane cache folder under ``tmp``."""
    return Path(tempfile.mkdtemp(prefix='planes_', dir=tmp))


if __name__ == '__main__':
    for r in run():
        print(f"{r['name']:<40} {r['value']:>8.3f} {r['unit']}  baseline "
              f"{r['baseline_value']:.3f} ({r['baseline']}) target {r.get('target', '-')}")
