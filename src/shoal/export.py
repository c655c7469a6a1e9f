"""``shoal export``: a run's ``result.nc`` as files other tools read.

- CSV and Parquet: one tidy long table, a row per (time, vehicle, variable, component): columns
  ``time`` (s), ``vehicle`` (its name), ``variable`` (``eta``, ``nu``, ``tau``, ...), ``component`` (``x``,
  ``u``, ``X``, ...; empty for a scalar), ``value``, ``unit``. Parquet carries each column's unit in its
  field metadata (``unit``); the CSV's header names them (``time_s``).
- MCAP (the ``mcap`` package, ``pip install -e '.[export]'``): JSON messages with a JSON schema, per vehicle
  the topics ``/<vehicle>/pose`` (position, m; roll, pitch, yaw, rad), ``/<vehicle>/state`` (body velocities,
  pose error) and ``/<vehicle>/controls`` (forces and moments, N and N m), one message per logged sample,
  stamped with the run's time (ns from the start of the run).

Only variables logged over time per vehicle (dims ``(time, vehicle, ...)``) are exported.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from shoal.errors import OutputError, ParameterError

FORMATS = ("csv", "parquet", "mcap")


def component_units(var) -> list[tuple[str, str]]:
    """``(component, unit)`` of each entry of a variable's last dimension (one ``("", unit)`` for a scalar).

    A unit written ``"m (x, y, z); rad (phi, theta, psi)"`` names its components; otherwise the components
    are the dimension's labels, each with the whole unit."""
    units = str(var.attrs.get("units", ""))
    extra = var.dims[2:]
    if not extra:
        return [("", units)]
    labels = [str(v) for v in var[extra[0]].values] if extra[0] in var.coords else [str(i) for i in range(var.shape[2])]
    parts = re.findall(r"([^;()]+?)\s*\(([^)]*)\)", units)
    named = [(name.strip(), unit.strip()) for unit, names in parts for name in names.split(",")]
    if len(named) == len(labels):
        return named
    return [(label, units) for label in labels]


def logged(ds) -> list[str]:
    """The variables of ``ds`` logged over time per vehicle, of at most one further dimension."""
    return [k for k, v in ds.data_vars.items() if v.dims[:2] == ("time", "vehicle") and v.ndim <= 3]


def long_table(ds):
    """The Result ``ds`` as one tidy long pyarrow Table (module docstring)."""
    import pyarrow as pa

    time = np.asarray(ds["time"].values, dtype=float)
    names = [str(n) for n in ds["vehicle_name"].values]
    n_t, n = time.size, len(names)
    cols = {"time": [], "vehicle": [], "variable": [], "component": [], "value": [], "unit": []}
    for key in logged(ds):
        var = ds[key]
        values = np.asarray(var.values, dtype=float).reshape(n_t, n, -1)
        for c, (component, unit) in enumerate(component_units(var)):
            cols["time"].append(np.repeat(time, n))
            cols["vehicle"].append(np.tile(np.arange(n), n_t))
            cols["value"].append(values[:, :, c].reshape(-1))
            for field, text in (("variable", key), ("component", component), ("unit", unit)):
                cols[field].append(np.full(n_t * n, text, dtype=object))
    vehicle = np.concatenate(cols["vehicle"])
    schema = pa.schema([
        pa.field("time", pa.float64(), metadata={"unit": "s"}),
        pa.field("vehicle", pa.dictionary(pa.int32(), pa.string()), metadata={"unit": "1"}),
        pa.field("variable", pa.string()),
        pa.field("component", pa.string()),
        pa.field("value", pa.float64(), metadata={"unit": "given by the column unit"}),
        pa.field("unit", pa.string()),
    ])
    return pa.table(
        {
            "time": np.concatenate(cols["time"]),
            "vehicle": pa.DictionaryArray.from_arrays(pa.array(vehicle, pa.int32()), pa.array(names)),
            "variable": np.concatenate(cols["variable"]),
            "component": np.concatenate(cols["component"]),
            "value": np.concatenate(cols["value"]),
            "unit": np.concatenate(cols["unit"]),
        },
        schema=schema,
    )


#: The MCAP topics of a vehicle: (topic suffix, [(field, variable)]), each variable's components as fields.
TOPICS = (
    ("pose", [("eta", "eta")]),
    ("state", [("nu", "nu"), ("e_p", "e_p")]),
    ("controls", [("tau", "tau"), ("tau_cmd", "tau_cmd")]),
)


def _schema(title: str, fields: dict) -> bytes:
    props = {"time": {"type": "number", "description": "s from the start of the run"},
             "vehicle": {"type": "string"}}
    for field, comps in fields.items():
        props[field] = {"type": "object", "properties": {c: {"type": "number", "description": u} for c, u in comps}}
    return json.dumps({"title": title, "type": "object", "properties": props}).encode()


def write_mcap(ds, path: Path) -> None:
    """The Result ``ds`` as MCAP (module docstring)."""
    try:
        from mcap.writer import Writer
    except ImportError:
        raise OutputError("--format mcap needs the `mcap` package: pip install -e '.[export]'") from None
    time = np.asarray(ds["time"].values, dtype=float)
    stamps = np.round((time - time[0]) * 1e9).astype(np.int64)
    names = [str(n) for n in ds["vehicle_name"].values]
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="shoal")
        channels = []
        for suffix, spec in TOPICS:
            fields = {f: component_units(ds[v]) for f, v in spec if v in ds}
            if not fields:
                continue
            schema = writer.register_schema(name=f"shoal.{suffix}", encoding="jsonschema",
                                            data=_schema(f"shoal.{suffix}", fields))
            for v, name in enumerate(names):
                cid = writer.register_channel(topic=f"/{name}/{suffix}", message_encoding="json", schema_id=schema)
                values = {f: np.asarray(ds[var].values[:, v], dtype=float) for f, var in spec if var in ds}
                channels.append((cid, name, fields, values))
        for k, stamp in enumerate(stamps):
            for cid, name, fields, values in channels:
                msg = {"time": float(time[k]), "vehicle": name}
                for f, comps in fields.items():
                    msg[f] = {c: float(values[f][k, i]) for i, (c, _) in enumerate(comps)}
                writer.add_message(channel_id=cid, log_time=int(stamp), publish_time=int(stamp), sequence=k,
                                   data=json.dumps(msg, allow_nan=True).encode())
        writer.finish()


def export(folder, fmt: str, out=None) -> Path:
    """Write the run in ``folder`` (its ``result.nc``) as ``fmt`` (:data:`FORMATS`) to ``out`` (default
    ``folder/result.<fmt>``), atomically; returns the path."""
    from shoal.files import write_atomic
    from shoal.sim import result as result_mod

    if fmt not in FORMATS:
        raise ParameterError(f"--format {fmt}: not one of {', '.join(FORMATS)}; e.g. --format parquet")
    folder = Path(folder)
    source = folder / "result.nc"
    if not source.is_file():
        raise ParameterError(f"{folder} has no result.nc: give the output folder of `shoal run`")
    try:
        ds = result_mod.load(source)
    except (OSError, ValueError) as exc:
        raise ParameterError(f"cannot read {source}: {exc}") from None
    path = Path(out) if out is not None else folder / f"result.{fmt}"

    def write(p):
        if fmt == "mcap":
            write_mcap(ds, Path(p))
            return
        table = long_table(ds)
        if fmt == "parquet":
            import pyarrow.parquet as pq

            pq.write_table(table, p)
        else:
            import pyarrow as pa
            import pyarrow.csv as pcsv

            table = table.set_column(1, "vehicle", table.column("vehicle").cast(pa.string()))
            pcsv.write_csv(table.rename_columns(["time_s", "vehicle", "variable", "component", "value", "unit"]), p)

    try:
        write_atomic(path, write)
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path
