"""One registry implementation for every kind of component.

Each role (vehicle model, controller, actuator set, sensor model, link model, formation
strategy, formation geometry, path, external force, environment, solver) has one
:class:`Registry` that maps the name a scenario file uses (``[model] name =
"subudhi_sahu_4dof"``) to the component's class. A component registers itself with the role's
decorator::

    from shoal.vehicles import MODELS

    @MODELS.register
    class MyAUV(VehicleModel):
        name = "my_auv"
        ...

and the scenario schema (:mod:`shoal.scenario.schema`) is rebuilt from the registries,
so the new name is accepted everywhere (``shoal validate``, ``shoal run``, ``shoal new``)
with no other edit. Third-party packages register through Python entry points: a
package that declares, in its ``pyproject.toml``,

.. code-block:: toml

    [project.entry-points."shoal.models"]
    my_auv = "my_package.my_auv:MyAUV"

offers the name ``my_auv`` (groups: :data:`GROUPS`). Entry points are read lazily and one by
one:

* :meth:`Registry.names` (and iterating, ``len``) lists the entry points' names without
  importing them;
* :meth:`Registry.get`, ``registry[name]`` and ``name in registry`` import the one entry point
  named, and only for a name that is not already registered (a built-in name is never looked
  up among the entry points, and a plugin cannot replace a built-in component);
* :meth:`Registry.items` and :meth:`Registry.values` (the classes themselves: what the
  scenario schema is built from) import every entry point of the registry's group.

A plugin that cannot be used (its module fails to import, its object is not a class of the
role's base, its name is not an identifier, two packages declare the name) is never an error
by itself: it is left out of ``items()``, ``values()`` and (once tried) ``names()``, and a
scenario that names it gets one :class:`~shoal.errors.ScenarioError` line naming the entry
point, its package, the cause and what to do, from ``get`` and from ``in`` alike (so the
loader reports it where it would report an unknown name).

The entry point's name is the component's name: the name a scenario writes. A class whose
own ``name`` differs is registered under the entry point's name only (the class's ``name``
is not an alias): as a subclass whose ``name`` and name key (the ``Literal`` field that
holds the class's name: ``[path] type``, ``[model] name``, ``[formation] strategy``) say the
entry point's name. A module that also registers its class with the decorator adds that
name itself.

Every lookup of an unknown name answers with :func:`shoal.errors.unknown_message`, the one
"unknown X (did you mean ...)" message. :func:`reset_entry_points` forgets what every
registry read from the entry points (for tests that install a plugin for a while).
"""

from __future__ import annotations

import typing
import weakref
from collections.abc import Iterator

from shoal.errors import ScenarioError, did_you_mean, one_line, unknown_message

#: Bumped by every registration; the scenario schema is rebuilt when it changes.
_generation = 0

#: Every registry made, so :func:`reset_entry_points` reaches them all.
_REGISTRIES: weakref.WeakSet = weakref.WeakSet()


def generation() -> int:
    """A counter that changes whenever any registry gains or loses a component."""
    return _generation


def _bump() -> None:
    global _generation
    _generation += 1


def _distribution(ep) -> str:
    """``"package 'name' 1.0"`` of an entry point, as far as its metadata says."""
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "an unknown package"
    try:
        name = dist.metadata["Name"] or getattr(dist, "name", None)
    except Exception:  # noqa: BLE001  (broken metadata must not hide the real problem)
        name = None
    version = getattr(dist, "version", None)
    return f"package '{name or '?'}'" + (f" {version}" if version else "")


def _package_name(ep) -> str | None:
    dist = getattr(ep, "dist", None)
    try:
        return None if dist is None else (dist.metadata["Name"] or None)
    except Exception:  # noqa: BLE001
        return None


def _renamed(cls: type, name: str) -> type:
    """``cls`` as a component called ``name``: a subclass whose ``name`` and name key say ``name``.

    The name key is every field (of ``cls`` itself when it is a config, and of its ``Config``)
    declared ``Literal[cls.name]``: it becomes ``Literal[name]`` with ``name`` as its default.
    """
    import pydantic
    from pydantic import Field

    old = getattr(cls, "name", None)

    def retagged(config: type) -> type:
        if not (isinstance(config, type) and issubclass(config, pydantic.BaseModel)):
            return config
        fields = {}
        for key, f in config.model_fields.items():
            if typing.get_origin(f.annotation) is typing.Literal and typing.get_args(f.annotation) == (old,):
                fields[key] = (typing.Literal[name], Field(name, description=f.description))
        if not fields:
            return config
        return pydantic.create_model(
            config.__name__, __base__=config, __module__=config.__module__, __doc__=config.__doc__, **fields
        )

    new = retagged(cls)
    if new is cls:
        new = type(cls)(cls.__name__, (cls,), {"__module__": cls.__module__, "__doc__": cls.__doc__})
    new.__qualname__ = cls.__qualname__
    new.name = name
    if "Config" in dir(cls) and getattr(cls, "Config", None) is not None:
        new.Config = retagged(cls.Config)
    return new


class Registry:
    """Names (as written in scenario files) of the components of one role.

    Args:
        role: what the components are, for messages ("vehicle model").
        group: the entry-point group third-party packages register under.
        base: the abstract class every component of the role derives from (checked on
            registration), or ``None``.
        default: the name a scenario gets when its table leaves the component out (declared
            here, beside the role, so that the scenario schema names no component itself).
    """

    def __init__(self, role: str, group: str, base: type | None = None, default: str | None = None):
        self.role = role
        self.group = group
        self.base = base
        self.default = default
        self._items: dict[str, type] = {}
        self._entry_points: dict | None = None  # name -> EntryPoint, read once from the metadata
        self._broken: dict[str, str] = {}  # name -> the one-line error of a plugin that cannot be used
        self._from_entry_points: set[str] = set()  # names registered by loading an entry point
        _REGISTRIES.add(self)

    def register(self, cls: type | None = None, *, name: str | None = None):
        """Register ``cls`` under ``name`` (default ``cls.name``); usable as a decorator.

        Registering a second class under a taken name is an error (a plugin cannot
        silently replace a built-in component); registering the same class again is a
        no-op.
        """

        def add(c):
            key = name if name is not None else getattr(c, "name", None)
            if not isinstance(key, str) or not key.isidentifier():
                raise TypeError(f"{self.role} {c!r}: needs a class attribute `name` that is an identifier, got {key!r}")
            if self.base is not None and not (isinstance(c, type) and issubclass(c, self.base)):
                raise TypeError(f"{self.role} '{key}': {c!r} does not derive from {self.base.__qualname__}")
            if key in self._items and self._items[key] is not c:
                raise ValueError(f"{self.role} '{key}' is already registered ({self._items[key].__qualname__})")
            self._items[key] = c
            self._broken.pop(key, None)
            _bump()
            return c

        return add if cls is None else add(cls)

    def unregister(self, name: str) -> None:
        """Remove ``name`` (for tests that register a component temporarily)."""
        self._items.pop(name, None)
        _bump()

    # -- entry points ------------------------------------------------------------------

    def _discovered(self) -> dict:
        """``{name: EntryPoint}`` of the group, read from the installed metadata once (no import)."""
        if self._entry_points is None:
            from importlib import metadata

            found: dict = {}
            for ep in metadata.entry_points(group=self.group):
                found.setdefault(ep.name, []).append(ep)
            self._entry_points = {}
            for ep_name, eps in found.items():
                packages = sorted({_package_name(e) or "?" for e in eps})
                if len(packages) > 1:
                    self._broken[ep_name] = one_line(
                        f"{self.role} '{ep_name}': packages {' and '.join(repr(p) for p in packages)} both declare it "
                        f"(entry point group {self.group}); uninstall one of them"
                    )
                self._entry_points[ep_name] = eps[0]
        return self._entry_points

    def _pending(self, name) -> bool:
        """Whether ``name`` is an entry point not tried yet (and not shadowed by a registered name)."""
        return name not in self._items and name not in self._broken and name in self._discovered()

    def _fail(self, ep, cause: str, remedy: str | None = None) -> None:
        package = _distribution(ep)
        pip = _package_name(ep)
        remedy = remedy or (
            f"fix or reinstall {package}" + (f", or uninstall it (pip uninstall {pip})" if pip else "")
        )
        self._broken[ep.name] = one_line(
            f"{self.role} '{ep.name}': the plugin entry point {ep.name} = {ep.value} (group {self.group}, "
            f"{package}) cannot be used: {cause}; {remedy}, or choose another {self.role}"
        )

    def _load(self, name: str) -> None:
        """Import the entry point ``name`` and register its class, or record why it cannot be used."""
        ep = self._discovered()[name]
        if not name.isidentifier():
            self._fail(ep, "its name is not an identifier", f"rename the entry point (letters, digits, _) in {_distribution(ep)}")
            return
        try:
            obj = ep.load()
        except Exception as exc:  # noqa: BLE001  (a broken plugin must not break Shoal)
            self._fail(ep, f"importing it raised {exc.__class__.__name__}: {exc}")
            return
        if self.base is not None and not (isinstance(obj, type) and issubclass(obj, self.base)):
            what = f"the class {obj.__module__}.{obj.__qualname__}" if isinstance(obj, type) else f"{type(obj).__name__} {obj!r}"
            self._fail(ep, f"{what} is not a subclass of {self.base.__module__}.{self.base.__qualname__}")
            return
        if name in self._items:  # importing the module registered it under this name (the decorator)
            if self._items[name] is not obj:
                self._fail(ep, f"its module registered another class as '{name}'")
            return
        cls = obj if getattr(obj, "name", None) == name else _renamed(obj, name)
        try:
            self.register(cls, name=name)
        except (TypeError, ValueError) as exc:
            self._fail(ep, str(exc))
            return
        self._from_entry_points.add(name)

    def _load_all(self) -> None:
        for name in list(self._discovered()):
            if self._pending(name):
                self._load(name)

    def reset_entry_points(self) -> None:
        """Forget the entry points read so far and unregister the components loaded from them."""
        for name in self._from_entry_points:
            self._items.pop(name, None)
        self._from_entry_points.clear()
        self._entry_points = None
        self._broken.clear()
        _bump()

    # -- lookups -----------------------------------------------------------------------

    def names(self) -> list[str]:
        """Names a scenario may write: the registered ones (built-ins first), then the entry
        points' (not imported), less those whose plugin is known not to work."""
        return list(self._items) + [n for n in self._discovered() if n not in self._items and n not in self._broken]

    def get(self, name) -> type:
        """The class registered as ``name``; :class:`ScenarioError` with "did you mean" otherwise
        (or saying why the plugin of that name cannot be used)."""
        try:
            return self._items[name]
        except TypeError:  # an unhashable value is no name
            raise ScenarioError(unknown_message(self.role, name, self.names())) from None
        except KeyError:
            pass
        if self._pending(name):
            self._load(name)
            if name in self._items:
                return self._items[name]
        if name in self._broken:
            raise ScenarioError(self._broken[name])
        raise ScenarioError(unknown_message(self.role, name, self.names()))

    __getitem__ = get

    def items(self):
        """``(name, class)`` of every usable component, the entry points' imported."""
        self._load_all()
        return list(self._items.items())

    def values(self):
        """Every usable component's class, the entry points' imported."""
        self._load_all()
        return list(self._items.values())

    def __contains__(self, name) -> bool:
        """Whether a scenario may use ``name``; a plugin that cannot be used raises its error."""
        try:
            if name in self._items:
                return True
        except TypeError:  # an unhashable value (a list where a name belongs) is no name
            return False
        if not isinstance(name, str) or name not in self._discovered():
            return False
        self.get(name)  # imports it, or raises why it cannot be used
        return True

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())

    def __repr__(self) -> str:
        return f"Registry({self.role!r}: {', '.join(self._items)})"


def registries() -> dict[str, Registry]:
    """Every role's registry, ``{entry-point group: registry}``, in the order of :data:`GROUPS`."""
    import importlib

    for module in _REGISTRY_MODULES:
        importlib.import_module(module)
    found = {r.group: r for r in list(_REGISTRIES) if r.group in GROUPS}
    return {g: found[g] for g in GROUPS if g in found}


#: Every role's entry-point group, and the module that defines its registry.
GROUPS = (
    "shoal.models",
    "shoal.controllers",
    "shoal.actuators",
    "shoal.sensors",
    "shoal.links",
    "shoal.strategies",
    "shoal.geometries",
    "shoal.paths",
    "shoal.forces",
    "shoal.environments",
    "shoal.solvers",
)
_REGISTRY_MODULES = (
    "shoal.vehicles",
    "shoal.control",
    "shoal.actuators",
    "shoal.sensing",
    "shoal.communication",
    "shoal.formation",
    "shoal.paths",
    "shoal.forces",
    "shoal.environment",
    "shoal.sim.solvers",
)


def reset_entry_points() -> None:
    """Make every registry forget its entry points (read again, lazily, on the next lookup)."""
    for reg in list(_REGISTRIES):
        reg.reset_entry_points()


__all__ = ["GROUPS", "Registry", "did_you_mean", "generation", "registries", "reset_entry_points", "unknown_message"]
