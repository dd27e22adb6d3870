//! The XDMF 3 sidecar of a run file: a temporal collection of the stored states on
//! the refined mesh, so that ParaView, VisIt and meshio open `run.xdmf` as a time
//! series.
//!
//! Each state's grid has
//! - the geometry `surface_points` and the topology `/mesh/refined_triangles`;
//! - point data: `position` (the same points as a vector, for readers that keep the
//!   first grid's geometry for every step, as meshio's `TimeSeriesReader` does),
//!   `displacement` (from state 0: state 0's geometry plus it is the state's), `Normals`
//!   (outward unit normals of the limit surface), `mean_curvature_H`,
//!   `gaussian_curvature_K`, `strain_norm`;
//! - cell data `solid` (`/mesh/refined_solid`);
//! - grid-centred attributes (ParaView's field data) with the state's scalars under
//!   their run-file names ([`is_grid_scalar`]). meshio's reader refuses a `Center="Grid"`
//!   attribute inside a step, so they are written once per state in an `Information`
//!   element of the domain and pulled into the state's grid by an `xi:include`:
//!   ParaView resolves it, meshio skips it.
//!
//! Time is the trace's `arclength` when every state has one, else v̄ when it
//! increases strictly over the states, else the state index; the domain's
//! `Information` element `time` says which. Increasing, not merely monotone: ParaView
//! 5.11's reader shows no time step at all for a collection whose times decrease (as
//! v̄ does along a deflation sweep), so such a sweep gets the state index, with v̄ in
//! the field data. The XML only points into the HDF5 file (`run.h5:/states/000003/H`, by
//! file *name*, so the pair can be moved together); all arrays stay in the HDF5 file,
//! the scalars are also written into the XML (shortest round-trip decimal form, so
//! they read back bitwise). The writer rewrites the whole sidecar atomically after
//! every state ([`super::write_atomically`]), so it always lists exactly the states the
//! HDF5 file holds and is never half-written.

use crate::model::ReducedScalars;
use std::fmt::Write as _;

/// What the sidecar needs to know about the run file.
#[derive(Clone, Debug)]
pub struct XdmfLayout {
    /// File name of the HDF5 file, relative to the sidecar.
    pub h5_name: String,
    pub n_vertices: usize,
    pub n_triangles: usize,
}

/// Dataset paths of the refined mesh and of state k, shared with the run-file writer.
pub const TRIANGLES: &str = "/mesh/refined_triangles";
pub const SOLID_TRIANGLES: &str = "/mesh/refined_solid";

/// Group of state k (`/states/000003`).
pub fn state_group(k: usize) -> String {
    format!("/states/{k:06}")
}

/// Scalar point fields drawn by the sidecar: (dataset name in the state group, shown name).
pub const POINT_FIELDS: [(&str, &str); 3] = [
    ("H", "mean_curvature_H"),
    ("K", "gaussian_curvature_K"),
    ("strain_norm", "strain_norm"),
];

/// Vector point fields: (dataset name in the state group, shown name). XDMF has no
/// attribute type for normals, so ParaView shows `Normals` as an ordinary vector
/// (docs/hdf5-layout.md says how to shade with it).
pub const VECTOR_FIELDS: [(&str, &str); 3] = [
    ("surface_points", "position"),
    ("displacement", "displacement"),
    ("normals", "Normals"),
];

/// Whether the state scalar `name` (run-file name) is given to readers as a
/// grid-centred attribute: the reduced scalars of the state, its stability and its
/// arclength along a trace.
pub fn is_grid_scalar(name: &str) -> bool {
    ReducedScalars::NAMES.contains(&name) || ["n_neg", "stable", "arclength"].contains(&name)
}

/// The time axis of the series (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeAxis {
    Arclength,
    Vbar,
    StateIndex,
}

impl TimeAxis {
    pub fn name(self) -> &'static str {
        match self {
            TimeAxis::Arclength => "arclength",
            TimeAxis::Vbar => "vbar",
            TimeAxis::StateIndex => "state index",
        }
    }
}

/// The scalars of one state, by run-file name (those of [`is_grid_scalar`]).
pub type StateScalarRow = Vec<(String, f64)>;

fn increasing(values: &[f64]) -> bool {
    values.windows(2).all(|w| w[1] > w[0])
}

/// The time axis and the time of each state (module doc).
pub fn times(states: &[StateScalarRow]) -> (TimeAxis, Vec<f64>) {
    let column = |name: &str| -> Option<Vec<f64>> {
        states
            .iter()
            .map(|row| row.iter().find(|(n, _)| n == name).map(|&(_, x)| x))
            .collect()
    };
    if let Some(s) = column("arclength").filter(|s| increasing(s)) {
        return (TimeAxis::Arclength, s);
    }
    if let Some(v) = column("vbar").filter(|v| increasing(v)) {
        return (TimeAxis::Vbar, v);
    }
    (
        TimeAxis::StateIndex,
        (0..states.len()).map(|k| k as f64).collect(),
    )
}

/// The sidecar's text for the given states (state k has the scalars `states[k]`).
pub fn xdmf(layout: &XdmfLayout, states: &[StateScalarRow]) -> String {
    let file = escape(&layout.h5_name);
    let (nv, nt) = (layout.n_vertices, layout.n_triangles);
    let item = |dims: &str, kind: &str, precision: u32, path: &str| {
        format!(
            "<DataItem Dimensions=\"{dims}\" NumberType=\"{kind}\" Precision=\"{precision}\" \
             Format=\"HDF\">{file}:{path}</DataItem>"
        )
    };
    let (axis, times) = times(states);
    let mut out = format!(
        "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n\
         <Xdmf Version=\"3.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n<Domain>\n\
         <Information Name=\"time\" Value=\"{}\"/>\n",
        axis.name()
    );
    // `write!` into a String cannot fail.
    for (k, row) in states.iter().enumerate() {
        let _ = writeln!(
            out,
            "<Information Name=\"{}\" Value=\"state scalars, included by the state's grid\">",
            scalars_name(k)
        );
        for (name, value) in row {
            let _ = writeln!(
                out,
                "<Attribute Name=\"{name}\" AttributeType=\"Scalar\" Center=\"Grid\">\
                 <DataItem Dimensions=\"1\" NumberType=\"Float\" Precision=\"8\" \
                 Format=\"XML\">{value:e}</DataItem></Attribute>"
            );
        }
        out.push_str("</Information>\n");
    }
    out.push_str("<Grid Name=\"states\" GridType=\"Collection\" CollectionType=\"Temporal\">\n");
    for (k, time) in times.iter().enumerate() {
        let group = state_group(k);
        let _ = write!(
            out,
            "<Grid Name=\"state {k:06}\" GridType=\"Uniform\">\n\
             <Time Value=\"{time:e}\"/>\n\
             <xi:include xpointer=\"xpointer(//Xdmf/Domain/Information[@Name=&quot;{}&quot;]/*)\"/>\n\
             <Topology TopologyType=\"Triangle\" NumberOfElements=\"{nt}\">{}</Topology>\n\
             <Geometry GeometryType=\"XYZ\">{}</Geometry>\n",
            scalars_name(k),
            item(&format!("{nt} 3"), "UInt", 4, TRIANGLES),
            item(
                &format!("{nv} 3"),
                "Float",
                8,
                &format!("{group}/surface_points")
            ),
        );
        for (name, shown) in VECTOR_FIELDS {
            let _ = writeln!(
                out,
                "<Attribute Name=\"{shown}\" AttributeType=\"Vector\" Center=\"Node\">{}</Attribute>",
                item(&format!("{nv} 3"), "Float", 8, &format!("{group}/{name}"))
            );
        }
        for (name, shown) in POINT_FIELDS {
            let _ = writeln!(
                out,
                "<Attribute Name=\"{shown}\" AttributeType=\"Scalar\" Center=\"Node\">{}</Attribute>",
                item(&nv.to_string(), "Float", 8, &format!("{group}/{name}"))
            );
        }
        let _ = write!(
            out,
            "<Attribute Name=\"solid\" AttributeType=\"Scalar\" Center=\"Cell\">{}</Attribute>\n\
             </Grid>\n",
            item(&nt.to_string(), "UChar", 1, SOLID_TRIANGLES)
        );
    }
    out.push_str("</Grid>\n</Domain>\n</Xdmf>\n");
    out
}

/// Name of the `Information` element holding state k's scalars.
fn scalars_name(k: usize) -> String {
    format!("state {k:06} scalars")
}

/// The file name as XML character data / attribute text.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(name: &str, values: &[f64]) -> Vec<StateScalarRow> {
        values
            .iter()
            .map(|&x| vec![(name.to_string(), x)])
            .collect()
    }

    #[test]
    fn time_is_the_arclength_or_an_increasing_vbar_else_the_state_index() {
        let s = rows("arclength", &[0.0, 0.1, 0.25]);
        assert_eq!(times(&s), (TimeAxis::Arclength, vec![0.0, 0.1, 0.25]));
        let up = rows("vbar", &[0.8, 0.85, 0.9]);
        assert_eq!(times(&up), (TimeAxis::Vbar, vec![0.8, 0.85, 0.9]));
        // Decreasing (a deflation sweep) or back and forth: the index.
        for v in [[0.9, 0.85, 0.8], [0.9, 0.85, 0.87]] {
            assert_eq!(
                times(&rows("vbar", &v)),
                (TimeAxis::StateIndex, vec![0.0, 1.0, 2.0])
            );
        }
        // A state without the column (an extra that appeared later): not that axis.
        let mut partial = rows("arclength", &[0.0, 0.1]);
        partial.insert(0, vec![]);
        assert_eq!(times(&partial).0, TimeAxis::StateIndex);
    }
}
