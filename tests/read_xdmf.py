#!/usr/bin/env python3
"""Reads the XDMF sidecar of a run file with another program's reader and prints, as one
JSON object, what that reader sees at every time step: the time, the points, the point
arrays `position`, `displacement`, `Normals` (floats as exact hexadecimal) and the
grid-centred scalars. tests/hdf5.rs compares it with the run file bit for bit.

    python3 tests/read_xdmf.py meshio RUN.xdmf      # meshio's TimeSeriesReader
    pvpython tests/read_xdmf.py paraview RUN.xdmf   # ParaView's XDMF 3 reader
"""
import json
import sys


def hexes(values):
    return [float(x).hex() for x in values]


def flat(array):
    return [x for row in array for x in (row if hasattr(row, "__len__") else [row])]


def meshio_steps(path):
    import meshio

    out = []
    with meshio.xdmf.TimeSeriesReader(path) as reader:
        points, _cells = reader.read_points_cells()
        for k in range(reader.num_steps):
            t, point_data, _cell_data = reader.read_data(k)
            out.append({
                "time": float(t).hex(),
                "points": hexes(flat(points)),
                "arrays": {name: hexes(flat(point_data[name]))
                           for name in ("position", "displacement", "Normals")
                           if name in point_data},
                "point_arrays": sorted(point_data),
                "field": {},
            })
    return out


def paraview_steps(path):
    from paraview import servermanager
    from paraview.simple import XDMFReader

    reader = XDMFReader(FileNames=[path])
    reader.UpdatePipelineInformation()
    out = []
    for t in reader.TimestepValues or [0.0]:
        reader.UpdatePipeline(t)
        data = servermanager.Fetch(reader)
        pts = data.GetPoints().GetData()
        point_data, field = data.GetPointData(), data.GetFieldData()

        def values(array):
            return [array.GetComponent(i, c) for i in range(array.GetNumberOfTuples())
                    for c in range(array.GetNumberOfComponents())]

        names = [point_data.GetArrayName(i) for i in range(point_data.GetNumberOfArrays())]
        out.append({
            "time": float(t).hex(),
            "points": hexes(values(pts)),
            "arrays": {name: hexes(values(point_data.GetArray(name)))
                       for name in ("position", "displacement", "Normals") if name in names},
            "point_arrays": sorted(names),
            "field": {field.GetArrayName(i): float(field.GetArray(i).GetValue(0)).hex()
                      for i in range(field.GetNumberOfArrays())},
        })
    return out


def main():
    reader, path = sys.argv[1], sys.argv[2]
    steps = meshio_steps(path) if reader == "meshio" else paraview_steps(path)
    print(json.dumps({"reader": reader, "steps": steps}))


if __name__ == "__main__":
    main()
