"""The vehicle-model interface. One file per model; each registers in :data:`MODELS`.

A model is stateless: it carries only options, and its functions take the plant's
parameter pytree explicitly (leaves with a leading vehicle axis ``(N, ...)``), so one
model serves any fleet, and a batch of plants is one ``jax.vmap`` over the parameters.
State layout is Shoal's uniform 6-DOF one: ``eta`` (N, 6) pose in {I} (m, rad), ``nu``
(N, 6) body velocity (m/s, rad/s), ``tau`` (N, 6) body forces (N) and moments (N m).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

from shoal.config import Config
from shoal.registry import Registry


class ModelConfig(Config):
    """Base of a model's ``[model]`` table: ``name`` plus the model's parameters.

    The same fields, each optional, are the per-vehicle overrides ``[vehicles.params]``.
    """



class VehicleModel(ABC):
    """A vehicle's dynamics ``nu_dot = f(eta, nu, tau, params)``.

    Class attributes a model defines:
        name: its name in scenario files (``[model] name``).
        Config: its :class:`ModelConfig` (``name`` plus the parameters, with units and
            bounds); the defaults are the model's reference values, each cited.
        active_dofs: indices (in the 6-DOF ``nu``/``tau`` layout) of the DOFs it moves.
        default_actuator: the actuator set (:data:`shoal.actuators.base.ACTUATORS`) a
            scenario without an ``[actuators]`` table gets; ``"ideal"`` by default.
    """

    name: ClassVar[str]
    Config: ClassVar[type[ModelConfig]]
    active_dofs: ClassVar[tuple[int, ...]] = (0, 1, 2, 3, 4, 5)
    default_actuator: ClassVar[str] = "ideal"

    @classmethod
    def from_config(cls, config: ModelConfig) -> VehicleModel:
        """The model for a validated ``[model]`` table (models with options override this)."""
        del config
        return cls()

    @abstractmethod
    def stack_params(self, configs: list[ModelConfig]):
        """One parameter pytree for a fleet from one validated config per vehicle."""

    @abstractmethod
    def nu_dot(self, eta, nu, tau, params, nu_current=None):
        """Body-frame acceleration ``(N, 6)``.

        ``nu_current``: the water's velocity in the body frame ``(N, 6)`` (from an
        environment with a current; ``None`` in still water). Hydrodynamic forces act on
        the relative velocity ``nu - nu_current``.
        """

    def inertia_diag(self, params):
        """Diagonal of the inertia matrix in the 6-DOF layout ``(N, 6)``, where a controller needs it."""
        raise NotImplementedError(f"model '{self.name}' does not provide its inertia diagonal")

    # -- optional: a model linear in its parameters (what the adaptive law needs) --------
    #
    # A model whose equations are linear in a parameter vector theta provides
    #
    #   param_names, param_units        names and units of theta's P entries
    #   theta(params) -> (N, P)         theta of a parameter set (``true_alpha`` is its alias)
    #   inverse_dynamics(eta, nu, nu_r, nu_r_dot, theta) -> (..., 6)
    #       M nu_r_dot + C(nu) nu_r + D(nu) nu_r + g(eta), written in theta (linear in it),
    #       in the 6-DOF tau layout (zero rows for the DOFs the model does not move)
    #   mass_matrix(params) -> (N, 6, 6)  (optional; else inertia_diag is M's diagonal)
    #
    # and the Slotine-Li regressor Y with Y theta = inverse_dynamics(..., theta) follows
    # from these by differentiation (:meth:`regressor_auto`); nothing is written by hand.
    # docs/derivations.md, "The regressor of any model linear in its parameters".

    def regressor_auto(self, eta, nu, nu_r, nu_r_dot, theta=None):
        """The regressor ``Y(eta, nu, nu_r, nu_r_dot)`` (N, 6, P) as the Jacobian of :meth:`inverse_dynamics`.

        ``Y = d inverse_dynamics / d theta`` by forward-mode differentiation (``jax.jacfwd``),
        one vehicle at a time (``jax.vmap``), so vehicles do not couple. The inverse dynamics
        is linear in theta, so Y does not depend on the theta it is evaluated at (``theta``,
        default zeros); ``Y theta = inverse_dynamics(..., theta)`` to round-off.
        """
        import jax  # here, not at the top: ``import shoal`` loads no jax
        import jax.numpy as jnp

        eta, nu = jnp.asarray(eta), jnp.asarray(nu)
        if theta is None:
            theta = jnp.zeros(eta.shape[:-1] + (len(self.param_names),), dtype=eta.dtype)

        def one(e, v, vr, vrd, th):
            return jax.jacfwd(lambda t: self.inverse_dynamics(e, v, vr, vrd, t))(th)

        return jax.vmap(one)(eta, nu, jnp.asarray(nu_r), jnp.asarray(nu_r_dot), jnp.asarray(theta))

    def regressor_products(self, eta, nu, nu_r, nu_r_dot, theta_hat, s):
        """``(Y theta_hat, Y^T s)`` without forming Y: (N, 6) and (N, P).

        The inverse dynamics ``f(theta)`` is linear, so ``Y theta_hat = f(theta_hat)`` and
        ``Y^T s`` is its transpose applied to ``s`` (``jax.linear_transpose``, which also
        refuses an ``f`` that is not linear in theta): one evaluation and one transpose, where
        :meth:`regressor_auto` takes P forward passes. The same numbers to round-off
        (tests/test_regressor_auto.py); the adaptive law uses this form. Vehicles do not
        couple (each row of ``f`` reads only its own vehicle).
        """
        import jax  # here, not at the top: ``import shoal`` loads no jax

        def f(th):
            return self.inverse_dynamics(eta, nu, nu_r, nu_r_dot, th)

        return f(theta_hat), jax.linear_transpose(f, theta_hat)(s)[0]


#: Vehicle models by scenario name (``[model] name``); entry-point group ``shoal.models``.
MODELS = Registry("vehicle model", "shoal.models", base=VehicleModel, default="subudhi_sahu_4dof")

__all__ = ["MODELS", "ModelConfig", "VehicleModel"]
