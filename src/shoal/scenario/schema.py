"""The scenario schema: a whole run described in one validated, frozen document.

A scenario file is TOML; every key is documented here with its unit. Unknown keys are
errors. Validation checks types, shapes and physics (masses > 0, damping >= 0, dt > 0,
one formation slot per vehicle, unique vehicle names) before anything runs.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Vec4Positive = Annotated[list[Positive], Field(min_length=4, max_length=4)]
Vec4NonNegative = Annotated[list[NonNegative], Field(min_length=4, max_length=4)]
Vec6 = Annotated[list[Finite], Field(min_length=6, max_length=6)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


class Simulation(_Strict):
    """[simulation]: how long and how to integrate."""

    duration: Positive = Field(1000.0, description="simulated time span, s")
    dt: Positive = Field(0.01, description="RK4 step (initial step for kvaerno5), s")
    solver: Literal["rk4", "kvaerno5"] = Field(
        "rk4", description='"rk4" (fixed step, explicit) or "kvaerno5" (adaptive, implicit, for stiff runs)'
    )
    log_every: int = Field(10, ge=1, description="log every k-th step; the log interval is dt * log_every, s")
    rtol: Positive = Field(1e-8, description="relative tolerance of kvaerno5")
    atol: Positive = Field(1e-8, description="absolute tolerance of kvaerno5")
    max_steps: int = Field(2_000_000, ge=1, description="step budget of kvaerno5")
    divergence_bound: Positive = Field(1e6, description="largest |position| (m) or |velocity| (m/s) accepted")

    @model_validator(mode="after")
    def _dt_within_duration(self):
        if self.dt > self.duration:
            raise ValueError(f"dt = {self.dt} s is longer than duration = {self.duration} s")
        return self


class ModelParams(_Strict):
    """[model]: the vehicle model and its parameters, ordered (surge, sway, heave, yaw)."""

    name: Literal["subudhi_sahu_4dof"] = Field("subudhi_sahu_4dof", description="vehicle model")
    mass: Vec4Positive = Field([99.0, 108.5, 126.5, 29.1], description="m11, m22, m33 (kg), m44 (kg m^2); Table 1")
    linear_damping: Vec4NonNegative = Field([10.0, 0.0, 10.0, 1.603], description="linear damping, kg/s (kg m^2/s)")
    quadratic_damping: Vec4NonNegative = Field(
        [227.18, 405.42, 227.18, 12.937], description="quadratic damping, kg/m (kg m^2); the paper's d_ii"
    )


class VehicleParams(_Strict):
    """[vehicles.params]: per-vehicle overrides of [model]'s parameters."""

    mass: Vec4Positive | None = None
    linear_damping: Vec4NonNegative | None = None
    quadratic_damping: Vec4NonNegative | None = None


class Controller(_Strict):
    """[controller]: the adaptive law (eq 9-11) and its gains (defaults: the paper's)."""

    name: Literal["adaptive"] = Field("adaptive", description="controller")
    K_D: Vec4Positive = Field([10.0, 20.0, 50.0, 10.0], description="diag K_D over (u, v, w, r), N s/m")
    Lambda: Vec4Positive = Field([50.0, 10.0, 20.0, 20.0], description="diag Lambda over (x, y, z, psi), 1/s")
    Gamma: list[NonNegative] = Field(
        [200.0, 10.0, 20.0, 0.0, 0.0, 0.0, 10.0, 10.0],
        description="diag Gamma over alpha (8 entries; 12 with linear_damping_regressor); 0 freezes an estimate",
    )
    linear_damping_regressor: bool = Field(False, description="add linear-damping columns to the regressor (eq 18)")
    initial_estimate_scale: Positive = Field(
        0.5, description="alpha_hat(0) = scale * true alpha, for vehicles without alpha_hat0"
    )

    @model_validator(mode="after")
    def _gamma_size(self):
        n = 12 if self.linear_damping_regressor else 8
        if len(self.Gamma) != n:
            raise ValueError(
                f"Gamma has {len(self.Gamma)} entries but the regressor has {n} parameters "
                f"(linear_damping_regressor = {str(self.linear_damping_regressor).lower()})"
            )
        return self


class Formation(_Strict):
    """[formation]: the paper's concentric circles (eq 33-34)."""

    type: Literal["concentric_circles"] = Field("concentric_circles", description="formation")
    radii: list[Positive] = Field([10.0, 20.0, 30.0], min_length=1, description="one circle radius per vehicle, m")
    omega: Finite = Field(0.01, description="angular rate, rad/s")
    depth: Finite = Field(10.0, description="z of the circles (NED, down positive), m")
    heading: Finite = Field(math.pi / 3, description="fixed reference heading psi, rad")
    centre: Annotated[list[Finite], Field(min_length=2, max_length=2)] = Field([0.0, 0.0], description="x, y, m")
    phase: Finite = Field(0.0, description="angle offset, rad")


class Vehicle(_Strict):
    """[[vehicles]]: one AUV and its initial state."""

    name: str = Field(..., min_length=1, description="unique name")
    eta0: Vec6 = Field(..., description="initial pose x, y, z (m), phi, theta, psi (rad)")
    nu0: Vec6 = Field([0.0] * 6, description="initial body velocity u, v, w (m/s), p, q, r (rad/s)")
    alpha_hat0: list[Finite] | None = Field(None, description="initial estimates, in alpha's order")
    params: VehicleParams = Field(default_factory=VehicleParams, description="overrides of [model]")

    @field_validator("eta0")
    @classmethod
    def _pitch(cls, v):
        if abs(math.cos(v[4])) < 1e-6:
            raise ValueError(f"pitch theta = {v[4]} rad is at +-90 deg, where the kinematics are singular")
        return v


class Scenario(_Strict):
    """A whole run. The top-level keys of a scenario file."""

    name: str = Field("scenario", min_length=1, description="short name, used in outputs")
    description: str = Field("", description="one line on what the run shows")
    simulation: Simulation = Field(default_factory=Simulation)
    model: ModelParams = Field(default_factory=ModelParams)
    controller: Controller = Field(default_factory=Controller)
    formation: Formation = Field(default_factory=Formation)
    vehicles: list[Vehicle] = Field(..., min_length=1)

    @model_validator(mode="after")
    def _consistent(self):
        names = [v.name for v in self.vehicles]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"duplicate vehicle names: {', '.join(dup)}")
        if len(self.formation.radii) != len(self.vehicles):
            raise ValueError(
                f"formation.radii has {len(self.formation.radii)} slots for {len(self.vehicles)} vehicles; "
                "give one radius per vehicle"
            )
        n_params = 12 if self.controller.linear_damping_regressor else 8
        for i, v in enumerate(self.vehicles):
            if v.alpha_hat0 is not None and len(v.alpha_hat0) != n_params:
                raise ValueError(
                    f"vehicles[{i}].alpha_hat0 has {len(v.alpha_hat0)} entries; the regressor has {n_params} parameters"
                )
        return self
