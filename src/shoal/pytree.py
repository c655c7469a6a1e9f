"""Components as pytrees: their numbers are leaves, their structure is static.

Every component Shoal builds (a vehicle model and its parameters, a controller and its gains, a
formation strategy and its slots, a path, a current, the actuators, the sensors, the links, and
the closed loop that holds them) is a frozen dataclass or a frozen pydantic model defined in
``shoal``. This module makes each of them a JAX pytree without a line in the component itself:

* its **leaves** are the numbers it holds: every float (a Python ``float``, a NumPy float array
  or scalar, a JAX array) in its attributes, at any depth of tuples, lists and dicts, and inside
  the components it holds;
* its **structure** (the pytree's static part) is everything else: names, flags, counts and other
  integers, strings, functions, integer arrays (a graph's edges), ``None``.

So ``jax.jit``, ``jax.vmap`` and ``jax.grad`` take a built closed loop as an argument: one
program is compiled per structure, and runs that differ only in their numbers (a gain, a path's
radius, a current's speed, a formation offset) share it and batch under ``jax.vmap``.

A component class may adjust the rule with two class attributes:

* ``__static_fields__``: names of attributes kept static even when they hold floats (a number
  that decides the program's shape, such as a count stored as a float);
* ``__data_fields__``: names of attributes that are leaves even when they hold integers (a seed
  consumed when the component was built: runs with other seeds then share one program).
  ``seed`` is one by default.

A number used in Python control flow inside a traced method (``if self.omega == 0``) cannot be a
leaf; such a component computes the flag when it is built, where the number is concrete (a
static boolean attribute), and writes the number's use with ``jnp.where``.

How an attribute is classified is decided once per object, from its values when it is first
flattened, and carried by the objects JAX rebuilds from it (JAX rebuilds pytrees with stand-ins
for the leaves, whatever their type, so the rule must not look at the values again).
"""

from __future__ import annotations

import dataclasses
import hashlib
import threading
import weakref

import jax
import numpy as np

#: Attribute names that are leaves even when they hold integers (see the module docstring).
DEFAULT_DATA_FIELDS = frozenset({"seed"})

_REGISTERED: set = set()
_LOCK = threading.Lock()
_MEMO: dict = {}  # id(obj) -> (weakref to obj, classification), see _classification


# -- the fingerprint of a static value ------------------------------------------------------------


def fingerprint(obj, _memo=None):
    """A hashable structural fingerprint of ``obj``: equal only if known equal.

    Walks dataclasses, pydantic models, plain objects' attributes, containers, arrays (dtype,
    shape and a hash of the bytes) and numbers (``float.hex``, so -0.0 and 0.0 differ); anything
    it cannot look inside (a function, a C object) is keyed by its identity, so two values are
    equal only when every part is known equal.
    """
    memo = {} if _memo is None else _memo
    if obj is None or isinstance(obj, bool | str | bytes):
        return (type(obj), obj)
    if isinstance(obj, int):
        return (int, obj)
    if isinstance(obj, float):
        return (float, obj.hex())
    if isinstance(obj, np.generic):
        return fingerprint(obj.item(), memo)
    if isinstance(obj, np.ndarray | jax.Array):
        a = np.asarray(obj)
        return ("array", a.dtype.str, a.shape, hashlib.sha1(np.ascontiguousarray(a).tobytes()).hexdigest())
    key = id(obj)
    if key in memo:  # a shared (or cyclic) part: fingerprinted once
        return ("seen", memo[key])
    memo[key] = len(memo)
    if isinstance(obj, list | tuple):
        return (type(obj), tuple(fingerprint(v, memo) for v in obj))
    if isinstance(obj, dict):
        return (type(obj), tuple((fingerprint(k, memo), fingerprint(v, memo)) for k, v in obj.items()))
    if isinstance(obj, frozenset | set):
        return (type(obj), tuple(sorted(repr(fingerprint(v, memo)) for v in obj)))
    if isinstance(obj, type):
        return ("type", obj)
    cls = type(obj)
    if dataclasses.is_dataclass(obj):
        return (cls, tuple((f.name, fingerprint(getattr(obj, f.name), memo)) for f in dataclasses.fields(obj)))
    fields = getattr(cls, "model_fields", None)  # a pydantic model
    if isinstance(fields, dict) and hasattr(obj, "__pydantic_fields_set__"):
        return (cls, tuple((name, fingerprint(getattr(obj, name), memo)) for name in fields))
    state = getattr(obj, "__dict__", None)
    slots = [s for c in cls.__mro__ for s in getattr(c, "__slots__", ())]
    if (state is not None or slots) and not callable(obj):
        items = dict(state or {})
        items.update({s: getattr(obj, s) for s in slots if hasattr(obj, s)})
        return (cls, tuple((k, fingerprint(v, memo)) for k, v in sorted(items.items())))
    return ("opaque", cls, id(obj))  # a function, a C object: equal only to itself


class _Static:
    """A static attribute value in a treedef: compared and hashed by its fingerprint."""

    __slots__ = ("_key", "value")

    def __init__(self, value):
        self.value = value
        self._key = None

    @property
    def key(self):
        if self._key is None:
            self._key = fingerprint(self.value)
        return self._key

    def __eq__(self, other):
        return isinstance(other, _Static) and (self.value is other.value or self.key == other.key)

    def __hash__(self):
        return hash(self.key)

    def __repr__(self):
        return f"static({self.value!r})"


class _Carried:
    """A value a treedef carries that is not structure (a pydantic model's set of fields given
    explicitly): two of them are always equal, so a model built from a file (a few keys set) and
    the same model built from its full dump (every key set) compile to one program."""

    __slots__ = ("value",)

    def __init__(self, value):
        self.value = value

    def __eq__(self, other):
        return isinstance(other, _Carried)

    def __hash__(self):
        return 0

    def __repr__(self):
        return "carried"


# -- what is a component, what is a number --------------------------------------------------------


def is_component(obj) -> bool:
    """Whether ``obj`` is a Shoal component this module makes a pytree: an instance of a
    dataclass or pydantic model defined in a ``shoal`` module."""
    cls = type(obj)
    if not (cls.__module__ == "shoal" or cls.__module__.startswith("shoal.")) and not getattr(
        cls, "__shoal_component__", False
    ):
        return False
    return dataclasses.is_dataclass(obj) or hasattr(obj, "__pydantic_fields_set__")


def _is_number(v) -> bool:
    if isinstance(v, bool):
        return False
    if isinstance(v, float | complex | np.floating | np.complexfloating | jax.Array):
        return True
    if isinstance(v, np.ndarray):
        return v.dtype.kind in "fc"
    return False


def _holds_numbers(v) -> bool:
    """Whether ``v`` holds a number anywhere (so it is a child, not a static value)."""
    if _is_number(v):
        return True
    if is_component(v):
        return True  # a component is always a child: its own rule applies inside it
    if isinstance(v, tuple | list):
        return any(_holds_numbers(x) for x in v)
    if isinstance(v, dict):
        return any(_holds_numbers(x) for x in v.values())
    if v is None or isinstance(v, bool | int | str | bytes | type | np.ndarray | np.generic):
        return False
    if _registered_pytree(v):
        return bool(jax.tree_util.tree_leaves(v))
    return False


def _registered_pytree(v) -> bool:
    """Whether JAX already treats ``v`` as a pytree node (a NamedTuple, a registered dataclass)."""
    try:
        treedef = jax.tree_util.tree_structure(v)
    except Exception:  # noqa: BLE001  (an object JAX cannot look at is not a pytree)
        return False
    return not (treedef.num_nodes == 1 and treedef.num_leaves == 1)


# -- flatten and unflatten ------------------------------------------------------------------------


def _state(obj) -> list:
    """``[(where, name, value)]``: an object's attributes (``where`` "d": its ``__dict__``,
    "p": a pydantic model's private attributes)."""
    items = [("d", k, v) for k, v in vars(obj).items()]
    private = getattr(obj, "__pydantic_private__", None)
    if private:
        items += [("p", k, v) for k, v in private.items()]
    return items


def _classification(obj, items) -> tuple:
    """Which of ``items`` are children (a tuple of booleans), remembered for ``obj``."""
    entry = _MEMO.get(id(obj))
    if entry is not None and entry[0]() is obj and len(entry[1]) == len(items):
        return entry[1]
    cls = type(obj)
    static = getattr(cls, "__static_fields__", ())
    data = DEFAULT_DATA_FIELDS | frozenset(getattr(cls, "__data_fields__", ()))
    kinds = tuple(
        name not in static and (_holds_numbers(value) or (name in data and isinstance(value, int | np.integer)))
        for _, name, value in items
    )
    _remember(obj, kinds)
    return kinds


def _remember(obj, kinds):
    key = id(obj)
    try:
        ref = weakref.ref(obj, lambda _r, key=key: _MEMO.pop(key, None))
    except TypeError:  # an object without weak references: classified from its values each time
        return
    _MEMO[key] = (ref, kinds)


def _flatten(obj):
    items = _state(obj)
    kinds = _classification(obj, items)
    for (_, _, value), child in zip(items, kinds, strict=True):
        if child:
            ensure_registered(value)
    children = tuple(value for (_, _, value), child in zip(items, kinds, strict=True) if child)
    layout = tuple(
        (where, name, None if child else _Static(value))
        for (where, name, value), child in zip(items, kinds, strict=True)
    )
    extra = getattr(obj, "__pydantic_fields_set__", None)
    aux = (layout, None if extra is None else _Carried(frozenset(extra)))
    return children, aux


def _flatten_with_keys(obj):
    children, aux = _flatten(obj)
    names = [name for (_, name, static) in aux[0] if static is None]
    return tuple((jax.tree_util.GetAttrKey(name), child) for name, child in zip(names, children, strict=True)), aux


def _unflatten(cls, aux, children):
    layout, fields_set = aux
    obj = object.__new__(cls)
    values = iter(children)
    state, private, kinds = {}, {}, []
    for where, name, static in layout:
        value = next(values) if static is None else static.value
        kinds.append(static is None)
        (state if where == "d" else private)[name] = value
    if fields_set is not None:  # a pydantic model, rebuilt without validation
        object.__setattr__(obj, "__dict__", state)
        object.__setattr__(obj, "__pydantic_fields_set__", set(fields_set.value))
        object.__setattr__(obj, "__pydantic_extra__", None)
        object.__setattr__(obj, "__pydantic_private__", private or None)
    else:
        for name, value in state.items():
            object.__setattr__(obj, name, value)
    _remember(obj, tuple(kinds))
    return obj


def register(cls):
    """Make ``cls`` (a dataclass or pydantic model) a pytree by the rule of the module docstring."""
    with _LOCK:
        if cls in _REGISTERED:
            return cls
        _REGISTERED.add(cls)
        try:
            jax.tree_util.register_pytree_with_keys(
                cls, _flatten_with_keys, lambda aux, ch, cls=cls: _unflatten(cls, aux, ch), _flatten
            )
        except ValueError:  # already a pytree by its own registration (jax.tree_util.register_dataclass)
            pass
    return cls


def ensure_registered(value):
    """Register every component class found in ``value`` (containers walked) that is not yet a pytree."""
    if is_component(value):
        cls = type(value)
        if cls not in _REGISTERED:
            if _registered_pytree(value):  # registered by the class itself
                _REGISTERED.add(cls)
            else:
                register(cls)
    elif isinstance(value, tuple | list):
        for v in value:
            ensure_registered(v)
    elif isinstance(value, dict):
        for v in value.values():
            ensure_registered(v)


def as_data(tree):
    """``tree`` with every leaf a NumPy float64 array where it was a Python or NumPy number (ints and
    other dtypes kept), so that trees of runs stack into batches."""

    def one(leaf):
        if isinstance(leaf, float | np.floating):
            return np.float64(leaf)
        return leaf

    return jax.tree_util.tree_map(one, tree)


def structure(tree):
    """``(treedef, leaf shapes and dtypes)``: what decides the program ``tree`` compiles to."""
    leaves, treedef = jax.tree_util.tree_flatten(tree)
    return treedef, tuple((np.shape(leaf), _dtype(leaf).str) for leaf in leaves)


def _dtype(leaf) -> np.dtype:
    dtype = getattr(leaf, "dtype", None)  # an array's own (np.result_type of a jax array is deprecated)
    return np.dtype(dtype) if dtype is not None else np.result_type(leaf)


__all__ = ["as_data", "ensure_registered", "fingerprint", "is_component", "register", "structure"]
