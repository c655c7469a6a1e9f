"""The paper's formation: vehicles on concentric circles, on one radius (eq 33-34).

Vehicle i tracks

    x_i = c_x + R_i sin(omega t + phase),  y_i = c_y + R_i cos(omega t + phase),
    z_i = depth,  phi = theta = 0,  psi = heading

(eq 33-34 with R = 10, 20, 30 m, omega = 0.01 rad/s, depth 10 m, psi = pi/3, centre
at the origin, zero phase). All vehicles share the phase, so they sit on one radius
and neighbours stay |R_i - R_j| apart.
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np

from shoal.errors import ParameterError


@dataclasses.dataclass(frozen=True)
class ConcentricCircles:
    """Concentric-circle references, one circle per vehicle (eq 33-34).

    Attributes:
        radii: R_i in m, one per vehicle (> 0).
        omega: angular rate in rad/s (the paper's 0.01).
        depth: z in m (NED, positive down; the paper's 10).
        heading: psi in rad, fixed (the paper's pi/3).
        centre: (c_x, c_y) in m.
        phase: angle offset in rad.
    """

    radii: tuple = (10.0, 20.0, 30.0)
    omega: float = 0.01
    depth: float = 10.0
    heading: float = math.pi / 3
    centre: tuple = (0.0, 0.0)
    phase: float = 0.0

    name = "concentric_circles"

    def __post_init__(self):
        radii = np.asarray(self.radii, dtype=float)
        if radii.ndim != 1 or radii.size == 0 or np.any(~np.isfinite(radii)) or np.any(radii <= 0):
            raise ParameterError(f"formation.radii: expected one radius > 0 (m) per vehicle, got {self.radii}")
        for key in ("omega", "depth", "heading", "phase"):
            if not math.isfinite(getattr(self, key)):
                raise ParameterError(f"formation.{key}: must be finite, got {getattr(self, key)}")
        object.__setattr__(self, "radii", tuple(float(r) for r in radii))

    @property
    def n_vehicles(self) -> int:
        return len(self.radii)

    def pose(self, t):
        """Reference pose eta_r(t) of every vehicle, shape ``(N, 6)``; ``t`` in s."""
        radii = jnp.asarray(self.radii)
        angle = self.omega * t + self.phase
        x = self.centre[0] + radii * jnp.sin(angle)
        y = self.centre[1] + radii * jnp.cos(angle)
        ones = jnp.ones_like(radii)
        return jnp.stack([x, y, self.depth * ones, 0 * ones, 0 * ones, self.heading * ones], axis=-1)

    def neighbour_pairs(self) -> tuple:
        """Pairs (i, i+1) whose distance the formation constrains (eq 2)."""
        return tuple((i, i + 1) for i in range(self.n_vehicles - 1))

    def desired_distance(self, i: int, j: int) -> float:
        """Desired distance (m) between vehicles i and j: ``|R_i - R_j|`` (same phase)."""
        return abs(self.radii[i] - self.radii[j])

    def init_state(self, eta0):
        """No strategy state: the references are a function of time alone."""
        del eta0
        return None

    def references(self, t, x, accel):
        """``((eta_r, eta_r_dot, eta_r_ddot), None)`` at ``t``, differentiated exactly."""
        del x, accel
        from shoal.formation import reference

        return reference(self, t), None
