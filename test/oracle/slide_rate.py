"""Reference oracle: the damped slide's rate in numpy, as the package computed it before.

:func:`beta_rate` is the package's former Python implementation of
:func:`grasp_state_monitor.core.advice.motion.beta_rate` (now the compiled
:func:`grasp_state_monitor.core.march.kernel.slide_rates`): the same model (the module
docstring of :mod:`grasp_state_monitor.core.advice.motion`), written with the finger's own
statics (its transmission's gradient, its springs' torques) and the trajectory's closed
form in numpy arrays.
"""

from __future__ import annotations

import math

from grasp_state_monitor.core.advice.motion import Damping
from grasp_state_monitor.core.march.prediction import AnyFinger
from grasp_state_monitor.core.model.planar import as_planar
from grasp_state_monitor.core.model.trajectory import ContactFamily
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def beta_rate(finger: AnyFinger, family: ContactFamily, dc: float, betas: FloatArray,
              torque: float, damping: Damping, phi: float = 0.0) -> FloatArray:
    """Return d beta/dt (rad/s) of the damped quasi-static slide at samples of a trajectory."""
    model = as_planar(finger)
    surface = model.distal_surface
    k2s, phi2, dth2 = _path(family, dc, betas)
    ths = phi2 - surface.angle
    th1 = phi - betas
    ga1, ga2 = model.gradient(th1, ths)
    t1 = model.proximal_spring.torque(th1)
    t2 = model.distal_spring.torque(ths)
    da = -ga1 + ga2 * dth2
    q = torque * da - t1 + t2 * dth2
    if model.friction > 0.0:
        tau1, tau2 = torque * ga1 + t1, torque * ga2 + t2
        d = tau1 - tau2
        g = k2s * d - model.l1 * np.cos(phi2) * tau2
        band = model.friction * np.abs(surface.offset * d
                                       + model.l1 * np.sin(phi2) * np.maximum(tau2, 0.0))
        ga = np.abs(g)
        q = q * (np.maximum(ga - band, 0.0) / np.maximum(ga, 1e-300))
    m = damping.joint * (1.0 + dth2 * dth2) + damping.actuator * da * da
    rate: FloatArray = q / m
    return rate


def _path(family: ContactFamily, dc: float, betas: FloatArray
          ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Return k2 (m), theta2 + the pad's angle (rad) and its d/d beta along trajectory dc."""
    c, s = np.cos(betas), np.sin(betas)
    wx, wy = dc * c - family.l1, dc * s
    w2 = wx * wx + wy * wy
    dphi = (wx * (wx + family.l1) + wy * wy) / w2
    polar = np.arctan2(wy, wx)
    rc = family.radius
    if rc == 0.0:
        return np.sqrt(w2), polar, dphi
    kk = w2 - rc * rc
    k2s = np.sign(kk) * np.sqrt(np.abs(kk))
    dk = (-wx * wy + wy * (wx + family.l1)) / np.where(k2s != 0.0, k2s, np.inf)
    ths = polar - np.arctan2(rc, np.maximum(k2s, 0.0))
    return k2s, (ths + math.pi) % (2 * math.pi) - math.pi, dphi + rc * dk / (rc * rc + k2s * k2s)
