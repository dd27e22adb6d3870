#!/usr/bin/env python3
"""Reads a vesicle run file with h5py (independently of the Rust reader) and prints one
JSON object: the root attributes, every state's arrays as hexadecimal floats (exact) and
scalars, the branch table, and the check of the XDMF sidecar (every DataItem names a
dataset of the HDF5 file with the stated shape). Used by tests/hdf5.rs.

    python3 tests/read_run.py RUN.h5
"""
import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np


def plain(value):
    """An attribute as JSON: strings as text, numbers as hex floats or ints."""
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, str):
        return value
    if isinstance(value, (np.integer, int)):
        return int(value)
    return float(value).hex()


def hexes(dataset):
    return [float(x).hex() for x in np.asarray(dataset, dtype=np.float64).ravel()]


def xdmf_check(h5_path, f):
    """Problems of the sidecar (an empty list when every reference resolves)."""
    xdmf = h5_path.with_suffix(".xdmf")
    root = ET.parse(xdmf).getroot()
    problems, grids = [], root.findall("./Domain/Grid/Grid")
    for item in root.iter("DataItem"):
        if item.get("Format") == "XML":  # a state's scalar, written inline
            float(item.text)
            continue
        name, _, path = item.text.strip().partition(":")
        dims = [int(d) for d in item.get("Dimensions").split()]
        if name != h5_path.name:
            problems.append(f"{item.text} names another file")
        elif path not in f:
            problems.append(f"{path} missing")
        elif list(f[path].shape) != dims:
            problems.append(f"{path} has shape {f[path].shape}, XDMF says {dims}")
    return {"grids": len(grids), "problems": problems,
            "times": [float(g.find("Time").get("Value")) for g in grids]}


def main():
    path = Path(sys.argv[1])
    with h5py.File(path, "r") as f:
        out = {"attrs": {k: plain(v) for k, v in f.attrs.items()}, "states": [],
               "branch": {}}
        for k in range(int(f.attrs["n_states"])):
            g = f[f"states/{k:06d}"]
            out["states"].append({
                "attrs": {a: plain(v) for a, v in g.attrs.items()},
                "arrays": {name: {"shape": list(g[name].shape), "data": hexes(g[name])}
                           for name in g},
            })
        for name, column in f["branch"].items():
            out["branch"][name] = {"first_state": int(column.attrs["first_state"]),
                                   "values": [plain(v) for v in column[:]]}
        out["mesh"] = {name: list(f["mesh"][name].shape) for name in f["mesh"]}
        out["filters"] = list(f["states/000000/H"]._filters.keys()) if out["states"] else []
        out["xdmf"] = xdmf_check(path, f)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
