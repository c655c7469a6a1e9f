"""The Result: an xarray Dataset with a fixed, documented schema, saved as NetCDF.

Schema (later versions add variables, never rename these):

==========  ===========================  ==========================================
variable    dims                         meaning (units)
==========  ===========================  ==========================================
time        (time)                       simulated time (s)
vehicle     (vehicle)                    0..N-1; ``vehicle_name`` holds the names
eta         (time, vehicle, eta_dof)     pose x, y, z (m), phi, theta, psi (rad), {I}
nu          (time, vehicle, nu_dof)      body velocity u, v, w (m/s), p, q, r (rad/s)
tau         (time, vehicle, nu_dof)      commanded body forces (N) and moments (N m)
eta_ref     (time, vehicle, eta_dof)     reference pose (formation), {I}
nu_ref      (time, vehicle, nu_dof)      reference body velocity J^-1(eta_ref) eta_ref_dot
alpha_hat   (time, vehicle, param)       parameter estimates (units per ``param_units``)
s           (time, vehicle, nu_dof)      sliding variable nu - nu_r (eq 10), {B}
lyapunov    (time, vehicle)              V of eq 19 over the adapted parameters (J)
control_effort (time, vehicle)           running integral of ||tau||^2 dt (N^2 s),
                                         integrated with the state
==========  ===========================  ==========================================

``formation_offset`` (vehicle, axis; m) holds each vehicle's slot in the path frame;
``pair_i``, ``pair_j`` (pair) and ``desired_distance`` (pair, m) name the formation's edges
(the pairs the metrics report) and their desired distances. The resolved scenario travels with the file as the TOML text in the global attribute
``scenario_toml``.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

from shoal.errors import OutputError
from shoal.formation.geometry import desired_distances

ETA_DOFS = ("x", "y", "z", "phi", "theta", "psi")
NU_DOFS = ("u", "v", "w", "p", "q", "r")
ETA_UNITS = "m (x, y, z); rad (phi, theta, psi)"
NU_UNITS = "m/s (u, v, w); rad/s (p, q, r)"
TAU_UNITS = "N (X, Y, Z); N m (K, M, N)"

#: Units of each named parameter (alpha entries).
PARAM_UNITS = {
    "m11": "kg", "m22": "kg", "m33": "kg", "m44": "kg m^2",
    "d11": "kg/m", "d22": "kg/m", "d33": "kg/m", "d44": "kg m^2",
    "d11_lin": "kg/s", "d22_lin": "kg/s", "d33_lin": "kg/s", "d44_lin": "kg m^2/s",
}  # fmt: skip


def make_dataset(t, xs, outputs, *, names, param_names, attrs) -> xr.Dataset:
    """Assemble the Result from logged states ``xs`` and derived ``outputs`` (numpy arrays)."""
    dims3 = ("time", "vehicle")
    ds = xr.Dataset(
        {
            "eta": (dims3 + ("eta_dof",), np.asarray(xs["eta"]), {"units": ETA_UNITS, "long_name": "pose in {I}"}),
            "nu": (dims3 + ("nu_dof",), np.asarray(xs["nu"]), {"units": NU_UNITS, "long_name": "body velocity"}),
            "tau": (
                dims3 + ("nu_dof",),
                np.asarray(outputs["tau"]),
                {"units": TAU_UNITS, "long_name": "commanded body forces and moments"},
            ),
            "eta_ref": (
                dims3 + ("eta_dof",),
                np.asarray(outputs["eta_ref"]),
                {"units": ETA_UNITS, "long_name": "reference pose"},
            ),
            "nu_ref": (
                dims3 + ("nu_dof",),
                np.asarray(outputs["nu_ref"]),
                {"units": NU_UNITS, "long_name": "reference body velocity"},
            ),
            "alpha_hat": (
                dims3 + ("param",),
                np.asarray(xs["alpha_hat"]),
                {
                    "units": "; ".join(f"{p}: {PARAM_UNITS.get(p, '1')}" for p in param_names),
                    "long_name": "parameter estimates",
                },
            ),
            "s": (
                dims3 + ("nu_dof",),
                np.asarray(outputs["s"]),
                {"units": NU_UNITS, "long_name": "sliding variable nu - nu_r"},
            ),
            "lyapunov": (
                dims3,
                np.asarray(outputs["lyapunov"]),
                {"units": "J", "long_name": "Lyapunov function V (eq 19)"},
            ),
            "control_effort": (
                dims3,
                np.asarray(xs["effort"]),
                {"units": "N^2 s", "long_name": "running integral of ||tau||^2 dt"},
            ),
        },
        coords={
            "time": ("time", np.asarray(t, dtype=float), {"units": "s"}),
            "vehicle": ("vehicle", np.arange(len(names)), {"units": "1"}),
            "vehicle_name": ("vehicle", np.array(names, dtype=str), {"units": "1"}),
            "eta_dof": ("eta_dof", np.array(ETA_DOFS), {"units": "1"}),
            "nu_dof": ("nu_dof", np.array(NU_DOFS), {"units": "1"}),
            "param": ("param", np.array(param_names), {"units": "1"}),
            "param_units": ("param", np.array([PARAM_UNITS.get(p, "1") for p in param_names]), {"units": "1"}),
        },
        attrs=dict(attrs),
    )
    return ds


def add_formation(ds: xr.Dataset, pairs, offsets) -> None:
    """Add the formation's geometry and the pairs the metrics report (in place).

    ``formation_offset`` (vehicle, axis = along, cross, down; m, path frame) is each
    vehicle's slot; coordinates ``pair_i``, ``pair_j`` (pair) name the formation's edges
    and ``desired_distance`` (pair, m) is ``||o_i - o_j||`` for each.
    """
    offsets = np.asarray(offsets, dtype=float)
    pairs = np.asarray(pairs, dtype=int).reshape(-1, 2)
    ds["formation_offset"] = (
        ("vehicle", "axis"),
        offsets,
        {"units": "m", "long_name": "formation slot in the path frame (along, cross-track to starboard, down)"},
    )
    ds.coords["axis"] = ("axis", np.array(["along", "cross", "down"]), {"units": "1"})
    ds.coords["pair_i"] = ("pair", pairs[:, 0], {"units": "1", "long_name": "first vehicle of the pair"})
    ds.coords["pair_j"] = ("pair", pairs[:, 1], {"units": "1", "long_name": "second vehicle of the pair"})
    desired = desired_distances(offsets, pairs.tolist())
    ds["desired_distance"] = (("pair",), desired, {"units": "m", "long_name": "desired distance of the pair"})


def write_atomic(path: Path, write) -> None:
    """Call ``write(tmp_path)`` on a temporary name in ``path``'s folder, then rename onto ``path``.

    A failure leaves nothing at ``path`` (and no temporary file behind).
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 would make results private by accident
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save(ds: xr.Dataset, path: Path) -> None:
    """Save the Result as NetCDF-4 (h5netcdf) atomically."""
    try:
        write_atomic(Path(path), lambda p: ds.to_netcdf(p, engine="h5netcdf"))
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None


def load(path) -> xr.Dataset:
    """Open a saved Result (loaded into memory)."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()
