"""Check a component against its role's contract: :func:`check_component`.

A plugin author runs it in the plugin's own tests::

    import shoal

    def test_my_path_keeps_the_contract():
        shoal.check_component(MyPath)          # role found from the base class (Path)

It checks what the engine relies on, for the role's abstract base (the ``base`` of the role's
:class:`~shoal.registry.Registry`):

* the class derives from the base and implements every abstract method;
* ``name`` is an identifier; ``Config`` (for vehicle models, controllers and formation
  strategies) is a :class:`shoal.config.Config` of the role's config base; the config (the
  class itself for the roles whose components are configs) describes every field, and its
  name key (``[model] name``, ``[path] type``, ``[formation] strategy``, ...) defaults to
  ``name``; a default config can be made (or pass an instance to check that one);
* the methods the engine calls, called once on a small fleet (3 vehicles), return what the
  role documents: a path's ``position(t)`` a finite ``(3,)`` (also under ``jax.jit``,
  ``jax.vmap`` and ``jax.jvp``), a model's ``nu_dot`` a finite ``(N, 6)``, a controller's
  ``control`` a :class:`~shoal.control.base.ControlOutput` whose state rate has its state's
  shapes, an environment's ``current`` ``None`` or ``(N, 3)``, a force ``(N, 6)``, a geometry's
  ``layout(n)`` ``(n, 3)``, a strategy's ``references(ctx)`` three ``(N, 6)``, a sensor's ``seen`` two
  ``(N, 6)``, a sampled link's ``neighbours`` its documented shapes, an actuator set's
  ``deliver`` ``(N, 6)``.

It raises one :class:`ContractError` that lists every problem found (its ``problems``
attribute holds them one by one), and returns the class when there is none. Solvers are
checked for their class attributes only (running one needs a whole closed loop).
"""

from __future__ import annotations

from shoal.errors import ShoalError, one_line

#: Vehicles in the small fleet the methods are called with.
N = 3


class ContractError(ShoalError, TypeError):
    """A component does not keep its role's contract; ``problems`` lists each problem."""

    def __init__(self, message: str, problems: list[str]):
        super().__init__(message)
        self.problems = list(problems)


#: Role -> (the name key of its config, whether ``Config`` is a separate class attribute).
_TAGS = {
    "shoal.models": ("name", True),
    "shoal.controllers": ("name", True),
    "shoal.strategies": ("strategy", True),
    "shoal.actuators": ("type", False),
    "shoal.sensors": ("type", False),
    "shoal.links": ("type", False),
    "shoal.paths": ("type", False),
    "shoal.environments": ("type", False),
    "shoal.geometries": (None, False),
    "shoal.forces": (None, False),
    "shoal.solvers": (None, None),
}


def _registry_for(cls, role):
    from shoal.registry import Registry, registries

    regs = registries()
    if isinstance(role, Registry):
        return role
    if role is not None:
        for group, reg in regs.items():
            if role in (group, group.removeprefix("shoal."), reg.role):
                return reg
        choices = ", ".join(g.removeprefix("shoal.") for g in regs)
        raise ContractError(f"check_component: unknown role {role!r}; give one of {choices}", [f"unknown role {role!r}"])
    found = [reg for reg in regs.values() if isinstance(cls, type) and reg.base is not None and issubclass(cls, reg.base)]
    if len(found) != 1:
        bases = ", ".join(f"{r.base.__module__}.{r.base.__qualname__}" for r in regs.values() if r.base is not None)
        what = f"{cls.__module__}.{cls.__qualname__}" if isinstance(cls, type) else repr(cls)
        raise ContractError(
            one_line(f"check_component: {what} derives from no role's base; derive it from one of {bases}, or give role="),
            ["no role"],
        )
    return found[0]


def _np(value):
    import numpy as np

    return np.asarray(value, dtype=float)


class _Checker:
    def __init__(self, cls, instance, reg):
        self.cls, self.instance, self.reg = cls, instance, reg
        self.problems: list[str] = []

    def problem(self, text: str) -> None:
        self.problems.append(text)

    def call(self, what: str, fn, *args, **kwargs):
        """``fn(*args)``, or ``None`` with a problem saying what it raised."""
        try:
            return fn(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001  (every failure is a finding)
            self.problem(f"{what} raised {exc.__class__.__name__}: {exc}")
            return _FAILED

    def array(self, what: str, value, shape: tuple) -> bool:
        """Whether ``value`` is a finite array of ``shape`` (a problem otherwise)."""
        import numpy as np

        try:
            a = _np(value)
        except Exception:  # noqa: BLE001
            self.problem(f"{what} returned {type(value).__name__}, not an array of shape {shape}")
            return False
        if a.shape != tuple(shape):
            self.problem(f"{what} returned shape {a.shape}, expected {tuple(shape)}")
            return False
        if not np.all(np.isfinite(a)):
            self.problem(f"{what} returned non-finite values")
            return False
        return True

    def same_tree(self, what: str, got, like) -> None:
        import jax

        try:
            g_leaves, g_def = jax.tree_util.tree_flatten(got)
            l_leaves, l_def = jax.tree_util.tree_flatten(like)
        except Exception as exc:  # noqa: BLE001
            self.problem(f"{what}: {exc}")
            return
        if g_def != l_def:
            self.problem(f"{what} has structure {g_def}, expected its state's {l_def}")
            return
        for g, l in zip(g_leaves, l_leaves):
            if _np(g).shape != _np(l).shape:
                self.problem(f"{what} has a leaf of shape {_np(g).shape} where its state has {_np(l).shape}")
                return

    # -- the class --------------------------------------------------------------------------

    def structure(self) -> None:
        cls, reg = self.cls, self.reg
        if reg.base is not None and not issubclass(cls, reg.base):
            self.problem(f"does not derive from {reg.base.__module__}.{reg.base.__qualname__}")
        name = getattr(cls, "name", None)
        if not isinstance(name, str) or not name.isidentifier():
            self.problem(f"class attribute `name` must be an identifier (the name scenario files use), got {name!r}")
        abstract = sorted(getattr(cls, "__abstractmethods__", ()) or ())
        if abstract:
            self.problem(f"does not implement the abstract method{'s' if len(abstract) > 1 else ''} {', '.join(abstract)}")

    def config_class(self):
        """The config class (``Config`` or the class itself), checked; ``None`` if unusable."""
        from shoal.config import Config

        tag, separate = _TAGS.get(self.reg.group, (None, False))
        if separate is None:
            return None
        if separate:
            config = getattr(self.cls, "Config", None)
            if not (isinstance(config, type) and issubclass(config, Config)):
                self.problem(f"class attribute `Config` must be a subclass of shoal.config.Config, got {config!r}")
                return None
            expected = _config_base(self.reg.group)
            if expected is not None and not issubclass(config, expected):
                self.problem(f"`Config` must derive from {expected.__module__}.{expected.__qualname__}")
        else:
            config = self.cls
            if not issubclass(config, Config):
                self.problem("must be a shoal.config.Config (its fields are its scenario keys)")
                return None
        for key, field in config.model_fields.items():
            if not (field.description or "").strip():
                self.problem(f"field `{key}` has no description (give Field(..., description=\"meaning, unit\"))")
        if tag is not None:
            field = config.model_fields.get(tag)
            name = getattr(self.cls, "name", None)
            if field is None:
                self.problem(f"the config has no `{tag}` field (the key that names it in a scenario)")
            elif field.default != name:
                self.problem(f"the config's `{tag}` defaults to {field.default!r}, not to its name {name!r}")
        return config

    def sample_config(self, config, given=None):
        """The config to exercise: ``given``, the instance checked, or a default config (``None``
        when the config has required keys and none was given: its methods are then not called)."""
        import pydantic

        if config is None:
            return None
        for candidate in (given, self.instance):
            if candidate is not None and not (config is not self.cls and isinstance(candidate, self.cls)):
                if isinstance(candidate, config):
                    return candidate
                self.problem(f"the config given is a {type(candidate).__name__}, not a {config.__name__}")
                return None
        try:
            return config()
        except pydantic.ValidationError as exc:
            wrong = [e for e in exc.errors() if e.get("type") != "missing"]
            if wrong:
                from shoal.config import first_error

                self.problem(f"its default config is invalid: {first_error(exc)}; fix the field's default")
            return None
        except Exception as exc:  # noqa: BLE001
            self.problem(f"a default config cannot be made ({exc.__class__.__name__}: {one_line(exc, 160)})")
            return None


_FAILED = object()


def _config_base(group):
    if group == "shoal.models":
        from shoal.vehicles.base import ModelConfig

        return ModelConfig
    if group == "shoal.controllers":
        from shoal.control.base import ControllerConfig

        return ControllerConfig
    if group == "shoal.strategies":
        from shoal.formation.base import FormationConfig

        return FormationConfig
    return None


def _fleet():
    """A small fleet's state: ``eta``, ``nu`` (each (N, 6)), a little apart, moving, nearly level."""
    import jax.numpy as jnp

    eta = jnp.array([[10.0 * i, 2.0 * i, 10.0, 0.01, -0.02, 0.1 * i] for i in range(N)])
    nu = jnp.array([[0.5, 0.05, 0.01, 0.01, 0.01, 0.02] for _ in range(N)])
    return eta, nu


def _paper_model():
    from shoal.vehicles import MODELS

    model_cls = MODELS["subudhi_sahu_4dof"]
    config = model_cls.Config()
    model = model_cls.from_config(config)
    return model, model.stack_params([config] * N)


# -- per role -------------------------------------------------------------------------------


def _check_path(c: _Checker, path) -> None:
    import jax
    import jax.numpy as jnp

    for t in (0.0, 7.5):
        p = c.call(f"position({t})", path.position, jnp.asarray(t))
        if p is not _FAILED and not c.array(f"position({t})", p, (3,)):
            return
    if p is _FAILED:
        return
    p = c.call("jax.jit(position)(1.0)", jax.jit(path.position), jnp.asarray(1.0))
    if p is not _FAILED:
        c.array("jax.jit(position)(1.0)", p, (3,))
    p = c.call("jax.vmap(position) over 4 times", jax.vmap(path.position), jnp.linspace(0.0, 3.0, 4))
    if p is not _FAILED:
        c.array("jax.vmap(position) over 4 times", p, (4, 3))
    v = c.call("jax.jvp(position) (the velocity)", lambda t: jax.jvp(path.position, (t,), (jnp.ones_like(t),))[1], jnp.asarray(1.0))
    if v is not _FAILED:
        c.array("jax.jvp(position) (the velocity)", v, (3,))
    chi = c.call("course(1.0)", path.course, jnp.asarray(1.0))
    if chi is not _FAILED:
        c.array("course(1.0)", chi, ())


def _check_environment(c: _Checker, env) -> None:
    eta, _ = _fleet()
    bound = c.call(f"bind({N}, 10.0)", env.bind, N, 10.0)
    if bound is _FAILED:
        return
    for t in (0.0, 5.0):
        v = c.call(f"current({t}, eta)", bound.current, t, eta)
        if v is _FAILED:
            return
        if v is None:
            if env.has_current:
                c.problem(f"current({t}, eta) returned None, but the environment defines current (has_current)")
        elif not c.array(f"current({t}, eta)", v, (N, 3)):
            return


def _check_force(c: _Checker, force) -> None:
    from shoal.kinematics import Kinematics

    if not isinstance(getattr(type(force), "couples_vehicles", None), bool):
        c.problem("class attribute `couples_vehicles` must be True or False")
    if "enabled" not in type(force).model_fields:
        c.problem("the config has no `enabled` field")
    eta, nu = _fleet()
    f = c.call("force(0.0, eta, nu, kin)", force.force, 0.0, eta, nu, Kinematics())
    if f is not _FAILED:
        c.array("force(0.0, eta, nu, kin)", f, (N, 6))


def _check_geometry(c: _Checker, geometry) -> None:
    slots = c.call("slots()", geometry.slots)
    if slots is _FAILED:
        return
    if slots is not None and (not isinstance(slots, int) or slots < 1):
        c.problem(f"slots() returned {slots!r}, expected None or a count >= 1")
        return
    n = N if slots is None else slots
    offsets = c.call(f"layout({n})", geometry.layout, n)
    if offsets is not _FAILED:
        c.array(f"layout({n})", offsets, (n, 3))


def _check_model(c: _Checker, cls, config) -> None:
    import jax.numpy as jnp

    from shoal.actuators import ACTUATORS

    dofs = getattr(cls, "active_dofs", None)
    if not (isinstance(dofs, tuple) and dofs and all(isinstance(i, int) and 0 <= i < 6 for i in dofs) and len(set(dofs)) == len(dofs)):
        c.problem(f"`active_dofs` must be a tuple of distinct DOF indices 0..5, got {dofs!r}")
    actuator = getattr(cls, "default_actuator", None)
    try:
        known = isinstance(actuator, str) and actuator in ACTUATORS
    except ShoalError as exc:
        known = False
        c.problem(f"`default_actuator` {actuator!r}: {exc}")
    else:
        if not known:
            c.problem(f"`default_actuator` {actuator!r} is not an actuator set (known: {', '.join(ACTUATORS.names())})")
    model = c.call("from_config(Config())", cls.from_config, config)
    if model is _FAILED:
        return
    params = c.call(f"stack_params([config] * {N})", model.stack_params, [config] * N)
    if params is _FAILED:
        return
    eta, nu = _fleet()
    tau = jnp.full((N, 6), 5.0)
    out = c.call("nu_dot(eta, nu, tau, params)", model.nu_dot, eta, nu, tau, params)
    if out is not _FAILED:
        c.array("nu_dot(eta, nu, tau, params)", out, (N, 6))
    out = c.call("nu_dot(eta, nu, tau, params, nu_current)", model.nu_dot, eta, nu, tau, params, nu_current=0.1 * nu)
    if out is not _FAILED:
        c.array("nu_dot(eta, nu, tau, params, nu_current)", out, (N, 6))
    if type(model).inertia_diag is not _base_attr(c, "inertia_diag"):
        m = c.call("inertia_diag(params)", model.inertia_diag, params)
        if m is not _FAILED:
            c.array("inertia_diag(params)", m, (N, 6))
    names = getattr(model, "param_names", None)
    if names is not None and hasattr(model, "inverse_dynamics"):
        theta = c.call("theta(params)", model.theta, params) if hasattr(model, "theta") else _FAILED
        if theta is not _FAILED and c.array("theta(params)", theta, (N, len(names))):
            f = c.call("inverse_dynamics(eta, nu, nu, 0, theta)", model.inverse_dynamics, eta, nu, nu, jnp.zeros_like(nu), theta)
            if f is not _FAILED:
                c.array("inverse_dynamics(eta, nu, nu, 0, theta)", f, (N, 6))


def _base_attr(c: _Checker, name):
    return getattr(c.reg.base, name, None)


def _check_controller(c: _Checker, cls, config) -> None:
    import jax.numpy as jnp

    from shoal.actuators import ACTUATORS
    from shoal.control.base import ControlOutput
    from shoal.kinematics import Kinematics
    from shoal.vehicles import MODELS

    keys = getattr(cls, "vehicle_keys", None)
    if not (isinstance(keys, dict) and all(isinstance(k, str) and isinstance(v, str) and v for k, v in keys.items())):
        c.problem(f"`vehicle_keys` must map each key to its description, got {keys!r}")
    output = getattr(cls, "output", None)
    if not isinstance(output, str):
        c.problem(f"`output` must be \"force\" or an actuator set's demand, got {output!r}")
        return
    demands = {a.demand for a in ACTUATORS.values()}
    if output not in demands:
        c.problem(f"`output` {output!r} is taken by no actuator set (demands: {', '.join(sorted(demands))})")
    # the plant: the paper's model for a force, else a model whose own actuators take the output
    candidates = ["subudhi_sahu_4dof"] + [n for n, m in MODELS.items() if n != "subudhi_sahu_4dof"]
    if output != "force":
        candidates = [n for n in candidates if ACTUATORS[MODELS[n].default_actuator].demand == output] or candidates
    errors = []
    for name in candidates:
        model_cls = MODELS[name]
        mconfig = model_cls.Config()
        model = model_cls.from_config(mconfig)
        try:
            controller = cls.from_config(config, model)
            break
        except Exception as exc:  # noqa: BLE001
            errors.append(f"{name}: {exc.__class__.__name__}: {one_line(exc, 120)}")
    else:
        c.problem(f"from_config(Config(), model) fits no built-in vehicle model ({'; '.join(errors[:2])})")
        return
    params = model.stack_params([mconfig] * N)
    state = c.call(f"init_state(params, {N}, [{{}}] * {N})", controller.init_state, params, N, [{}] * N)
    if state is _FAILED:
        return
    eta, nu = _fleet()
    ref = (eta + 0.5, jnp.full((N, 6), 0.1), jnp.zeros((N, 6)))
    extra = {"params": params} if getattr(cls, "uses_plant_params", False) else {}
    out = c.call("control(eta, nu, state, ref, kin)", controller.control, eta, nu, state, ref, Kinematics(), **extra)
    if out is _FAILED:
        return
    if not isinstance(out, ControlOutput):
        c.problem(f"control(...) returned {type(out).__name__}, expected shoal.control.ControlOutput(tau, state_dot, signals)")
        return
    if output == "force":
        c.array("control(...).tau", out.tau, (N, 6))
    elif _np(out.tau).ndim != 2 or _np(out.tau).shape[0] != N:
        c.problem(f"control(...).tau has shape {_np(out.tau).shape}, expected ({N}, k) commands")
    if state is None:
        if out.state_dot is not None:
            c.problem("control(...).state_dot is not None, but init_state returned None (no state)")
    else:
        c.same_tree("control(...).state_dot", out.state_dot, state)
    if not isinstance(out.signals, dict):
        c.problem(f"control(...).signals must be a dict, got {type(out.signals).__name__}")
    declared = c.call("variables()", controller.variables)
    if declared is not _FAILED and not isinstance(declared, dict):
        c.problem(f"variables() must return a dict, got {type(declared).__name__}")
    elif declared is not _FAILED and isinstance(out.signals, dict):
        missing = sorted(set(out.signals) - set(declared))
        if missing:
            c.problem(f"control(...).signals {', '.join(missing)} not declared in variables()")
    consts = c.call("constants(params)", controller.constants, params)
    if consts is not _FAILED and not isinstance(consts, dict):
        c.problem(f"constants(params) must return a dict, got {type(consts).__name__}")


def _check_strategy(c: _Checker, cls, config) -> None:
    import jax.numpy as jnp
    import numpy as np

    from shoal.formation.base import StrategyContext
    from shoal.formation.strategies import PathFrame
    from shoal.paths import PATHS

    frame = PathFrame(path=PATHS["circle"](), heading="tangent", heading_value=0.0)
    offsets = np.array([[0.0, 10.0 * (i - 1), 0.0] for i in range(N)])
    strategy = c.call("from_config(Config(), frame, offsets)", cls.from_config, config, frame, offsets)
    if strategy is _FAILED:
        return
    eta, nu = _fleet()
    x = {"eta": eta, "nu": nu, "effort": jnp.zeros(N)}
    own = c.call("init_state(eta0)", strategy.init_state, eta)
    if own is _FAILED:
        return
    if own is not None:
        x["formation"] = own
    plan = c.call("plan(1.0)", strategy.plan, jnp.asarray(1.0))
    if plan is _FAILED:
        return
    eta_dot = jnp.full((N, 6), 0.1)
    ctx = StrategyContext(jnp.asarray(1.0), x, lambda ref: jnp.zeros((N, 6)), plan, eta_dot)
    out = c.call("references(ctx)", strategy.references, ctx)
    if out is _FAILED:
        return
    try:
        (eta_r, eta_r_dot, eta_r_ddot), state_dot = out
    except (TypeError, ValueError):
        c.problem("references(...) must return ((eta_r, eta_r_dot, eta_r_ddot), state_dot)")
        return
    for what, a in (("eta_r", eta_r), ("eta_r_dot", eta_r_dot), ("eta_r_ddot", eta_r_ddot)):
        c.array(f"references(...) {what}", a, (N, 6))
    if own is None and state_dot is not None:
        c.problem("references(...) state_dot is not None, but init_state returned None (no state)")
    elif own is not None:
        c.same_tree("references(...) state_dot", state_dot, own)
    senders = c.call("message_senders()", strategy.message_senders)
    if senders is not _FAILED and senders is not None:
        s = np.asarray(senders)
        if s.ndim != 2 or s.shape[0] != N or not np.issubdtype(s.dtype, np.integer) or s.min() < -1 or s.max() >= N:
            c.problem(f"message_senders() must be ({N}, K) vehicle indices (-1: none), got {s.dtype} {s.shape}")
    pairs = c.call("neighbour_pairs()", strategy.neighbour_pairs)
    if pairs is not _FAILED:
        try:
            ok = all(len(p) == 2 and all(0 <= int(i) < N for i in p) for p in pairs)
        except TypeError:
            ok = False
        if not ok:
            c.problem(f"neighbour_pairs() must be pairs (i, j) of vehicle indices, got {pairs!r}")


def _check_sensor(c: _Checker, sensor) -> None:
    from shoal.kinematics import Kinematics

    period = c.call("period", lambda: sensor.period)
    if period is _FAILED:
        return
    if period is not None and not (isinstance(period, (int, float)) and period > 0):
        c.problem(f"period must be None or a positive number of seconds, got {period!r}")
        return
    if period is None:
        return  # the closed loop then reads the true state and calls nothing else
    model, _ = _paper_model()
    bound = c.call(f"bind(model, {N})", sensor.bind, model, N)
    if bound is _FAILED:
        return
    eta, nu = _fleet()
    kin = Kinematics()
    state = c.call("init_state(eta0, nu0, seed=0)", bound.init_state, eta, nu, 0)
    if state is _FAILED:
        return
    after = c.call("sample(0, 0.0, state, eta, nu, kin)", bound.sample, 0, 0.0, state, eta, nu, kin)
    if after is not _FAILED:
        c.same_tree("sample(...)", after, state)
    seen = c.call("seen(state, eta, nu, kin)", bound.seen, state, eta, nu, kin)
    if seen is not _FAILED:
        try:
            eta_s, nu_s = seen
        except (TypeError, ValueError):
            c.problem("seen(...) must return (eta, nu)")
        else:
            c.array("seen(...) eta", eta_s, (N, 6))
            c.array("seen(...) nu", nu_s, (N, 6))
    _logged(c, bound, "logged(state)", lambda: bound.logged(state))


def _logged(c: _Checker, bound, what, logged) -> None:
    declared = c.call("variables()", bound.variables)
    got = c.call(what, logged)
    if declared is _FAILED or got is _FAILED:
        return
    if not isinstance(declared, dict) or not isinstance(got, dict):
        c.problem(f"variables() and {what} must return dicts")
    elif set(got) != set(declared):
        c.problem(f"{what} gives {sorted(got)} but variables() declares {sorted(declared)}")
    consts = c.call("constants()", bound.constants)
    if consts is not _FAILED and not isinstance(consts, dict):
        c.problem(f"constants() must return a dict, got {type(consts).__name__}")


def _check_link(c: _Checker, link) -> None:
    import jax.numpy as jnp
    import numpy as np

    from shoal.communication.base import Neighbours

    period = c.call("message_period", lambda: link.message_period)
    if period is _FAILED:
        return
    if period is not None and not (isinstance(period, (int, float)) and period > 0):
        c.problem(f"message_period must be None or a positive number of seconds, got {period!r}")
        return
    if period is None:
        return  # perfect knowledge: the strategies read the fleet's state, nothing else is called
    senders = np.array([[-1], [0], [1]])  # a chain: vehicle i listens to i - 1
    bound = c.call("bind(senders, n)", link.bind, senders, N)
    if bound is _FAILED:
        return
    delay = getattr(bound, "delay", None)
    if not (isinstance(delay, (int, float)) and delay >= 0):
        c.problem(f"the bound link's `delay` must be a number of seconds >= 0, got {delay!r}")
    if getattr(bound, "message_period", None) != period:
        c.problem("the bound link's message_period differs from the config's")
    eta, nu = _fleet()
    p = eta[:, :3]
    state = c.call("init_state(eta, eta_dot, position, seed=0)", bound.init_state, eta, nu, p, 0)
    if state is _FAILED:
        return
    sent = c.call("send(0, 0.0, state, eta, eta_dot, position)", bound.send, 0, 0.0, state, eta, nu, p)
    if sent is _FAILED:
        return
    c.same_tree("send(...)", sent, state)
    got = c.call("deliver(0, state, position)", bound.deliver, 0, sent, p)
    if got is _FAILED:
        return
    c.same_tree("deliver(...)", got, state)
    out = c.call("neighbours(t, state)", bound.neighbours, jnp.asarray(1.0), got)
    if out is _FAILED:
        return
    if not isinstance(out, Neighbours):
        c.problem(f"neighbours(...) returned {type(out).__name__}, expected shoal.communication.base.Neighbours")
        return
    k = senders.shape[1]
    c.array("neighbours(...).eta", out.eta, (N, k, 6))
    c.array("neighbours(...).eta_dot", out.eta_dot, (N, k, 6))
    c.array("neighbours(...).age", out.age, (N, k))
    c.array("neighbours(...).valid", out.valid, (N, k))
    _logged(c, bound, "logged(t, state)", lambda: bound.logged(jnp.asarray(1.0), got))


def _check_actuator(c: _Checker, actuator) -> None:
    import jax.numpy as jnp

    from shoal.vehicles import MODELS

    cls = type(actuator)
    demand = getattr(cls, "demand", None)
    if not isinstance(demand, str):
        c.problem(f"class attribute `demand` must be \"force\" or a command vector's name, got {demand!r}")
        return
    owner = next((n for n, m in MODELS.items() if m.default_actuator == cls.name), "subudhi_sahu_4dof")
    model_cls = MODELS[owner]
    mconfig = model_cls.Config()
    model = model_cls.from_config(mconfig)
    params = model.stack_params([mconfig] * N)
    bound = c.call(f"bind(model, params, {N})", actuator.bind, model, params, N)
    if bound is _FAILED:
        return
    state = c.call(f"init_state({N})", bound.init_state, N)
    if state is _FAILED:
        return
    if demand == "force":
        command = jnp.full((N, 6), 5.0)
    elif getattr(cls, "demand_labels", None):
        command = jnp.zeros((N, len(cls.demand_labels)))
    else:
        return  # a command vector of unknown length: deliver is not called here
    eta, nu = _fleet()
    out = c.call("deliver(t, state, demand, eta, nu, None)", bound.deliver, 0.0, state, command, eta, nu, None)
    if out is _FAILED:
        return
    try:
        tau, state_dot, signals = out
    except (TypeError, ValueError):
        c.problem("deliver(...) must return (tau, state_dot, signals)")
        return
    c.array("deliver(...) tau", tau, (N, 6))
    if state is None and state_dot is not None:
        c.problem("deliver(...) state_dot is not None, but init_state returned None (no state)")
    elif state is not None:
        c.same_tree("deliver(...) state_dot", state_dot, state)
    if not isinstance(signals, dict):
        c.problem(f"deliver(...) signals must be a dict, got {type(signals).__name__}")
        return
    declared = c.call("variables()", bound.variables)
    if declared is not _FAILED and isinstance(declared, dict) and set(signals) - set(declared):
        c.problem(f"deliver(...) signals {', '.join(sorted(set(signals) - set(declared)))} not declared in variables()")


def _check_solver(c: _Checker, cls) -> None:
    if not isinstance(getattr(cls, "adaptive", None), bool):
        c.problem("class attribute `adaptive` must be True or False")
    if not isinstance(getattr(cls, "remedy", ""), str):
        c.problem("class attribute `remedy` must be a string")
    poly = getattr(cls, "stability_polynomial", None)
    if poly is not None and not (isinstance(poly, tuple) and all(isinstance(x, (int, float)) for x in poly)):
        c.problem(f"`stability_polynomial` must be None or a tuple of coefficients, got {poly!r}")


_BEHAVIOUR = {
    "shoal.paths": _check_path,
    "shoal.environments": _check_environment,
    "shoal.forces": _check_force,
    "shoal.geometries": _check_geometry,
    "shoal.sensors": _check_sensor,
    "shoal.links": _check_link,
    "shoal.actuators": _check_actuator,
}
_WITH_CONFIG = {"shoal.models": _check_model, "shoal.controllers": _check_controller, "shoal.strategies": _check_strategy}


def check_component(component_or_class, role=None, *, config=None) -> type:
    """Check a component class (or an instance of one) against its role's contract.

    Args:
        component_or_class: the class, or an instance (a config whose values to exercise).
        role: the role, when the class's base does not say it: a registry, its entry-point
            group (``"shoal.paths"``), the group's last part (``"paths"``) or the registry's
            role (``"path"``).
        config: the config to call the methods with, for a component whose config has keys
            without a default (a controller's ``Config(...)``; for a path, an environment and
            the other roles whose components are configs, pass the instance itself). Without
            one, such a component's methods are not called (its class is still checked).

    Returns:
        The class, when it keeps the contract.

    Raises:
        ContractError: one line listing every problem found (also in its ``problems``).
    """
    instance = None if isinstance(component_or_class, type) else component_or_class
    cls = component_or_class if instance is None else type(component_or_class)
    reg = _registry_for(cls, role)
    checker = _Checker(cls, instance, reg)
    checker.structure()
    usable = (reg.base is None or issubclass(cls, reg.base)) and not getattr(cls, "__abstractmethods__", None)
    if reg.group == "shoal.solvers":
        _check_solver(checker, cls)
    else:
        config = checker.sample_config(checker.config_class(), config)
        if usable and config is not None:
            if reg.group in _WITH_CONFIG:
                _WITH_CONFIG[reg.group](checker, cls, config)
            elif reg.group in _BEHAVIOUR:
                _BEHAVIOUR[reg.group](checker, config)
    if checker.problems:
        problems = [one_line(p, 300) for p in checker.problems]
        listed = "; ".join(f"({i}) {p}" for i, p in enumerate(problems, 1))
        count = f"{len(problems)} problem{'s' if len(problems) > 1 else ''}"
        message = (
            f"{reg.role} '{getattr(cls, 'name', '?')}' ({cls.__module__}.{cls.__qualname__}) breaks its contract, "
            f"{count}: {listed}; fix each (README, 'Extending Shoal')"
        )
        raise ContractError(one_line(message, 4000), problems)
    return cls


__all__ = ["ContractError", "check_component"]
