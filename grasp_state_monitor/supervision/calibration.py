"""Calibrate a finger's motion model: its damping, fitted to the slides it made in bags.

The time a distal-only slide takes (:mod:`~grasp_state_monitor.core.advice.motion`) is, along
its path, ``t = c_j A + c_a B``: linear in the damping at the joints ``c_j`` and at the input
``c_a`` (N m s/rad), with ``A`` and ``B`` the times of the same path at unit damping at the
joints only and at the input only (:func:`~grasp_state_monitor.core.advice.motion.slide_time`
with ``Damping(1, 0)`` and ``Damping(0, 1)``). So the damping follows from recorded slides
by non-negative least squares:

1. :func:`observed_slides` takes the slides out of a replay's reports: runs of distal-only
   reports predicting one outcome with a travel beyond ``rest_travel`` (the finger moves),
   each with its observed end: the end of its grasp for a lost grasp
   (:mod:`~grasp_state_monitor.supervision.grasps`), or the time theta1 came within
   ``rest_travel`` of where it rested for a stable end;
2. :func:`fit_damping` fits ``(c_j, c_a)`` to the time elapsed from each slide's first
   report to every later one (the residual is in seconds);
3. :func:`calibrate` also fits with each slide held out and times that slide from its first
   report, against its observed end: the time-to-event error the node would make from its
   first warning on a slide it did not learn from.

The actuator torque is the reports' (the recorded effort as the monitor reads it). Without
a spring the slide's time depends on the damping over the torque only, so a torque scale
(current or effort to torque) cannot be told from the damping by timing; with a spring it
can in principle (:func:`torque_scale`, which says whether the data fix it).

Units: m, rad, N m, N m s/rad, s.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
import math
from typing import Any

from grasp_state_monitor.conventions import LOSS_ENDS
from grasp_state_monitor.core.advice.advisor import has_spring
from grasp_state_monitor.core.advice.motion import (
    Damping,
    Inertia,
    NO_INERTIA,
    PATH_SAMPLES,
    path_times,
    SlideClock,
    unit_inverse_rates,
)
from grasp_state_monitor.core.march.prediction import Prediction
from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.planar import as_planar, PlanarFinger
from grasp_state_monitor.core.model.trajectory import ContactFamily
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.supervision.analysis import GRASP_OUTCOMES
from grasp_state_monitor.supervision.grasps import Grasp
from grasp_state_monitor.supervision.outlook import MIN_OBSERVED_TRAVEL, SLIDE_GAP_S
from grasp_state_monitor.supervision.report import FingerReport
import numpy as np
from numpy.typing import NDArray

__all__ = ['MIN_REPORTS', 'Calibration', 'ObservedSlide', 'SlidePath', 'calibrate',
           'fit_damping', 'fit_motion', 'observed_slides', 'slide_basis', 'slide_path',
           'torque_scale']

FloatArray = NDArray[np.float64]
#: A slide is used with at least this many reports.
MIN_REPORTS = 5
#: Time (s) a stable slide's finger must stay at rest after it, for its end to be timed.
REST_SEEN_S = 0.05


@dataclass(frozen=True)
class ObservedSlide:
    """One slide of a finger in a recording (module docstring).

    Attributes:
        finger: Finger name.
        t: Stamps of its reports (s).
        theta1: Proximal angle (rad) at each.
        k2: Distal contact location (m) at each.
        theta2: Distal angle (rad) at each.
        torque: The actuator torque (N m), the median of its reports'.
        outcome: The outcome predicted at its first report.
        travel: The predicted travel at its first report (rad of theta1).
        final: ``(final k2 (m), final theta2 (rad))`` predicted at its first report.
        end_s: Its observed end (s): the lost grasp's end, or when theta1 came within
            ``rest_travel`` of its rest; None if not observed.
        source: Where it came from (the bag), for the report.
        rate: The observed d theta1/dt (rad/s) at its first report (NaN: unknown), where a
            slide with inertia starts.
    """

    finger: str
    t: FloatArray
    theta1: FloatArray
    k2: FloatArray
    theta2: FloatArray
    torque: float
    outcome: str
    travel: float
    final: tuple[float, float]
    end_s: float | None
    source: str = ''
    rate: float = math.nan

    @property
    def direction(self) -> int:
        """The sign of the observed change of theta1 (+1 closing)."""
        return 1 if self.theta1[-1] >= self.theta1[0] else -1

    def prediction(self) -> Prediction:
        """Return the prediction of its first report."""
        return Prediction(Outcome(self.outcome), self.final[0], self.final[1], self.travel,
                          self.direction)


def _moving(r: FingerReport, rest_travel: float) -> bool:
    """Whether a report is a distal-only state predicted to slide beyond ``rest_travel``."""
    return (r.distal_contact and not r.proximal_contact and r.outcome in GRASP_OUTCOMES
            and r.travel > rest_travel)


def observed_slides(reports: Sequence[FingerReport], grasps: Sequence[Grasp], l2: float,
                    rest_travel: float, source: str = '') -> list[ObservedSlide]:
    """Return the slides of one finger's reports (in time order) and grasps.

    Args:
        reports: The finger's reports (:attr:`ReplayResult.reports` of one finger).
        grasps: The finger's grasps.
        l2: Its distal phalanx length (m), for the reports' k2/l2.
        rest_travel: The monitor's ``rest_travel`` (rad).
        source: Named in each slide.
    """
    out = []
    run: list[FingerReport] = []
    for r in [*reports, None]:
        if (r is not None and _moving(r, rest_travel) and run and r.outcome == run[0].outcome
                and 0.0 <= r.now_s - run[-1].now_s <= SLIDE_GAP_S):
            run.append(r)
            continue
        if len(run) >= MIN_REPORTS and abs(run[-1].theta1 - run[0].theta1) >= MIN_OBSERVED_TRAVEL:
            out.append(_slide(run, reports, grasps, l2, rest_travel, source))
        run = [r] if r is not None and _moving(r, rest_travel) else []
    return out


def _slide(run: list[FingerReport], reports: Sequence[FingerReport], grasps: Sequence[Grasp],
           l2: float, rest_travel: float, source: str) -> ObservedSlide:
    first = run[0]
    t = np.array([r.now_s for r in run])
    grasp = next((g for g in grasps if g.start_s <= first.now_s <= g.end_s), None)
    if Outcome(first.outcome).is_stable:
        end = _rest_time(first.now_s, reports, grasp, rest_travel)
    else:
        end = grasp.end_s if grasp is not None and grasp.end in LOSS_ENDS else None
    return ObservedSlide(
        first.finger, t, np.array([r.theta1 for r in run]),
        np.array([r.k2_over_l2 * l2 for r in run]), np.array([r.theta2 for r in run]),
        float(np.median([r.actuator_torque for r in run])), first.outcome, first.travel,
        (first.final_k2_over_l2 * l2, first.final_theta2), end, source, first.theta1_rate)


def _rest_time(t0: float, reports: Sequence[FingerReport], grasp: Grasp | None,
               rest_travel: float) -> float | None:
    """When theta1 came within ``rest_travel`` of where the grasp's distal state rested."""
    if grasp is None:
        return None
    after = [r for r in reports if t0 <= r.now_s <= grasp.end_s and r.distal_contact
             and not r.proximal_contact and r.outcome in GRASP_OUTCOMES]
    if len(after) < 2 or after[-1].now_s - after[0].now_s < REST_SEEN_S:
        return None
    t = np.array([r.now_s for r in after])
    gap = np.abs(np.array([r.theta1 for r in after]) - after[-1].theta1)
    far = np.flatnonzero(gap > rest_travel)
    if not len(far) or far[-1] + 1 >= len(t) or t[-1] - t[far[-1] + 1] < REST_SEEN_S:
        return None
    i = int(far[-1])
    u = (gap[i] - rest_travel) / (gap[i] - gap[i + 1])
    return float(t[i] + u * (t[i + 1] - t[i]))


def _family(finger: Finger | PlanarFinger, shape: ContactShape) -> tuple[ContactFamily, float]:
    """Return a finger's contact family of ``shape`` and the angle its states add (rad)."""
    model = as_planar(finger)
    radius = shape.radius if shape.kind == 'circle' else 0.0
    return model.contact_family(radius), model.distal_surface.angle


@dataclass(frozen=True)
class SlidePath:
    """One observed slide along the model's path from its first state.

    Attributes:
        dist: Samples of the path (rad of beta from the first state, along the motion).
        inverse: :func:`~grasp_state_monitor.core.advice.motion.unit_inverse_rates` there.
        along: Each report's distance along the path (rad).
        elapsed: Each report's time since the first (s).
        rate: The first report's rate along the motion (rad/s of beta; NaN: unknown).
    """

    dist: FloatArray
    inverse: tuple[FloatArray, FloatArray]
    along: FloatArray
    elapsed: FloatArray
    rate: float

    def times(self, damping: Damping, inertia: Inertia) -> FloatArray:
        """Return the model's time (s) from the first state to each report's."""
        return np.interp(self.along, self.dist,
                         path_times(self.dist, self.inverse, damping, inertia, self.rate))

    def basis(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Return :func:`slide_basis`'s ``(A, B, elapsed)`` of the path."""
        step = np.diff(self.dist)
        out = []
        for inv in self.inverse:
            inv = np.where(inv > 0.0, inv, np.inf)   # stuck or driven back from there on
            times = np.zeros(len(self.dist))
            with np.errstate(invalid='ignore'):
                np.cumsum(0.5 * (inv[1:] + inv[:-1]) * step, out=times[1:])
            out.append(np.interp(self.along, self.dist, times))
        return out[0], out[1], self.elapsed


def slide_path(finger: Finger | PlanarFinger, shape: ContactShape, slide: ObservedSlide
               ) -> SlidePath:
    """Return a slide's path from its first state (the first state's trajectory).

    A line contact is timed as a point (its vertex).
    """
    family, angle = _family(finger, shape)
    dc, beta = family.to_param(slide.k2, slide.theta2 + angle)
    direction = 1 if beta[-1] >= beta[0] else -1
    along = np.maximum(direction * (beta - beta[0]), 0.0)
    dist = float(along.max()) * np.linspace(0.0, 1.0, PATH_SAMPLES)
    inverse = unit_inverse_rates(finger, family, float(np.median(dc)),
                                 float(beta[0]) + direction * dist, direction, slide.torque,
                                 float(slide.theta1[0] + beta[0]))
    # theta1 = phi - beta: beta's rate along the motion is -direction d theta1/dt
    return SlidePath(dist, inverse, along, slide.t - slide.t[0], -direction * slide.rate)


def slide_basis(finger: Finger | PlanarFinger, shape: ContactShape, slide: ObservedSlide
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Return ``(A, B, elapsed)``: the unit-damping times and the observed time, per report.

    ``A`` and ``B`` (s per N m s/rad) are the times from the slide's first state to each
    report's state at unit damping on the joints only and on the input only, along the
    first state's trajectory (the quasi-static slide: the trapezoidal rule of
    :func:`~grasp_state_monitor.core.advice.motion.slide_time`); ``elapsed`` the observed
    times (s).
    """
    return slide_path(finger, shape, slide).basis()


def fit_damping(bases: Iterable[tuple[FloatArray, FloatArray, FloatArray]]
                ) -> tuple[Damping, float]:
    """Fit ``elapsed = c_j A + c_a B`` with c_j, c_a >= 0; return the damping, RMS residual (s).

    >>> a = np.array([0.0, 1.0, 2.0]); b = np.array([0.0, 0.5, 1.5])
    >>> d, rms = fit_damping([(a, b, 0.02 * a + 0.004 * b)])
    >>> round(d.joint, 6), round(d.actuator, 6), rms < 1e-12
    (0.02, 0.004, True)
    """
    rows = [(a, b, e) for a, b, e in bases]
    good = [np.isfinite(a) & np.isfinite(b) for a, b, _ in rows]
    a = np.concatenate([r[0][g] for r, g in zip(rows, good, strict=True)])
    b = np.concatenate([r[1][g] for r, g in zip(rows, good, strict=True)])
    e = np.concatenate([r[2][g] for r, g in zip(rows, good, strict=True)])
    candidates = []
    both = np.linalg.lstsq(np.column_stack([a, b]), e, rcond=None)[0]
    if (both >= 0.0).all():
        candidates.append((float(both[0]), float(both[1])))
    for col, pick in ((a, 0), (b, 1)):
        c = max(float(col @ e) / float(col @ col), 0.0) if col @ col > 0.0 else 0.0
        candidates.append((c, 0.0) if pick == 0 else (0.0, c))
    best = min(candidates, key=lambda c: float(np.sum((e - c[0] * a - c[1] * b) ** 2)))
    rms = math.sqrt(float(np.mean((e - best[0] * a - best[1] * b) ** 2))) if len(e) else math.nan
    return Damping(*best), rms


#: Time constants (s) of the inertia over the damping that :func:`fit_motion` tries.
TIME_CONSTANTS = tuple(float(x) for x in np.geomspace(2e-3, 0.2, 16))
#: Gauss-Newton steps of the dampings at each time constant.
GAUSS_NEWTON_STEPS = 8
#: The inertia is fitted (else none) when it brings the residual below this fraction of
#: the quasi-static fit's.
INERTIA_GAIN = 0.9


def fit_motion(paths: Sequence[SlidePath]) -> tuple[Damping, Inertia, float, float]:
    """Fit dampings and inertias; return them, the RMS residual (s) and the quasi-static one.

    The inertia is taken as the damping times a time constant tau, ``joint_inertia = tau
    joint``, ``actuator_inertia = tau actuator`` (the timing does not tell the split of the
    inertia any better than the damping's): tau runs over :data:`TIME_CONSTANTS` (a 1-D
    search), and at each the dampings are fitted by Gauss-Newton from the quasi-static fit
    (:func:`fit_damping`; with inertia the time is no longer linear in them). The best fit
    is kept if its residual is below :data:`INERTIA_GAIN` of the quasi-static one, else the
    quasi-static fit (no inertia).
    """
    start, quasi = fit_damping(p.basis() for p in paths)
    best = (start, NO_INERTIA, quasi)
    for tau in TIME_CONSTANTS:
        damping, rms = _gauss_newton(paths, start, tau)
        if rms < best[2]:
            best = (damping, Inertia(tau * damping.joint, tau * damping.actuator), rms)
    if not best[2] < INERTIA_GAIN * quasi:
        best = (start, NO_INERTIA, quasi)
    return best[0], best[1], best[2], quasi


def _residuals(paths: Sequence[SlidePath], c: FloatArray, tau: float) -> FloatArray:
    """Model minus observed times (s) of every report at dampings ``c`` and time constant tau."""
    damping, inertia = Damping(c[0], c[1]), Inertia(tau * c[0], tau * c[1])
    r = np.concatenate([p.times(damping, inertia) - p.elapsed for p in paths])
    return np.where(np.isfinite(r), r, 0.0)


def _gauss_newton(paths: Sequence[SlidePath], start: Damping, tau: float
                  ) -> tuple[Damping, float]:
    """Fit the dampings (>= 0) at time constant tau; return them and the RMS residual (s)."""
    c = np.array([start.joint, start.actuator])
    r = _residuals(paths, c, tau)
    for _ in range(GAUSS_NEWTON_STEPS):
        h = 1e-4 * np.maximum(c, 1e-3 * max(float(c.max()), 1e-300))
        jac = np.column_stack([(_residuals(paths, c + h[k] * np.eye(2)[k], tau) - r) / h[k]
                               for k in range(2)])
        step = np.linalg.lstsq(jac, -r, rcond=None)[0]
        for shrink in (1.0, 0.5, 0.25, 0.125):
            trial = np.maximum(c + shrink * step, 0.0)
            rt = _residuals(paths, trial, tau)
            if rt @ rt < r @ r:
                c, r = trial, rt
                break
        else:
            break
    return Damping(float(c[0]), float(c[1])), math.sqrt(float(r @ r) / max(len(r), 1))


@dataclass
class Calibration:
    """The result of :func:`calibrate` for one finger.

    Attributes:
        finger: Finger name.
        damping: The fitted damping (N m s/rad).
        residual_s: RMS of the fit's time residual over every report of every slide (s).
        slides: The slides fitted.
        held_out: Per slide with an observed end, fitted without it: ``(source, outcome,
            predicted time to its end at its first report (s), observed (s))``.
        torque_scale: The fitted effort-to-torque scale and whether the data fix it, or
            None when it was not fitted (no spring).
        inertia: The fitted inertia (kg m^2; none: the quasi-static slide).
        quasi_static_residual_s: The residual (s) of the quasi-static fit of the same slides.
    """

    finger: str
    damping: Damping
    residual_s: float
    slides: list[ObservedSlide]
    held_out: list[tuple[str, str, float, float]] = field(default_factory=list)
    torque_scale: tuple[float, bool] | None = None
    inertia: Inertia = NO_INERTIA
    quasi_static_residual_s: float = math.nan

    def errors(self) -> FloatArray:
        """Return the held-out relative errors ``predicted / observed - 1``."""
        return np.array([p / o - 1.0 for _, _, p, o in self.held_out])

    def summary(self) -> dict[str, Any]:
        """Return the numbers of the calibration (JSON-ready)."""
        err = self.errors()
        return {'finger': self.finger, 'joint_damping': self.damping.joint,
                'actuator_damping': self.damping.actuator, 'residual_s': self.residual_s,
                'joint_inertia': self.inertia.joint, 'actuator_inertia': self.inertia.actuator,
                'quasi_static_residual_s': self.quasi_static_residual_s,
                'slides': len(self.slides), 'held_out': len(self.held_out),
                'median_error': float(np.median(err)) if len(err) else None,
                'worst_error': float(err[np.argmax(np.abs(err))]) if len(err) else None,
                'torque_scale': self.torque_scale}


def _time_to_end(finger: Finger | PlanarFinger, shape: ContactShape, slide: ObservedSlide,
                 motion: tuple[Damping, Inertia], rest_travel: float, separation: float
                 ) -> float:
    """Return the model's time (s) from a slide's first report to its predicted end.

    ``separation`` (m) is the contact's, for the peel of a loss on the input's limit.
    """
    clock = SlideClock(finger, shape, motion[0], separation=separation, inertia=motion[1])
    return clock.time_to_event(float(slide.k2[0]), float(slide.theta2[0]), slide.torque,
                               slide.prediction(), rest_travel, float(slide.theta1[0]),
                               slide.rate)


def calibrate(name: str, finger: Finger | PlanarFinger, shape: ContactShape,
              slides: Sequence[ObservedSlide], rest_travel: float,
              separation: float = 0.0, inertia: bool = True) -> Calibration:
    """Fit a finger's damping to its slides, and time each slide held out (module docstring).

    ``separation`` (m): the finger's ``motion.contact_separation``, for the held-out times of
    losses on the input's travel limit (not fitted). ``inertia``: fit the inertia beside the
    damping (:func:`fit_motion`), else the quasi-static damping only (:func:`fit_damping`).

    Raises:
        ValueError: without slides.
    """
    if not slides:
        raise ValueError(f'finger {name!r}: no slide to fit (distal-only slides of at least '
                         f'{MIN_REPORTS} reports and {MIN_OBSERVED_TRAVEL:g} rad)')
    paths = [slide_path(finger, shape, s) for s in slides]
    fit = _fitter(inertia)
    damping, fitted, rms, quasi = fit(paths)
    result = Calibration(name, damping, rms, list(slides), inertia=fitted,
                         quasi_static_residual_s=quasi)
    for k, s in enumerate(slides):
        if s.end_s is None or len(slides) < 2:
            continue
        others = fit([p for j, p in enumerate(paths) if j != k])[:2]
        predicted = _time_to_end(finger, shape, s, others, rest_travel, separation)
        result.held_out.append((s.source, s.outcome, predicted, s.end_s - float(s.t[0])))
    if has_spring(finger):
        result.torque_scale = torque_scale(finger, shape, slides)
    return result


def _fitter(inertia: bool) -> Any:
    """Return :func:`fit_motion`, or the quasi-static fit in its form."""
    if inertia:
        return fit_motion

    def quasi_static(paths: Sequence[SlidePath]) -> tuple[Damping, Inertia, float, float]:
        damping, rms = fit_damping(p.basis() for p in paths)
        return damping, NO_INERTIA, rms, rms
    return quasi_static


#: Effort-to-torque scales tried by :func:`torque_scale` (a factor of two either way).
SCALES = tuple(float(x) for x in np.geomspace(0.5, 2.0, 13))


def torque_scale(finger: Finger | PlanarFinger, shape: ContactShape,
                 slides: Sequence[ObservedSlide]) -> tuple[float, bool]:
    """Return the effort-to-torque scale that fits the slides best, and whether it is fixed.

    The damping is fitted at each scale of :data:`SCALES` (the slides' torques times it);
    the scale is fixed by the data when the best residual is below 0.8 of the residual at
    both ends of the range.
    """
    residual = []
    for scale in SCALES:
        scaled = [replace(s, torque=s.torque * scale) for s in slides]
        residual.append(fit_damping(slide_basis(finger, shape, s) for s in scaled)[1])
    best = int(np.argmin(residual))
    fixed = residual[best] < 0.8 * min(residual[0], residual[-1])
    return SCALES[best], bool(fixed)
