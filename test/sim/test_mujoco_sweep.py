"""Systematic sweep of distal-only point-contact starts: MuJoCo against predict().

For each finger (Table 1 set 1, set 2 and soft gripper with 0 <= theta2 <= pi/2, set 1 with
-pi/2 <= theta2 <= pi/2 so that opening ejection and hyperextension occur, and the example
finger with spring and friction) a stratified random sample of starts (k2/l2, theta2) over the
whole plane is simulated from rest (DistalStart) and judged by the simulator alone; the
quasi-static prediction uses Finger.from_mapping of the same mapping in the same config units
(the simulator scales lengths by its length_scale and reports final_k2 in config units, so
the outcomes compare directly, as in the catalogue tests). Each disagreement is located on
the predicted 200 x 200 GraspPlane: its distance, in cells, to the nearest cell with the
MuJoCo outcome, and the kind of frontier. Disagreements are measured and printed, not tuned
away; docs/mujoco_agreement.md interprets them.
"""

from dataclasses import dataclass
import math
import os
import time

from grasp_state_monitor.core.march.prediction import predict
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.plane import GraspPlane
from grasp_state_monitor.sim import DistalStart, finger_model, Scenario, simulate
import numpy as np
import pytest

#: Seed of the stratified sample (GRASP_SWEEP_SEED overrides it, to vary the sample).
SEED = int(os.environ.get('GRASP_SWEEP_SEED', '0'))
#: Strata per axis: STRATA x STRATA cells over (k2/l2, theta2), one random start in each.
STRATA = 7
#: Cells per axis of the predicted plane used to locate disagreements.
GRID = 200
#: Simulated time limit (s). With the catalogue's 3 s, 0 to 3 of the 245 runs of a seed
#: (seeds 0-9) are undecided (timeout): the finger creeps where f1 is close to 0. With 10 s
#: every one of those runs ends.
DURATION = 10.0
#: A path passing within this many cells of a paradox point grazes it.
GRAZE_CELLS = 3.0
#: Radius of the rod that models a point object in the simulator (times l1, its default).
ROD_RADIUS = 0.01
#: The simulator's phalanges are capsules of radius 0.02 l1 whose rounded ends meet at the
#: distal joint; within CORNER l1 of it the rod can touch the proximal capsule's end, so the
#: geometry is not a point on the phalanx line any more.
CORNER = 2 * 0.02 + ROD_RADIUS

#: Agreement rate measured on 2026-12-14 (mujoco 4.0.1): seed 0 gives 225/245 = 0.918. The
#: seed moves the sample across the frontiers: seeds 0-9 give 220/245 = 0.898 to
#: 229/245 = 0.935, so the floor is the lowest of them rounded down, 0.89, which holds for
#: any of those seeds (set GRASP_SWEEP_SEED to run another).
AGREEMENT_RATE = 0.89
#: Largest distance, in cells of the 200 x 200 plane, of a frontier disagreement (all but the
#: hyperextension ones) to the nearest cell with the MuJoCo outcome, measured on 2026-12-14
#: over seeds 0-9: 15.5 cells (seed 7, a start in the k2 -> 0 corner, whose width is
#: CORNER l1 = 15 cells for set 1); seed 0: 3.5 cells. Bound: 16 cells.
K_CELLS = 16.0

HALF_PI = math.pi / 2
FINGERS = {
    'set1': finger_model('set1'),
    'set1_wide': finger_model('set1', theta2_min=-HALF_PI),
    'set2': finger_model('set2'),
    'soft_gripper': finger_model('soft_gripper'),
    'example': finger_model('example'),
}
POINT = ContactShape.point()
HYPEREXTENSION = 'hyperextension survived'


@dataclass
class Run:
    """One start: the MuJoCo ground truth, the prediction and the frontier measure.

    Attributes:
        finger: Finger name (key of FINGERS).
        u: Start k2 / l2.
        theta2: Start distal angle (rad).
        mujoco: MuJoCo outcome (None: undecided within DURATION).
        predicted: predict() outcome.
        final_u: MuJoCo final k2 / l2 (NaN if unknown).
        final_theta2: MuJoCo final distal angle (rad).
        cells: Distance (plane cells) to the nearest cell with the MuJoCo outcome.
        du: k2 / l2 offset of that cell.
        dtheta2: theta2 offset of that cell (rad).
        kind: Kind of frontier ('' when they agree).
    """

    finger: str
    u: float
    theta2: float
    mujoco: str | None
    predicted: str
    final_u: float
    final_theta2: float
    cells: float = 0.0
    du: float = 0.0
    dtheta2: float = 0.0
    kind: str = ''

    @property
    def agrees(self) -> bool:
        """Whether MuJoCo and predict() give the same outcome."""
        return self.mujoco == self.predicted


def stratified_starts(model, rng):
    """Return STRATA**2 starts (k2/l2, theta2 rad), one uniform draw in each stratum."""
    lo, hi = model['theta2_min'], model['theta2_max']
    out = []
    for i in range(STRATA):
        for j in range(STRATA):
            u = min(max((i + rng.random()) / STRATA, 1e-3), 1.0 - 1e-3)
            out.append((u, lo + (j + rng.random()) / STRATA * (hi - lo)))
    return out


def cell_of(plane, u, theta2):
    """Return the plane cell (theta2 index, k2 index) holding a state, as lookup() does."""
    m, n = plane.theta2.size, plane.k2_over_l2.size
    f = plane.finger
    i = int((theta2 - f.theta2_min) / (f.theta2_max - f.theta2_min) * m)
    return min(max(i, 0), m - 1), min(max(int(u * n), 0), n - 1)


def path_to_paradox_cells(plane, model, u, theta2, pred):
    """Closest approach (cells) of the predicted path, start to end, to a paradox point."""
    if plane.paradox.size == 0:
        return math.inf
    l1, l2 = model['l1'], model['l2']
    span = model['theta2_max'] - model['theta2_min']

    def beta(k2, th):
        return math.atan2(k2 * math.sin(th), l1 + k2 * math.cos(th))

    k2 = u * l2
    d = math.hypot(l1 + k2 * math.cos(theta2), k2 * math.sin(theta2))
    b = np.linspace(beta(k2, theta2), beta(pred.final_k2, pred.final_theta2), 400)
    wx, wy = d * np.cos(b) - l1, d * np.sin(b)
    pu, pth = np.hypot(wx, wy) / l2, np.arctan2(wy, wx)
    return min(float(np.min(np.hypot((pu - pe) * GRID, (pth - pt) / span * GRID)))
               for pe, pt in plane.paradox)


def locate(run, plane, model, pred):
    """Fill the frontier distance and kind of a disagreement on the predicted plane.

    The distance is to the nearest cell with the MuJoCo outcome. A run that starts within
    CORNER l1 of the distal joint, or ends against it (within 1.5 rod radii), lies on the
    plane's k2 = 0 edge, where a slide ends on both phalanges (STABLE_TWO_CONTACT): the
    distance is to that edge. Where the plane has no cell with the MuJoCo outcome, that
    outcome's own frontier is used: the k2 = 0 edge for STABLE_TWO_CONTACT, the mu = 0 locus
    for STABLE_EQUILIBRIUM inside a friction band and, for an undecided run, the nearest cell
    with another outcome than predicted.
    """
    ci, cj = cell_of(plane, run.u, run.theta2)
    span = model['theta2_max'] - model['theta2_min']
    codes = plane.outcome
    corner = CORNER * model['l1'] / model['l2']
    if run.u <= corner or run.final_u <= 1.5 * ROD_RADIUS * model['l1'] / model['l2']:
        run.cells, run.du, run.dtheta2 = cj + 0.5, -(cj + 0.5) / GRID, 0.0
        run.kind = ('k2 -> 0 corner: starts at the distal joint' if run.u <= corner
                    else 'k2 -> 0 corner: slides into the distal joint')
        return
    if run.mujoco is None:
        mask = codes != Outcome(run.predicted).code
    else:
        mask = codes == Outcome(run.mujoco).code
    if mask.any():
        ii, jj = np.nonzero(mask)
        dist = np.hypot(ii - ci, jj - cj)
        k = int(np.argmin(dist))
        run.cells, run.du = float(dist[k]), (jj[k] - cj) / GRID
        run.dtheta2 = (ii[k] - ci) * span / GRID
    elif run.mujoco == Outcome.STABLE_TWO_CONTACT:
        run.cells, run.du, run.dtheta2 = cj + 0.5, -(cj + 0.5) / GRID, 0.0
    elif run.mujoco == Outcome.STABLE_EQUILIBRIUM:
        ok = np.isfinite(plane.equilibrium)
        ei = (plane.curve_theta2[ok] - model['theta2_min']) / span * GRID - 0.5
        ej = plane.equilibrium[ok] * GRID - 0.5
        dist = np.hypot(ei - ci, ej - cj)
        k = int(np.argmin(dist))
        run.cells, run.du = float(dist[k]), (ej[k] - cj) / GRID
        run.dtheta2 = (ei[k] - ci) * span / GRID
    else:
        run.cells = math.inf
    graze = path_to_paradox_cells(plane, model, run.u, run.theta2, pred)
    run.kind = frontier_kind(run, graze)


def frontier_kind(run, graze):
    """Name the kind of frontier a disagreement lies on."""
    pair = {Outcome(x) for x in (run.mujoco, run.predicted) if x is not None}
    if run.mujoco is None:
        what = 'paradox point graze' if graze <= GRAZE_CELLS else 'slow approach to the locus'
        return f'undecided in {DURATION:g} s: {what}'
    if run.predicted == Outcome.DISTAL_CONTACT_LOST and run.mujoco in (
            Outcome.STABLE_JOINT_LIMIT, Outcome.EJECTION_OPENING):
        how = ('caught by theta2_min' if run.mujoco == Outcome.STABLE_JOINT_LIMIT
               else 'slid off the tip')
        return f'{HYPEREXTENSION} (f2 <= 0), {how}'
    if Outcome.STABLE_FRICTION in pair:
        if run.mujoco == Outcome.STABLE_EQUILIBRIUM:
            return 'friction band: at rest on the mu = 0 locus'
        return 'friction band edge'
    if graze <= GRAZE_CELLS:
        return 'paradox point graze'
    if pair == {Outcome.STABLE_EQUILIBRIUM, Outcome.STABLE_JOINT_LIMIT}:
        return 'joint limit vs equilibrium'
    if pair & {Outcome.EJECTION_CLOSING, Outcome.EJECTION_OPENING}:
        return 'ejection boundary (k2 = l2)'
    return 'other'


def sweep(seed=SEED):
    """Simulate and predict every start of every finger; return (runs, wall time s)."""
    wall0 = time.perf_counter()
    runs = []
    for index, (name, model) in enumerate(FINGERS.items()):
        finger = Finger.from_mapping(model)
        plane = GraspPlane.compute(finger, POINT, GRID, GRID)
        l2 = model['l2']
        for u, theta2 in stratified_starts(model, np.random.default_rng((seed, index))):
            truth = simulate(Scenario(f'{name}_sweep', model, {'shape': 'point'},
                                      DistalStart(u * l2, theta2),
                                      duration=DURATION)).truth
            pred = predict(finger, POINT, u * l2, theta2)
            final_u = math.nan if truth.final_k2 is None else truth.final_k2 / l2
            run = Run(name, u, theta2, truth.outcome, pred.outcome.value, final_u,
                      truth.final_theta2)
            if not run.agrees:
                locate(run, plane, model, pred)
            runs.append(run)
    return runs, time.perf_counter() - wall0


def table(runs, wall):
    """Return the agreement table: per finger n, agree, rate; then each disagreement."""
    lines = [f'MuJoCo sweep, seed {SEED}, {STRATA}x{STRATA} strata per finger, '
             f'{wall:.1f} s wall', f'  {"finger":<13} {"n":>3} {"agree":>5} {"rate":>6}']
    for name in FINGERS:
        mine = [r for r in runs if r.finger == name]
        agree = sum(r.agrees for r in mine)
        lines.append(f'  {name:<13} {len(mine):>3} {agree:>5} {agree / len(mine):>6.3f}')
    agree = sum(r.agrees for r in runs)
    lines.append(f'  {"all":<13} {len(runs):>3} {agree:>5} {agree / len(runs):>6.3f}')
    lines.append('disagreements (start k2/l2, theta2; MuJoCo vs predicted; end in MuJoCo; '
                 'distance to the nearest MuJoCo-outcome cell):')
    for r in runs:
        if not r.agrees:
            lines.append(
                f'  {r.finger:<12} ({r.u:.3f}, {math.degrees(r.theta2):6.1f} deg) '
                f'{r.mujoco!s:<19} vs {r.predicted:<19} end ({r.final_u:.3f}, '
                f'{math.degrees(r.final_theta2):6.1f} deg) {r.cells:6.1f} cells '
                f'(dk2/l2 {r.du:+.3f}, dtheta2 {math.degrees(r.dtheta2):+6.1f} deg) {r.kind}')
    return '\n'.join(lines)


@pytest.fixture(scope='module')
def swept():
    runs, wall = sweep()
    print('\n' + table(runs, wall))
    return runs


def test_agreement_rate_is_at_least_the_measured_one(swept):
    rate = sum(r.agrees for r in swept) / len(swept)
    assert len(swept) == len(FINGERS) * STRATA ** 2
    assert rate >= AGREEMENT_RATE, f'agreement {rate:.3f} < {AGREEMENT_RATE}'


def test_every_disagreement_lies_near_a_frontier_or_is_a_hyperextension(swept):
    wrong = [r for r in swept if not r.agrees]
    hyper = [r for r in wrong if r.kind.startswith(HYPEREXTENSION)]
    frontier = [r for r in wrong if r not in hyper]
    kinds = sorted({r.kind for r in wrong})
    print('\n' + '\n'.join(
        f'  {sum(r.kind == k for r in wrong):>3} x {k}, up to '
        f'{max(r.cells for r in wrong if r.kind == k):.1f} cells' for k in kinds))
    print(f'frontier disagreements: {len(frontier)}, largest distance '
          f'{max((r.cells for r in frontier), default=0.0):.1f} cells (K = {K_CELLS:g}); '
          f'hyperextension: {len(hyper)}, {sum(r.cells > K_CELLS for r in hyper)} beyond K')
    for r in frontier:
        assert r.cells <= K_CELLS, (r.finger, r.u, r.theta2, r.cells, r.kind)
    for r in hyper:
        assert r.finger == 'set1_wide', (r.finger, r.u, r.theta2)


def test_hyperextension_is_caught_by_the_joint_limit_when_the_finger_reaches_the_object(
        swept):
    # The quasi-static analysis calls f2 <= 0 a loss. In MuJoCo the distal phalanx swings
    # open onto its theta2_min stop and the finger, now rigid, turns about O onto the fixed
    # object: it comes to rest at k2 = sqrt(d^2 - l1^2) (theta2 = -pi/2 in eq. 14) if that
    # lies on the phalanx, and loses the object otherwise.
    model = FINGERS['set1_wide']
    l1, l2 = model['l1'], model['l2']
    checked = 0
    for r in swept:
        if r.finger != 'set1_wide' or r.predicted != Outcome.DISTAL_CONTACT_LOST:
            continue
        k2 = r.u * l2
        d2 = l1 * l1 + k2 * k2 + 2 * l1 * k2 * math.cos(r.theta2)
        reach = math.sqrt(d2 - l1 * l1) / l2
        if abs(reach - 1.0) < 0.03 or k2 <= CORNER * l1:
            continue                          # meets the tip, or starts in the joint corner
        checked += 1
        if reach < 1.0:
            assert r.mujoco == Outcome.STABLE_JOINT_LIMIT, (r.u, r.theta2, r.mujoco)
            assert r.final_theta2 == pytest.approx(-HALF_PI, abs=0.03)
            assert r.final_u == pytest.approx(reach, abs=0.03)
        else:
            assert r.mujoco in (Outcome.EJECTION_OPENING, Outcome.DISTAL_CONTACT_LOST)
    assert checked >= 10
