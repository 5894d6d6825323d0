"""The predicted path of a grasp state on its plane, drawn on the node's plane image."""

from __future__ import annotations

import math

from grasp_state_monitor.supervision.model import FingerModel
from grasp_state_monitor.supervision.report import FingerReport
import numpy as np
from numpy.typing import NDArray

__all__ = ['predicted_path']


def predicted_path(model: FingerModel, report: FingerReport,
                   samples: int = 64) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Contact trajectory from the report's state to its predicted end, for the plane image.

    Samples the trajectory of the state's contact family (paper eq. 14 for a point and a
    line's vertex, eq. 16-17 for a circle; a planar finger's offset pad as a circle) between
    the parameters beta of the state and of the predicted end.

    Returns:
        ``(k2_over_l2, theta2)`` arrays (rad), or None without a slide to draw.
    """
    if not report.distal_contact or not report.travel > 0.0:
        return None
    if not (math.isfinite(report.final_k2_over_l2) and math.isfinite(report.final_theta2)):
        return None
    finger = model.finger
    radius = model.shape.radius if model.shape.kind == 'circle' else 0.0
    k2 = np.array([report.k2_over_l2, report.final_k2_over_l2]) * finger.l2
    th = np.array([report.theta2, report.final_theta2])
    # The state's trajectory family (a planar finger's offset, inclined pad as a circle:
    # PlanarFinger.contact_family).
    shape = model.model
    dc, beta = shape.trajectory(k2, th, radius)
    betas = np.linspace(beta[0], beta[1], samples)
    pk2, pth = shape.trajectory_state(np.full(samples, dc[0]), betas, radius)
    return np.clip(pk2 / finger.l2, 0.0, 1.0), pth
