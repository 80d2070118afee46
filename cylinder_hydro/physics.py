"""The water and the body of a case: density, gravity and hull, in one object.

`Case` (:mod:`cylinder_hydro.coefficients`), `ModelSpec` (:mod:`cylinder_hydro.model`)
and `EstimatorConfig` (:mod:`cylinder_hydro.loads`, whose node parameters are named
``density``, ``gravity``, ``radius`` and ``draft``) each hand theirs over as a `Physics`;
`WATER` holds the defaults of :mod:`cylinder_hydro.parameters`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from .geometry import Hull
from .parameters import ESTIMATOR


@dataclass(frozen=True)
class Physics:
    """Density, gravity and hull.

    Attributes
    ----------
    rho : float
        Water density (kg/m^3), finite and > 0.
    g : float
        Gravitational acceleration (m/s^2), finite and > 0.
    hull : Hull
        Radius and draft (m).
    """

    rho: float = ESTIMATOR["density"].default
    g: float = ESTIMATOR["gravity"].default
    hull: Hull = field(default_factory=lambda: Hull(ESTIMATOR["radius"].default,
                                                    ESTIMATOR["draft"].default))

    def __post_init__(self):
        for name in ("rho", "g"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive and finite, not {value}")

    def fields(self) -> dict[str, Any]:
        """Return ``rho``, ``g`` and ``hull`` by name, as `Case` and `ModelSpec` take them."""
        return {"rho": self.rho, "g": self.g, "hull": self.hull}


WATER = Physics()
"""The default water and body: the node's defaults."""
