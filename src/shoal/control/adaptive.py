"""The paper's adaptive formation-tracking law (eq 9-11), vectorised over the fleet.

Frames (the paper mixes a body-frame velocity with an inertial position error; see
docs/derivations.md, "Frames of the adaptive law"). Shoal keeps every error where it is
defined and maps between frames with J(eta) of eq 5:

* position/attitude error, inertial {I}:   ``e_p = eta - eta_r``  (angles wrapped)
* reference velocity, body {B}:            ``nu_r = J(eta)^-1 (eta_r_dot - Lambda e_p)``
* sliding variable, body {B}:              ``s = nu - nu_r``
  (so ``J s = e_p_dot + Lambda e_p``: the paper's ``s = e_v + Lambda e_p`` of eq 10
  expressed in {I})
* control, body {B} (eq 9):                ``tau = Y(nu_r, nu_r_dot) alpha_hat - K_D s``
* adaptation (eq 11):                      ``alpha_hat_dot = -Gamma Y^T s``

With these choices, for a plant that matches the regressor's structure,
``M s_dot = Y alpha_tilde - K_D s - D_q(|nu| nu - |nu_r| nu_r)`` and the Lyapunov
function ``V = 1/2 s^T M s + 1/2 alpha_tilde^T Gamma^-1 alpha_tilde`` (eq 19; the second
term over the adapted entries, Gamma_j > 0) obeys ``V_dot <= -s^T K_D s`` (eq 32): the
quadratic mismatch is dissipative because x|x| is monotone.

Gamma is diagonal (the paper's is): a zero entry leaves that estimate at its initial
value for the whole run.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar, Literal

import jax
import jax.numpy as jnp
import numpy as np
from pydantic import Field, model_validator

from shoal import kinematics
from shoal.config import Finite, NonNegative, Positive, vector
from shoal.control import robust
from shoal.control.base import CONTROLLERS, Controller, ControllerConfig, ControlOutput
from shoal.control.tracking import active_mask, size_mismatch, sliding_reference, to_six
from shoal.errors import ParameterError
from shoal.variables import Constant, Variable

#: The paper's gains (section IV), ordered (x|u, y|v, z|w, psi|r) and alpha's order.
PAPER_K_D = (10.0, 20.0, 50.0, 10.0)
PAPER_LAMBDA = (50.0, 10.0, 20.0, 20.0)
PAPER_GAMMA = (200.0, 10.0, 20.0, 0.0, 0.0, 0.0, 10.0, 10.0)


def _vector(name, value, n, *, strictly_positive):
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 or arr.shape[0] != n:
        raise ParameterError(f"{name}: expected {n} values, got {arr.tolist() if arr.ndim <= 1 else arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name}: values must be finite, got {arr.tolist()}")
    if strictly_positive and np.any(arr <= 0):
        raise ParameterError(f"{name}: every entry must be > 0 (positive definite), got {arr.tolist()}")
    if np.any(arr < 0):
        raise ParameterError(f"{name}: every entry must be >= 0, got {arr.tolist()}")
    return tuple(float(x) for x in arr)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class AdaptiveGains:
    """Gains of eq 9-11 (diagonals). Defaults: the paper's, section IV.

    Attributes:
        K_D: diag(K_D) over the model's active DOFs, N s/m (N m s/rad for yaw).
        Lambda: diag(Lambda) over the same DOFs' pose entries, 1/s.
        Gamma: diag(Gamma) over alpha (adaptation rates; 0 freezes an estimate).
    """

    K_D: tuple = PAPER_K_D
    Lambda: tuple = PAPER_LAMBDA
    Gamma: tuple = PAPER_GAMMA

    def checked(self, n_dofs: int, n_params: int) -> AdaptiveGains:
        """Return self after checking sizes and signs against a model."""
        return AdaptiveGains(
            K_D=_vector("K_D", self.K_D, n_dofs, strictly_positive=True),
            Lambda=_vector("Lambda", self.Lambda, n_dofs, strictly_positive=True),
            Gamma=_vector("Gamma", self.Gamma, n_params, strictly_positive=False),
        )


class AdaptiveConfig(ControllerConfig):
    """[controller] of ``adaptive``: the law of eq 9-11 and its gains (defaults: section IV)."""

    name: Literal["adaptive"] = Field("adaptive", description="controller")
    K_D: vector(Positive, min_length=1) = Field(
        list(PAPER_K_D), description="diag K_D over the model's active DOFs (u, v, w, r for the paper's), N s/m"
    )
    Lambda: vector(Positive, min_length=1) = Field(
        list(PAPER_LAMBDA), description="diag Lambda over the same DOFs' pose entries (x, y, z, psi), 1/s"
    )
    Gamma: vector(NonNegative, min_length=1) = Field(
        list(PAPER_GAMMA),
        description="diag Gamma over alpha, [alpha_j]^2 / J per entry (eq 19's V is in J); one per model "
        "parameter (8 for the paper's model, 12 with linear_damping_regressor, 32 for bluerov2_heavy); "
        "0 freezes an estimate",
    )
    linear_damping_regressor: bool = Field(False, description="add linear-damping columns to the regressor (eq 18)")
    initial_estimate_scale: Positive = Field(
        0.5, description="alpha_hat(0) = scale * true alpha (a dimensionless ratio), for vehicles without alpha_hat0"
    )
    # Robust adaptation (control/robust.py): all off by default, the paper's plain law.
    sigma_modification: NonNegative = Field(
        0.0, description="sigma: leak -Gamma sigma alpha_hat added to the adaptation, 1/s ([alpha] units); 0 = off"
    )
    e_modification: NonNegative = Field(
        0.0, description="nu_e: leak -Gamma nu_e ||s|| alpha_hat, 1/m ([alpha] units, s in m/s); 0 = off"
    )
    dead_zone: NonNegative = Field(
        0.0, description="delta: no adaptation while ||s|| <= delta (continuous), m/s; 0 = off"
    )
    projection_lower: vector(Finite, min_length=1) | None = Field(
        None,
        description="lower bounds of alpha_hat in alpha's order and units (kg, kg/m, kg m^2); with projection_upper",
        examples=[[20.0, 50.0, 20.0, 100.0, 30.0, 50.0, 5.0, 3.0]],
    )
    projection_upper: vector(Finite, min_length=1) | None = Field(
        None,
        description="upper bounds of alpha_hat in alpha's order and units (kg, kg/m, kg m^2)",
        examples=[[400.0, 900.0, 430.0, 1600.0, 500.0, 900.0, 120.0, 50.0]],
    )
    projection_band: Positive = Field(
        0.1, lt=0.5, description="share of each bound's width, at each side, where the projection acts (a ratio)"
    )

    @model_validator(mode="after")
    def _bounds_in_pairs(self):
        if (self.projection_lower is None) != (self.projection_upper is None):
            given = "projection_lower" if self.projection_upper is None else "projection_upper"
            missing = "projection_upper" if self.projection_upper is None else "projection_lower"
            raise ValueError(f"{given} needs {missing} too (the projection keeps alpha_hat in [lower, upper])")
        if self.projection_lower is not None:
            if len(self.projection_lower) != len(self.projection_upper):
                raise ValueError(
                    f"projection_lower has {len(self.projection_lower)} entries and projection_upper "
                    f"{len(self.projection_upper)}; give one pair per parameter"
                )
            for j, (lo, hi) in enumerate(zip(self.projection_lower, self.projection_upper, strict=True)):
                if not lo < hi:
                    raise ValueError(f"projection_lower[{j}] = {lo:g} must be below projection_upper[{j}] = {hi:g}")
        return self


#: The paper's alpha (Table 1: m11, d11, m22, d22, m33, d33, m44, d44) within a factor 4 either way:
#: the default bounds of ``adaptive_projection``.
PAPER_ALPHA = (99.0, 227.18, 108.5, 405.42, 126.5, 227.18, 29.1, 12.937)
PAPER_PROJECTION = (tuple(a / 4 for a in PAPER_ALPHA), tuple(4 * a for a in PAPER_ALPHA))


class AdaptiveProjectionConfig(AdaptiveConfig):
    """[controller] of ``adaptive_projection``: the adaptive law with smooth projection on by default."""

    name: Literal["adaptive_projection"] = Field("adaptive_projection", description="controller")
    projection_lower: vector(Finite, min_length=1) | None = Field(
        list(PAPER_PROJECTION[0]),
        description="lower bounds of alpha_hat (kg, kg/m, kg m^2, alpha's order); default the paper's alpha / 4",
    )
    projection_upper: vector(Finite, min_length=1) | None = Field(
        list(PAPER_PROJECTION[1]),
        description="upper bounds of alpha_hat (kg, kg/m, kg m^2, alpha's order); default the paper's alpha * 4",
    )


@dataclasses.dataclass(frozen=True)
class RobustAdaptation:
    """The modifications of :mod:`shoal.control.robust` the adaptive law applies (all off: the plain law).

    ``lower``/``upper``: projection bounds (P,), or ``None``; ``band``: the projection's band.
    The leaks pull towards zero (Ioannou & Sun's fixed sigma-modification).
    """

    sigma: float = 0.0
    e_mod: float = 0.0
    dead_zone: float = 0.0
    lower: tuple | None = None
    upper: tuple | None = None
    band: float = 0.1

    def __post_init__(self):
        # Which modifications are on is the program's structure, decided here where the numbers are
        # concrete; their values stay numbers of the run's data (shoal.pytree).
        object.__setattr__(self, "_on", (bool(self.dead_zone > 0), bool(self.sigma > 0), bool(self.e_mod > 0)))

    @property
    def off(self) -> bool:
        return not any(self._on) and self.lower is None

    def apply(self, alpha_hat_dot, alpha_hat, s, gamma):
        """``Gamma u`` of the plain law (eq 11) -> the modified rate (Gamma diagonal, so each
        modification acts on ``u`` and ``Gamma`` scales it; a frozen entry, Gamma_j = 0, stays frozen)."""
        out = alpha_hat_dot
        dead_zone_on, sigma_on, e_mod_on = self._on
        if dead_zone_on:
            out = robust.dead_zone(out, s, self.dead_zone)
        if sigma_on:
            out = robust.sigma_modification(out, alpha_hat, 0.0, gamma * self.sigma)
        if e_mod_on:
            out = robust.e_modification(out, alpha_hat, 0.0, gamma * self.e_mod, s)
        if self.lower is not None:
            out = robust.smooth_projection(out, alpha_hat, jnp.asarray(self.lower), jnp.asarray(self.upper), self.band)
        return out


@CONTROLLERS.register
@dataclasses.dataclass(frozen=True)
class AdaptiveController(Controller):
    """The adaptive law of eq 9-11 for any model linear in its parameters, any number of DOFs.

    The model provides ``param_names``, ``param_units``, ``true_alpha(params)`` and
    ``inertia_diag(params)`` (or ``mass_matrix(params)``), and its regressor either written
    out (``regressor_entries(nu_r, nu_r_dot)``, the paper's eq 16-18 for the 4-DOF model, the
    fast path its run uses) or implied by its inverse dynamics
    (``inverse_dynamics(eta, nu, nu_r, nu_r_dot, theta)``, linear in theta): then
    ``Y = d inverse_dynamics / d theta`` (:meth:`VehicleModel.regressor_auto`). Gains are
    diagonals over the model's active DOFs (K_D, Lambda) and over theta (Gamma). The
    controller's state is ``{"alpha_hat": (N, P)}``, integrated alongside the plant.
    """

    model: object
    gains: AdaptiveGains
    initial_estimate_scale: float = 0.5
    robust: RobustAdaptation = dataclasses.field(default_factory=RobustAdaptation)

    name: ClassVar[str] = "adaptive"
    Config: ClassVar[type] = AdaptiveConfig
    vehicle_keys: ClassVar[dict] = {
        "alpha_hat0": "initial estimates alpha_hat(0), in alpha's order and units (kg, kg/m, kg m^2)"
    }

    @classmethod
    def from_config(cls, config: AdaptiveConfig, model) -> AdaptiveController:
        """The law for ``model``; ``linear_damping_regressor`` picks the model's regressor variant."""
        common = ("param_names", "true_alpha", "inertia_diag")
        hand = all(hasattr(model, a) for a in common + ("regressor_entries",))
        auto = all(hasattr(model, a) for a in common + ("inverse_dynamics",))
        if not (hand or auto):
            raise ParameterError(
                f"controller: the adaptive law needs a model linear in its parameters (with {', '.join(common)} "
                f"and inverse_dynamics or regressor_entries); model '{model.name}' has no regressor"
            )
        if config.linear_damping_regressor:
            # optional model abilities (regressor_variant, regressor_entries, mass_matrix) are listed
            # in shoal.vehicles.base beside the ones every model has
            if not hasattr(model, "regressor_variant"):
                raise ParameterError(
                    f"controller.linear_damping_regressor: model '{model.name}' has no linear-damping regressor"
                )
            model = model.regressor_variant(linear_damping_regressor=True)
        gains = AdaptiveGains(K_D=tuple(config.K_D), Lambda=tuple(config.Lambda), Gamma=tuple(config.Gamma))
        n_dofs, names = len(model.active_dofs), model.param_names
        dofs = f"active DOFs ({', '.join(kinematics.NU_DOFS[i] for i in model.active_dofs)})"
        for key, vals, n, what in (
            ("K_D", gains.K_D, n_dofs, dofs),
            ("Lambda", gains.Lambda, n_dofs, dofs),
            ("Gamma", gains.Gamma, len(names), f"regressor parameters ({', '.join(names)})"),
        ):
            if len(vals) != n:
                raise ParameterError(size_mismatch(key, len(vals), n, what, model, config))
        robust_options = RobustAdaptation(
            sigma=config.sigma_modification,
            e_mod=config.e_modification,
            dead_zone=config.dead_zone,
            lower=None if config.projection_lower is None else tuple(config.projection_lower),
            upper=None if config.projection_upper is None else tuple(config.projection_upper),
            band=config.projection_band,
        )
        for key, bound in (("projection_lower", robust_options.lower), ("projection_upper", robust_options.upper)):
            if bound is not None and len(bound) != len(names):
                what = f"regressor parameters ({', '.join(names)})"
                raise ParameterError(size_mismatch(key, len(bound), len(names), what, model, config))
        return cls(model, gains.checked(n_dofs, len(names)), config.initial_estimate_scale, robust_options)

    def init_state(self, params, n, initial):
        """``alpha_hat(0)``: each vehicle's ``alpha_hat0``, else ``initial_estimate_scale * alpha``."""
        true_alpha = np.broadcast_to(np.asarray(self.model.true_alpha(params)), (n, len(self.model.param_names)))
        alpha_hat = self.initial_estimate_scale * true_alpha
        for i, given in ((i, d.get("alpha_hat0")) for i, d in enumerate(initial)):
            if given is None:
                continue
            if len(given) != true_alpha.shape[1]:
                raise ParameterError(
                    f"vehicles[{i}].alpha_hat0: has {len(given)} entries; the regressor has "
                    f"{true_alpha.shape[1]} parameters ({', '.join(self.model.param_names)})"
                )
            alpha_hat[i] = np.asarray(given, dtype=float)
        lower, upper = self.robust.lower, self.robust.upper
        if lower is not None:
            outside = (alpha_hat < np.asarray(lower)) | (alpha_hat > np.asarray(upper))
            if np.any(outside):
                i, j = (int(v) for v in np.argwhere(outside)[0])
                raise ParameterError(
                    f"controller.projection_lower/upper: vehicle {i}'s initial estimate of "
                    f"{self.model.param_names[j]} = {alpha_hat[i, j]:g} is outside "
                    f"[{lower[j]:g}, {upper[j]:g}]; widen the bounds or change alpha_hat0"
                )
        return {"alpha_hat": alpha_hat}

    @property
    def constrains_state(self) -> bool:
        """Whether :meth:`constrain_state` does anything (projection is on)."""
        return self.robust.lower is not None

    def constrain_state(self, state):
        """The state with every estimate clipped into the projection bounds (a no-op without them).

        The smooth projection (:func:`shoal.control.robust.smooth_projection`) keeps the exact
        solution inside the bounds, and an adaptive solver's solution to its tolerance. A fixed
        step does not: one RK4 step of a large update (a saturated transient, sensor noise
        multiplied by Lambda and Gamma) can jump past a bound, and the projection then only stops
        the estimate from going further. The RK4 solver therefore applies this after every step
        (:meth:`shoal.sim.system.ClosedLoop.constrain`), the projected form of the integrator,
        which changes nothing while the estimates are inside.
        """
        if self.robust.lower is None:
            return state
        lo, hi = jnp.asarray(self.robust.lower), jnp.asarray(self.robust.upper)
        return {**state, "alpha_hat": jnp.clip(state["alpha_hat"], lo, hi)}

    def reference_velocity(self, eta, nu, ref, kin=None):
        """``(e_p, nu_r, nu_r_dot)``, each ``(N, 6)``, from the pose and reference.

        ``ref = (eta_r, eta_r_dot, eta_r_ddot)`` in {I}. ``nu_r = J^-1 (eta_r_dot - Lambda e_p)``
        and ``nu_r_dot`` is its exact time derivative along the current motion
        (``eta_dot = J nu``), by forward-mode differentiation of
        :func:`kinematics.body_velocity` (``d/dt J^-1`` and ``w_dot`` together).
        ``kin``: the loop's :class:`kinematics.Kinematics` (general by default).
        """
        kin = kinematics.Kinematics() if kin is None else kin
        lam = to_six(self.gains.Lambda, self.model.active_dofs)
        e_p, nu_r, nu_r_dot = sliding_reference(eta, nu, ref, lam, kin)
        return e_p, nu_r, nu_r_dot

    def __call__(self, eta, nu, alpha_hat, ref, kin=None):
        """Control and adaptation (eq 9, 11).

        ``kin``: as in :meth:`reference_velocity`.

        Returns a dict with ``tau`` (N, 6) in N / N m (body frame), ``alpha_hat_dot``
        (N, P), ``s`` (N, 6) body frame, ``e_p`` (N, 6) inertial.
        """
        e_p, nu_r, nu_r_dot = self.reference_velocity(eta, nu, ref, kin)
        s = active_mask(self.model.active_dofs) * (nu - nu_r)
        k_d = to_six(self.gains.K_D, self.model.active_dofs)
        gamma = jnp.asarray(self.gains.Gamma)
        if hasattr(self.model, "regressor_entries"):
            y = self.model.regressor_entries(nu_r, nu_r_dot)  # Y of eq 18, structural zeros skipped
            tau = kinematics.apply(y, alpha_hat) - k_d * s
            alpha_hat_dot = -gamma * kinematics.apply(y, s, transpose=True)  # -Gamma Y^T s
        else:
            # Y = d/d theta of the model's own inverse dynamics (VehicleModel.regressor_auto); its
            # products Y alpha_hat and Y^T s by one evaluation and one pullback (regressor_products)
            nu_r, nu_r_dot, s = jax.lax.optimization_barrier((nu_r, nu_r_dot, s))
            y_alpha, y_t_s = self.model.regressor_products(eta, nu, nu_r, nu_r_dot, alpha_hat, s)
            tau = y_alpha - k_d * s
            alpha_hat_dot = -gamma * y_t_s
        return {"tau": tau, "alpha_hat_dot": alpha_hat_dot, "s": s, "e_p": e_p}

    def control(self, eta, nu, state, ref, kin):
        """The controller interface: eq 9 and 11 on the state ``{"alpha_hat": (N, P)}``, with the
        robust modifications configured (none: the paper's law)."""
        out = self(eta, nu, state["alpha_hat"], ref, kin)
        rate = out["alpha_hat_dot"]
        if not self.robust.off:
            rate = self.robust.apply(rate, state["alpha_hat"], out["s"], jnp.asarray(self.gains.Gamma))
        return ControlOutput(out["tau"], {"alpha_hat": rate}, {"s": out["s"]})

    def diagnostics(self, eta, nu, state, ref, kin, params, signals):
        """V of eq 19 against the true plant (a logged check, not fed back)."""
        has_m = hasattr(self.model, "mass_matrix")
        inertia = self.model.mass_matrix(params) if has_m else self.model.inertia_diag(params)
        lyap = self.lyapunov(signals["s"], state["alpha_hat"], self.model.true_alpha(params), inertia)
        return {"lyapunov": lyap}

    def variables(self):
        names, units = tuple(self.model.param_names), tuple(self.model.param_units)
        return {
            "alpha_hat": Variable(
                "; ".join(f"{p}: {u}" for p, u in zip(names, units, strict=True)),
                "parameter estimates (eq 11)",
                ("param",),
                {"param": (names, units)},
            ),
            "s": Variable("m/s (u, v, w); rad/s (p, q, r)", "sliding variable nu - nu_r (eq 10), {B}", ("nu_dof",)),
            "lyapunov": Variable("J", "Lyapunov function V (eq 19)"),
        }

    def constants(self, params):
        names, units = tuple(self.model.param_names), tuple(self.model.param_units)
        coords = {"param": (names, units)}
        return {
            "alpha_true": Constant(
                np.asarray(self.model.true_alpha(params)),
                "; ".join(f"{p}: {u}" for p, u in zip(names, units, strict=True)),
                "true parameters of the simulated plant",
                ("vehicle", "param"),
                coords,
            ),
            "gamma": Constant(np.asarray(self.gains.Gamma), "1", "diag Gamma", ("param",), coords),
            **self._projection_constants(units, coords),
        }

    def _projection_constants(self, units, coords) -> dict:
        """``projection_lower``/``projection_upper`` (param,) when the projection is on, else nothing."""
        if self.robust.lower is None:
            return {}
        unit_text = "; ".join(f"{p}: {u}" for p, u in zip(self.model.param_names, units, strict=True))
        return {
            f"projection_{side}": Constant(
                np.asarray(bound, dtype=float), unit_text, f"{side} bound of the projected estimates", ("param",), coords
            )
            for side, bound in (("lower", self.robust.lower), ("upper", self.robust.upper))
        }

    def lyapunov(self, s, alpha_hat, alpha_true, inertia_diag):
        """V of eq 19 per vehicle (J): ``1/2 s^T M s + 1/2 sum_{Gamma_j>0} alpha_tilde_j^2 / Gamma_j``.

        ``inertia_diag``: M's diagonal (N, 6), or the whole M (N, 6, 6) for a model with a
        coupled mass matrix.
        """
        gamma = jnp.asarray(self.gains.Gamma)
        adapted = gamma > 0
        inv_gamma = jnp.where(adapted, 1.0 / jnp.where(adapted, gamma, 1.0), 0.0)
        tilde = alpha_hat - alpha_true
        inertia = jnp.asarray(inertia_diag)
        kinetic = jnp.einsum("ni,nij,nj->n", s, inertia, s) if inertia.ndim == 3 else jnp.sum(inertia * s * s, axis=-1)
        return 0.5 * kinetic + 0.5 * jnp.sum(inv_gamma * tilde * tilde, axis=-1)


@CONTROLLERS.register
@dataclasses.dataclass(frozen=True)
class AdaptiveProjection(AdaptiveController):
    """The adaptive law with smooth projection of its estimates (bounds default to the paper's alpha / 4 and * 4)."""

    name: ClassVar[str] = "adaptive_projection"
    Config: ClassVar[type] = AdaptiveProjectionConfig
