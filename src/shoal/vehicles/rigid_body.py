"""Fossen's generic 6-DOF building blocks: pure, fleet-vectorised JAX functions.

Every function takes arrays with any leading axes (typically the fleet axis ``N``) and
returns arrays with the same leading axes; nothing here knows a particular vehicle. A
vehicle model (:mod:`shoal.vehicles.bluerov2`, the REMUS 100) is a parameter set plus
these terms, assembled into Fossen's matrix-vector equations of motion

    M nu_dot + C(nu) nu + D(nu) nu + g(eta) = tau,        M = M_RB + M_A, C = C_RB + C_A

Reference: T. I. Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*,
2nd ed., Wiley, 2021 ("Fossen (2021)"). The section, named result and equation number of
each formula are given in its docstring. Frames and units: ``nu = [u, v, w, p, q, r]`` in
the body frame {b} about the body origin CO (m/s, rad/s); ``eta = [x, y, z, phi, theta,
psi]`` in NED (m, rad); forces in N, moments in N m; lengths (``r_g``, ``r_b``) in m from
CO in {b} (NED-like body axes: z down, so a centre *above* CO has negative z).

Which Coriolis-centripetal parametrisation, and where it matters. ``C(nu) nu`` is unique,
``C(nu)`` is not. Two skew-symmetric choices are provided:

* :func:`coriolis_from_mass` (Fossen 2021, Sec. 3.3, Theorem 3.2): ``C`` from any
  symmetric positive mass matrix, the form used for the added mass ``C_A`` and valid
  for ``M_RB`` too;
* :func:`coriolis_rigid_body` (Fossen 2021, Sec. 3.3, the linear-velocity-independent
  parametrisation of ``C_RB``): it depends on ``nu_2 = [p, q, r]`` only. This is the one
  that matters in a current: with it, for an irrotational current constant in {n},
  ``M_RB nu_dot + C_RB(nu) nu = M_RB nu_r_dot + C_RB(nu_r) nu_r`` (Fossen 2021, Sec. 10.3,
  Property 10.1; Fossen's MSS ``spheroid.m`` and ``rbody.m`` state it with the
  parametrisation, Sec. 3.3.1), so a model can be written entirely in the relative velocity. Shoal's
  vehicles use it for ``C_RB``.

Both are skew-symmetric for every ``nu`` (``x^T C(nu) x = 0``), which is what the
Slotine-Li adaptive law and the kinetic-energy balance need (tests/test_rigid_body.py).

Equation numbers: some of the numbers given here have been confirmed against Fossen's own code
(MSS, the Python Vehicle Simulator), and others have not: docs/citations.md lists which. The
named result beside each (section, theorem, property) identifies the formula. Check an
unconfirmed number in the book before citing it.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from shoal import kinematics
from shoal.columns import stack_last

#: Standard acceleration of gravity (m/s^2), ISO 80000-3 / CGPM 1901.
G = 9.80665


def skew(a):
    """The cross-product operator ``S(a)``: ``S(a) b = a x b``, shape ``(..., 3)`` -> ``(..., 3, 3)``.

    ``S(a) = -S(a)^T = [[0, -a3, a2], [a3, 0, -a1], [-a2, a1, 0]]`` (Fossen 2021, Sec. 2.1,
    Definition 2.2, eq 2.10). Units: those of ``a``.
    """
    a = jnp.asarray(a)
    a1, a2, a3 = a[..., 0], a[..., 1], a[..., 2]
    z = jnp.zeros_like(a1)
    return jnp.stack([jnp.stack([z, -a3, a2], -1), jnp.stack([a3, z, -a1], -1), jnp.stack([-a2, a1, z], -1)], axis=-2)


def _blocks(m11, m12, m21, m22):
    """A ``(..., 6, 6)`` matrix from four ``(..., 3, 3)`` blocks."""
    return jnp.concatenate([jnp.concatenate([m11, m12], -1), jnp.concatenate([m21, m22], -1)], -2)


def inertia_about_origin(m, r_g, I_g):
    """``I_b = I_g - m S(r_g)^2``: the inertia dyadic about CO (parallel-axis theorem), kg m^2.

    Fossen (2021), Sec. 3.2, eq 3.34 (Huygens-Steiner). ``m`` (...) kg, ``r_g`` (..., 3) m,
    ``I_g`` (..., 3, 3) kg m^2 about the centre of gravity CG.
    """
    m = jnp.asarray(m)[..., None, None]
    s = skew(r_g)
    return jnp.asarray(I_g) - m * (s @ s)


def rigid_body_mass(m, r_g, I_g):
    """The rigid-body mass matrix ``M_RB`` about CO, shape ``(..., 6, 6)``.

    ``M_RB = [[m I_3, -m S(r_g)], [m S(r_g), I_g - m S(r_g)^2]]`` (Fossen 2021, Sec. 3.3,
    eq 3.44); symmetric and positive definite for ``m > 0``, ``I_g > 0``.

    Args:
        m: mass (...), kg.
        r_g: CG in {b} relative to CO (..., 3), m.
        I_g: inertia dyadic about CG (..., 3, 3), kg m^2.
    """
    m = jnp.asarray(m, dtype=jnp.float64)
    s = skew(r_g)
    mm = m[..., None, None]
    eye = jnp.broadcast_to(jnp.eye(3), s.shape)
    return _blocks(mm * eye, -mm * s, mm * s, inertia_about_origin(m, r_g, I_g))


def coriolis_from_mass(M, nu):
    """The Coriolis-centripetal matrix of a mass matrix, ``C(nu)`` ``(..., 6, 6)``.

    Fossen (2021), Sec. 3.3, Theorem 3.2 (eq 3.46), after Sagatun and Fossen (1991): with
    ``M = [[M11, M12], [M21, M22]]`` (its symmetric part; the kinetic energy sees no
    other), ``nu_1 = [u, v, w]``, ``nu_2 = [p, q, r]``,

        C(nu) = [[0, -S(M11 nu_1 + M12 nu_2)], [-S(M11 nu_1 + M12 nu_2), -S(M21 nu_1 + M22 nu_2)]].

    Skew-symmetric for every ``nu``. Used for the added mass, ``C_A(nu_r) =
    coriolis_from_mass(M_A, nu_r)`` (Fossen 2021, Sec. 6.3, eq 6.43). Linear in ``M``: the
    regressor of a model linear in M's entries stays linear.

    Args:
        M: ``(..., 6, 6)`` mass matrix (kg, kg m, kg m^2 blocks).
        nu: ``(..., 6)`` velocity (m/s, rad/s).
    """
    M = jnp.asarray(M)
    M = 0.5 * (M + jnp.swapaxes(M, -1, -2))
    nu = jnp.asarray(nu)
    p = M @ nu[..., None]  # momentum dT/dnu, (..., 6, 1)
    a = skew(p[..., :3, 0])
    b = skew(p[..., 3:, 0])
    return _blocks(jnp.zeros_like(a), -a, -a, -b)


def coriolis_rigid_body(m, r_g, I_g, nu):
    """``C_RB(nu)`` in the linear-velocity-independent parametrisation, ``(..., 6, 6)``.

    Fossen (2021), Sec. 3.3 (eq 3.57):

        C_RB(nu) = [[m S(nu_2), -m S(nu_2) S(r_g)], [m S(r_g) S(nu_2), -S(I_b nu_2)]],

    ``I_b = I_g - m S(r_g)^2`` (:func:`inertia_about_origin`). It depends on the angular
    velocity ``nu_2`` only, is skew-symmetric, and gives the same ``C_RB(nu) nu`` as
    Theorem 3.2 applied to ``M_RB``. Arguments as :func:`rigid_body_mass`; ``nu`` (..., 6).
    """
    m = jnp.asarray(m, dtype=jnp.float64)[..., None, None]
    nu = jnp.asarray(nu)
    s2 = skew(nu[..., 3:])
    sg = skew(jnp.broadcast_to(jnp.asarray(r_g), nu[..., :3].shape))
    ib = inertia_about_origin(m[..., 0, 0], r_g, I_g)
    return _blocks(m * s2, -m * (s2 @ sg), m * (sg @ s2), -skew((ib @ nu[..., 3:, None])[..., 0]))


def restoring_forces(eta, W, B, r_g, r_b):
    """Gravitational and buoyancy forces ``g(eta)`` of a submerged vehicle, ``(..., 6)``.

    Fossen (2021), Sec. 4.1, eq 4.6 (moved to the left-hand side, so ``M nu_dot + ... +
    g(eta) = tau``):

        g(eta) = [ (W - B) s_theta,
                  -(W - B) c_theta s_phi,
                  -(W - B) c_theta c_phi,
                  -(y_g W - y_b B) c_theta c_phi + (z_g W - z_b B) c_theta s_phi,
                   (z_g W - z_b B) s_theta + (x_g W - x_b B) c_theta c_phi,
                  -(x_g W - x_b B) c_theta s_phi - (y_g W - y_b B) s_theta ]

    Args:
        eta: ``(..., 6)`` pose; only roll ``phi`` and pitch ``theta`` (rad) enter.
        W: weight ``m g`` (...), N. B: buoyancy ``rho g V`` (...), N.
        r_g, r_b: centres of gravity and buoyancy in {b} from CO (..., 3), m.
    """
    eta = jnp.asarray(eta)
    W, B = jnp.asarray(W), jnp.asarray(B)
    r_g, r_b = jnp.asarray(r_g), jnp.asarray(r_b)
    # the moment arms enter only as W r_g - B r_b
    mom = W[..., None] * r_g - B[..., None] * r_b
    return restoring_forces_lumped(eta, W - B, mom)


def restoring_forces_lumped(eta, net_weight, moment):
    """``g(eta)`` of eq 4.6 in its linear parameters: ``W - B`` (N) and ``W r_g - B r_b`` (..., 3) (N m).

    The same vector as :func:`restoring_forces`; written in the two lumped quantities
    that it is linear in, which is how an adaptive regressor sees it.
    """
    eta = jnp.asarray(eta)
    cf, sf = jnp.cos(eta[..., 3]), jnp.sin(eta[..., 3])
    ct, st = jnp.cos(eta[..., 4]), jnp.sin(eta[..., 4])
    wb = jnp.asarray(net_weight)
    mx, my, mz = moment[..., 0], moment[..., 1], moment[..., 2]
    return jnp.stack(
        [
            wb * st,
            -wb * ct * sf,
            -wb * ct * cf,
            -my * ct * cf + mz * ct * sf,
            mz * st + mx * ct * cf,
            -mx * ct * sf - my * st,
        ],
        axis=-1,
    )


def damping_force(nu, linear, quadratic, nu_abs=None):
    """Linear plus quadratic damping ``D(nu) nu``, ``(..., 6)``, diagonal coefficients.

    ``D(nu) = D_L + D_NL(nu)``, ``D_L = diag(linear)``, ``D_NL(nu) = diag(quadratic * |nu|)``
    (Fossen 2021, Sec. 6.4, eq 6.60 and 6.62 restricted to the diagonal, the usual model of
    an open-frame ROV at low speed). ``nu_abs``: the velocity whose magnitude sets
    ``D_NL`` (default ``nu``): ``D(nu_abs) nu`` is what the Slotine-Li regressor needs
    (``D(nu) nu_r``). Coefficients are positive for dissipation: ``linear`` = ``-X_u,
    -Y_v, ...`` in kg/s (kg m^2/s for rotation), ``quadratic`` = ``-X_|u|u, ...`` in kg/m
    (kg m^2 for rotation).
    """
    nu = jnp.asarray(nu)
    mag = jnp.abs(nu if nu_abs is None else jnp.asarray(nu_abs))
    return (jnp.asarray(linear) + jnp.asarray(quadratic) * mag) * nu


def matvec(A, x):
    """``A x`` for ``A`` ``(..., n, n)`` and ``x`` ``(..., n)`` (batched matrix-vector product)."""
    return jnp.einsum("...ij,...j->...i", A, x)


def matvec_const(A, x):
    """``A x`` (..., m) for a constant matrix ``A`` (m, k) (NumPy) and ``x`` (..., k), as elementwise sums.

    The same product as :func:`matvec` with one shared ``A`` (exact zeros of ``A`` skipped), written
    so that it fuses with what computes ``x`` and what uses the result: a batched dot of a fleet
    by a small matrix is a library call of its own in XLA:CPU. It is :func:`shoal.kinematics.apply`
    on ``A``'s entries, joined by :func:`shoal.columns.stack_last`.
    """
    if isinstance(A, jax.core.Tracer):  # a matrix of the run's data: the product as it is
        return jnp.einsum("mk,...k->...m", A, x)
    entries = [[float(a) if a != 0.0 else None for a in row] for row in np.asarray(A, dtype=float)]
    return kinematics.apply(entries, x, stack=stack_last)


def kinetic_energy(M, nu):
    """``T = 1/2 nu^T M nu`` (J), ``(...)``: Fossen (2021), Sec. 3.3 (the kinetic energy behind Theorem 3.2)."""
    return 0.5 * jnp.einsum("...i,...ij,...j->...", nu, M, nu)


__all__ = [
    "G",
    "coriolis_from_mass",
    "coriolis_rigid_body",
    "damping_force",
    "inertia_about_origin",
    "kinetic_energy",
    "matvec",
    "matvec_const",
    "restoring_forces",
    "restoring_forces_lumped",
    "rigid_body_mass",
    "skew",
]
