"""Geometry of the cylinder and the panels of the computational domain.

The fluid domain is closed by six segments, in this order along the contour:
the upstream free surface (left to right), the wetted hull (from the upstream
waterline under the body to the downstream one), the downstream free surface,
the downstream vertical boundary (downwards), the bottom (right to left) and
the upstream vertical boundary (upwards).  Each panel is a straight segment
with its collocation point at the midpoint; the normal n points out of the
fluid (into the body on the hull), as in the paper.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

SEGMENTS = ("fs_up", "hull", "fs_down", "right", "bottom", "left")


@dataclass(frozen=True)
class Hull:
    """A horizontal circular cylinder floating at draft D.

    Attributes
    ----------
    radius : float
        R (m).
    draft : float
        D (m), 0 < D < 2R; the centre is at z = R - D.
    """

    radius: float = 1.0
    draft: float = 1.0

    def __post_init__(self):
        if not (self.radius > 0 and np.isfinite(self.radius)):
            raise ValueError(f"radius must be positive and finite, not {self.radius}")
        if not (0.0 < self.draft < 2.0 * self.radius):
            raise ValueError(f"draft must lie in (0, 2R) = (0, {2 * self.radius}), "
                             f"not {self.draft}")

    @property
    def centre_z(self) -> float:
        """Height of the centre above still water (m)."""
        return self.radius - self.draft

    @property
    def half_beam(self) -> float:
        """Half the waterline width c (m)."""
        return float(np.sqrt(self.draft * (2.0 * self.radius - self.draft)))

    @property
    def displaced_area(self) -> float:
        """Submerged cross-section area (m^2)."""
        r, zc = self.radius, self.centre_z
        beta0 = np.arccos(zc / r)
        return float(r * r * beta0 - zc * self.half_beam)

    def points(self, n: int, grading: float = 0.0) -> np.ndarray:
        """Return n + 1 points on the wetted arc, upstream waterline first, shape (n+1, 2).

        ``grading`` a in [0, 1) clusters them at the waterlines: the angles are a blend of
        uniform (weight 1 - a) and cosine spacing (weight a), so that the panels next to
        the waterlines are 1 - a times the uniform size and the middle ones 1 + a (pi/2 - 1).
        """
        beta0 = np.arccos(self.centre_z / self.radius)
        u = np.linspace(0.0, 1.0, n + 1)
        beta = -beta0 * ((1.0 - grading) * (1.0 - 2.0 * u) + grading * np.cos(np.pi * u))
        pts = np.column_stack(
            [self.radius * np.sin(beta), self.centre_z - self.radius * np.cos(beta)]
        )
        pts[[0, -1], 1] = 0.0  # exactly on the waterline
        return pts


@dataclass(frozen=True)
class GridSpec:
    """Resolution of the computational domain; defaults follow the paper.

    Attributes
    ----------
    n_hull : int
        Panels on the wetted hull (80; the paper has 40, which leaves 4% error in
        the sway added mass at w0 sqrt(R/g) = 1.5).
    n_fs_upstream : int
        Panels on the upstream free surface (paper: 60); the downstream side
        gets the same far-field spacing, hence more panels when its waves are longer.
    domain_wavelengths : float
        Length of each free-surface side in wavelengths of its own longest wave (3).
    depth_wavelengths : float
        Depth of the domain in wavelengths of the longer (downstream) wave (1).
    min_depth : float
        Least depth of the domain in radii (10): short waves radiate from a body
        whose near field still reaches a few radii down.
    n_bottom : int
        Panels on the bottom (10).
    vertical_spacing : float
        Panel size on the vertical boundaries over the far free-surface spacing (2).
    fs_refinement : float
        Far over near-hull free-surface panel size (4; 1 = equidistant, as the
        paper, whose sway coefficients it says need finer panels at the waterline);
        the spacing grows geometrically by at most ``growth`` per panel.
    growth : float
        Largest ratio of neighbouring free-surface panel sizes when refined.
    waterline_ratio : float
        Largest free-surface panel at the waterline over the uniform hull panel size,
        wetted arc / n_hull (0 = no limit: sized by the wave alone, fs_refinement times
        finer than far out).  Long waves otherwise get waterline panels many times the
        hull's, which the sway coefficients feel first.
    hull_grading : float
        Clustering of the hull panels at the waterlines, in [0, 1) (0 = uniform in angle,
        the paper's; see :meth:`Hull.points`): the hull panels next to the waterlines are
        1 - hull_grading times the uniform size.  The near field's two large waterline
        terms of the drift converge with the size of those panels.
    """

    n_hull: int = 80
    n_fs_upstream: int = 60
    domain_wavelengths: float = 3.0
    depth_wavelengths: float = 1.0
    min_depth: float = 10.0
    n_bottom: int = 10
    vertical_spacing: float = 2.0
    fs_refinement: float = 4.0
    growth: float = 1.1
    waterline_ratio: float = 0.0
    hull_grading: float = 0.0

    def __post_init__(self):
        for name in ("n_hull", "n_fs_upstream", "n_bottom"):
            if int(getattr(self, name)) < 4:
                raise ValueError(f"{name} must be at least 4, not {getattr(self, name)}")
        for name in ("domain_wavelengths", "depth_wavelengths", "min_depth", "vertical_spacing"):
            val = getattr(self, name)
            if not (np.isfinite(val) and val > 0):
                raise ValueError(f"{name} must be positive and finite, not {val}")
        if not (1.0 <= self.fs_refinement < 1e3):
            raise ValueError(f"fs_refinement must lie in [1, 1000), not {self.fs_refinement}")
        if not (1.0 < self.growth <= 2.0):
            raise ValueError(f"growth must lie in (1, 2], not {self.growth}")
        if not (np.isfinite(self.waterline_ratio) and self.waterline_ratio >= 0):
            raise ValueError(
                f"waterline_ratio must be finite and at least 0, not {self.waterline_ratio}")
        if not (0.0 <= self.hull_grading < 1.0):
            raise ValueError(f"hull_grading must lie in [0, 1), not {self.hull_grading}")

    def scaled(self, factor: float) -> GridSpec:
        """Return the spec with every panel count multiplied by ``factor``."""
        return replace(
            self,
            n_hull=max(4, round(self.n_hull * factor)),
            n_fs_upstream=max(4, round(self.n_fs_upstream * factor)),
            n_bottom=max(4, round(self.n_bottom * factor)),
        )


#: Largest ratio of neighbouring free-surface panel sizes in a damping zone of coarser
#: panels (:class:`ZoneLayout`): the waves of the tuning frequency that enter the zone
#: are not yet damped where the panels start to grow, and a slow growth does not reflect
#: them (docs/free_surface.md).
ZONE_GROWTH = 1.03


@dataclass(frozen=True)
class ZoneLayout:
    """Damping zones laid beyond the undamped free surface, in panels that grow coarser.

    Attributes
    ----------
    undamped : float
        Length of the free surface next to the hull, in wavelengths of each side's wave
        (``wavelength_up``, ``wavelength_down`` of :func:`build_grid`).
    lengths : (float, float)
        Lengths (m) of the upstream and downstream zones, beyond the undamped part.
    spacing : float
        Far panel size in the zones over the far size of the undamped part (>= 1),
        reached at the growth :data:`ZONE_GROWTH` per panel.
    """

    undamped: float
    lengths: tuple[float, float]
    spacing: float

    def __post_init__(self):
        if not (np.isfinite(self.undamped) and self.undamped >= 0):
            raise ValueError(f"undamped must be finite and at least 0, not {self.undamped}")
        if not all(np.isfinite(v) and v > 0 for v in self.lengths):
            raise ValueError(f"zone lengths must be positive and finite, not {self.lengths}")
        if not (np.isfinite(self.spacing) and self.spacing >= 1):
            raise ValueError(f"spacing must be finite and at least 1, not {self.spacing}")


def _sizes(length: float, far: float, first: float, growth: float) -> list[float]:
    """Panel sizes (m) from ``first`` growing by ``growth`` up to ``far``, to fill ``length``."""
    sizes = []
    h = first
    while sum(sizes) < length:
        sizes.append(h)
        h = min(far, h * growth)
    return sizes


def _graded(length: float, far: float, near: float, growth: float) -> np.ndarray:
    """Node distances from 0 to ``length``: sizes grow from ``near`` to ``far``."""
    sizes = np.array(_sizes(length, far, near, growth))
    # Scale the sizes so they fill the length exactly; the scale is close to 1.
    sizes *= length / sizes.sum()
    return np.concatenate([[0.0], np.cumsum(sizes)])


def _side(length: float, far: float, near: float, growth: float, zone: float,
          zone_far: float) -> np.ndarray:
    """Node distances of one free-surface side: ``length`` graded, then a zone of ``zone`` m.

    The zone's sizes grow from ``far`` (from ``near`` where ``length`` is 0, the zone
    reaching the hull) by :data:`ZONE_GROWTH` up to ``zone_far``.
    """
    if length <= 0:
        inner, first = np.zeros(1), near
    else:
        inner, first = _graded(length, far, near, growth), far * ZONE_GROWTH
    if zone <= 0:
        return inner
    sizes = np.array(_sizes(zone, zone_far, first, ZONE_GROWTH))
    sizes *= zone / sizes.sum()
    return np.concatenate([inner, inner[-1] + np.cumsum(sizes)])


@dataclass(frozen=True)
class Grid:
    """Panels of the closed contour of the fluid domain.

    Attributes
    ----------
    start, end : np.ndarray of shape (N, 2)
        Panel end points (m), in contour order.
    segments : dict[str, slice]
        Panel index ranges of the segments named in :data:`SEGMENTS`.
    hull : Hull
        The body.
    """

    start: np.ndarray
    end: np.ndarray
    segments: dict[str, slice] = field(repr=False)
    hull: Hull

    @property
    def size(self) -> int:
        """Number of panels N."""
        return len(self.start)

    @cached_property
    def midpoints(self) -> np.ndarray:
        """Collocation points (m), shape (N, 2)."""
        return 0.5 * (self.start + self.end)

    @cached_property
    def lengths(self) -> np.ndarray:
        """Panel lengths (m), shape (N,)."""
        return np.hypot(*(self.end - self.start).T)

    @cached_property
    def tangents(self) -> np.ndarray:
        """Unit tangents along the contour, shape (N, 2)."""
        return (self.end - self.start) / self.lengths[:, None]

    @cached_property
    def normals(self) -> np.ndarray:
        """Unit normals out of the fluid, shape (N, 2)."""
        t = self.tangents
        return np.column_stack([-t[:, 1], t[:, 0]])

    def index(self, *names: str) -> np.ndarray:
        """Panel indices of the named segments, in contour order."""
        return np.concatenate([np.arange(self.size)[self.segments[n]] for n in names])

    @cached_property
    def free_surface(self) -> np.ndarray:
        """Indices of the free-surface panels (both sides)."""
        return self.index("fs_up", "fs_down")


def build_grid(
    hull: Hull, spec: GridSpec, wavelength_up: float, wavelength_down: float,
    zones: ZoneLayout | None = None,
) -> Grid:
    """Panel the domain for the given longest wavelengths (m) up- and downstream.

    Each free-surface side is ``spec.domain_wavelengths`` of its wavelength long, or with
    ``zones`` its undamped part followed by its zone, whose panels grow coarser.
    """
    c = hull.half_beam
    # The upstream waves are the shorter ones; taking the shorter side for the
    # spacing keeps the grids for +U and -U mirror images of each other.
    h = spec.domain_wavelengths * min(wavelength_up, wavelength_down) / spec.n_fs_upstream
    near = h / spec.fs_refinement
    if spec.waterline_ratio > 0:
        hull_panel = 2.0 * np.arccos(hull.centre_z / hull.radius) * hull.radius / spec.n_hull
        near = min(near, spec.waterline_ratio * hull_panel)
    inner = spec.domain_wavelengths if zones is None else zones.undamped
    zone_lengths, zone_far = (0.0, 0.0), h
    if zones is not None:
        zone_lengths, zone_far = zones.lengths, zones.spacing * h
    depth = max(spec.depth_wavelengths * max(wavelength_up, wavelength_down),
                spec.min_depth * hull.radius)

    s_up = _side(inner * wavelength_up, h, near, spec.growth, zone_lengths[0], zone_far)
    s_down = _side(inner * wavelength_down, h, near, spec.growth, zone_lengths[1], zone_far)
    x_left = -c - (inner * wavelength_up + zone_lengths[0])
    x_right = c + (inner * wavelength_down + zone_lengths[1])
    n_vert = max(2, int(np.ceil(depth / (spec.vertical_spacing * h))))

    pieces = {
        "fs_up": np.column_stack([(-c - s_up)[::-1], np.zeros_like(s_up)]),
        "hull": hull.points(spec.n_hull, spec.hull_grading),
        "fs_down": np.column_stack([c + s_down, np.zeros_like(s_down)]),
        "right": np.column_stack(
            [np.full(n_vert + 1, x_right), np.linspace(0.0, -depth, n_vert + 1)]
        ),
        "bottom": np.column_stack(
            [np.linspace(x_right, x_left, spec.n_bottom + 1), np.full(spec.n_bottom + 1, -depth)]
        ),
        "left": np.column_stack(
            [np.full(n_vert + 1, x_left), np.linspace(-depth, 0.0, n_vert + 1)]
        ),
    }
    starts, ends, segments, n = [], [], {}, 0
    for name in SEGMENTS:
        pts = pieces[name]
        starts.append(pts[:-1])
        ends.append(pts[1:])
        segments[name] = slice(n, n + len(pts) - 1)
        n += len(pts) - 1
    return Grid(np.vstack(starts), np.vstack(ends), segments, hull)
