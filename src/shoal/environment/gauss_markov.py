"""A slowly varying random current: first-order Gauss-Markov (Ornstein-Uhlenbeck) speed and direction.

Fossen models a slowly varying current speed as a first-order Gauss-Markov process
``V_c_dot + V_c / T = w`` with Gaussian white noise w, kept within ``[V_min, V_max]`` (Fossen,
*Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed. 2021, section 10.3; MSS).
In its stationary form, with mean mu, standard deviation sigma and time constant T, it is the
Ornstein-Uhlenbeck process ``dx = -(x - mu)/T dt + sigma sqrt(2/T) dW``: Gaussian, mean mu,
variance sigma^2, autocorrelation ``exp(-|tau|/T)``. The direction may vary the same way about
its mean.

The closed loop's vector field must be a deterministic function of time (adaptive solvers
evaluate it at trial stages and again after a rejected step), so the process is not stepped
with the solver. :meth:`GaussMarkovCurrent.bind` draws it once, seeded, on a fixed grid of
``sample_interval`` h that covers the run, with the exact discretisation

    x_{k+1} = mu + rho (x_k - mu) + sigma sqrt(1 - rho^2) w_k,   rho = exp(-h / T),  w_k ~ N(0, 1)

(x_0 ~ N(mu, sigma^2): the process starts stationary, one sample before t = 0). Between grid
points the current is the Catmull-Rom cubic through the four neighbouring samples (continuous
slope, so the adaptive solvers do not stop at a kink every h), divided by the square root of its
variance ``w(s)^T R w(s)``, ``R_ij = rho^|i-j|``, which makes its variance exactly sigma^2 at
every instant (docs/currents.md derives it). Nothing depends on the solver's step: the same scenario
gives the same current at any dt and with any solver, and the samples' statistics are the
process's for any h (the noise is scaled by the exact ``sqrt(1 - rho^2)``, not sqrt(h)).

The speed is clipped to ``[min_speed, max_speed]`` after interpolation (MSS's saturation); a limit
within about 3 sigma of the mean changes the speed's statistics. By default the whole fleet sees
one realisation (a uniform, time-varying current); ``per_vehicle = true`` gives each vehicle its
own, independent one (vehicles far apart compared with the current's correlation length).
Vehicle i's sequence comes from the seed sequence ``(seed, component, i)``, so it does not depend
on the fleet's size or the run's length.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar, Literal

import jax
import jax.numpy as jnp
import numpy as np
from pydantic import Field, field_validator, model_validator

from shoal.columns import stack_columns
from shoal.config import Finite, NonNegative, Positive
from shoal.environment.base import ENVIRONMENTS, Environment, check_speed, velocity_ned
from shoal.errors import ParameterError

#: Default grid: this many samples per time constant (the shorter of speed's and direction's).
SAMPLES_PER_TIME_CONSTANT = 100
#: Most samples one run may hold (per component, all vehicles): they are constants of the compiled program.
MAX_SAMPLES = 1_000_000
#: Stream numbers of the seed sequence (seed, stream, vehicle).
SPEED_STREAM, DIRECTION_STREAM = 0, 1


def ou_samples(seed: int, stream: int, vehicle: int, n_samples: int, rho: float) -> np.ndarray:
    """Unit-variance, zero-mean AR(1) samples ``(n_samples,)``: the exact discretisation of an OU process.

    ``d_0 ~ N(0, 1)``, ``d_{k+1} = rho d_k + sqrt(1 - rho^2) w_k``, ``w_k ~ N(0, 1)`` from NumPy's
    PCG64 seeded by the sequence ``(seed, stream, vehicle)``; so the samples are stationary with
    autocorrelation ``rho^k`` at lag k. A longer run extends the same sequence.
    """
    from scipy.signal import lfilter

    w = np.random.default_rng([int(seed), int(stream), int(vehicle)]).standard_normal(n_samples)
    w[1:] *= math.sqrt(1.0 - rho * rho)
    return lfilter([1.0], [1.0, -rho], w)


def cubic_weights(s):
    """Weights ``(..., 4)`` of the samples d_{k-1}, d_k, d_{k+1}, d_{k+2} in the Catmull-Rom cubic at fraction ``s``.

    The cubic Hermite interpolant between d_k (s = 0) and d_{k+1} (s = 1) with the tangents
    ``(d_{k+1} - d_{k-1}) / 2`` and ``(d_{k+2} - d_k) / 2``: continuous with a continuous first
    derivative across the grid points, and equal to the samples there.
    """
    s = jnp.asarray(s)
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return stack_columns([-h10 / 2, h00 - h11 / 2, h01 + h10 / 2, h11 / 2])


def interpolated_variance(s, rho: float):
    """Variance of the uncorrected cubic ``sum_i w_i(s) d_i`` of unit-variance AR(1) samples: ``w^T R w``,
    ``R_ij = rho^|i - j|`` (docs/currents.md)."""
    lag = np.abs(np.subtract.outer(np.arange(4), np.arange(4)))
    w = cubic_weights(s)
    return jnp.einsum("...i,ij,...j->...", w, jnp.asarray(rho**lag), w)


def interpolate(samples, rho: float, h: float, t):
    """The unit-variance deviation at time ``t`` (s) from grid ``samples`` ``(K, M)`` of interval ``h`` (s).

    Sample j is at time ``(j - 1) h`` (one sample before t = 0, so the first interval has its
    left neighbour). The deviation is the Catmull-Rom cubic through the four samples around ``t``
    (:func:`cubic_weights`) divided by the square root of its variance
    (:func:`interpolated_variance`), so that its variance is exactly 1 at every ``t``; it equals
    the samples at the grid points and its time derivative is continuous (docs/currents.md).
    Before 0 the value at 0 holds, after the grid the last interval's end. Shape ``(M,)``.
    """
    samples = jnp.asarray(samples)
    last = samples.shape[0] - 4  # the last interval that has its four samples
    u = jnp.clip(jnp.asarray(t, dtype=float) / h, 0.0, float(last + 1))
    k = jnp.clip(jnp.floor(u), 0, last).astype(jnp.int32)
    s = u - k
    w = cubic_weights(s)
    four = jax.lax.dynamic_slice_in_dim(samples, k, 4, axis=0)  # (4, M)
    # summed term by term (not a matrix product), so vehicle i's value is the same bits whatever M is
    cubic = w[0] * four[0] + w[1] * four[1] + w[2] * four[2] + w[3] * four[3]
    return cubic / jnp.sqrt(interpolated_variance(s, rho))


@ENVIRONMENTS.register
class GaussMarkovCurrent(Environment):
    """A uniform current whose speed (and direction) is a seeded first-order Gauss-Markov process."""

    name: ClassVar[str] = "gauss_markov"
    type: Literal["gauss_markov"] = Field("gauss_markov", description="environment model")
    mean: NonNegative = Field(0.3, description="mean horizontal current speed mu, m/s")
    std: NonNegative = Field(0.05, description="standard deviation sigma of the speed, m/s")
    time_constant: Positive = Field(120.0, description="time constant T of the speed (autocorrelation exp(-tau/T)), s")
    min_speed: NonNegative = Field(0.0, description="lower limit of the speed (MSS's V_min), m/s")
    max_speed: Positive | None = Field(None, description="upper limit of the speed (MSS's V_max), m/s; none if not set")
    direction: Finite = Field(
        90.0, description="mean direction the water flows towards, deg clockwise from north (Fossen's beta_c)"
    )
    direction_std: NonNegative = Field(0.0, description="standard deviation of the direction, deg (0: constant)")
    direction_time_constant: Positive | None = Field(
        None, description="time constant of the direction, s; the speed's time_constant if not set"
    )
    vertical: Finite = Field(0.0, description="constant vertical current w_c, m/s, NED: positive flows down")
    seed: int = Field(0, ge=0, le=2**63 - 1, description="random seed of the current, 0 to 2^63 - 1")
    per_vehicle: bool = Field(
        False, description="each vehicle its own independent realisation (false: one current for the whole fleet)"
    )
    sample_interval: Positive | None = Field(
        None,
        description="grid of the pre-drawn process, s; time_constant / 100 (the shorter time constant) if not set",
    )

    @field_validator("mean", "std", "max_speed", "vertical")
    @classmethod
    def _speed(cls, value, info):
        return value if value is None else check_speed(value, info.field_name)

    @model_validator(mode="after")
    def _limits(self):
        if self.max_speed is not None and self.max_speed < self.min_speed:
            raise ValueError(
                f"max_speed = {self.max_speed} m/s is below min_speed = {self.min_speed} m/s; give min_speed <= max_speed"
            )
        return self

    @property
    def direction_tau(self) -> float:
        """The direction's time constant (s)."""
        return self.time_constant if self.direction_time_constant is None else self.direction_time_constant

    @property
    def interval(self) -> float:
        """The grid's sample interval h (s)."""
        if self.sample_interval is not None:
            return self.sample_interval
        tau = min(self.time_constant, self.direction_tau) if self.direction_std > 0 else self.time_constant
        return tau / SAMPLES_PER_TIME_CONSTANT

    def bind(self, n_vehicles: int, duration: float) -> GaussMarkovField:
        """Draw the process on its grid over ``[0, duration]`` s for ``n_vehicles`` (or one for the fleet)."""
        h = self.interval
        m = int(n_vehicles) if self.per_vehicle else 1
        wanted = duration / h + 4.0  # one sample before t = 0, two past the end (float: h may be tiny)
        if not math.isfinite(wanted) or wanted * m > MAX_SAMPLES:
            raise ParameterError(self._too_many_samples(wanted, m, duration))
        n_samples = math.ceil(duration / h) + 4

        def draw(stream, rho):
            cols = [ou_samples(self.seed, stream, i, n_samples, rho) for i in range(m)]
            return np.stack(cols, axis=-1)

        rho = math.exp(-h / self.time_constant)
        rho_d = math.exp(-h / self.direction_tau)
        speed = draw(SPEED_STREAM, rho)
        direction = draw(DIRECTION_STREAM, rho_d) if self.direction_std > 0 else np.zeros((4, m))
        return GaussMarkovField(
            config=self,
            h=h,
            rho=rho,
            rho_direction=rho_d,
            speed_dev=speed,
            direction_dev=direction,
            direction_varies=bool(self.direction_std > 0),
        )

    def _too_many_samples(self, wanted: float, m: int, duration: float) -> str:
        """The one-line refusal of a grid of more than :data:`MAX_SAMPLES` samples, naming the key that set it."""
        h = self.interval
        if self.sample_interval is not None:
            cause = f"environment.sample_interval = {h:.3g} s"
            fix = "give a longer sample_interval"
        else:
            key = (
                "direction_time_constant"
                if self.direction_std > 0 and self.direction_tau < self.time_constant
                else "time_constant"
            )
            tau = self.direction_tau if key == "direction_time_constant" else self.time_constant
            cause = f"environment.{key} = {tau:.3g} s sets a sample interval of {h:.3g} s ({key} / {SAMPLES_PER_TIME_CONSTANT})"
            fix = f"give a longer {key}, or a sample_interval"
        count = "more samples than float64 can count" if not math.isfinite(wanted) else f"{wanted:.3g} samples"
        return (
            f"{cause}: {count} x {m} realisation(s) over {duration:g} s, more than the {MAX_SAMPLES:.0e} Shoal "
            f"draws; {fix}, or a shorter run"
        )

    def current(self, t, eta):
        raise ParameterError(
            "the gauss_markov current is drawn for a run: call bind(n_vehicles, duration) first (build() does)"
        )


@dataclasses.dataclass(frozen=True, eq=False)
class GaussMarkovField:
    """A :class:`GaussMarkovCurrent` drawn for one run: unit-variance deviations on a grid of ``h`` s.

    ``speed_dev`` and ``direction_dev`` are ``(K, M)``: K grid samples, M = 1 (one current for the
    fleet) or N (one per vehicle).
    """

    config: GaussMarkovCurrent
    h: float
    rho: float
    rho_direction: float
    speed_dev: np.ndarray
    direction_dev: np.ndarray
    #: whether the direction varies (direction_std > 0): the program's structure, decided when drawn
    direction_varies: bool = True

    has_current: ClassVar[bool] = True
    name: ClassVar[str] = GaussMarkovCurrent.name

    def speed(self, t):
        """The current's horizontal speed (m/s) at ``t`` (s), ``(M,)``: mu + sigma d(t), clipped to the limits."""
        c = self.config
        v = c.mean + c.std * interpolate(self.speed_dev, self.rho, self.h, t)
        hi = jnp.inf if c.max_speed is None else c.max_speed
        return jnp.clip(v, c.min_speed, hi)

    def direction(self, t):
        """The direction it flows towards (rad, clockwise from north) at ``t`` (s), ``(M,)``."""
        c = self.config
        if not self.direction_varies:
            return jnp.full(self.speed_dev.shape[1], jnp.deg2rad(c.direction))
        dev = interpolate(self.direction_dev, self.rho_direction, self.h, t)
        return jnp.radians(c.direction + c.direction_std * dev)

    def current(self, t, eta):
        """The velocity ``(N, 3)`` (m/s, {I}) at ``t`` (s): one current for the fleet, or vehicle i's own."""
        v = velocity_ned(self.speed(t), self.direction(t), self.config.vertical)  # (M, 3)
        n = eta.shape[0]
        if v.shape[0] not in (1, n):
            raise ParameterError(f"gauss_markov: drawn for {v.shape[0]} vehicles, asked for {n}")
        return jnp.broadcast_to(v, (n, 3))
