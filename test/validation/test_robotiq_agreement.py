"""predict_planar against the Menagerie 2F-85 in MuJoCo: a subset of the agreement catalogue.

The full catalogue (80 starts per set) is ``python bench/robotiq_agreement.py``; measured
there: 78/80 frictionless, 77/80 with friction in the judge's words (75/80 exactly), see
docs/robotiq_2f85_agreement.md. Set GSM_ROBOTIQ_FULL=1 to run
a larger set here (slow).
"""

import os

from grasp_state_monitor.validation.robotiq import agreement, catalogue, compare, FRICTION
import pytest

#: Starts per set in the default run (each runs 0.3-3 s in MuJoCo).
SUBSET = 5


@pytest.mark.parametrize('friction', [0.0, FRICTION], ids=['frictionless', 'friction'])
def test_subset_agrees_with_mujoco(friction):
    results = [compare(s) for s in catalogue(SUBSET, friction, seed=3)]
    ok, total, pairs = agreement(results, judged=True)
    assert ok == total, pairs
    for c in results:
        # The ends agree too where both rest (MuJoCo's contacts and limits are soft).
        if c.run.termination == 'rest':
            assert c.run.theta2 == pytest.approx(c.predicted.final_theta2, abs=0.03)
            assert c.run.k2 == pytest.approx(c.predicted.final_k2, abs=1.5e-3)


@pytest.mark.slow
@pytest.mark.skipif(not os.environ.get('GSM_ROBOTIQ_FULL'), reason='set GSM_ROBOTIQ_FULL=1')
@pytest.mark.parametrize('friction', [0.0, FRICTION], ids=['frictionless', 'friction'])
def test_catalogue_agrees_with_mujoco_at_95_percent(friction):
    results = [compare(s) for s in catalogue(40, friction, seed=0)]
    ok, total, pairs = agreement(results, judged=True)
    assert ok >= 0.95 * total, pairs
