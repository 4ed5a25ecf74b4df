"""Arguments and helpers shared by the sub-commands."""
from __future__ import annotations

import json
import os
from pathlib import Path

from fcsim.config import VehicleConfig, load_vehicle
from fcsim.errors import InputError


def add_vehicle_argument(parser) -> None:
    parser.add_argument("--vehicle", metavar="FILE", default=None,
                        help="vehicle file (default: configs/vehicles/daza-quad.toml)")


def vehicle_from_args(args) -> VehicleConfig:
    return load_vehicle(args.vehicle)


def write_json(path: str | os.PathLike, obj) -> None:
    """Write JSON atomically (temporary file, then rename) so a reader never sees half a file."""
    p = Path(path)
    if p.parent and not p.parent.exists():
        raise InputError(f"--json {p}: directory {p.parent} does not exist")
    tmp = p.with_name(p.name + ".tmp")
    with tmp.open("w") as fh:
        json.dump(obj, fh, indent=2, allow_nan=False)
        fh.write("\n")
    os.replace(tmp, p)
