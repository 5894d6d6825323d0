"""A design's proof in MuJoCo, and the node starting on the best.yaml it writes."""

import math
from pathlib import Path

from grasp_state_monitor.cli.design import main
from grasp_state_monitor.design.evaluate import finger_settings
from grasp_state_monitor.design.proof import loss_check, random_starts, rate_of
from grasp_state_monitor.ros.node import GraspStateMonitorNode
from grasp_state_monitor.supervision import parameters
import numpy as np
import pytest
import rclpy
from rclpy.context import Context

ROOT = Path(__file__).resolve().parents[2]
SET2 = ROOT / 'config' / 'set2.yaml'
#: The best set-2 design of docs/design.md (seed 1, 300 designs): a, b, c, psi.
SET2_BEST = {'a': 0.9854109275399847, 'b': 1.3041752520645125, 'c': 0.30955041061108723,
             'psi': 1.7258286899212716}


def set2_settings(**transmission):
    given = parameters.read_parameters_file(SET2)
    given.update({f'finger.model.transmission.{k}': v for k, v in transmission.items()})
    return finger_settings(given, 'finger')


def test_random_starts_are_seeded_and_inside_the_plane():
    starts = random_starts(200, 5, (0.0, math.pi / 2))
    assert starts == random_starts(200, 5, (0.0, math.pi / 2))
    u, th = np.array(starts).T
    assert u.min() >= 0.05 and u.max() <= 0.98
    assert th.min() >= 0.0 and th.max() <= math.pi / 2


def test_loss_rates_leave_undecided_runs_out():
    rate = rate_of([True] * 6 + [False] * 3 + [None])
    assert (rate.lost, rate.decided, rate.undecided) == (3, 9, 1)
    assert rate.low < 1 / 3 < rate.high


@pytest.mark.slow
def test_mujoco_loses_fewer_set2_fingertip_starts_with_the_best_design():
    # Starts near set 2's closing-ejection region (Fig. 10, region 2) and around it: the
    # plane says which ones the baseline loses; MuJoCo, which never reads the plane, must
    # lose the same ones, and none with the best design.
    rng = np.random.default_rng(11)
    starts = [(float(u), float(t)) for u, t in zip(rng.uniform(0.75, 0.98, 40),
                                                   rng.uniform(0.0, 0.7, 40), strict=True)]
    baseline = loss_check(set2_settings(), starts, steps=200, jobs=2)
    best = loss_check(set2_settings(**SET2_BEST), starts, steps=200, jobs=2)
    assert baseline['predicted'].lost >= 12
    assert baseline['mujoco'].lost == baseline['predicted'].lost
    assert baseline['mujoco'].undecided == 0
    agree = [(p.startswith('STABLE')) == (s.startswith('STABLE'))
             for _, _, p, s in baseline['outcomes']]
    assert all(agree)
    assert best['predicted'].lost == 0
    assert best['mujoco'].lost == 0
    assert best['mujoco'].high < baseline['mujoco'].low  # the fall is beyond sampling error


@pytest.mark.ros
def test_the_node_starts_on_best_yaml_with_the_best_design(tmp_path):
    vary = ['model.transmission.a=0.3333:1.0', 'model.transmission.psi=0.7854:2.3562']
    argv = ['--config', str(SET2), '--out', str(tmp_path), '--grid', '40', '--budget', '10',
            '--no-progress']
    for v in vary:
        argv += ['--vary', v]
    assert main(argv) == 0
    expected = parameters.config_from_files([tmp_path / 'best.yaml']).values
    context = Context()
    rclpy.init(args=['--ros-args', '--params-file', str(tmp_path / 'best.yaml')],
               context=context)
    try:
        node = GraspStateMonitorNode(context=context)
        try:
            for name in ('finger.model.transmission.a', 'finger.model.transmission.psi',
                         'finger.model.transmission.b', 'finger.model.l2'):
                assert node.get_parameter(name).value == expected[name]
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
