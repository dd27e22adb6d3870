#!/usr/bin/env python3
"""Reading a vesicle run file from Python: the branch table as a pandas DataFrame, the
branch diagram Ē(v̄) with matplotlib, and one state's surface coloured by its reduced
mean curvature H·R, read through the XDMF sidecar with meshio.

    python3 docs/examples/read_run.py RUN.h5 [--state K] -o FIGURE.png

Needs h5py, pandas, matplotlib and meshio (`pip install h5py pandas matplotlib meshio`).
The surface is drawn with matplotlib's plot_trisurf rather than pyvista or ParaView:
both of those need VTK and an off-screen OpenGL context, which a headless CI machine
does not have; matplotlib draws anywhere.
"""
import argparse

import h5py
import matplotlib

matplotlib.use("Agg")  # no display needed
import matplotlib.pyplot as plt  # noqa: E402
import meshio  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def branch_table(f):
    """/branch as a DataFrame indexed by state; a column that starts at a later state
    (an extra scalar) is NaN before it, and rows past n_states (a killed run) are cut."""
    n = int(f.attrs["n_states"])
    return pd.DataFrame({name: pd.Series(c[: n - c.attrs["first_state"]],
                                         index=range(c.attrs["first_state"], n))
                         for name, c in f["branch"].items()})


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run")
    parser.add_argument("--state", type=int, help="state to draw (default: the last)")
    parser.add_argument("-o", "--out", required=True)
    args = parser.parse_args()

    with h5py.File(args.run, "r") as f:
        branch = branch_table(f)
        radius = f.attrs["radius"]
        units = {name: f["branch"][name].attrs["units"] for name in ("vbar", "energy")}
    k = len(branch) - 1 if args.state is None else args.state
    print(branch[["vbar", "energy", "tension", "n_neg"]].describe().loc[["min", "max"]])

    # The state through the XDMF sidecar: meshio keeps state 0's geometry for every
    # step, so the state's own points are its point array `position`.
    with meshio.xdmf.TimeSeriesReader(args.run.removesuffix(".h5") + ".xdmf") as reader:
        _points, cells = reader.read_points_cells()
        _time, point_data, _ = reader.read_data(k)
    x = point_data["position"]
    triangles = cells[0].data
    h_r = point_data["mean_curvature_H"] * radius

    fig = plt.figure(figsize=(11, 4.5))
    ax = fig.add_subplot(1, 2, 1)
    stable = branch["stable"] == 1
    ax.plot(branch["vbar"], branch["energy"], "-", color="0.6", lw=1)
    ax.plot(branch["vbar"][stable], branch["energy"][stable], "o", ms=3, label="stable")
    ax.plot(branch["vbar"][~stable], branch["energy"][~stable], "x", ms=4, label="unstable")
    ax.plot(branch["vbar"][k], branch["energy"][k], "s", mfc="none", ms=9, label=f"state {k}")
    ax.set_xlabel(f"reduced volume v̄ (units {units['vbar']})")
    ax.set_ylabel(f"energy Ē (units {units['energy']})")
    ax.legend()

    ax = fig.add_subplot(1, 2, 2, projection="3d")
    surface = ax.plot_trisurf(x[:, 0], x[:, 1], x[:, 2], triangles=triangles,
                              cmap="coolwarm", linewidth=0, antialiased=False)
    surface.set_array(h_r[triangles].mean(axis=1))  # one colour per triangle
    fig.colorbar(surface, ax=ax, shrink=0.7, label="H·R")
    ax.set_box_aspect(np.ptp(x, axis=0))
    ax.set_axis_off()
    ax.set_title(f"state {k}: v̄ = {branch['vbar'][k]:.4f}, Ē = {branch['energy'][k]:.4f}")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
