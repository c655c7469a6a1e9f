"""``shoal.compile``: a scenario as one pure, differentiable function of its numbers.

::

    import jax, shoal
    sim = shoal.compile("paper")                       # a built-in name, a file, or a Scenario
    p = sim.params                                     # every number of the run (a pytree)
    p["controller.K_D"]                                # read by the scenario's own dotted keys
    q = p.replace({"controller.K_D": [20.0, 20.0, 50.0, 10.0]})
    raw = sim.solve(q)                                 # pure: jax.jit, jax.vmap and jax.grad apply
    ds = sim.result(q)                                 # the Dataset shoal.run returns
    sim.losses(q)["tracking_rms_m"]                    # the run's metrics as JAX functions
    loss, grads = sim.gradient("tracking_rms_m", ["controller.K_D", "vehicles.0.eta0"])

**What ``params`` is.** The built closed loop and its initial state are pytrees
(:mod:`shoal.pytree`): every number the run uses is a leaf. :class:`Params` holds those leaves and
an index from the scenario's dotted keys to them. The index is found, once per key and when the
key is first used, by building the scenario again with that key's value moved a little and
looking at which numbers of the built run moved:

* a number the build **copies** (a gain into the controller, a path's radius into the path, an
  initial pose into the state, a model coefficient into every vehicle's parameters) is written
  where it was copied, exactly;
* a number the build passes through an **affine** map (the paper's initial estimates
  ``alpha_hat(0) = 0.5 alpha`` move with the model's masses) moves every number it reaches by
  the map's coefficients, found by central differences of the build and checked to be affine
  (a map that is not is refused, naming the key);
* a number that changes the run's **structure** (the duration, a solver setting, a sample period
  in steps, the number of lawnmower legs) cannot be replaced in a compiled program: build the
  scenario again (``shoal.compile`` of the changed scenario, or a sweep, which groups runs by
  structure).

Two keys that both move one derived number (``model.mass`` and
``controller.initial_estimate_scale`` both set ``alpha_hat(0)``, a product) are refused in one
``replace``: the affine maps hold one key at a time.

**Gradients.** ``jax.grad`` of a function of ``sim.solve(params.replace({key: value}))`` with
respect to ``value`` is the derivative of the run with respect to that scenario key, through RK4
(a ``lax.scan`` whose log intervals are checkpointed: the backward pass keeps one state per log
sample and recomputes the steps in between) or through diffrax's adaptive solvers (their
recursive-checkpoint adjoint, with the step sequence held). :meth:`Simulation.gradient` does it for
a list of keys. What each is the derivative of, and how a key's value is mapped onto the run's
numbers: docs/derivations.md, "What a gradient through a run is the derivative of".
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import threading

import jax
import jax.numpy as jnp
import numpy as np

from shoal.errors import DivergenceError, ParameterError

#: Relative size of the probe that finds where a key's value goes (and its affine coefficients).
PROBE_STEP = 1e-6
#: A derived number is affine in a key when the central second difference of the build is within
#: this fraction of its size.
AFFINE_TOL = 1e-7


@dataclasses.dataclass(frozen=True)
class KeyMap:
    """Where the value of one scenario key reaches the run's numbers.

    ``kind``: ``"copy"`` (every number it reaches is one of its entries), ``"affine"`` (some are
    affine functions of it), ``"structural"`` or ``"unused"``. ``nominal``: its value in the
    compiled scenario, as an array; ``copies``: ``(leaf, flat positions, entry of the value)``
    triples; ``affine``: ``(leaf, flat positions, base values, coefficient matrix)``; ``source``:
    for each entry of the value, one ``(leaf, position)`` that holds it (``None`` where none
    does), so that the value can be read back from the leaves; ``fixed``: the entries that set the
    run's structure (they stay at their nominal values: :meth:`Params.replace` refuses to move
    them, and :meth:`Simulation.gradient` reports NaN for them).
    """

    key: str
    kind: str
    nominal: np.ndarray
    copies: tuple = ()
    affine: tuple = ()
    source: tuple = ()
    reason: str = ""
    fixed: tuple = ()


class _Index:
    """The key maps of one compiled scenario, found on demand (shared by every Params of it)."""

    def __init__(self, sim):
        self._sim = sim
        self._maps: dict = {}
        self._lock = threading.Lock()

    def __hash__(self):
        return id(self)

    def __eq__(self, other):
        return self is other

    def get(self, key: str) -> KeyMap:
        with self._lock:
            if key not in self._maps:
                self._maps[key] = self._sim._discover(key)
            return self._maps[key]


class Params:
    """Every number of one compiled run, a pytree (module docstring).

    ``tree``: ``(loop, x0)``, the built closed loop and its initial state with their numbers as
    leaves. Read a scenario key with ``params["controller.K_D"]`` and change keys with
    :meth:`replace`, which returns new Params (pure: it works on traced values, so ``jax.grad``
    and ``jax.vmap`` go through it).
    """

    def __init__(self, tree, index: _Index, values: dict | None = None, touched=frozenset()):
        self.tree = tree
        self._index = index
        self._values = dict(values or {})
        self._touched = frozenset(touched)

    @property
    def loop(self):
        """The closed loop (:class:`shoal.sim.system.ClosedLoop`) made of these numbers."""
        return self.tree[0]

    @property
    def x0(self):
        """The initial state made of these numbers."""
        return self.tree[1]

    def __getitem__(self, key: str):
        if key in self._values:
            return self._values[key]
        entry = self._index.get(key)
        if entry.source and all(s is not None for s in entry.source):
            leaves = jax.tree_util.tree_leaves(self.tree)
            flat = [jnp.ravel(jnp.asarray(leaves[j]))[p] for j, p in entry.source]
            return jnp.reshape(jnp.stack(flat), entry.nominal.shape)
        return jnp.asarray(entry.nominal)

    def replace(self, changes: dict) -> Params:
        """New Params with each ``{key: value}`` of ``changes`` written where the build put it."""
        if not isinstance(changes, dict):
            raise ParameterError(f"Params.replace takes a dict {{key: value}}, got {type(changes).__name__}")
        leaves, treedef = jax.tree_util.tree_flatten(self.tree)
        leaves = list(leaves)
        values, touched = dict(self._values), set(self._touched)
        for key, value in changes.items():
            entry = self._index.get(key)
            if entry.kind == "structural":
                raise ParameterError(
                    f"{key} changes the run's structure ({entry.reason}), so it cannot be replaced in a compiled "
                    f"run; compile the changed scenario (shoal.compile) or sweep over it (shoal sweep)"
                )
            if entry.kind == "unused":
                raise ParameterError(f"{key} does not enter the run's numbers ({entry.reason}); nothing to replace")
            v = jnp.asarray(value, dtype=jnp.float64)
            if v.shape != entry.nominal.shape:
                if v.size == 1 and entry.nominal.size > 1:
                    raise ParameterError(
                        f"{key}: has 1 value; it needs {entry.nominal.size} (shape {entry.nominal.shape})"
                    )
                if v.shape != entry.nominal.shape:
                    raise ParameterError(
                        f"{key}: has shape {tuple(v.shape)}; it needs {tuple(entry.nominal.shape)} "
                        f"({entry.nominal.size} values)"
                    )
            flat = jnp.ravel(v)
            if entry.fixed:
                _check_fixed(key, entry, flat)
            for j, pos, elem in entry.copies:
                leaves[j] = _set(leaves[j], pos, flat[np.asarray(elem)])
            if entry.affine:
                clash = {j for j, *_ in entry.affine} & {j for j, _ in touched if _ != key}
                others = sorted({k for j, k in touched if j in clash and k != key})
                if others:
                    raise ParameterError(
                        f"{key} and {', '.join(others)} both set numbers the build derives from them (a product); "
                        "replace them one at a time in separate compiled scenarios, or rebuild the scenario"
                    )
                delta = flat - jnp.ravel(jnp.asarray(entry.nominal))
                for j, pos, base, coef in entry.affine:
                    leaves[j] = _set(leaves[j], pos, jnp.asarray(base) + jnp.asarray(coef) @ delta)
                    touched.add((j, key))
            values[key] = v
        return Params(jax.tree_util.tree_unflatten(treedef, leaves), self._index, values, touched)

    def __repr__(self):
        changed = ", ".join(self._values) or "none"
        return f"Params({self._index._sim.name!r}; keys replaced: {changed})"


def _check_fixed(key, entry, flat):
    """Refuse a concrete value that moves an entry fixing the run's structure (a traced one cannot be
    checked: those entries are simply not written, and their gradient is reported as NaN)."""
    if isinstance(flat, jax.core.Tracer):
        return
    nominal = entry.nominal.ravel()
    moved = [i for i in entry.fixed if float(flat[i]) != float(nominal[i])]
    if moved:
        raise ParameterError(
            f"{key}: entries {moved} set the run's structure (at {nominal[moved].tolist()}, e.g. a roll or pitch "
            "that keeps a vehicle's kinematics level), so they cannot be moved in a compiled run; compile the "
            "changed scenario (shoal.compile) or sweep over it"
        )


def _set(leaf, positions, new):
    """``leaf`` with its flat ``positions`` set to ``new`` (a leaf may be a Python float)."""
    arr = jnp.asarray(leaf, dtype=jnp.result_type(leaf, jnp.float64))
    return jnp.ravel(arr).at[np.asarray(positions)].set(new).reshape(jnp.shape(arr))


def _params_flatten(p):
    return (p.tree, p._values), (p._index, p._touched)


def _params_unflatten(aux, children):
    tree, values = children
    return Params(tree, aux[0], values, aux[1])


jax.tree_util.register_pytree_node(Params, _params_flatten, _params_unflatten)


class Simulation:
    """A compiled scenario (:func:`compile`): its numbers (:attr:`params`) and pure functions of them."""

    def __init__(self, scenario):
        from shoal.scenario import build

        self.scenario = scenario
        self.name = scenario.name
        self._doc = scenario.model_dump(exclude_none=True)
        self.built = build(scenario)
        self.settings = self.built.settings
        tree = (self.built.system, self.built.x0)
        self._leaves0, self._treedef0 = _numbers(tree)
        self.params = Params(tree, _Index(self))
        from shoal import losses

        # Computed here, outside any trace: under jax.jit every jax.numpy operation is staged, even
        # on constants, and the spec must hold plain numbers (it is static).
        self.loss_spec = losses.spec_from_built(self.built)
        """What :mod:`shoal.losses` needs of this run that is not in its trajectory (pairs, slots)."""
        self._solve_jit = jax.jit(self.solve)
        self._trajectory_jit = jax.jit(self.trajectory)

    # -- pure functions of the numbers --------------------------------------------------------

    def solve(self, params: Params | None = None):
        """The run as one pure function (:func:`shoal.sim.engine.solve`): a ``RawSolution`` whose
        ``xs`` are the logged states and ``code`` 0 when the run succeeded."""
        from shoal.sim.engine import solve

        p = self.params if params is None else params
        return solve(p.loop, p.x0, None, self.settings)

    def trajectory(self, params: Params | None = None):
        """``(t, values, code)``: the log times (s), every logged variable of the Result by name
        (``eta`` (T, N, 6), ``tau``, ``eta_ref``, ...) and the run's status code; pure."""
        p = self.params if params is None else params
        raw = self.solve(p)
        ts = jnp.asarray(self.settings.log_times())
        outputs = p.loop.outputs_over_time(ts, raw.xs)
        return ts, p.loop.logged(raw.xs, outputs), raw.code

    def losses(self, params: Params | None = None, *, after: float = 0.0) -> dict:
        """The run's metrics as JAX scalars (:func:`shoal.losses.compute`), from ``after`` s on."""
        from shoal import losses

        t, values, _ = self.trajectory(params)
        return losses.compute(values, t, self.loss_spec, after=after)

    def loss(self, name: str, params: Params | None = None, *, after: float = 0.0):
        """One of :meth:`losses` by name (a JAX scalar)."""
        out = self.losses(params, after=after)
        if name not in out:
            raise ParameterError(f"unknown loss {name!r}; the losses are {', '.join(sorted(out))}")
        return out[name]

    def gradient(self, loss, keys, params: Params | None = None, *, after: float = 0.0):
        """``(value, {key: d loss / d key})`` of a loss (a name of :meth:`losses`, or a function of
        Params returning a scalar) with respect to scenario keys, by ``jax.grad``."""
        p0 = self.params if params is None else params
        keys = [keys] if isinstance(keys, str) else list(keys)
        fn = (lambda p: self.loss(loss, p, after=after)) if isinstance(loss, str) else loss
        start = {k: jnp.asarray(p0[k], dtype=jnp.float64) for k in keys}
        value, grads = jax.jit(jax.value_and_grad(lambda v: fn(p0.replace(v))))(start)
        for k in keys:
            fixed = list(p0._index.get(k).fixed)
            if fixed:
                grads[k] = jnp.ravel(grads[k]).at[np.asarray(fixed)].set(jnp.nan).reshape(jnp.shape(grads[k]))
        return value, grads

    # -- host side -------------------------------------------------------------------------------

    def result(self, params: Params | None = None):
        """The Result (xarray Dataset) of the run with ``params``, the one :func:`shoal.run` gives
        for the scenario they describe; raises :class:`DivergenceError` as :func:`shoal.run` does."""
        from shoal.runner import logged_outputs, make_result
        from shoal.sim.engine import status_message

        p = self.params if params is None else params
        raw = jax.tree_util.tree_map(np.asarray, self._solve_jit(p))
        built = dataclasses.replace(self.built, system=_concrete(p.loop), x0=_concrete(p.x0))
        message = status_message(built.system, self.settings, raw, names=built.names)
        if message:
            raise DivergenceError(message)
        outputs = logged_outputs(built.system, self.settings.log_times(), raw.xs)
        return make_result(
            self.scenario, built, raw.xs, outputs, solver=self.settings.solver, steps=int(raw.steps),
            rejected=int(raw.rejected), wall_time_s=float("nan"), compile_time_s=float("nan"),
        )

    def keys(self) -> list[str]:
        """The scenario's numeric keys (candidates for :meth:`Params.replace`)."""
        return sorted(_numeric_keys(self._doc))

    # -- finding where a key goes ----------------------------------------------------------------

    def _built_with(self, key: str, value: np.ndarray, like):
        from shoal.errors import ShoalError
        from shoal.scenario import build, validate
        from shoal.sweep.spec import set_path

        doc = copy.deepcopy(self._doc)
        set_path(doc, key, _like(value, like))
        try:
            b = build(validate(doc, f"{self.name} with {key} probed"))
        except ShoalError:
            return None
        leaves, treedef = _numbers((b.system, b.x0))
        same = treedef == self._treedef0 and all(a.shape == c.shape for a, c in zip(leaves, self._leaves0))
        from shoal.pytree import fingerprint

        settings_same = fingerprint(b.settings) == fingerprint(self.settings)
        return (leaves if same and settings_same else None), ("settings" if not settings_same else "structure")

    def _discover(self, key: str) -> KeyMap:
        from shoal.sweep.spec import get_path

        try:
            like = get_path(self._doc, key)
        except (KeyError, IndexError, TypeError):
            close = difflib.get_close_matches(key, _numeric_keys(self._doc), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ParameterError(f"{key}: not a key of scenario {self.name!r}{hint}") from None
        try:
            v0 = np.asarray(like, dtype=np.float64)
        except (TypeError, ValueError):
            raise ParameterError(f"{key}: is not a number or a list of numbers (got {like!r})") from None
        if isinstance(like, bool) or v0.dtype.kind not in "fiu":
            raise ParameterError(f"{key}: is not a number or a list of numbers (got {like!r})")
        if v0.dtype.kind in "iu":
            return KeyMap(key, "structural", v0, reason="it is a whole number (a count, an index or a seed)")
        flat0 = v0.ravel()
        n = flat0.size
        steps = PROBE_STEP * np.maximum(np.abs(flat0), 1.0) * (1.0 + np.arange(n) / (n + 1.0))
        fixed = self._structural_entries(key, like, flat0, steps)
        if len(fixed) == n:
            probe = self._built_with(key, flat0 + steps, like)
            if probe is None:
                return KeyMap(key, "structural", v0, reason="its probed value is refused by the scenario's checks")
            what = "a solver setting" if probe[1] == "settings" else "the compiled program's structure"
            return KeyMap(key, "structural", v0, reason=f"it sets {what}")
        steps[list(fixed)] = 0.0
        leaves, _ = self._built_with(key, flat0 + steps, like)
        target = np.where(steps != 0, flat0 + steps, np.nan)  # a fixed entry is never a copy's source
        copies, derived = [], []
        for j, (a, b) in enumerate(zip(self._leaves0, leaves, strict=True)):
            fa, fb = a.ravel(), b.ravel()
            moved = np.flatnonzero(fa != fb)
            if moved.size == 0:
                continue
            pos_c, elem_c, pos_d = [], [], []
            for p in moved:
                hit = np.flatnonzero((target == fb[p]) & (flat0 == fa[p]))
                if hit.size:
                    pos_c.append(int(p))
                    elem_c.append(int(hit[0]))
                else:
                    pos_d.append(int(p))
            if pos_c:
                copies.append((j, tuple(pos_c), tuple(elem_c)))
            if pos_d:
                derived.append((j, np.asarray(pos_d)))
        source = [None] * n
        for j, pos, elem in copies:
            for p, e in zip(pos, elem, strict=True):
                if source[e] is None:
                    source[e] = (j, p)
        fixed = tuple(sorted(fixed))
        if not copies and not derived:
            return KeyMap(key, "unused", v0, reason="no number of the built run depends on it")
        if not derived:
            return KeyMap(key, "copy", v0, copies=tuple(copies), source=tuple(source), fixed=fixed)
        affine = self._affine(key, like, flat0, derived, fixed)
        return KeyMap(key, "affine", v0, copies=tuple(copies), affine=affine, source=tuple(source), fixed=fixed)

    def _structural_entries(self, key, like, flat0, steps) -> set:
        """The entries of a key's value that change the run's structure when moved (the roll and
        pitch of a 4-DOF vehicle's initial pose, which decide that its kinematics stay level)."""
        whole = self._built_with(key, flat0 + steps, like)
        if whole is not None and whole[0] is not None:
            return set()
        if flat0.size == 1:
            return {0}
        fixed = set()
        for i in range(flat0.size):
            one = flat0.copy()
            one[i] += steps[i]
            probe = self._built_with(key, one, like)
            if probe is None or probe[0] is None:
                fixed.add(i)
        return fixed

    def _affine(self, key, like, flat0, derived, fixed=()):
        """Coefficients of the derived numbers, column by column, by central differences (checked affine)."""
        n = flat0.size
        cols = {j: [] for j, _ in derived}
        for i in range(n):
            if i in fixed:
                for j, pos in derived:
                    cols[j].append(np.zeros(len(pos)))
                continue
            h = PROBE_STEP * max(abs(flat0[i]), 1.0)
            up, down = flat0.copy(), flat0.copy()
            up[i] += h
            down[i] -= h
            hi, lo = self._built_with(key, up, like), self._built_with(key, down, like)
            if hi is None or lo is None or hi[0] is None or lo[0] is None:
                raise ParameterError(f"{key}: its entry {i} cannot be moved either way without changing the run")
            for j, pos in derived:
                a, b, c = (x.ravel()[pos] for x in (hi[0][j], lo[0][j], self._leaves0[j]))
                scale = np.maximum(np.abs(c), np.abs(a - b)) + 1e-300
                if np.any(np.abs(a + b - 2 * c) > AFFINE_TOL * scale):
                    raise ParameterError(
                        f"{key}: the build derives numbers of the run from it nonlinearly, so it cannot be replaced "
                        "in a compiled run; compile the changed scenario (shoal.compile) or sweep over it"
                    )
                cols[j].append((a - b) / (2 * h))
        return tuple(
            (j, tuple(int(p) for p in pos), self._leaves0[j].ravel()[pos].copy(), np.stack(cols[j], axis=1))
            for j, pos in derived
        )


def _numbers(tree):
    """``(leaves as float64/int arrays, treedef)`` of a pytree, on the host."""
    leaves, treedef = jax.tree_util.tree_flatten(tree)
    return [np.asarray(leaf) for leaf in leaves], treedef


def _concrete(tree):
    return jax.tree_util.tree_map(np.asarray, tree)


def _like(flat: np.ndarray, like):
    """``flat`` in the shape (and Python types) of the document's value ``like``."""
    arr = np.asarray(flat, dtype=float).reshape(np.shape(like))
    return float(arr) if isinstance(like, int | float) else arr.tolist()  # (whole numbers never get here)


def _numeric_keys(doc, prefix: str = "") -> list[str]:
    out = []
    if isinstance(doc, dict):
        items = doc.items()
    elif isinstance(doc, list) and doc and all(isinstance(v, dict) for v in doc):
        items = ((str(i), v) for i, v in enumerate(doc))
    else:
        return out
    for k, v in items:
        key = f"{prefix}{k}"
        if isinstance(v, bool) or isinstance(v, str):
            continue
        if isinstance(v, int | float) or (isinstance(v, list) and v and not isinstance(v[0], dict | str)):
            out.append(key)
        else:
            out += _numeric_keys(v, key + ".")
    return out


def compile(scenario) -> Simulation:  # noqa: A001  (shoal.compile, the public name)
    """A scenario (a :class:`~shoal.scenario.schema.Scenario`, a built-in name or a file path)
    compiled into a :class:`Simulation` (module docstring)."""
    from shoal.scenario import load
    from shoal.scenario.schema import ScenarioBase

    if isinstance(scenario, str) or hasattr(scenario, "__fspath__"):
        scenario = load(scenario)
    if not isinstance(scenario, ScenarioBase):
        raise ParameterError(
            f"compile() takes a Scenario, a built-in scenario's name or a file path, got {type(scenario).__name__}"
        )
    return Simulation(scenario)


__all__ = ["KeyMap", "Params", "Simulation", "compile"]
