"""The controller interface. One file per law; each registers in :data:`CONTROLLERS`.

A controller maps explicit inputs to a force and the rate of its own state::

    out = controller.control(eta, nu, state, ref, kin)
    out.tau        (N, 6)  demanded body forces (N) and moments (N m), which the actuator set
                           delivers (or the set's own commands, see :attr:`Controller.output`)
    out.state_dot  pytree  d/dt of the controller's state (same structure as ``state``)
    out.signals    dict    named outputs (``s``, ...), declared in :meth:`Controller.variables`

``ref = (eta_r, eta_r_dot, eta_r_ddot)`` is the formation strategy's reference in {I}
(each (N, 6)); ``kin`` is the loop's :class:`shoal.kinematics.Kinematics`. The state (for
the adaptive law, ``alpha_hat``) is part of the simulated state pytree, so the plant's
integrator integrates it too; a controller with no state returns ``None`` from
:meth:`Controller.init_state` and as ``state_dot``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar, NamedTuple

from shoal.config import Config
from shoal.registry import Registry


class ControllerConfig(Config):
    """Base of a controller's ``[controller]`` table: ``name`` plus its gains and options."""



class ControlOutput(NamedTuple):
    """What :meth:`Controller.control` returns (see the module docstring)."""

    tau: object
    state_dot: object
    signals: dict


class Controller(ABC):
    """A control law over the whole fleet (arrays with a leading vehicle axis).

    Class attributes a controller defines:
        name: its name in scenario files (``[controller] name``).
        Config: its :class:`ControllerConfig`.
        vehicle_keys: ``{key: description with units}`` of the per-vehicle initial-state
            keys it accepts in ``[[vehicles]]`` (the adaptive law's ``alpha_hat0``); none by
            default.
        uses_plant_params: ``True`` for a law that uses the simulated plant's own model
            (computed torque with exact parameters): :meth:`control` then also receives
            ``params=``, the plant's parameter pytree (so a batch over plants stays one vmap).
        output: what ``tau`` of its :class:`ControlOutput` is: ``"force"`` (a generalised
            body force (N, 6), the default) or the command vector an actuator set takes
            (its :attr:`shoal.actuators.base.Actuator.demand`).
        tracks_reference: ``False`` for a law that ignores the reference (``open_loop`` holds a
            table of commands): its run then reports no tracking or formation metrics.

    A law that keeps its state in a set (projected estimates) overrides :attr:`constrains_state`
    and :meth:`constrain_state`, which fixed-step solvers apply after every step.
    """

    name: ClassVar[str]
    Config: ClassVar[type[ControllerConfig]]
    vehicle_keys: ClassVar[dict[str, str]] = {}
    output: ClassVar[str] = "force"
    uses_plant_params: ClassVar[bool] = False
    tracks_reference: ClassVar[bool] = True

    @property
    def constrains_state(self) -> bool:
        """Whether :meth:`constrain_state` changes anything (``False`` unless a law keeps a set)."""
        return False

    def constrain_state(self, state):
        """``state`` put back into the law's admissible set (as it is, by default)."""
        return state

    @classmethod
    @abstractmethod
    def from_config(cls, config: ControllerConfig, model) -> Controller:
        """The controller for a validated ``[controller]`` table and the plant's model.

        Raise :class:`shoal.errors.ParameterError` ("controller.<key>: ...") when the config
        does not fit the model (a gain vector of the wrong length, say).
        """

    def init_state(self, params, n: int, initial: list[dict]):
        """The controller's state at t = 0 (arrays with a leading vehicle axis), or ``None``.

        ``params``: the plant's parameters; ``initial[i]``: vehicle i's entries of
        :attr:`vehicle_keys` that its ``[[vehicles]]`` table gives.
        """
        del params, n, initial

    @abstractmethod
    def control(self, eta, nu, state, ref, kin) -> ControlOutput:
        """Force, state rate and signals (module docstring)."""

    def diagnostics(self, eta, nu, state, ref, kin, params, signals) -> dict:
        """Extra logged outputs that may use the true plant (a Lyapunov function); not fed back."""
        del eta, nu, state, ref, kin, params, signals
        return {}

    def variables(self) -> dict:
        """``{name: Variable}`` of the state entries, signals and diagnostics the Result logs.

        State entries are named by their key in the state dict (``alpha_hat``); a state that
        is a bare array is logged under the controller's :attr:`name`.
        """
        return {}

    def constants(self, params) -> dict:
        """``{name: Constant}``: fixed quantities the Result records (gains, true parameters)."""
        del params
        return {}


#: Controllers by scenario name (``[controller] name``); entry-point group ``shoal.controllers``.
CONTROLLERS = Registry("controller", "shoal.controllers", base=Controller, default="adaptive")

__all__ = ["CONTROLLERS", "ControlOutput", "Controller", "ControllerConfig"]
