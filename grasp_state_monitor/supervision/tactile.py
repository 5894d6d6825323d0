"""A tactile pad: from a frame of taxel forces to one contact (presence, location, force).

The conventions of a pad's pressure frame (a ``sensor_msgs/Image`` on
``<finger>/tactile/pressure``; a bag or a client that follows them works as is):

* encoding ``mono16``, height = the pad's rows (7 on the Robotiq TSF-85), width = its columns
  (4), row-major, one ``uint16`` per taxel (``is_bigendian`` as the message says);
* each taxel holds the normal force on it, in millinewtons (a calibrated map; 0 = nothing);
* row 0 lies at the pad's inner end, nearest the distal joint, the last row at its tip;
* ``header.stamp`` is the sample's time.

:class:`PadGeometry` gives the row centres along the pad, in the contact-location convention
of the finger's file (m along the distal contact surface from its point nearest the distal
joint axis). :func:`pad_contact` turns one frame into a :class:`PadContact`:

* total normal force: the sum of the taxels (N);
* presence: the force above ``threshold_on`` turns it on, below ``threshold_off`` off
  (hysteresis, from the previous frame's presence);
* location: the row profile (the sum of each row's taxels) is interpolated between rows, with
  sub-taxel resolution: an elastomer spreads a contact over neighbouring rows about like a
  Gaussian, so the peak row and its two neighbours give the location exactly for a Gaussian
  spread (the three-point Gaussian interpolation); at the pad's ends, or with one row lit,
  the centroid of the lit rows;
* problems, each a frame the pad drops: a wrong size or encoding, a saturated taxel, two
  separated blobs of pressure (two contacts on one pad: the location of neither is their
  mean, so no location is given).

Units: m, N (a taxel count is ``force_scale`` N, 1e-3 by the convention).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
import struct
from typing import NamedTuple

from grasp_state_monitor.supervision import estimator_kernel as kernel
import numpy as np
from numpy.typing import NDArray

__all__ = ['ENCODING', 'TSF85_COLUMNS', 'TSF85_ROWS', 'PadContact',
           'PadGeometry', 'decode_frame', 'decode_taxels', 'end_row_location', 'frame_contact',
           'frame_problem', 'frame_reading', 'kernel_params', 'pad_contact', 'pair_location',
           'row_profile', 'saturated_problem', 'tsf85_rows', 'two_contacts_problem']

#: The frame's encoding: one unsigned 16-bit value per taxel.
ENCODING = 'mono16'
#: Taxel rows (along the pad) and columns (across it) of a Robotiq TSF-85 fingertip.
TSF85_ROWS = 7
TSF85_COLUMNS = 4
#: The 2F-85 pad's face along the distal surface (m): where its boxes begin and its tip.
PAD_FACE = (0.00702, 0.04452)

#: A problem of a frame: ``(kind, message)``.
FrameProblem = tuple[str, str]
#: A frame's contact as plain values: ``(present, x (m), force (N), sigma (m))``.
Reading = tuple[bool, float, float, float]


def tsf85_rows(start: float = PAD_FACE[0], end: float = PAD_FACE[1],
               rows: int = TSF85_ROWS) -> tuple[float, ...]:
    """Row centres (m): ``rows`` equal rows over the face from ``start`` to ``end`` (m).

    The stated geometry of the TSF-85 on the 2F-85's pad: 7.02 + (i + 1/2) 5.357 mm.

    >>> [round(x * 1e3, 3) for x in tsf85_rows()][:2]
    [9.699, 15.056]
    """
    pitch = (end - start) / rows
    return tuple(start + (i + 0.5) * pitch for i in range(rows))


@dataclass(frozen=True)
class PadGeometry:
    """Where a pad's taxels are and how its frames are read.

    Attributes:
        rows: Row centres along the pad (m), row 0 first (the inner end), increasing.
        columns: Taxels per row.
        force_scale: Newtons per taxel count (1e-3: the frame holds mN).
        threshold_on: Total force (N) at or above which a contact appears.
        threshold_off: Total force (N) below which it disappears (<= threshold_on).
        saturation: Taxel count that means saturated (the sensor's full scale).
        blob_floor: Share of the peak row's force above which a row counts as lit, for the
            location and the test of two blobs.
        interpolation_sigma: Standard deviation (m) of an interpolated location (two or more
            rows lit); one lit row gives ``pitch / sqrt(12)``.
        spread: Standard deviation (m) of a point contact's pressure along the pad (the
            elastomer's spread): locates a blob whose peak is on an end row
            (:func:`edge_location`).
    """

    rows: tuple[float, ...] = tsf85_rows()
    columns: int = TSF85_COLUMNS
    force_scale: float = 1e-3
    threshold_on: float = 0.2
    threshold_off: float = 0.1
    saturation: int = 65535
    blob_floor: float = 0.05
    interpolation_sigma: float = 3e-4
    spread: float = 2e-3

    @property
    def pitch(self) -> float:
        """Mean distance between row centres (m)."""
        r = self.rows
        return (r[-1] - r[0]) / (len(r) - 1) if len(r) > 1 else 0.0

    @property
    def shape(self) -> tuple[int, int]:
        """``(height, width)`` of a frame: rows, columns."""
        return len(self.rows), self.columns


class PadContact(NamedTuple):
    """What one frame says about the contact on the pad (a named tuple: made per frame).

    Attributes:
        present: Whether a contact is present (after the hysteresis).
        x: Its location along the pad (m), NaN when none.
        force: Total normal force on the pad (N).
        sigma: Standard deviation of ``x`` (m), NaN when none.
    """

    present: bool
    x: float
    force: float
    sigma: float


def frame_problem(geometry: PadGeometry, height: int, width: int, encoding: str,
                  step: int, size: int) -> FrameProblem | None:
    """Check a frame's layout against the pad; the ``bad_frame`` problem, or None.

    ``size`` is the length of the data (bytes), ``step`` the bytes per image row.

    >>> frame_problem(PadGeometry(), 7, 4, 'mono16', 8, 56) is None
    True
    >>> frame_problem(PadGeometry(), 4, 7, 'mono16', 14, 56)[0]
    'bad_frame'
    """
    rows, cols = geometry.shape
    if encoding != ENCODING:
        return 'bad_frame', f"encoding '{encoding}' is not '{ENCODING}'"
    if (height, width) != (rows, cols):
        return ('bad_frame', f'frame is {height} x {width} taxels, the pad has {rows} x '
                             f'{cols} (rows x columns)')
    if step != 2 * width or size != 2 * width * height:
        return ('bad_frame', f'frame holds {size} bytes in rows of {step}, expected '
                             f'{2 * width * height} in rows of {2 * width}')
    return None


def decode_taxels(data: bytes, big_endian: bool = False) -> tuple[int, ...]:
    """Return the taxel counts of a checked frame's data, row-major (no numpy call).

    >>> decode_taxels(bytes([1, 0, 0, 2]))
    (1, 512)
    """
    return struct.unpack(f"{'>' if big_endian else '<'}{len(data) // 2}H", data)


def decode_frame(data: bytes, geometry: PadGeometry, big_endian: bool = False
                 ) -> NDArray[np.uint16]:
    """Return the taxel counts of a checked frame as a ``(rows, columns)`` array."""
    return np.array(decode_taxels(data, big_endian), dtype=np.uint16).reshape(geometry.shape)


def row_profile(counts: Sequence[int], geometry: PadGeometry) -> list[float]:
    """Return the normal force on each row (N) of row-major counts, row 0 first."""
    scale, rows = geometry.force_scale, iter(counts)
    # One iterator zipped with itself: the rows of a checked frame, a row per tuple.
    return [scale * sum(row) for row in zip(*[rows] * geometry.columns, strict=False)]


def _separated(lit: list[bool]) -> bool:
    """Whether the lit rows form two runs or more (an unlit row between two lit ones)."""
    first = lit.index(True)
    last = len(lit) - 1 - lit[::-1].index(True)
    return False in lit[first:last + 1]


def _location(profile: list[float], lit: list[bool], peak: int,
              geometry: PadGeometry) -> tuple[float, float]:
    """Location (m) and its standard deviation (m) of one blob of the row profile (N).

    ``peak`` is the row of the largest force. Three lit rows about it: the three-point
    Gaussian interpolation; the peak and one lit neighbour (a peak on an end row has one
    neighbour only): :func:`pair_location`; the peak alone, on an end row:
    :func:`end_row_location`, elsewhere its centre. Scalar arithmetic over the rows (a frame
    is a few dozen taxels: no numpy call).
    """
    rows = geometry.rows
    end = len(rows) - 1
    if lit.count(True) == 1:
        if peak in (0, end) and end > 0:
            return end_row_location(rows[peak], rows[1 if peak == 0 else end - 1], geometry)
        return rows[peak], geometry.pitch / math.sqrt(12.0)
    below = peak > 0 and lit[peak - 1]
    above = peak < end and lit[peak + 1]
    if below and above:
        lo, mid, hi = (math.log(profile[peak - 1]), math.log(profile[peak]),
                       math.log(profile[peak + 1]))
        curvature = lo - 2.0 * mid + hi
        if curvature < 0.0:
            # Three-point Gaussian interpolation: exact for a Gaussian spread over the rows.
            shift = min(max(0.5 * (lo - hi) / curvature, -0.5), 0.5)
            if shift >= 0.0:
                x = rows[peak] + shift * (rows[peak + 1] - rows[peak])
            else:
                x = rows[peak] + shift * (rows[peak] - rows[peak - 1])
            return x, geometry.interpolation_sigma
    elif below or above:
        near = peak - 1 if below else peak + 1
        return (pair_location(rows[peak], rows[near], profile[peak], profile[near],
                              geometry.spread), geometry.interpolation_sigma)
    weights = [p if on else 0.0 for p, on in zip(profile, lit, strict=True)]
    x = sum(w * r for w, r in zip(weights, rows, strict=True)) / sum(weights)
    return x, geometry.interpolation_sigma


def _normal_cdf(z: float) -> float:
    """Return the standard normal distribution function at ``z``."""
    return 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))


def _pair_ratio(u: float, half: float, spread: float) -> float:
    """Return the peak row's force over its neighbour's, a contact ``u`` (m) past their boundary.

    Each row takes the Gaussian of ``spread`` (m) about the contact over its extent: the
    peak row ``[0, 2 half]``, its neighbour ``[-2 half, 0]`` (m from their boundary, towards
    the peak row); what lies beyond the peak row (the next row, or beyond the pad's end) is
    in neither. Infinite where the neighbour's share is below what a float holds (a spread
    far narrower than the rows).
    """
    at = _normal_cdf(-u / spread)
    near = at - _normal_cdf((-2.0 * half - u) / spread)
    if not near > 0.0:
        return math.inf
    return (_normal_cdf((2.0 * half - u) / spread) - at) / near


def _pair_offset(ratio: float, half: float, spread: float) -> float:
    """Return the distance (m) past the rows' boundary where :func:`_pair_ratio` is ``ratio``.

    ``ratio`` >= 1; by bisection between the boundary and the peak row's far edge, in
    ``PAIR_STEPS`` of :mod:`~grasp_state_monitor.supervision.estimator_kernel` steps.
    """
    lo, hi = 0.0, 2.0 * half
    if not _pair_ratio(hi, half, spread) > ratio:
        return hi
    for _ in range(kernel.PAIR_STEPS):
        mid = 0.5 * (lo + hi)
        if _pair_ratio(mid, half, spread) < ratio:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def pair_location(peak: float, near: float, peak_force: float, near_force: float,
                  spread: float) -> float:
    """Locate (m) a blob on its peak row and one lit neighbour, from the two rows' forces.

    The three-point interpolation needs a lit row on each side of the peak; without one,
    the centroid of the rows is drawn towards the neighbour, and on an end row it cannot lie
    beyond the row's centre. Each row holds the elastomer's Gaussian spread of the contact
    (``spread``, m) over its extent, the boundary halfway between the centres and the peak
    row as wide on its far side (on an end row, to the pad's end): the ratio of the two
    forces grows with the contact's distance past the boundary, and is solved for it
    (:func:`_pair_offset`). Row centres m, forces N (``peak_force >= near_force > 0``).

    >>> round(pair_location(0.04184, 0.03648, 20.0, 1.0, 0.002) * 1e3, 2)
    42.68
    >>> round(pair_location(0.04184, 0.03648, 1.0, 1.0, 0.002) * 1e3, 2)  # the boundary
    39.16
    """
    half = 0.5 * abs(peak - near)
    toward = 1.0 if peak > near else -1.0
    return near + toward * (half + _pair_offset(peak_force / near_force, half, spread))


def end_row_location(end: float, near: float, geometry: PadGeometry) -> tuple[float, float]:
    """Locate (m, with its deviation) a contact that lights only an end row of the pad.

    Its neighbour then holds at most ``blob_floor`` of its force, so the contact lies beyond
    where :func:`pair_location` would put that share, up to the pad's end: the middle of
    that span, its deviation that of a uniform spread over it (at least
    ``interpolation_sigma``).

    >>> x, sigma = end_row_location(0.04184, 0.03648, PadGeometry())
    >>> round(x * 1e3, 2), round(sigma * 1e3, 2)
    (43.6, 0.53)
    """
    half = 0.5 * abs(end - near)
    toward = 1.0 if end > near else -1.0
    floor = geometry.blob_floor
    offset = _pair_offset(1.0 / floor, half, geometry.spread) if floor > 0.0 else 2.0 * half
    width = 2.0 * half - offset
    return (near + toward * (half + offset + 0.5 * width),
            max(width / math.sqrt(12.0), geometry.interpolation_sigma))


def saturated_problem(geometry: PadGeometry, index: int) -> FrameProblem:
    """Return the ``saturated`` problem of the taxel at row-major ``index``."""
    row, col = divmod(index, geometry.columns)
    return ('saturated', f'taxel (row {row}, column {col}) is saturated '
                         f'({geometry.saturation} counts): the force is not known')


def two_contacts_problem(lit: Sequence[int]) -> FrameProblem:
    """Return the ``two_contacts`` problem of a frame whose rows ``lit`` are lit."""
    where = ', '.join(str(i) for i in lit)
    return ('two_contacts', f'two separated pressure blobs (rows {where} lit): two '
                            'contacts on one pad, not averaged')


def pad_contact(counts: NDArray[np.uint16] | Sequence[int], geometry: PadGeometry,
                was_present: bool) -> PadContact | FrameProblem:
    """Estimate the contact of one frame of taxel counts.

    Args:
        counts: The frame's taxel counts: a ``(rows, columns)`` array
            (:func:`decode_frame`) or row-major (:func:`decode_taxels`; scalar arithmetic).
        geometry: The pad.
        was_present: Whether the previous frame had a contact (the hysteresis).

    Returns:
        The contact, or the problem of a frame the pad drops: ``saturated`` (a taxel at
        full scale: the force is not known) or ``two_contacts`` (two separated blobs).

    >>> g = PadGeometry()
    >>> frame = np.zeros((7, 4), np.uint16); frame[2:5] = [[100], [400], [200]]
    >>> c = pad_contact(frame, g, False)
    >>> c.present, round(c.x * 1e3, 3), round(c.force, 3)
    (True, 26.663, 2.8)
    """
    flat = counts.ravel().tolist() if isinstance(counts, np.ndarray) else counts
    if max(flat, default=0) >= geometry.saturation:
        return saturated_problem(geometry, flat.index(max(flat)))
    profile = row_profile(flat, geometry)
    force = sum(profile)
    threshold = geometry.threshold_off if was_present else geometry.threshold_on
    if not force >= threshold:
        return PadContact(False, math.nan, force, math.nan)
    top = max(profile)
    floor = geometry.blob_floor * top
    lit = [p > floor for p in profile]
    if _separated(lit):
        return two_contacts_problem([i for i, on in enumerate(lit) if on])
    x, sigma = _location(profile, lit, profile.index(top), geometry)
    return PadContact(True, x, force, sigma)


def kernel_params(geometry: PadGeometry) -> NDArray[np.float64]:
    """Return the pad's geometry packed for :func:`frame_contact` (once per configuration)."""
    return kernel.pad_params(geometry.rows, geometry.columns, geometry.force_scale,
                             geometry.threshold_on, geometry.threshold_off,
                             geometry.saturation, geometry.blob_floor,
                             geometry.interpolation_sigma, geometry.pitch, geometry.spread)


def frame_reading(data: bytes, big_endian: bool, geometry: PadGeometry,
                  params: NDArray[np.float64], was_present: bool) -> Reading | FrameProblem:
    """Return :func:`frame_contact`'s contact as a plain ``(present, x, force, sigma)``.

    The estimator's path for every frame (no named tuple made); a problem as there.
    """
    size = len(data) // 2
    if type(data) is not bytes or len(data) % 8:   # read-only, whole 64-bit words
        data = bytes(data) + bytes(-len(data) % 8)
    status, present, x, force, sigma, detail = kernel.pad_frame(
        np.frombuffer(data, dtype='<i8'), size, big_endian, params, was_present)
    if status == kernel.PAD_OK:
        return present > 0.0, x, force, sigma
    if status == kernel.PAD_SATURATED:
        return saturated_problem(geometry, int(detail))
    mask = int(detail)
    return two_contacts_problem([i for i in range(len(geometry.rows)) if mask >> i & 1])


def frame_contact(data: bytes, big_endian: bool, geometry: PadGeometry,
                  params: NDArray[np.float64], was_present: bool
                  ) -> PadContact | FrameProblem:
    """:func:`pad_contact` of a checked frame's data (its bytes), in one compiled call.

    ``params`` is :func:`kernel_params` of ``geometry``. The same contact or problem, value
    for value (:func:`~grasp_state_monitor.supervision.estimator_kernel.pad_frame`).
    """
    found = frame_reading(data, big_endian, geometry, params, was_present)
    if len(found) == 2:
        return found
    return PadContact(*found)
