"""A bag of a 2F-85 with TSF-85 pads as sold: the driver joint and the pad's frames."""

import dataclasses
import math

from grasp_state_monitor.bags.writer import joint_state, pressure_image, write_messages
from grasp_state_monitor.replay.bag_replay import (
    BagReplay,
    read_timeline,
    replay_bag,
    TIMELINE_COLUMNS,
    write_timeline,
)
from grasp_state_monitor.replay.config import load_config, topic_map
from grasp_state_monitor.sim.sensed_grasp import run_sensed_grasp, SensedStart
from grasp_state_monitor.supervision.parameters import config_from_files
from grasp_state_monitor.supervision.supervisor import Supervisor
from grasp_state_monitor.validation.tsf85 import bag_messages, EPOCH_S, estimated_samples
import numpy as np
import pytest

CONFIG = 'config/robotiq_2f85_tsf85.yaml'


@pytest.fixture(scope='module')
def grasp():
    return run_sensed_grasp(SensedStart(0.02, 0.3, force=120, speed=120, radius=0.01,
                                        shape='cylinder'))


def write_grasp_bag(run, path, frames=None, imu=True):
    """Write what a 2F-85 with TSF-85 pads publishes: the driver, the frames (the IMU)."""
    write_messages(path, bag_messages(run, frames, imu))
    return path


def test_a_bag_with_only_the_driver_and_the_pad_is_analysed(grasp, tmp_path) -> None:
    bag = write_grasp_bag(grasp, tmp_path / 'bag')
    config = load_config(CONFIG)
    result = replay_bag(bag, config, topic_map(config))
    assert result.ok, result.error
    assert result.method == 'messages' and 'tactile' in result.fallback
    write_timeline(result.rows, tmp_path / 'timeline.csv')
    rows = read_timeline(tmp_path / 'timeline.csv')
    modes = [r['estimate_mode'] for r in rows]
    assert 'rigid' in modes and 'contact' in modes
    held = [r for r in rows if r['estimate_mode'] == 'contact']
    assert all(r['theta1_sigma_rad'] > 0 and r['k2_sigma_m'] > 0 for r in held)
    assert all(math.isfinite(r['theta1_rad']) for r in held)
    assert result.fingers['right'].predicted_outcome is not None


def test_the_replay_is_the_supervisor_fed_message_by_message(grasp, tmp_path) -> None:
    """The same code path: the replay's timeline is an in-process supervisor's."""
    bag = write_grasp_bag(grasp, tmp_path / 'bag')
    config = load_config(CONFIG)
    result = replay_bag(bag, config, topic_map(config))
    sup = Supervisor(config_from_files([CONFIG]).monitor)
    direct = BagReplay(sup)
    received = {'TactileSample': 1e-6, 'ImuSample': 2e-6}     # as write_grasp_bag
    for sample in estimated_samples(grasp):
        if type(sample).__name__ == 'JointSample':
            sample = type(sample)(sample.stamp, sample.names, sample.positions, (), (),
                                  sample.receive)
        sample = dataclasses.replace(sample, receive=sample.receive + received.get(
            type(sample).__name__, 0.0))
        direct.feed(sample)
    assert len(result.rows) == len(direct.rows) > 50
    for a, b in zip(result.rows, direct.rows, strict=True):
        # The bag holds stamps in ns: the same values within float rounding.
        for x, y in zip(a, b, strict=True):
            if isinstance(x, float):
                assert x == pytest.approx(y, rel=1e-9, abs=1e-9, nan_ok=True)
            else:
                assert x == y


def test_bad_frames_are_named_problems_and_the_replay_goes_on(grasp, tmp_path) -> None:
    frames = grasp.frames.copy()
    contact = int(np.argmax(grasp.force > 1.0))
    frames[contact + 3, 2, 1] = 65535                     # saturated
    frames[contact + 5] = 0
    frames[contact + 5, 0] = 800
    frames[contact + 5, 6] = 800                          # two blobs
    bag = write_grasp_bag(grasp, tmp_path / 'bag', frames)
    config = load_config(CONFIG)
    result = replay_bag(bag, config, topic_map(config))
    assert result.ok
    problems = result.fingers['right'].input_problems
    assert '2 (latest:' in problems and 'two separated pressure blobs' in problems


def test_a_stream_that_starts_in_contact_is_stale_with_the_reason(grasp, tmp_path) -> None:
    first = int(np.argmax(grasp.force > 1.0))
    messages = []
    for i in range(first, first + 20):
        ns = round((grasp.t[i] + EPOCH_S) * 1e9)
        messages.append(('/joint_states', 'sensor_msgs/msg/JointState', ns,
                         joint_state(ns, ['right_driver_joint'], [float(grasp.gpo[i])], [],
                                     [])))
        messages.append(('/right/tactile/pressure', 'sensor_msgs/msg/Image', ns,
                         pressure_image(ns, grasp.frames[i])))
    write_messages(tmp_path / 'bag', messages)
    config = load_config(CONFIG)
    result = replay_bag(tmp_path / 'bag', config, topic_map(config))
    summary = result.fingers['right']
    assert summary.final_level == 'STALE' and summary.predicted_outcome is None
    message = result.rows[-1][TIMELINE_COLUMNS.index('message')]
    assert message.startswith('not observable') and 'no contact onset seen' in message
    assert result.rows[-1][TIMELINE_COLUMNS.index('estimate_mode')] == 'not_observable'


def test_a_current_that_falls_to_zero_is_no_torque_on_the_estimated_side(grasp) -> None:
    """A current of 0 (a servo resting at its goal) is Ta 0: NOT_CLOSING, as for joints.

    Without an effort the configured Ta stands in.
    """
    from grasp_state_monitor.bags.reader import JointSample
    from grasp_state_monitor.validation.tsf85 import TORQUE_PER_COUNT

    overrides = {'right.contact.shape': 'circle', 'right.contact.radius': 0.01,
                 'right.estimator.effort_to_torque': TORQUE_PER_COUNT}
    sup = Supervisor(config_from_files([CONFIG], overrides).monitor)
    after = float(grasp.t[np.flatnonzero(~np.isnan(grasp.k2))[0]]) + 0.2 + EPOCH_S

    def outcomes(current):
        sup.reset()
        replay = BagReplay(sup, keep_reports=True)
        for s in estimated_samples(grasp):
            if type(s) is JointSample and s.stamp > after:
                s = dataclasses.replace(s, efforts=current)   # from 0.2 s into the contact
            replay.feed(s)
        return [r.outcome for r in replay.reports if r.stamp_s > after]

    assert set(outcomes((0.0,))) == {'NOT_CLOSING'}
    configured = outcomes(())
    assert configured and 'NOT_CLOSING' not in configured
