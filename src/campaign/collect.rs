//! Collecting a campaign into one table: a row per stored state of every run file the
//! campaign wrote (its grid point's physical parameters from the run file's own
//! recipe, the branch-table scalars Ē, E_bend, E_strain, γ̄, γ̃, P̄, n_neg, stable, and
//! the class and scalar features `vesicle analyze --store` wrote for that state), a row
//! per special point of each trace (folds, branch points), and a row per energy
//! crossing between two runs of the same grid point (the crossings of
//! [`crate::analysis::crossing::compare`], the ones `vesicle compare` reports).
//!
//! Numbers are written as the shortest decimal that reads back to the same f64, so
//! two tables of the same states are equal text. Missing values (γ̃ of a fluid, a
//! state without analysis) are empty cells in CSV and NaN in HDF5 (whose datasets
//! are typed columns; text columns are variable-length strings there).

use super::plan::Index;
use crate::analysis::crossing::{compare, Branch, BranchState};
use crate::error::{Error, Result};
use crate::io::run_file::RunFile;
use crate::io::write_atomically;
use crate::model::ReducedScalars;
use std::collections::BTreeMap;
use std::path::Path;

/// A table cell.
#[derive(Clone, Debug, PartialEq)]
pub enum Cell {
    Num(f64),
    Text(String),
    Empty,
}

impl Cell {
    pub fn num(&self) -> Option<f64> {
        match self {
            Cell::Num(x) => Some(*x),
            _ => None,
        }
    }
    pub fn text(&self) -> Option<&str> {
        match self {
            Cell::Text(s) => Some(s),
            _ => None,
        }
    }
}

/// The text columns (every other column is a number).
pub const TEXT_COLUMNS: [&str; 5] = ["kind", "job", "other_job", "mesh", "class"];

/// The columns, in order.
pub const COLUMNS: [&str; 31] = [
    "kind",
    "job",
    "other_job",
    "solid_fraction",
    "tbar",
    "beta",
    "poisson",
    "spontaneous_curvature",
    "mesh",
    "state",
    "vbar",
    "energy",
    "bending",
    "strain",
    "tension",
    "strain_tension",
    "pressure",
    "n_neg",
    "stable",
    "class",
    "margin",
    "solid_radius_over_r",
    "strain_fraction",
    "mean_abs_h_r",
    "mean_abs_k_r2",
    "turning_angle",
    "wrinkle_number",
    "wrinkle_length_over_w",
    "max_nonaxisymmetry",
    "rim_peaks",
    "crumples",
];

/// The collected table.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    pub rows: Vec<Vec<Cell>>,
}

fn column_index(name: &str) -> usize {
    COLUMNS
        .iter()
        .position(|c| *c == name)
        .expect("a known column")
}

/// The branch of a run file: its `/branch` rows in state order.
pub fn branch_of(run: &RunFile) -> Result<Branch> {
    let column = |name: &str| run.column(name);
    let (vbar, energy, pressure, tension, n_neg, stable) = (
        column("vbar")?,
        column("energy")?,
        column("pressure")?,
        column("tension")?,
        column("n_neg")?,
        column("stable")?,
    );
    let states = (0..run.n_states())
        .filter_map(|index| {
            Some(BranchState {
                index,
                vbar: vbar.at_state(index)?,
                energy: energy.at_state(index)?,
                pressure: pressure.at_state(index)?,
                tension: tension.at_state(index)?,
                n_neg: n_neg.at_state(index)? as usize,
                stable: stable.at_state(index)? != 0.0,
            })
        })
        .collect();
    Ok(Branch {
        name: run.path().to_string(),
        states,
    })
}

/// The analysis scalars of state k as named numbers, and its class.
fn analysis_of(run: &RunFile, k: usize) -> Result<(BTreeMap<String, f64>, Option<String>)> {
    let Some(a) = run.annotation(&format!("analysis/{k:06}"))? else {
        return Ok((BTreeMap::new(), None));
    };
    let class = a
        .strings
        .iter()
        .find(|(n, _)| n == "class")
        .map(|(_, v)| v.clone());
    Ok((
        a.scalars
            .into_iter()
            .map(|(n, v)| (n, v.as_f64()))
            .collect(),
        class,
    ))
}

/// Collects every run file of the campaign in `dir` (module doc). Runs still missing
/// are left out and named in the returned list.
pub fn collect(dir: &Path, index: &Index) -> Result<(Table, Vec<String>)> {
    let mut rows = Vec::new();
    let mut missing = Vec::new();
    // Runs of each grid point, for the crossings.
    let mut by_point: BTreeMap<String, Vec<(String, Branch, Vec<Cell>)>> = BTreeMap::new();
    for job in &index.jobs {
        let Some(run_path) = job.run_file() else {
            continue;
        };
        let path = dir.join(run_path);
        let run = match RunFile::open(&path) {
            Ok(r) if r.is_complete() => r,
            _ => {
                missing.push(job.name.clone());
                continue;
            }
        };
        let p = run.parameters();
        let mut base = vec![Cell::Empty; COLUMNS.len()];
        let set = |row: &mut Vec<Cell>, name: &str, cell: Cell| row[column_index(name)] = cell;
        let num = |x: Option<f64>| x.filter(|x| x.is_finite()).map_or(Cell::Empty, Cell::Num);
        set(&mut base, "job", Cell::Text(job.name.clone()));
        set(&mut base, "solid_fraction", num(p.solid_fraction));
        if p.solid_fraction.is_some() {
            set(&mut base, "tbar", Cell::Num(p.tbar));
            set(&mut base, "beta", Cell::Num(p.beta));
            set(&mut base, "poisson", Cell::Num(p.poisson));
        }
        set(
            &mut base,
            "spontaneous_curvature",
            Cell::Num(p.spontaneous_curvature),
        );
        set(
            &mut base,
            "mesh",
            Cell::Text(run.header().mesh_name.clone()),
        );
        // The state's reduced scalars and its stability, as the branch table has them.
        let branch_columns: Vec<&str> = ReducedScalars::NAMES
            .into_iter()
            .chain(["n_neg", "stable"])
            .collect();
        let columns: Vec<_> = branch_columns.iter().map(|c| run.column(c).ok()).collect();
        for k in 0..run.n_states() {
            let mut row = base.clone();
            set(&mut row, "kind", Cell::Text("state".into()));
            set(&mut row, "state", Cell::Num(k as f64));
            for (name, column) in branch_columns.iter().zip(&columns) {
                set(
                    &mut row,
                    name,
                    num(column.as_ref().and_then(|c| c.at_state(k))),
                );
            }
            let (features, class) = analysis_of(&run, k)?;
            if let Some(class) = class {
                set(&mut row, "class", Cell::Text(class));
            }
            for name in &COLUMNS[column_index("margin")..] {
                if let Some(&x) = features.get(*name) {
                    set(&mut row, name, num(Some(x)));
                }
            }
            rows.push(row);
        }
        if let Some(points) = run.special_points()? {
            let get = |name: &str, i: usize| {
                points
                    .iter()
                    .find(|c| c.name == name)
                    .and_then(|c| c.values.get(i))
                    .map(|v| v.as_f64())
            };
            let n = points.first().map_or(0, |c| c.values.len());
            for i in 0..n {
                let kind = match get("kind", i).map(|k| k as i64) {
                    Some(0) => "fold",
                    Some(1) => "branch_point",
                    _ => "crossing",
                };
                let mut row = base.clone();
                set(&mut row, "kind", Cell::Text(kind.into()));
                set(&mut row, "state", num(get("state_before", i)));
                for name in ReducedScalars::NAMES {
                    set(&mut row, name, num(get(name, i)));
                }
                rows.push(row);
            }
        }
        let point = serde_json::to_string(&job.point)?;
        if let Ok(branch) = branch_of(&run) {
            by_point
                .entry(point)
                .or_default()
                .push((job.name.clone(), branch, base));
        }
    }
    for runs in by_point.values() {
        for (i, (name_a, a, base)) in runs.iter().enumerate() {
            for (name_b, b, _) in &runs[i + 1..] {
                // Branches that cannot be compared (one state, one v̄) have no crossing.
                let Ok(comparison) = compare(a, b) else {
                    continue;
                };
                for c in comparison.crossings {
                    let mut row = base.clone();
                    let set = |row: &mut Vec<Cell>, name: &str, cell: Cell| {
                        row[column_index(name)] = cell
                    };
                    set(&mut row, "kind", Cell::Text("crossing".into()));
                    set(&mut row, "job", Cell::Text(name_a.clone()));
                    set(&mut row, "other_job", Cell::Text(name_b.clone()));
                    set(&mut row, "vbar", Cell::Num(c.vbar));
                    set(&mut row, "energy", Cell::Num(c.energy));
                    set(&mut row, "tension", Cell::Num(c.tension_a));
                    set(&mut row, "pressure", Cell::Num(c.pressure_a));
                    rows.push(row);
                }
            }
        }
    }
    Ok((Table { rows }, missing))
}

impl Table {
    /// The table as CSV (a header line, then one line per row).
    pub fn to_csv(&self) -> String {
        let mut s = COLUMNS.join(",");
        s.push('\n');
        for row in &self.rows {
            let cells: Vec<String> = row
                .iter()
                .map(|c| match c {
                    Cell::Num(x) => x.to_string(),
                    Cell::Text(t) if t.contains([',', '"', '\n']) => {
                        format!("\"{}\"", t.replace('"', "\"\""))
                    }
                    Cell::Text(t) => t.clone(),
                    Cell::Empty => String::new(),
                })
                .collect();
            s += &cells.join(",");
            s.push('\n');
        }
        s
    }

    /// Parses a table written by [`Table::to_csv`].
    pub fn from_csv(text: &str, path: &str) -> Result<Table> {
        let bad = |line: usize, message: String| Error::Campaign {
            path: path.into(),
            message: format!("line {line}: {message}"),
        };
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
        if header != COLUMNS {
            return Err(bad(
                1,
                format!(
                    "not a campaign table: the header must be {}",
                    COLUMNS.join(",")
                ),
            ));
        }
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            let cells = split_csv(line);
            if cells.len() != COLUMNS.len() {
                return Err(bad(
                    i + 2,
                    format!("{} cells, expected {}", cells.len(), COLUMNS.len()),
                ));
            }
            let row = cells
                .into_iter()
                .zip(COLUMNS)
                .map(|(c, name)| {
                    if c.is_empty() {
                        Ok(Cell::Empty)
                    } else if TEXT_COLUMNS.contains(&name) {
                        Ok(Cell::Text(c))
                    } else {
                        c.parse()
                            .map(Cell::Num)
                            .map_err(|_| bad(i + 2, format!("{name} = {c:?} is not a number")))
                    }
                })
                .collect::<Result<Vec<_>>>()?;
            rows.push(row);
        }
        Ok(Table { rows })
    }

    /// The column `name` of every row.
    pub fn column(&self, name: &str) -> impl Iterator<Item = &Cell> {
        let i = column_index(name);
        self.rows.iter().map(move |r| &r[i])
    }

    /// Writes the table, CSV or HDF5 by the extension (.csv, .h5), atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        let io = |source| Error::Io {
            path: path.display().to_string(),
            source,
        };
        match path.extension().and_then(|e| e.to_str()) {
            Some("csv") => write_atomically(path, self.to_csv().as_bytes()).map_err(io),
            Some("h5") => {
                let temp = crate::io::temporary_beside(path).map_err(io)?;
                let result = self
                    .write_hdf5(&temp)
                    .and_then(|()| std::fs::rename(&temp, path).map_err(io));
                if result.is_err() {
                    let _ = std::fs::remove_file(&temp);
                }
                result
            }
            _ => Err(Error::OutputFormat {
                path: path.display().to_string(),
            }),
        }
    }

    fn write_hdf5(&self, path: &Path) -> Result<()> {
        use h5::types::VarLenUnicode;
        use hdf5_metno as h5;
        let shown = path.display().to_string();
        let fail = |e: h5::Error| Error::Campaign {
            path: shown.clone(),
            message: format!("cannot write the HDF5 table: {e}"),
        };
        let file = h5::File::create(path).map_err(fail)?;
        let group = file.create_group("table").map_err(fail)?;
        for (i, name) in COLUMNS.iter().enumerate() {
            if TEXT_COLUMNS.contains(name) {
                let data: Vec<VarLenUnicode> = self
                    .rows
                    .iter()
                    .map(|r| r[i].text().unwrap_or("").parse().unwrap_or_default())
                    .collect();
                group
                    .new_dataset_builder()
                    .with_data(&data)
                    .create(*name)
                    .map_err(fail)?;
            } else {
                let data: Vec<f64> = self
                    .rows
                    .iter()
                    .map(|r| r[i].num().unwrap_or(f64::NAN))
                    .collect();
                group
                    .new_dataset_builder()
                    .with_data(&data)
                    .create(*name)
                    .map_err(fail)?;
            }
        }
        file.flush().map_err(fail)?;
        Ok(())
    }

    /// Reads a table written by [`Table::write`] (CSV or HDF5, by the extension).
    pub fn read(path: &Path) -> Result<Table> {
        let shown = path.display().to_string();
        if path.extension().is_some_and(|e| e == "h5") {
            use h5::types::VarLenUnicode;
            use hdf5_metno as h5;
            let fail = |e: h5::Error| Error::Campaign {
                path: shown.clone(),
                message: format!("not a campaign table: {e}"),
            };
            let file = h5::File::open(path).map_err(fail)?;
            let group = file.group("table").map_err(fail)?;
            let mut columns: Vec<Vec<Cell>> = Vec::new();
            for name in COLUMNS {
                let ds = group.dataset(name).map_err(fail)?;
                columns.push(if TEXT_COLUMNS.contains(&name) {
                    ds.read_raw::<VarLenUnicode>()
                        .map_err(fail)?
                        .into_iter()
                        .map(|s| {
                            if s.as_str().is_empty() {
                                Cell::Empty
                            } else {
                                Cell::Text(s.as_str().into())
                            }
                        })
                        .collect()
                } else {
                    ds.read_raw::<f64>()
                        .map_err(fail)?
                        .into_iter()
                        .map(|x| {
                            if x.is_nan() {
                                Cell::Empty
                            } else {
                                Cell::Num(x)
                            }
                        })
                        .collect()
                });
            }
            let n = columns.first().map_or(0, Vec::len);
            let rows = (0..n)
                .map(|i| columns.iter().map(|c| c[i].clone()).collect())
                .collect();
            return Ok(Table { rows });
        }
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: shown.clone(),
            source,
        })?;
        Table::from_csv(&text, &shown)
    }
}

/// The cells of one CSV line (double quotes around a cell with commas).
fn split_csv(line: &str) -> Vec<String> {
    let mut cells = vec![String::new()];
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                cells.last_mut().expect("one cell").push('"');
            }
            ('"', _) => quoted = !quoted,
            (',', false) => cells.push(String::new()),
            (c, _) => cells.last_mut().expect("one cell").push(c),
        }
    }
    cells
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_reads_back_from_csv_exactly() {
        let mut row = vec![Cell::Empty; COLUMNS.len()];
        row[0] = Cell::Text("state".into());
        row[1] = Cell::Text("a,b".into());
        row[10] = Cell::Num(0.1 + 0.2);
        row[11] = Cell::Num(-1.234_567_890_123_456_7e-300);
        let t = Table { rows: vec![row] };
        assert_eq!(Table::from_csv(&t.to_csv(), "t.csv").unwrap(), t);
    }
}
