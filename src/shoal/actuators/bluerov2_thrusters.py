"""The BlueROV2 Heavy's eight thrusters: allocation, saturation that keeps direction, first-order lag.

The controller demands a generalised force ``tau_d`` (N, 6). The set

1. allocates it to the eight thrusts by the pseudo-inverse, ``f_d = T^+ tau_d``
   (:func:`shoal.actuators.thrust_allocation.allocate_pinv`);
2. limits the command: ``allocation = "keep_direction"`` (default) scales all eight by one
   factor so the largest meets the thrust limit, so the delivered force keeps the demand's
   direction; ``"clip"`` clips each thruster on its own (for comparison);
3. delivers through first-order thruster dynamics ``f_dot = (f_cmd - f) / T_thr`` (or
   ``f = f_cmd`` with ``time_constant = 0``), and the vehicle receives ``tau = T f``.

The Result logs the demand (``tau_cmd``, by the closed loop), the thruster commands
(``thrust_cmd``), the thrusts (``thrust``), the common scale factor (``thrust_scale``, 1
inside the limits) and the delivered force (``tau``).

Layout (positions and thrust directions in {b}, z down; von Benzon et al. 2022, Appendix
Table A1, after Wu 2018): four horizontal thrusters at (+-0.156, +-0.111, 0.085) m pointing
45 deg off the surge axis (the Heavy's vectored frame), four vertical thrusters at
(+-0.12, +-0.218, 0) m pushing along -z (up). Thrust limit: the largest thrust of the T200
thrust curve vB22 fitted (their eq 18, a 9th-order odd polynomial of the normalised input,
30.4 N at full input; docs/bluerov2.md). Time constant: vB22 identify a third-order thruster
response (their eq 19); its first-order equivalent with the same mean delay (first moment
of the impulse response) is ``a1/a0 - b1/b0 = (9258 - 6136)/108700 = 0.0287 s``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar, Literal

import jax.numpy as jnp
import numpy as np
from pydantic import Field, field_validator, model_validator

from shoal.actuators import thrust_allocation as ta
from shoal.actuators.base import ACTUATORS, Actuator
from shoal.config import Finite, NonNegative, Positive, fixed
from shoal.variables import Constant, Variable

_S = 1.0 / math.sqrt(2.0)

#: Thruster positions (m, {b}, z down): vB22 Table A1. T1-T4 horizontal, T5-T8 vertical.
POSITIONS = (
    (0.156, 0.111, 0.085),
    (0.156, -0.111, 0.085),
    (-0.156, 0.111, 0.085),
    (-0.156, -0.111, 0.085),
    (0.12, 0.218, 0.0),
    (0.12, -0.218, 0.0),
    (-0.12, 0.218, 0.0),
    (-0.12, -0.218, 0.0),
)
#: Directions of positive thrust (unit vectors, {b}): vB22, T3's as corrected by one reader (the paper
#: prints a wrong rotation angle for it); the horizontal four are also those of the thrust
#: configuration matrix the vB22 authors' lab flies (AAU-Underwater-Robot-Lab/ROS_BlueROV2, TAM.yaml;
#: docs/bluerov2.md, "Sources").
DIRECTIONS = (
    (_S, -_S, 0.0),
    (_S, _S, 0.0),
    (-_S, -_S, 0.0),
    (-_S, _S, 0.0),
    (0.0, 0.0, -1.0),
    (0.0, 0.0, -1.0),
    (0.0, 0.0, -1.0),
    (0.0, 0.0, -1.0),
)

#: Largest relative error in a direction's length that is taken for rounding and normalised away
#: (0.7071 for 1/sqrt(2) is 2e-5 short); beyond it, a direction is refused as not a unit vector.
DIRECTION_TOLERANCE = 1e-3

#: vB22 eq 18: thrust (N) of a T200 at normalised input u in [-1, 1] (odd in u).
T200_POLY = (8.9, 176.0, -404.1, 389.9, -140.3)  # coefficients of u, u^3, u^5, u^7, u^9


def t200_thrust(u):
    """vB22 eq 18: thrust (N) at normalised input ``u`` in [-1, 1]."""
    u = np.asarray(u, dtype=float)
    return sum(c * u ** (2 * k + 1) for k, c in enumerate(T200_POLY))


#: Thrust of eq 18 at full input u = 1 (N): 30.4 N (the fit peaks at 30.6 N near u = 0.97, an artefact of the polynomial).
THRUST_LIMIT = float(t200_thrust(1.0))
#: First-order equivalent of vB22 eq 19, H(s) = (6136 s + 108700)/(s^3 + 89 s^2 + 9258 s + 108700):
#: the same mean delay, a1/a0 - b1/b0 (s).
TIME_CONSTANT = (9258.0 - 6136.0) / 108700.0

LABELS = tuple(f"T{i + 1}" for i in range(8))
Vec3 = fixed(Finite, 3)


@ACTUATORS.register
class BlueROV2Thrusters(Actuator):
    """The BlueROV2 Heavy's eight T200 thrusters (module docstring)."""

    name: ClassVar[str] = "bluerov2_thrusters"
    type: Literal["bluerov2_thrusters"] = Field("bluerov2_thrusters", description="actuator set")
    thrust_limit: Positive = Field(
        THRUST_LIMIT, description="largest |thrust| of each thruster, N; von Benzon et al. 2022 eq 18 at full input"
    )
    time_constant: NonNegative = Field(
        TIME_CONSTANT,
        description="first-order thruster time constant, s (0 = instantaneous); the mean delay of "
        "von Benzon et al. 2022 eq 19",
    )
    allocation: Literal["keep_direction", "clip"] = Field(
        "keep_direction",
        description="at saturation: scale all thrusts by one factor (keeps the force's direction) or clip each",
    )
    positions: fixed(Vec3, 8) = Field(
        POSITIONS, description="thruster positions in {b} from the body origin (z down), m; Table A1"
    )
    directions: fixed(Vec3, 8) = Field(
        DIRECTIONS,
        description="unit vectors of positive thrust in {b} (dimensionless; normalised if within 0.1 % of "
        "length 1, so 0.7071 may stand for 1/sqrt(2)); Table A1",
    )

    @field_validator("directions")
    @classmethod
    def _unit(cls, directions):
        out = []
        for i, d in enumerate(directions):
            norm = math.sqrt(sum(x * x for x in d))
            if abs(norm - 1.0) > DIRECTION_TOLERANCE:
                raise ValueError(f"entry {i} has length {norm:.6g}, not 1 (a unit vector); divide it by that")
            # unit to round-off already: kept as given, so a scenario written back reruns to the bit
            out.append(tuple(d) if abs(norm - 1.0) <= 1e-12 else tuple(x / norm for x in d))
        return tuple(out)

    @model_validator(mode="after")
    def _layout(self):
        rank = np.linalg.matrix_rank(ta.configuration_matrix(self.positions, self.directions), tol=1e-9)
        if rank < 6:
            raise ValueError(
                f"positions/directions: the thrusters span only {rank} of the 6 DOFs; "
                "the allocation needs a layout that reaches every force and moment"
            )
        return self

    def bind(self, model, params, n: int):
        del model, params, n
        T = ta.configuration_matrix(self.positions, self.directions)
        return BoundThrusters(
            T=T,
            T_pinv=ta.pseudo_inverse(T),
            f_max=np.full(8, self.thrust_limit),
            time_constant=self.time_constant,
            allocation=self.allocation,
        )


@dataclasses.dataclass(frozen=True, eq=False)
class BoundThrusters:
    """The thruster set the closed loop runs: the configuration matrix and its pseudo-inverse precomputed."""

    T: np.ndarray  # (6, 8)
    T_pinv: np.ndarray  # (8, 6)
    f_max: np.ndarray  # (8,) N
    time_constant: float
    allocation: str

    demand: ClassVar[str] = "force"
    #: The layout's matrices stay constants of the program (shoal.pytree): their exact zeros are
    #: skipped in the products; the limits and the lag are numbers of the run's data.
    __static_fields__: ClassVar[tuple] = ("T", "T_pinv")

    def __post_init__(self):
        # a lag or none is the program's structure (a state or none), decided where the number is concrete
        object.__setattr__(self, "_dynamic", bool(self.time_constant > 0))

    @property
    def dynamic(self) -> bool:
        return self._dynamic

    def init_state(self, n: int):
        """The thrusts (N, 8), at rest (0 N), when the thrusters have dynamics."""
        return jnp.zeros((n, 8)) if self.dynamic else None

    def command(self, demand):
        """``(thrust_cmd (N, 8), scale (N,))`` for a demanded force ``(N, 6)``."""
        f = ta.allocate_pinv(demand, self.T_pinv)
        if self.allocation == "clip":
            clipped = ta.clip_to_limits(f, self.f_max)
            return clipped, jnp.ones(f.shape[:-1])
        return ta.scale_to_limits(f, self.f_max)

    def deliver(self, t, state, demand, eta, nu, nu_current):
        del t, eta, nu, nu_current
        f_cmd, scale = self.command(demand)
        f = state if self.dynamic else f_cmd
        f_dot = (f_cmd - state) / self.time_constant if self.dynamic else None
        signals = {"thrust_cmd": f_cmd, "thrust": f, "thrust_scale": scale}
        return ta.generalised_force(f, self.T), f_dot, signals

    def variables(self) -> dict:
        coords = {"thruster": (LABELS, ("N",) * 8)}
        return {
            "thrust_cmd": Variable("N", "thruster commands (allocated, limited)", ("thruster",), coords),
            "thrust": Variable("N", "thrusts delivered (after the thruster dynamics)", ("thruster",), coords),
            "thrust_scale": Variable("1", "common scale of the allocated thrusts (1 = inside the limits)"),
        }

    def constants(self) -> dict:
        coords = {"thruster": (LABELS, ("N",) * 8)}
        return {
            "thrust_limit": Constant(self.f_max.copy(), "N", "largest |thrust| per thruster", ("thruster",), coords),
            "thrust_configuration": Constant(
                self.T.copy(),
                "1 (X, Y, Z); m (K, M, N)",
                "thrust configuration matrix T",
                ("nu_dof", "thruster"),
                coords,
            ),
        }


__all__ = [
    "DIRECTIONS",
    "POSITIONS",
    "THRUST_LIMIT",
    "TIME_CONSTANT",
    "BlueROV2Thrusters",
    "BoundThrusters",
    "t200_thrust",
]
