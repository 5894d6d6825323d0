"""Pictures of the grasp-state plane: a matplotlib figure and a numpy raster for the live node.

* :func:`plot_plane` / :func:`plot_plane_png` draw a figure in the spirit of the paper's
  Figs. 5 and 9-11: the outcome regions of a distal-only contact shaded and listed with the
  fraction of the plane they cover, the f2 < 0 zone hatched, the equilibrium curve (eq. 6;
  attractive part solid, repulsive part dashed), the friction band, the paradox points, the
  joint limits, the spring-degeneracy angles (eq. 15), the ejection limit k2/l2 = 1 and a
  few contact trajectories (eq. 14, 16-17) with arrows for the direction of motion.
  matplotlib is imported only by these functions (Agg canvas, no pyplot state).
* :func:`render_plane_rgb` and :func:`overlay_state` draw with numpy only, for a live image
  stream: a base image of the regions, equilibrium curve and limits (cached per plane) and
  the live state, its predicted path and its end on top. They never import matplotlib.

Both use one colour per :class:`~grasp_state_monitor.core.outcome.Outcome`,
:data:`OUTCOME_COLOURS`. Axes: x = k2/l2 (unitless), y = theta2 (rad).
"""

from __future__ import annotations

from collections.abc import Callable
import math
import os
from pathlib import Path
from typing import Any, TYPE_CHECKING
import weakref

from grasp_state_monitor.core.model.contact import ContactShape
from grasp_state_monitor.core.model.finger import Finger
from grasp_state_monitor.core.model.statics import degeneracy_angles
from grasp_state_monitor.core.model.trajectory import ContactFamily
from grasp_state_monitor.core.outcome import Outcome
from grasp_state_monitor.core.plane.plane import GraspPlane
import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = [
    'OUTCOME_COLOURS',
    'OUTCOME_LABELS',
    'finger_summary',
    'outcome_palette',
    'overlay_state',
    'plot_plane',
    'plot_plane_png',
    'render_plane_rgb',
]

RGB = tuple[int, int, int]
ImageArray = NDArray[np.uint8]
FloatArray = NDArray[np.float64]

#: Fill colour (8-bit RGB) of each outcome region: stable outcomes in greens and blues,
#: ejections in red and orange, distal contact loss grey, spring degeneracy purple.
OUTCOME_COLOURS: dict[Outcome, RGB] = {
    Outcome.STABLE_TWO_CONTACT: (35, 139, 69),
    Outcome.STABLE_EQUILIBRIUM: (161, 217, 155),
    Outcome.STABLE_JOINT_LIMIT: (158, 202, 225),
    Outcome.STABLE_FRICTION: (65, 182, 196),
    Outcome.EJECTION_CLOSING: (222, 45, 38),
    Outcome.EJECTION_OPENING: (253, 141, 60),
    Outcome.DISTAL_CONTACT_LOST: (150, 150, 150),
    Outcome.DEGENERATE: (128, 90, 170),
    Outcome.STABLE_TRANSMISSION_STOP: (49, 130, 189),
    Outcome.STABLE_INPUT_LIMIT: (107, 174, 214),
}

#: Words for each outcome, used in legends.
OUTCOME_LABELS: dict[Outcome, str] = {
    Outcome.STABLE_TWO_CONTACT: 'stable: two contacts',
    Outcome.STABLE_EQUILIBRIUM: 'stable: equilibrium curve',
    Outcome.STABLE_JOINT_LIMIT: 'stable: joint limit',
    Outcome.STABLE_FRICTION: 'stable: held by friction',
    Outcome.EJECTION_CLOSING: 'ejection, closing',
    Outcome.EJECTION_OPENING: 'ejection, opening',
    Outcome.DISTAL_CONTACT_LOST: 'distal contact lost',
    Outcome.DEGENERATE: 'degenerate (spring)',
    Outcome.STABLE_TRANSMISSION_STOP: 'stable: transmission stop',
    Outcome.STABLE_INPUT_LIMIT: 'stable: input at its limit',
}

_PALETTE = np.array([OUTCOME_COLOURS[o] for o in Outcome], dtype=np.uint8)
_CURVE_RGB = (8, 48, 107)          # equilibrium curve
_LIMIT_RGB = (0, 0, 0)             # joint limits
_EJECT_RGB = (140, 0, 0)           # ejection limit k2/l2 = 1
_HATCH_RGB = (60, 60, 60)          # f2 < 0 stripes
_OUTSIDE_RGB = (240, 240, 240)     # beyond the plane
_PARADOX_RGB = (255, 215, 0)
_CURVE_HEX = '#08306b'
_DEGENERACY_HEX = '#3f007d'

#: Share of the plane's extent added around it (raster and figure) so that limits show.
_MARGIN = 0.05


def outcome_palette() -> ImageArray:
    """Return the (len(Outcome), 3) uint8 colour table indexed by :attr:`Outcome.code`."""
    return _PALETTE.copy()


def finger_summary(finger: Finger, shape: ContactShape) -> str:
    """One-line description of a finger and contact shape, for titles.

    Lengths are in the finger's unit (m for a real finger), angles in degrees, Ta in N m.

    >>> from grasp_state_monitor.core.model.finger import Finger
    >>> f = Finger.from_mapping({'l1': 1, 'l2': 1,
    ...                          'transmission': {'type': 'tendon', 'r1': 1, 'r2': 0.5}})
    >>> finger_summary(f, ContactShape.point())  # doctest: +NORMALIZE_WHITESPACE
    'tendon (r1 = 1, r2 = 0.5) | point contact | l1 = 1, l2 = 1 | Ta = 1 N m |
     theta2 in [0, 90] deg'
    """
    t = finger.transmission.to_mapping()
    kind = t.get('type', type(finger.transmission).__name__)
    if kind == 'linkage':
        trans = (f"four-bar linkage (a = {t['a']:.3g}, b = {t['b']:.3g}, c = {t['c']:.3g}, "
                 f"psi = {math.degrees(t['psi']):.3g} deg)")
    elif kind == 'tendon':
        trans = f"tendon (r1 = {t['r1']:.3g}, r2 = {t['r2']:.3g})"
    elif kind == 'table':
        trans = f"R table ({len(t['theta2_samples'])} samples)"
    else:
        trans = str(kind)
    parts = [trans, f'{shape} contact', f'l1 = {finger.l1:.3g}, l2 = {finger.l2:.3g}',
             f'Ta = {finger.actuator.torque:.3g} N m']
    if finger.spring.stiffness > 0.0:
        parts.append(f'spring K = {finger.spring.stiffness:.3g} N m/rad, rest '
                     f'{math.degrees(finger.spring.rest_angle):.3g} deg')
    if finger.friction > 0.0:
        parts.append(f'mu_s = {finger.friction:.3g}')
    parts.append(f'theta2 in [{math.degrees(finger.theta2_min):.3g}, '
                 f'{math.degrees(finger.theta2_max):.3g}] deg')
    return ' | '.join(parts)


# -- shared geometry -------------------------------------------------------------------------

def _view(plane: GraspPlane) -> tuple[float, float, float]:
    """Visible extent ``(u_max, theta_lo, theta_hi)``: the plane plus a margin."""
    lo, hi = plane.finger.theta2_min, plane.finger.theta2_max
    pad = _MARGIN * (hi - lo)
    return 1.0 + _MARGIN, lo - pad, hi + pad


def _curve_parts(plane: GraspPlane) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Equilibrium curve e/l2 split into attractive and repulsive parts (NaN elsewhere).

    Each part is widened by one sample so that the two parts meet.
    """
    e = np.asarray(plane.equilibrium, dtype=float)
    on = np.isfinite(e) & (e > 1e-9)  # e = l1 cos(pi/2) (...) is 6e-17 at theta2 = pi/2
    att = on & np.asarray(plane.attractive, dtype=bool)
    rep = on & ~att

    def widen(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
        out = mask.copy()
        out[1:] |= mask[:-1]
        out[:-1] |= mask[1:]
        widened: NDArray[np.bool_] = out & on
        return widened

    th = np.asarray(plane.curve_theta2, dtype=float)
    return th, np.where(widen(att), e, np.nan), np.where(widen(rep), e, np.nan)


def _trajectory_seeds(plane: GraspPlane, count: int) -> list[tuple[float, float]]:
    """Grid states (k2 (m), theta2 (rad)) on ``count`` well-spread contact trajectories.

    Trajectories are labelled by their invariant dc (eq. 14 / 16); the seeds take dc at
    evenly spaced quantiles of its distribution over the plane.
    """
    if count <= 0:
        return []
    radius = plane.shape.radius if plane.shape.kind == 'circle' else 0.0
    fam = ContactFamily(plane.finger.l1, radius)
    k2 = plane.k2_over_l2[None, :] * plane.finger.l2 * np.ones((plane.theta2.size, 1))
    th = plane.theta2[:, None] * np.ones((1, plane.k2_over_l2.size))
    dc, _ = fam.to_param(k2, th)
    flat = dc.ravel()
    seeds = []
    for q in (np.arange(count) + 0.5) / count:
        i = int(np.argmin(np.abs(flat - np.quantile(flat, q))))
        seeds.append((float(k2.flat[i]), float(th.flat[i])))
    return seeds


def _break_wraps(u: FloatArray, th: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Insert NaN where theta2 jumps across +-pi or the contact leaves the phalanx."""
    u = np.where(u > 0.0, u, np.nan)
    jump = np.nonzero(np.abs(np.diff(th)) > math.pi)[0] + 1
    return np.insert(u, jump, np.nan), np.insert(th, jump, np.nan)


# -- matplotlib figure -----------------------------------------------------------------------

def plot_plane(plane: GraspPlane, path_or_ax: Any, trajectories: int = 9,
               live: tuple[float, float] | None = None) -> Axes:
    """Draw the grasp-state plane (paper Figs. 5, 9-11).

    Args:
        plane: The computed plane.
        path_or_ax: A matplotlib Axes to draw on, or a file path (the format follows the
            suffix, e.g. ``.png``, ``.pdf``, ``.svg``) for a new figure.
        trajectories: Number of contact trajectories drawn (dotted, with arrows).
        live: Optional live state ``(k2/l2, theta2 (rad))`` to mark.

    Returns:
        The Axes drawn on (for a path, the figure is saved before returning).
    """
    from matplotlib.axes import Axes as _Axes

    if isinstance(path_or_ax, _Axes):
        _draw(path_or_ax, plane, trajectories, live)
        return path_or_ax
    fig = _figure()
    ax: Axes = fig.add_subplot()
    _draw(ax, plane, trajectories, live)
    fig.savefig(os.fspath(path_or_ax))
    return ax


def plot_plane_png(plane: GraspPlane, path: str | os.PathLike[str], trajectories: int = 9,
                   live: tuple[float, float] | None = None) -> Path:
    """Write the figure of :func:`plot_plane` to ``path`` in PNG format; return the path."""
    fig = _figure()
    _draw(fig.add_subplot(), plane, trajectories, live)
    fig.savefig(os.fspath(path), format='png')
    return Path(path)


def _figure() -> Any:
    """Return a new figure on an Agg canvas (no pyplot, no global state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 6.5), dpi=100, layout='constrained')
    FigureCanvasAgg(fig)
    return fig


def _draw(ax: Axes, plane: GraspPlane, trajectories: int,
          live: tuple[float, float] | None) -> None:
    """Draw the plane on ``ax``, layer by layer, with its legend."""
    u_max, y_lo, y_hi = _view(plane)
    handles = _draw_regions(ax, plane, y_lo, y_hi)
    handles += _draw_negative_f2(ax, plane)
    th, att, rep = _curve_parts(plane)
    handles += _draw_friction_band(ax, plane, th)
    handles += _draw_trajectories(ax, plane, trajectories)
    handles += _draw_equilibrium_curve(ax, th, att, rep, u_max)
    _draw_paradox_points(ax, plane)
    _draw_limits(ax, plane)
    handles += _draw_live(ax, live)
    _finish_axes(ax, plane, u_max, (y_lo, y_hi), handles)


def _draw_regions(ax: Axes, plane: GraspPlane, y_lo: float, y_hi: float) -> list[Any]:
    """Draw the outcome regions and grey out beyond the joint limits; return the legend."""
    from matplotlib.patches import Patch

    lo, hi = plane.finger.theta2_min, plane.finger.theta2_max
    handles: list[Any] = []
    ax.imshow(_PALETTE[plane.outcome], origin='lower', extent=(0.0, 1.0, lo, hi),
              aspect='auto', interpolation='nearest', zorder=0)
    for outcome, share in plane.fractions().items():
        if share > 0.0:
            o = Outcome(outcome)
            red, green, blue = OUTCOME_COLOURS[o]
            handles.append(Patch(color=(red / 255.0, green / 255.0, blue / 255.0),
                                 label=f'{OUTCOME_LABELS[o]} ({_share(share)})'))
    ax.axhspan(y_lo, lo, color='0.93', zorder=0)
    ax.axhspan(hi, y_hi, color='0.93', zorder=0)
    return handles


def _draw_negative_f2(ax: Axes, plane: GraspPlane) -> list[Any]:
    """Hatch the two-contact states with f2 < 0 (paper Fig. 5); return the legend."""
    from matplotlib.patches import Patch

    f2 = np.asarray(plane.f2, dtype=float)
    if not np.nanmin(f2, initial=np.inf) < 0.0:
        return []
    cs = ax.contourf(plane.k2_over_l2, plane.theta2, f2,
                     levels=[float(np.nanmin(f2)) - 1.0, 0.0], colors='none',
                     hatches=['////'], zorder=1)
    cs.set_edgecolor('0.2')
    cs.set_linewidth(0.0)
    return [Patch(facecolor='none', edgecolor='0.2', hatch='////',
                  label='f2 < 0: hyperflexion / hyperextension')]


def _draw_friction_band(ax: Axes, plane: GraspPlane, th: FloatArray) -> list[Any]:
    """Shade the friction band (sect. 4.2.2) of a finger with friction; return the legend."""
    from matplotlib.patches import Patch

    friction = plane.finger.friction
    if not friction > 0.0:
        return []
    band = np.isfinite(plane.band_low) & np.isfinite(plane.band_high)
    ax.fill_betweenx(th, plane.band_low, plane.band_high, where=band, color=_CURVE_HEX,
                     alpha=0.18, lw=0, zorder=2)
    return [Patch(color=_CURVE_HEX, alpha=0.18, label=f'friction band (mu = +-{friction:g})')]


def _draw_trajectories(ax: Axes, plane: GraspPlane, trajectories: int) -> list[Any]:
    """Draw ``trajectories`` contact trajectories with the direction of motion."""
    from matplotlib.lines import Line2D

    lo, hi = plane.finger.theta2_min, plane.finger.theta2_max
    traj_style: dict[str, Any] = {'color': '0.15', 'lw': 0.9, 'ls': ':', 'zorder': 3}
    for k2, th0 in _trajectory_seeds(plane, trajectories):
        tu, tt, sign = plane.trajectory_through(k2, th0, samples=400)
        pu, pt = _break_wraps(tu, tt)
        ax.plot(pu, pt, **traj_style)
        _arrows(ax, tu, tt, sign, lo, hi)
    if not trajectories > 0:
        return []
    return [Line2D([], [], marker='>', markersize=5, **traj_style,
                   label='contact trajectories (arrow: motion)')]


def _draw_equilibrium_curve(ax: Axes, th: FloatArray, att: FloatArray, rep: FloatArray,
                            u_max: float) -> list[Any]:
    """Draw the equilibrium curve (eq. 6): attractive solid, repulsive dashed."""
    from matplotlib.lines import Line2D

    handles: list[Any] = []
    for part, ls, text in ((att, '-', 'attractive'), (rep, '--', 'repulsive')):
        if _visible(part, u_max):
            ax.plot(part, th, color=_CURVE_HEX, lw=2.2, ls=ls, zorder=4)
            handles.append(Line2D([], [], color=_CURVE_HEX, lw=2.2, ls=ls,
                                  label=f'equilibrium curve, {text}'))
            _label_curve(ax, part, th, text, u_max)
    return handles


def _draw_paradox_points(ax: Axes, plane: GraspPlane) -> None:
    """Mark and label the paradox points."""
    paradox = np.asarray(plane.paradox, dtype=float).reshape(-1, 2)
    if not paradox.size:
        return
    ax.plot(paradox[:, 0], paradox[:, 1], ls='none', marker='*', ms=15,
            mfc=np.array(_PARADOX_RGB) / 255.0, mec='k', zorder=6)
    for pu, pt in paradox:
        ax.annotate('paradox point', (pu, pt), xytext=(-70, 18), textcoords='offset points',
                    fontsize=9, zorder=7, arrowprops={'arrowstyle': '->', 'lw': 0.8},
                    bbox={'boxstyle': 'round', 'fc': 'white', 'alpha': 0.8, 'lw': 0})


def _draw_limits(ax: Axes, plane: GraspPlane) -> None:
    """Draw the joint limits, the spring degeneracies (eq. 15) and the ejection limit."""
    finger = plane.finger
    lo, hi = finger.theta2_min, finger.theta2_max
    for value, name, va in ((lo, 'min', 'top'), (hi, 'max', 'bottom')):
        ax.axhline(value, color='k', lw=1.6, zorder=5)
        ax.text(0.01, value, f' joint limit theta2,{name} = {value:.3g} rad '
                f'({math.degrees(value):.3g} deg)', va=va, ha='left', fontsize=8, zorder=7)
    for angle in degeneracy_angles(finger, plane.torque):
        ax.axhline(angle, color=_DEGENERACY_HEX, lw=1.6, ls='-.', zorder=5)
        ax.text(0.5, angle, f'spring degeneracy (eq. 15): theta2 = {angle:.3g} rad',
                va='center', ha='center', fontsize=8, color=_DEGENERACY_HEX, zorder=7,
                transform=ax.get_yaxis_transform(),
                bbox={'boxstyle': 'round', 'fc': 'white', 'alpha': 0.85, 'lw': 0})
    ax.axvline(1.0, color=np.array(_EJECT_RGB) / 255.0, lw=2.0, zorder=5)
    ax.text(1.0, lo + 0.8 * (hi - lo), 'ejection limit k2/l2 = 1 ', rotation=90, ha='right',
            va='center', fontsize=8, color=np.array(_EJECT_RGB) / 255.0, zorder=7)


def _draw_live(ax: Axes, live: tuple[float, float] | None) -> list[Any]:
    """Mark the live state ``(k2/l2, theta2)``, if any; return the legend."""
    from matplotlib.lines import Line2D

    if live is None:
        return []
    ax.plot([live[0]], [live[1]], ls='none', marker='o', ms=10, mfc='yellow', mec='k',
            mew=1.5, zorder=8)
    return [Line2D([], [], ls='none', marker='o', ms=8, mfc='yellow', mec='k',
                   label='live state')]


def _finish_axes(ax: Axes, plane: GraspPlane, u_max: float, y_range: tuple[float, float],
                 handles: list[Any]) -> None:
    """Set the view, the axis labels (theta2 also in degrees), the title and the legend."""
    ax.set_xlim(0.0, u_max)
    ax.set_ylim(*y_range)
    ax.set_xlabel('k2 / l2 (distal contact location)')
    ax.set_ylabel('theta2 (rad)')
    sec = ax.secondary_yaxis('right', functions=(np.degrees, np.radians))
    sec.set_ylabel('theta2 (deg)')
    summary = finger_summary(plane.finger, plane.shape).split(' | ')
    ax.set_title('Grasp-state plane: final outcome of a distal-only contact\n'
                 + ' | '.join(summary[:2]) + '\n' + ' | '.join(summary[2:]), fontsize=10)
    ax.legend(handles=handles, loc='upper left', bbox_to_anchor=(1.09, 1.0), fontsize=8,
              framealpha=0.95)


def _arrows(ax: Axes, u: FloatArray, th: FloatArray, sign: FloatArray, lo: float,
            hi: float) -> None:
    """Arrows along a trajectory where its state moves (``sign``: +1 to higher index)."""
    visible = (u > 0.0) & (u <= 1.0) & (th >= lo) & (th <= hi) & (sign != 0)
    idx = np.flatnonzero(visible)
    if idx.size < 8:
        return
    for q in (0.2, 0.5, 0.8):
        i = int(idx[int(q * (idx.size - 1))])
        j = i + 3 * int(sign[i])
        if not 0 <= j < u.size or abs(th[j] - th[i]) > math.pi:
            continue
        ax.annotate('', xy=(u[j], th[j]), xytext=(u[i], th[i]), zorder=3,
                    arrowprops={'arrowstyle': '-|>', 'color': '0.15', 'lw': 0.9,
                                'shrinkA': 0, 'shrinkB': 0, 'mutation_scale': 11})


def _visible(e: FloatArray, u_max: float) -> bool:
    """Whether a curve e/l2 has at least two samples inside the drawn k2/l2 range."""
    return int(np.count_nonzero(np.isfinite(e) & (e <= u_max))) >= 2


def _share(share: float) -> str:
    """Format a fraction of the plane as a percentage; tiny shares stay visible."""
    return f'{share:.1%}' if share >= 0.001 else '< 0.1%'


def _label_curve(ax: Axes, e: FloatArray, th: FloatArray, text: str, u_max: float) -> None:
    """Write ``text`` next to the middle of the visible part of a curve."""
    idx = np.flatnonzero(np.isfinite(e) & (e > 0.02) & (e < 0.98 * u_max))
    if idx.size == 0:
        return
    i = int(idx[idx.size // 2])
    ax.annotate(text, (e[i], th[i]), xytext=(8, 0), textcoords='offset points', fontsize=9,
                color=_CURVE_HEX, style='italic', va='center', zorder=7,
                bbox={'boxstyle': 'round', 'fc': 'white', 'alpha': 0.75, 'lw': 0})


# -- numpy raster for the live node ----------------------------------------------------------

_BASE_CACHE: dict[int, tuple[weakref.ref[GraspPlane], dict[tuple[int, int], ImageArray]]] = {}


def _forget_base(key: int) -> Callable[[weakref.ref[GraspPlane]], None]:
    """Return the callback that drops a plane's cached rasters when the plane is deleted."""
    def forget(_ref: weakref.ref[GraspPlane]) -> None:
        _BASE_CACHE.pop(key, None)
    return forget


def _to_pixels(plane: GraspPlane, width: int, height: int, u: ArrayLike,
               theta2: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Continuous pixel coordinates (x right, y down) of states (k2/l2, theta2 (rad))."""
    u_max, y_lo, y_hi = _view(plane)
    x = np.asarray(u, dtype=float) / u_max * width
    y = (y_hi - np.asarray(theta2, dtype=float)) / (y_hi - y_lo) * height
    return x, y


def render_plane_rgb(plane: GraspPlane, width: int = 320, height: int = 320) -> ImageArray:
    """Raster image of the plane's outcome regions, equilibrium curve and limits (numpy only).

    x = k2/l2 from 0 to 1.05, y = theta2 (rad) from the top (theta2_max plus a margin) down;
    the joint limits are horizontal black lines, the ejection limit a dark red vertical line,
    the equilibrium curve dark blue (solid: attractive, dashed: repulsive), the f2 < 0 zone
    striped. The image is computed once per plane and size and cached; it is read-only (draw
    on a copy, e.g. with :func:`overlay_state`).

    Args:
        plane: The computed plane.
        width: Image width (pixels), >= 16.
        height: Image height (pixels), >= 16.

    Returns:
        Array of shape (height, width, 3), dtype uint8.

    Raises:
        ValueError: if the size is below 16 pixels.
    """
    width, height = int(width), int(height)
    if width < 16 or height < 16:
        raise ValueError(f'image must be at least 16 x 16 pixels (got {width} x {height})')
    key = id(plane)
    entry = _BASE_CACHE.get(key)
    if entry is None or entry[0]() is not plane:
        entry = (weakref.ref(plane, _forget_base(key)), {})
        _BASE_CACHE[key] = entry
    images = entry[1]
    image = images.get((width, height))
    if image is None:
        image = _render_base(plane, width, height)
        image.flags.writeable = False
        images[(width, height)] = image
    return image


def _render_base(plane: GraspPlane, width: int, height: int) -> ImageArray:
    finger = plane.finger
    lo, hi = finger.theta2_min, finger.theta2_max
    u_max, y_lo, y_hi = _view(plane)
    u = (np.arange(width) + 0.5) * (u_max / width)
    th = y_hi - (np.arange(height) + 0.5) * ((y_hi - y_lo) / height)
    n, m = plane.k2_over_l2.size, plane.theta2.size
    j = np.clip(np.floor(u * n).astype(np.int64), 0, n - 1)
    i = np.clip(np.floor((th - lo) / (hi - lo) * m).astype(np.int64), 0, m - 1)
    inside = ((th >= lo) & (th <= hi))[:, None] & (u <= 1.0)[None, :]
    image = np.empty((height, width, 3), dtype=np.uint8)
    image[...] = _OUTSIDE_RGB
    codes = plane.outcome[np.ix_(i, j)]
    image[inside] = _PALETTE[codes[inside]]
    stripes = (np.arange(width)[None, :] - np.arange(height)[:, None]) % 7 == 0
    f2 = plane.f2[np.ix_(i, j)]
    image[inside & stripes & (f2 < 0.0)] = _HATCH_RGB

    th_c, att, rep = _curve_parts(plane)
    for e, dash in ((att, None), (rep, (6.0, 4.0))):
        e = np.where(e <= u_max, e, np.nan)
        x, y = _to_pixels(plane, width, height, e, th_c)
        _polyline(image, x, y, _CURVE_RGB, radius=1, dash=dash)
    x1, _ = _to_pixels(plane, width, height, 1.0, 0.0)
    for limit in (lo, hi):
        _, y = _to_pixels(plane, width, height, 0.0, limit)
        _polyline(image, np.array([0.0, float(x1)]), np.array([y, y]), _LIMIT_RGB, radius=1)
    _, ya = _to_pixels(plane, width, height, 0.0, lo)
    _, yb = _to_pixels(plane, width, height, 0.0, hi)
    _polyline(image, np.array([x1, x1]), np.array([ya, yb]), _EJECT_RGB, radius=1)
    paradox = np.asarray(plane.paradox, dtype=float).reshape(-1, 2)
    if paradox.size:
        x, y = _to_pixels(plane, width, height, paradox[:, 0], paradox[:, 1])
        _disk(image, x, y, 4.0, (0, 0, 0))
        _disk(image, x, y, 2.6, _PARADOX_RGB)
    return image


def overlay_state(base_rgb: ImageArray, plane: GraspPlane, k2_over_l2: float, theta2: float,
                  path: ArrayLike | None = None,
                  end: tuple[float, float] | None = None) -> ImageArray:
    """Draw the live state, its predicted path and its end on a copy of a base image.

    Numpy only; about a copy of the image plus a few hundred pixels of drawing.

    Args:
        base_rgb: Image from :func:`render_plane_rgb` for this plane, (H, W, 3) uint8.
        plane: The plane the image shows (sets the pixel mapping).
        k2_over_l2: Live distal contact location k2/l2 (unitless); not drawn if not finite.
        theta2: Live distal joint angle (rad).
        path: Predicted path, an array of (k2/l2, theta2 (rad)) points, drawn as a polyline.
        end: Predicted end (k2/l2, theta2 (rad)), drawn as a ring.

    Returns:
        A new (H, W, 3) uint8 image.

    Raises:
        ValueError: if ``base_rgb`` is not an (H, W, 3) uint8 image or ``path`` not (K, 2).
    """
    base = np.asarray(base_rgb)
    if base.ndim != 3 or base.shape[2] != 3 or base.dtype != np.uint8:
        raise ValueError(f'base image must be (H, W, 3) uint8 (got {base.shape} {base.dtype})')
    image = base.copy()
    height, width = image.shape[:2]
    if path is not None:
        pts = np.asarray(path, dtype=float)
        if pts.size:
            if pts.ndim != 2 or pts.shape[1] != 2:
                raise ValueError(f'path must be an array of (k2/l2, theta2) points '
                                 f'(got shape {pts.shape})')
            x, y = _to_pixels(plane, width, height, pts[:, 0], pts[:, 1])
            _polyline(image, x, y, (0, 0, 0), radius=2)
            _polyline(image, x, y, (255, 255, 255), radius=1)
    if end is not None:
        x, y = _to_pixels(plane, width, height, [end[0]], [end[1]])
        _ring(image, x, y, 6.5, 4.0, (0, 0, 0))
        _ring(image, x, y, 4.0, 2.5, (255, 255, 255))
    x, y = _to_pixels(plane, width, height, [k2_over_l2], [theta2])
    _disk(image, x, y, 6.0, (0, 0, 0))
    _disk(image, x, y, 4.2, (255, 235, 0))
    return image


def _offsets(radius: float, inner: float = -1.0) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    r = math.ceil(radius)
    dy, dx = np.mgrid[-r:r + 1, -r:r + 1]
    d2 = dx * dx + dy * dy
    keep = (d2 <= radius * radius) & (d2 > inner * inner if inner >= 0.0 else True)
    return dx[keep], dy[keep]


def _stamp(image: ImageArray, x: FloatArray, y: FloatArray, offsets: tuple[Any, Any],
           colour: RGB) -> None:
    """Paint the offset pattern at the pixel centres (x, y); non-finite points are skipped."""
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    ok = np.isfinite(x) & np.isfinite(y)
    if not ok.any():
        return
    cx = np.floor(x[ok]).astype(np.int64)
    cy = np.floor(y[ok]).astype(np.int64)
    px = (cx[:, None] + offsets[0][None, :]).ravel()
    py = (cy[:, None] + offsets[1][None, :]).ravel()
    h, w = image.shape[:2]
    inside = (px >= 0) & (px < w) & (py >= 0) & (py < h)
    image[py[inside], px[inside]] = colour


def _disk(image: ImageArray, x: FloatArray, y: FloatArray, radius: float, colour: RGB) -> None:
    _stamp(image, x, y, _offsets(radius), colour)


def _ring(image: ImageArray, x: FloatArray, y: FloatArray, outer: float, inner: float,
          colour: RGB) -> None:
    _stamp(image, x, y, _offsets(outer, inner), colour)


def _polyline(image: ImageArray, x: FloatArray, y: FloatArray, colour: RGB, radius: int = 0,
              dash: tuple[float, float] | None = None) -> None:
    """Draw a polyline through pixel coordinates; segments with a NaN end are skipped.

    ``dash = (on, off)`` in pixels of arc length draws it dashed.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size < 2:
        return
    x0, y0, dx, dy = x[:-1], y[:-1], np.diff(x), np.diff(y)
    length = np.hypot(dx, dy)
    h, w = image.shape[:2]
    ok = np.isfinite(length) & (length < 4.0 * (w + h))
    x0, y0, dx, dy, length = x0[ok], y0[ok], dx[ok], dy[ok], length[ok]
    if length.size == 0:
        return
    steps = np.ceil(2.0 * length).astype(np.int64) + 1
    seg = np.repeat(np.arange(length.size), steps)
    first = np.cumsum(steps) - steps
    t = (np.arange(seg.size) - first[seg]) / np.maximum(steps[seg] - 1, 1)
    px = x0[seg] + t * dx[seg]
    py = y0[seg] + t * dy[seg]
    if dash is not None:
        arc = (np.cumsum(length) - length)[seg] + t * length[seg]
        keep = arc % (dash[0] + dash[1]) < dash[0]
        px, py = px[keep], py[keep]
    _stamp(image, px, py, _offsets(radius), colour)
