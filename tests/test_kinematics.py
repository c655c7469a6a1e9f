"""Kinematics (eq 5-7): rotation, Euler-rate matrix, J(eta), angle wrapping.

Every expected value is computed independently here (elementary rotations, finite
differences, the closed forms of eq 6-7 written out again), never copied from a run.
"""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import shoal.sim.engine  # noqa: F401  (enables float64 in JAX)
from shoal import kinematics as kin
from shoal.errors import KinematicsError

RNG_SEED = 20120817


# --- independent reference formulas -------------------------------------------------


def rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def r_zyx(phi, theta, psi):
    """Body-to-inertial rotation Rz(psi) Ry(theta) Rx(phi)."""
    return rz(psi) @ ry(theta) @ rx(phi)


def t_matrix(phi, theta):
    """T(phi, theta) of eq 7, written out from the paper."""
    sf, cf, ct, tt = np.sin(phi), np.cos(phi), np.cos(theta), np.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def j_matrix(eta):
    out = np.zeros((6, 6))
    out[:3, :3] = r_zyx(*eta[3:6])
    out[3:, 3:] = t_matrix(eta[3], eta[4])
    return out


def random_eta(rng, n, max_pitch_deg=80.0):
    eta = np.empty((n, 6))
    eta[:, :3] = rng.uniform(-50.0, 50.0, (n, 3))
    eta[:, 3] = rng.uniform(-np.pi, np.pi, n)
    eta[:, 4] = rng.uniform(-np.radians(max_pitch_deg), np.radians(max_pitch_deg), n)
    eta[:, 5] = rng.uniform(-np.pi, np.pi, n)
    return eta


# --- rotation ------------------------------------------------------------------------


def test_rotation_is_proper_orthogonal_for_random_angles():
    rng = np.random.default_rng(RNG_SEED)
    n = 2000
    phi, psi = rng.uniform(-np.pi, np.pi, (2, n))
    theta = rng.uniform(-np.pi, np.pi, n)  # orthogonality holds for any pitch
    r = np.asarray(kin.rotation_zyx(jnp.asarray(phi), jnp.asarray(theta), jnp.asarray(psi)))
    assert r.shape == (n, 3, 3)
    rtr = np.einsum("nki,nkj->nij", r, r)
    np.testing.assert_allclose(rtr, np.broadcast_to(np.eye(3), rtr.shape), atol=1e-13)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-13)


def test_rotation_equals_product_of_elementary_rotations():
    rng = np.random.default_rng(RNG_SEED + 1)
    angles = rng.uniform(-np.pi, np.pi, (200, 3))
    r = np.asarray(kin.rotation_zyx(*(jnp.asarray(angles[:, i]) for i in range(3))))
    expected = np.stack([r_zyx(*a) for a in angles])
    np.testing.assert_allclose(r, expected, atol=1e-14)


def test_pure_yaw_quarter_turn_maps_body_x_to_inertial_y():
    r = np.asarray(kin.rotation_zyx(0.0, 0.0, np.pi / 2))
    np.testing.assert_allclose(r @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(r @ [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(r @ [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], atol=1e-15)


@pytest.mark.parametrize("angle", [0.4, -1.1, 2.5])
def test_pure_yaw_pitch_roll_match_elementary_rotations(angle):
    np.testing.assert_allclose(np.asarray(kin.rotation_zyx(0.0, 0.0, angle)), rz(angle), atol=1e-15)
    np.testing.assert_allclose(np.asarray(kin.rotation_zyx(0.0, angle, 0.0)), ry(angle), atol=1e-15)
    np.testing.assert_allclose(np.asarray(kin.rotation_zyx(angle, 0.0, 0.0)), rx(angle), atol=1e-15)


def test_pitch_and_roll_move_the_axes_the_ned_way():
    # Nose-up pitch: body x gains an "up" (negative z in NED) component.
    th = 0.3
    r = np.asarray(kin.rotation_zyx(0.0, th, 0.0))
    np.testing.assert_allclose(r @ [1.0, 0.0, 0.0], [math.cos(th), 0.0, -math.sin(th)], atol=1e-15)
    # Positive roll: the starboard (body y) axis tips down (positive z in NED).
    ph = 0.3
    r = np.asarray(kin.rotation_zyx(ph, 0.0, 0.0))
    np.testing.assert_allclose(r @ [0.0, 1.0, 0.0], [0.0, math.cos(ph), math.sin(ph)], atol=1e-15)


# --- J(eta), T(phi, theta) -------------------------------------------------------------


def test_J_matches_eq_5_to_7_and_J_inv_is_its_inverse():
    rng = np.random.default_rng(RNG_SEED + 2)
    eta = random_eta(rng, 500)
    j = np.asarray(kin.J(jnp.asarray(eta)))
    j_inv = np.asarray(kin.J_inv(jnp.asarray(eta)))
    assert j.shape == j_inv.shape == (500, 6, 6)
    expected = np.stack([j_matrix(e) for e in eta])
    np.testing.assert_allclose(j, expected, rtol=1e-13, atol=1e-13)
    prod = np.einsum("nij,njk->nik", j, j_inv)
    np.testing.assert_allclose(prod, np.broadcast_to(np.eye(6), prod.shape), atol=1e-11)
    prod2 = np.einsum("nij,njk->nik", j_inv, j)
    np.testing.assert_allclose(prod2, np.broadcast_to(np.eye(6), prod2.shape), atol=1e-11)


def _skew_to_vec(s):
    return np.array([s[2, 1], s[0, 2], s[1, 0]])


def test_euler_rates_from_body_rates_against_finite_differences():
    """T(phi, theta) omega = (phi_dot, theta_dot, psi_dot) along an analytic attitude history.

    omega is measured from R(t)^T dR/dt (central differences of the independent
    rotation), so this checks eq 7 against the definition of the body angular velocity.
    """

    def angles(t):
        return np.array([0.6 * np.sin(0.7 * t) + 0.1, 0.9 * np.cos(0.5 * t), 1.3 * t - 0.4])

    def rates(t):
        return np.array([0.6 * 0.7 * np.cos(0.7 * t), -0.9 * 0.5 * np.sin(0.5 * t), 1.3])

    h = 1e-5
    ts = np.linspace(0.0, 10.0, 41)
    omegas, phis, thetas = [], [], []
    for t in ts:
        r = r_zyx(*angles(t))
        r_dot = (r_zyx(*angles(t + h)) - r_zyx(*angles(t - h))) / (2 * h)
        skew = r.T @ r_dot
        np.testing.assert_allclose(skew, -skew.T, atol=1e-8)  # it is a rotation history
        omegas.append(_skew_to_vec(skew))
        phis.append(angles(t)[0])
        thetas.append(angles(t)[1])
    omegas, phis, thetas = np.array(omegas), np.array(phis), np.array(thetas)
    assert np.max(np.abs(np.degrees(thetas))) > 45.0  # far from the small-angle regime
    t_mat = np.asarray(kin.euler_rate_matrix(jnp.asarray(phis), jnp.asarray(thetas)))
    got = np.einsum("nij,nj->ni", t_mat, omegas)
    expected = np.stack([rates(t) for t in ts])
    np.testing.assert_allclose(got, expected, atol=1e-6)
    t_inv = np.asarray(kin.euler_rate_matrix_inv(jnp.asarray(phis), jnp.asarray(thetas)))
    np.testing.assert_allclose(np.einsum("nij,nj->ni", t_inv, expected), omegas, atol=1e-6)


def test_eta_dot_and_body_velocity_equal_the_matrix_products():
    rng = np.random.default_rng(RNG_SEED + 3)
    eta = random_eta(rng, 300)
    nu = rng.normal(size=(300, 6))
    v = rng.normal(size=(300, 6))
    expected_eta_dot = np.stack([j_matrix(e) @ x for e, x in zip(eta, nu)])
    expected_nu = np.stack([np.linalg.solve(j_matrix(e), x) for e, x in zip(eta, v)])
    np.testing.assert_allclose(np.asarray(kin.eta_dot(jnp.asarray(eta), jnp.asarray(nu))), expected_eta_dot, atol=1e-12)
    np.testing.assert_allclose(np.asarray(kin.body_velocity(jnp.asarray(eta), jnp.asarray(v))), expected_nu, atol=1e-10)
    j_inv_v = np.einsum("nij,nj->ni", np.asarray(kin.J_inv(jnp.asarray(eta))), v)
    np.testing.assert_allclose(np.asarray(kin.body_velocity(jnp.asarray(eta), jnp.asarray(v))), j_inv_v, atol=1e-12)
    # and the two are inverse maps
    back = kin.body_velocity(jnp.asarray(eta), kin.eta_dot(jnp.asarray(eta), jnp.asarray(nu)))
    np.testing.assert_allclose(np.asarray(back), nu, atol=1e-10)


def test_apply_against_dense_products():
    rng = np.random.default_rng(RNG_SEED + 4)
    n = 50
    a, b, c = (rng.normal(size=n) for _ in range(3))
    entries = [[a, None, 2.0], [None, b, None], [c, 1.0, None]]
    dense = np.zeros((n, 3, 3))
    dense[:, 0, 0], dense[:, 0, 2] = a, 2.0
    dense[:, 1, 1] = b
    dense[:, 2, 0], dense[:, 2, 1] = c, 1.0
    x = rng.normal(size=(n, 3))
    got = np.asarray(kin.apply(entries, jnp.asarray(x)))
    np.testing.assert_allclose(got, np.einsum("nij,nj->ni", dense, x), atol=1e-14)
    got_t = np.asarray(kin.apply(entries, jnp.asarray(x), transpose=True))
    np.testing.assert_allclose(got_t, np.einsum("nji,nj->ni", dense, x), atol=1e-14)
    # an all-None row gives zeros of the right shape
    z = np.asarray(kin.apply([[None, None], [1.0, None]], jnp.asarray(x[:, :2])))
    np.testing.assert_array_equal(z[:, 0], 0.0)
    np.testing.assert_allclose(z[:, 1], x[:, 0])


# --- angles --------------------------------------------------------------------------


def test_wrap_angle_range_and_equivalence():
    rng = np.random.default_rng(RNG_SEED + 5)
    a = np.concatenate([rng.uniform(-60.0, 60.0, 5000), [0.0, np.pi, -np.pi, 3 * np.pi, -3 * np.pi, 2 * np.pi]])
    w = np.asarray(kin.wrap_angle(jnp.asarray(a)))
    assert np.all(w >= -np.pi) and np.all(w < np.pi)
    turns = (w - a) / (2 * np.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-12)
    # angles already inside the range are unchanged
    inside = rng.uniform(-3.0, 3.0, 100)
    np.testing.assert_allclose(np.asarray(kin.wrap_angle(jnp.asarray(inside))), inside, atol=1e-15)
    assert float(kin.wrap_angle(jnp.asarray(np.pi))) == pytest.approx(-np.pi)


def test_wrap_angle_range_at_float_edges():
    # just below -pi, (a + pi) % 2 pi can round up to 2 pi; the result must still be < pi
    edges = np.array([np.nextafter(-np.pi, -np.inf), np.nextafter(np.pi, np.inf), np.nextafter(np.pi, 0.0), -5e-16])
    w = np.asarray(kin.wrap_angle(jnp.asarray(edges)))
    assert np.all(w >= -np.pi) and np.all(w < np.pi)
    turns = (w - edges) / (2 * np.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-15)


def test_pose_error_wraps_angles_but_not_positions():
    eta = jnp.array([[12.0, -3.0, 10.0, 3.0, 0.2, 3.1]])
    eta_r = jnp.array([[2.0, 4.0, 10.0, -3.0, 0.1, -3.1]])
    e = np.asarray(kin.pose_error(eta, eta_r))[0]
    np.testing.assert_allclose(e[:3], [10.0, -7.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(e[3], 6.0 - 2 * np.pi, atol=1e-14)
    np.testing.assert_allclose(e[4], 0.1, atol=1e-15)
    np.testing.assert_allclose(e[5], 6.2 - 2 * np.pi, atol=1e-14)
    assert e[5] == pytest.approx(-0.0832, abs=1e-4)


# --- singularity check -----------------------------------------------------------------


@pytest.mark.parametrize("theta", [np.pi / 2, -np.pi / 2])
def test_check_attitude_raises_at_the_pitch_singularity(theta):
    eta = np.zeros((2, 6))
    eta[1, 4] = theta
    with pytest.raises(KinematicsError) as err:
        kin.check_attitude(eta, names=["AUV1", "AUV2"])
    msg = str(err.value)
    assert "pitch" in msg and "90" in msg and "AUV2" in msg


def test_check_attitude_passes_away_from_the_singularity():
    eta = np.zeros((3, 6))
    eta[:, 4] = [0.3, -1.2, 1.5]
    assert kin.check_attitude(eta) is None
    assert kin.check_attitude(np.array([0, 0, 0, 0, 0.3, 0])) is None


# --- level attitude (roll and pitch identically zero) ---------------------------------


def test_level_forms_equal_the_general_forms_at_zero_attitude():
    """At phi = theta = 0 the reduced R_z(psi), T = I, T^-1 = I give exactly the general values."""
    rng = np.random.default_rng(RNG_SEED + 7)
    n = 64
    eta = np.zeros((n, 6))
    eta[:, :3] = rng.normal(scale=50.0, size=(n, 3))
    eta[:, 5] = rng.uniform(-20.0, 20.0, size=n)  # many turns, both signs
    nu = rng.normal(size=(n, 6))
    nu[:, 3:5] = 0.0
    w = rng.normal(size=(n, 6))
    for general, level in (
        (kin.eta_dot(eta, nu), kin.eta_dot(eta, nu, level=True)),
        (kin.body_velocity(eta, w), kin.body_velocity(eta, w, level=True)),
    ):
        np.testing.assert_array_equal(np.asarray(level), np.asarray(general))
    # and both equal the independent rotation R_z(psi) of the body velocity
    expected = np.einsum("nij,nj->ni", np.array([rz(p) for p in eta[:, 5]]), nu[:, :3])
    np.testing.assert_allclose(np.asarray(kin.eta_dot(eta, nu, level=True))[:, :3], expected, rtol=0, atol=1e-12)


def test_level_trig_ignores_roll_and_pitch_entries():
    """level=True is a promise about the state: it uses cos = 1, sin = 0 for roll and pitch."""
    eta = np.array([[0.0, 0.0, 0.0, 0.3, -0.2, 1.0]])
    trig = kin.attitude_trig(eta, level=True)
    assert (trig.c_phi, trig.s_phi, trig.c_theta, trig.s_theta) == (1.0, 0.0, 1.0, 0.0)
    general = kin.attitude_trig(eta)
    np.testing.assert_allclose(
        [float(general.c_phi[0]), float(general.s_theta[0])], [math.cos(0.3), math.sin(-0.2)], rtol=1e-15
    )
