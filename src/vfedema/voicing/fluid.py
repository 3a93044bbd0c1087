"""Quasi-steady 1D Bernoulli glottal flow, one model per coronal node plane (paper Sec. II A).

Each plane's ``pressure``-surface nodes, ordered inferior -> superior, define a channel
between the fold and the symmetry plane y = y_mid. Area per unit depth (cm):
a = 2 (y_mid - y), floored at ``area_floor`` (closure). The flow separates where the
area has grown to ``r_sep`` times the minimum a_min (a/a_min = 1.2): the jet area is
a_sep = r_sep a_min and the separation node is the node at or downstream of the minimum
whose area is closest to a_sep (the first such node on ties). Flow rate per unit depth
(cm^2/s): q = a_sep sqrt(2 (p_sub - p_sup) / rho_air); pressure
p = p_sub - rho_air q^2 / (2 a^2) upstream of the separation node and p_sup from it on.
All functions are vectorised over planes: arrays (n_planes, n_surf).

With ``fluid.separation = "crossing"`` the separation node is instead the first node
downstream of the minimum whose area exceeds a_sep: the paper's words (separation at
s_sep where a(s)/a_min > 1.2, Sec. II A), where the nearest-node rule above is the
research code's, which produced the published results. The Bernoulli pressure at the
area a_sep is p_sup (q = a_sep sqrt(2 dp / rho)), so the nodal pressures are those of
the continuous profile (Bernoulli up to the point where a = a_sep, p_sup beyond it) and
change continuously as that point passes a node, where the nearest-node rule switches a
node of area a between Bernoulli and p_sup half-way between nodes, a jump of
(p_sub - p_sup) ((a_sep / a)^2 - 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import ParameterError
from .settings import SEPARATIONS, FluidParameters


@dataclass(frozen=True)
class FlowState:
    """Bernoulli solution on all planes.

    Attributes:

    * ``q``: (n_planes,) flow rate per unit depth (cm^2/s).
    * ``p``: (n_planes, n_surf) surface pressure (dyn/cm^2).
    * ``area``: (n_planes, n_surf) channel area per unit depth (cm).
    * ``i_min, i_sep``: (n_planes,) indices of the minimum-area node and of the separation
      node (the first node carrying p_sup).
    """

    q: np.ndarray
    p: np.ndarray
    area: np.ndarray
    i_min: np.ndarray
    i_sep: np.ndarray


def channel_area(y: np.ndarray, y_mid: float, area_floor: float) -> np.ndarray:
    """a = max(2 (y_mid - y), area_floor), cm (per unit depth)."""
    return np.maximum(2.0 * (y_mid - y), area_floor)


@njit(cache=True)
def channel_area_of(x, ydof, y0, y_mid, area_floor, out):
    """out <- :func:`channel_area` of the nodes whose reference y is ``y0`` (cm) and whose
    free y dof is ``ydof`` (-1: fixed) at free displacement ``x`` (cm), compiled."""
    for k in range(y0.shape[0]):
        for j in range(y0.shape[1]):
            d = ydof[k, j]
            y = y0[k, j] + x[d] if d >= 0 else y0[k, j]
            out[k, j] = max(2.0 * (y_mid - y), area_floor)


@njit(cache=True)
def _separate(area, r_sep, crossing, i_min, a_sep, i_sep):
    """i_min, a_sep, i_sep <- each plane's minimum node, jet area r_sep a_min (cm) and
    separation node: the node at or downstream of the minimum whose area is closest to
    a_sep, the first one on ties (as numpy's argmin); with ``crossing``, the first node
    downstream of the minimum whose area exceeds a_sep, where there is one."""
    for k in range(area.shape[0]):
        row = area[k]
        m = 0
        for j in range(1, row.size):
            if row[j] < row[m]:
                m = j
        i_min[k] = m
        a = r_sep * row[m]
        a_sep[k] = a
        if crossing:
            j = m + 1
            while j < row.size and row[j] <= a:
                j += 1
            if j < row.size:
                i_sep[k] = j
                continue
        best, miss = m, abs(row[m] - a)
        for j in range(m + 1, row.size):
            d = abs(row[j] - a)
            if d < miss:
                best, miss = j, d
        i_sep[k] = best


@njit(cache=True)
def _surface_pressure(area, q, i_sep, p_up, p_down, rho, p):
    """p <- p_up - rho q^2 / (2 a^2) upstream of each plane's separation node, p_down from
    it on (dyn/cm^2)."""
    c = 0.5 * rho
    for k in range(area.shape[0]):
        for j in range(area.shape[1]):
            if j < i_sep[k]:
                r = q[k] / area[k, j]
                p[k, j] = p_up - c * (r * r)
            else:
                p[k, j] = p_down


def separation(area: np.ndarray, r_sep: float, rule: str = "nearest") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i_min, a_sep, i_sep) of channels ``area`` (n_planes, n_surf) cm: the minimum's
    node, the jet area a_sep = r_sep a_min (cm) and the separation node by ``rule``
    ("nearest" | "crossing", ``SEPARATIONS``; compiled)."""
    if rule not in SEPARATIONS:
        raise ParameterError(f"fluid.separation = {rule!r} must be one of {list(SEPARATIONS)}")
    area = np.ascontiguousarray(area, dtype=float)
    n_planes = area.shape[0]
    i_min, i_sep, a_sep = np.empty(n_planes, np.int64), np.empty(n_planes, np.int64), np.empty(n_planes)
    _separate(area, float(r_sep), rule == "crossing", i_min, a_sep, i_sep)
    return i_min, a_sep, i_sep


def bernoulli(area: np.ndarray, p_sub: float, fp: FluidParameters) -> FlowState:
    """Bernoulli flow with area-ratio separation for channels ``area`` (n_planes, n_surf)."""
    area = np.ascontiguousarray(np.atleast_2d(area), dtype=float)
    i_min, a_sep, i_sep = separation(area, fp.r_sep, fp.separation)
    dp = p_sub - fp.p_sup
    if dp < 0:
        raise ParameterError(f"subglottal pressure {p_sub} dyn/cm^2 is below the supraglottal {fp.p_sup}")
    q = a_sep * np.sqrt(2.0 * dp / fp.rho_air)
    p = np.empty_like(area)
    _surface_pressure(area, q, i_sep, float(p_sub), float(fp.p_sup), float(fp.rho_air), p)
    return FlowState(q=q, p=p, area=area, i_min=i_min, i_sep=i_sep)


def total_flow(q: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Total glottal flow (cm^3/s): q per unit depth integrated over the fold length in z
    (trapezoid rule over the node planes). ``q`` (..., n_planes)."""
    return np.trapezoid(q, z, axis=-1)


def trapezoid_weights(z: np.ndarray) -> np.ndarray:
    """w with w @ q = :func:`total_flow` of one sample ``q`` (n_planes,) (cm; the
    trapezoid rule over the node planes ``z``, to rounding)."""
    z = np.asarray(z, dtype=float)
    dz = np.diff(z)
    w = np.zeros(z.size)
    w[:-1] += 0.5 * dz
    w[1:] += 0.5 * dz
    return w


@dataclass(frozen=True)
class TractFlowState(FlowState):
    """A :class:`FlowState` driven by the tracts' pressures at the glottis: also the
    total flow ``U`` (cm^3/s), the sub- and supraglottal pressures ``p_s``, ``p_e``
    (dyn/cm^2) it gives there and the jet area ``a_jet`` (cm^2) it passes through."""

    U: float = 0.0
    p_s: float = 0.0
    p_e: float = 0.0
    a_jet: float = 0.0


def coupled_flow(a_jet: float, p_open: float, z: float, rho: float) -> float:
    """The total glottal flow U (cm^3/s) through a jet of area ``a_jet`` (cm^2) driven by
    p_open - z U, ``p_open`` (dyn/cm^2) the transglottal pressure at zero flow and
    ``z`` (dyn s/cm^5) the sum of the tracts' impedances at the glottis: the root of
    the Bernoulli law with the tracts' loads,

        rho U abs(U) / (2 a_jet^2) = p_open - z U,

    in closed form, U = 2 P / (z + sqrt(z^2 + 2 rho abs(P) / a_jet^2)) with P = p_open (the
    form without cancellation of the quadratic's root: Titze's interactive source, Titze
    1984, J. Acoust. Soc. Am. 75, 570; Titze 2008, J. Acoust. Soc. Am. 123, 2733). U has the sign of P; with z = 0 it is the
    Bernoulli flow a_jet sqrt(2 P / rho)."""
    return 2.0 * p_open / (z + np.sqrt(z * z + 2.0 * rho * abs(p_open) / (a_jet * a_jet)))


def bernoulli_tract(
    area: np.ndarray, z_planes: np.ndarray, p_s0: float, z_s: float, p_e0: float, z_e: float, fp: FluidParameters
) -> TractFlowState:
    """The Bernoulli flow of channels ``area`` (n_planes, n_surf) cm between tracts that
    give the glottis p_s = p_s0 - z_s U below and p_e = p_e0 + z_e U above (dyn/cm^2,
    z in dyn s/cm^5): the planes share the jet velocity v = U / A_jet, A_jet the jet
    area per unit depth a_sep integrated over the fold length (``z_planes``, cm; as
    :func:`total_flow`), so q = a_sep v on each plane and U solves
    :func:`coupled_flow`. The surface pressure is p_s - rho q^2 / (2 a^2) upstream of the
    separation node and p_e from it on, as :func:`bernoulli` with p_s, p_e; when p_e > p_s
    (a reversed flow, near closure) the same pressure law with q < 0 (a reversed jet's
    separation on the inferior side is not modelled)."""
    area = np.ascontiguousarray(np.atleast_2d(area), dtype=float)
    i_min, a_sep, i_sep = separation(area, fp.r_sep, fp.separation)
    a_jet = float(total_flow(a_sep, z_planes))
    u = float(coupled_flow(a_jet, p_s0 - p_e0, z_s + z_e, fp.rho_air))
    q = a_sep * (u / a_jet)
    p_s, p_e = p_s0 - z_s * u, p_e0 + z_e * u
    p = np.empty_like(area)
    _surface_pressure(area, q, i_sep, float(p_s), float(p_e), float(fp.rho_air), p)
    return TractFlowState(q=q, p=p, area=area, i_min=i_min, i_sep=i_sep, U=u, p_s=p_s, p_e=p_e, a_jet=a_jet)
