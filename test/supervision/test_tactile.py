"""The tactile pad: presence with hysteresis, sub-taxel location, force, bad frames, its IMU."""

import math

from grasp_state_monitor.supervision.parameters import config_from_files, ParameterError
from grasp_state_monitor.supervision.records import ImuRecord
from grasp_state_monitor.supervision.supervisor import Supervisor
from grasp_state_monitor.supervision.tactile import (
    decode_frame,
    frame_problem,
    pad_contact,
    PadGeometry,
    tsf85_rows,
)
import numpy as np
import pytest

PAD = PadGeometry()


def gaussian_frame(x: float, force_n: float, sigma: float = 0.002) -> np.ndarray:
    """Return a frame of a contact at x (m) spread by a Gaussian over the rows (mN)."""
    edges = np.linspace(0.00702, 0.04452, 8)
    cdf = np.array([0.5 * (1 + math.erf((e - x) / (sigma * math.sqrt(2)))) for e in edges])
    rows = np.diff(cdf) * force_n * 1e3
    return np.rint(np.repeat(rows[:, None] / 4, 4, axis=1)).astype(np.uint16)


def test_the_stated_geometry_is_seven_equal_rows_over_the_pad_face() -> None:
    rows = tsf85_rows()
    assert len(rows) == 7
    assert rows[0] == pytest.approx(0.00702 + 0.5 * 0.0053571, abs=1e-7)
    assert np.diff(rows) == pytest.approx(np.full(6, 0.0375 / 7))


@pytest.mark.parametrize('x', [0.012, 0.0181, 0.0253, 0.0307, 0.0366])
def test_location_between_rows_is_sub_taxel(x) -> None:
    contact = pad_contact(gaussian_frame(x, 5.0), PAD, False)
    assert contact.present
    # The pitch is 5.36 mm; a Gaussian spread is located to a few hundredths of a mm.
    assert contact.x == pytest.approx(x, abs=1e-4)
    assert contact.force == pytest.approx(5.0, rel=0.01)


@pytest.mark.parametrize('x', [0.0092, 0.0110, 0.0400, 0.0415, 0.0425])
def test_a_peak_on_an_end_row_is_located_from_it_and_its_neighbour(x) -> None:
    """No three rows bracket it; the centroid of its rows stayed inside the row's centre."""
    frame = gaussian_frame(x, 5.0)
    rows = np.array(PAD.rows)
    assert int(np.argmax(frame.sum(axis=1))) in (0, 6)
    contact = pad_contact(frame, PAD, False)
    assert contact.x == pytest.approx(x, abs=1e-4)
    assert contact.sigma == PAD.interpolation_sigma
    if x > 0.0418 or x < 0.0097:        # beyond the end row's centre, where it used to stay
        assert abs(contact.x - rows[6 if x > 0.02 else 0]) > 5e-4


@pytest.mark.parametrize('x', [0.0436, 0.0440, 0.0445, 0.00705, 0.0080])
def test_a_contact_that_lights_an_end_row_alone_lies_between_its_floor_and_the_end(x) -> None:
    frame = gaussian_frame(x, 5.0)
    lit = frame.sum(axis=1) > PAD.blob_floor * frame.sum(axis=1).max()
    assert lit.sum() == 1
    contact = pad_contact(frame, PAD, False)
    low, high = (0.04268, 0.04452) if x > 0.02 else (0.00702, 0.00886)
    assert contact.x == pytest.approx(0.5 * (low + high), abs=2e-5)
    assert contact.sigma == pytest.approx((high - low) / math.sqrt(12.0), rel=0.02)
    assert abs(contact.x - x) <= math.sqrt(3.0) * contact.sigma   # the truth in the span


@pytest.mark.parametrize('x', [0.0225, 0.0240, 0.0285])
def test_a_narrow_contact_on_two_rows_is_located_from_their_ratio(x) -> None:
    """A contact that lights its row and one neighbour (a stiff elastomer): their ratio."""
    pad = PadGeometry(spread=0.0008)
    frame = gaussian_frame(x, 5.0, sigma=0.0008)
    assert (frame.sum(axis=1) > pad.blob_floor * frame.sum(axis=1).max()).sum() == 2
    assert pad_contact(frame, pad, False).x == pytest.approx(x, abs=1e-4)


@pytest.mark.parametrize('spread', [1e-5, 1e-4, 5e-4, 0.05])
def test_a_spread_far_from_the_rows_pitch_still_locates_within_the_rows(spread) -> None:
    """A narrow spread leaves the neighbour's share below what a float holds: no division."""
    pad = PadGeometry(spread=spread)
    for x in (0.0253, 0.0400, 0.0440, 0.0080):
        contact = pad_contact(gaussian_frame(x, 5.0), pad, False)
        # Within the end rows' far edges, the pad face (to rounding).
        assert 0.00702 - 1e-12 <= contact.x <= 0.04452 + 1e-12 and contact.sigma > 0.0


def test_presence_has_hysteresis() -> None:
    weak = gaussian_frame(0.02, 0.15)
    assert not pad_contact(weak, PAD, False).present       # below threshold_on 0.2 N
    assert pad_contact(weak, PAD, True).present            # above threshold_off 0.1 N
    none = pad_contact(gaussian_frame(0.02, 0.05), PAD, True)
    assert not none.present and math.isnan(none.x)


def test_two_separated_blobs_are_two_contacts_not_their_mean() -> None:
    frame = gaussian_frame(0.011, 3.0) + gaussian_frame(0.038, 3.0)
    kind, message = pad_contact(frame, PAD, False)
    assert kind == 'two_contacts' and 'not averaged' in message


def test_a_saturated_taxel_is_refused() -> None:
    frame = gaussian_frame(0.02, 3.0)
    frame[2, 1] = 65535
    assert pad_contact(frame, PAD, False)[0] == 'saturated'


@pytest.mark.parametrize('layout, words', [
    ((7, 4, 'rgb8', 12, 84), "encoding 'rgb8'"),
    ((4, 7, 'mono16', 14, 56), '4 x 7 taxels'),
    ((7, 4, 'mono16', 8, 50), 'holds 50 bytes'),
])
def test_a_wrong_size_or_encoding_is_a_bad_frame(layout, words) -> None:
    kind, message = frame_problem(PAD, *layout)
    assert kind == 'bad_frame' and words in message


def test_both_byte_orders_decode_alike() -> None:
    frame = gaussian_frame(0.02, 4.0)
    little = decode_frame(frame.astype('<u2').tobytes(), PAD, False)
    big = decode_frame(frame.astype('>u2').tobytes(), PAD, True)
    assert (little == frame).all() and (big == frame).all()


def test_bad_imu_samples_are_named_problems_and_good_ones_feed_the_observer() -> None:
    sup = Supervisor(config_from_files(['config/robotiq_2f85_tsf85.yaml']).monitor)
    assert sup.tactile_route('/right/tactile/imu') == 'right'
    ok = sup.on_imu('right', ImuRecord(1.0, (0.5, 0.0, 0.0), (0.0, 0.0, 0.0)), 1.0)
    assert ok.problems == [] and ok.reports == {}
    observer = sup.fingers['right'].estimator.observer
    assert observer._gyro and observer._phi_rate == 0.5          # along gyro_axis x
    nan = sup.on_imu('right', ImuRecord(1.01, (math.nan, 0.0, 0.0), (0.0, 0.0, 0.0)), 1.01)
    assert [p.kind for p in nan.problems] == ['non_finite']
    assert 'right/tactile/imu' in nan.problems[0].message
    old = sup.on_imu('right', ImuRecord(0.5, (0.1, 0.0, 0.0), (0.0, 0.0, 0.0)), 1.02)
    assert [p.kind for p in old.problems] == ['non_monotonic']
    assert observer._phi_rate == 0.5                               # neither reached it


@pytest.mark.parametrize('rows', [[1.0, 2.0, 3.0], [0.01], [-0.01, 0.0, 0.01]])
def test_taxel_rows_off_the_pad_are_refused(rows) -> None:
    with pytest.raises(ParameterError, match=r'right\.tactile\.rows: must be at least two row'):
        config_from_files(['config/robotiq_2f85_tsf85.yaml'], {'right.tactile.rows': rows})


@pytest.mark.parametrize('rows', [[0.01, 0.02, 0.03, 0.04], [0.004, 0.012, 0.02]])
def test_taxel_rows_whose_end_rows_reach_off_the_pad_are_refused(rows) -> None:
    """A contact is located up to an end row's far edge: that edge must be on the phalanx."""
    with pytest.raises(ParameterError, match=r'right\.tactile\.rows: the end rows .* must lie '
                                             r'on the distal pad.*they span'):
        config_from_files(['config/robotiq_2f85_tsf85.yaml'], {'right.tactile.rows': rows})


def test_the_stated_rows_reach_the_pad_face_exactly() -> None:
    rows = config_from_files(['config/robotiq_2f85_tsf85.yaml']).monitor.fingers[0].tactile
    assert rows is not None
    r = rows.pad.rows
    assert 1.5 * r[0] - 0.5 * r[1] == pytest.approx(0.00702, abs=1e-7)
    assert 1.5 * r[-1] - 0.5 * r[-2] == pytest.approx(0.04452, abs=1e-7)
