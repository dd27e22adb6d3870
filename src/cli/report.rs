//! What a subcommand prints: an ordered list of named values, shown either as aligned
//! `name  value` lines for a person or as one JSON object for a script.
//!
//! The two forms are built from the same list, so they can never disagree, and the JSON
//! keys are the names a person sees. The JSON object keeps the order of the list (a
//! hand-written `Serialize`, because `serde_json::Map` sorts its keys) and is printed on
//! a single line, the last of standard output, so `tail -n 1` always finds it.
//! Non-finite numbers become JSON `null` (serde_json's rule), never invalid JSON.

use serde::ser::{Serialize, SerializeMap, Serializer};
use serde_json::Value;
use std::io::Write as _;
use vesicle::error::{Error, Result};

/// Width of the name column of the human-readable form.
const NAME_WIDTH: usize = 26;
/// Width of the name column of a record (one term of a check).
const LABEL_WIDTH: usize = 12;

/// The output of one subcommand (see the module doc).
#[derive(Debug)]
pub struct Report {
    /// First line of the human-readable form; not part of the JSON object.
    title: String,
    fields: Vec<(&'static str, Value)>,
    /// Fields shown as a summary (first, last, count) in the human form unless verbose.
    series: Vec<&'static str>,
}

impl Report {
    pub fn new(title: impl Into<String>) -> Self {
        Report {
            title: title.into(),
            fields: Vec::new(),
            series: Vec::new(),
        }
    }

    /// Appends a named value.
    pub fn put(&mut self, name: &'static str, value: impl Serialize) -> Result<()> {
        self.fields.push((name, serde_json::to_value(value)?));
        Ok(())
    }

    /// Appends a long series of numbers (a residual history): whole in the JSON, as
    /// first, last and count in the human form unless `--verbose`.
    pub fn put_series(&mut self, name: &'static str, values: &[f64]) -> Result<()> {
        self.series.push(name);
        self.put(name, values)
    }

    /// Prints the report to standard output, as JSON or for a person (`verbose`: long
    /// series in full).
    pub fn print(&self, json: bool, verbose: bool) -> Result<()> {
        let text = if json {
            let mut line = serde_json::to_string(self)?;
            line.push('\n');
            line
        } else {
            self.human(verbose)
        };
        // Written, not `println!`ed: a closed pipe is an error to report, not a panic.
        std::io::stdout()
            .lock()
            .write_all(text.as_bytes())
            .map_err(|source| Error::Io {
                path: "standard output".into(),
                source,
            })
    }

    fn human(&self, verbose: bool) -> String {
        let mut out = format!("{}\n", self.title);
        for (name, value) in &self.fields {
            match value {
                Value::Array(items) if !verbose && self.series.contains(name) => {
                    push_human(&mut out, 1, name, &series_summary(items));
                }
                _ => push_human(&mut out, 1, name, value),
            }
        }
        out
    }
}

impl Serialize for Report {
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.fields.len()))?;
        for (name, value) in &self.fields {
            map.serialize_entry(name, value)?;
        }
        map.end()
    }
}

/// A series as one record: its first and last value and its length.
fn series_summary(items: &[Value]) -> Value {
    let record = serde_json::json!({
        "first": items.first(),
        "last": items.last(),
        "count": items.len(),
    });
    Value::String(format!("{} (--verbose: all)", inline(&record)))
}

/// One `name  value` line at indentation `depth`; an object becomes a heading with its
/// entries indented below it, an array of records one compact line per record.
fn push_human(out: &mut String, depth: usize, name: &str, value: &Value) {
    let indent = "  ".repeat(depth);
    let width = NAME_WIDTH.saturating_sub(indent.len());
    match value {
        Value::Object(entries) => {
            out.push_str(&format!("{indent}{name}\n"));
            for (k, v) in entries {
                push_human(out, depth + 1, k, v);
            }
        }
        Value::Array(items) if items.iter().all(Value::is_object) => {
            out.push_str(&format!("{indent}{name}\n"));
            for item in items {
                out.push_str(&format!("{indent}  {}\n", inline(item)));
            }
        }
        _ => out.push_str(&format!("{indent}{name:<width$} {}\n", inline(value))),
    }
}

/// A value on one line: numbers to 10 significant digits, strings unquoted, `null` as
/// `-` (a non-finite number or an absent optional value), records as `key=value` pairs.
fn inline(value: &Value) -> String {
    match value {
        Value::Null => "-".into(),
        Value::String(s) => s.clone(),
        Value::Number(n) if n.is_f64() => n.as_f64().map_or_else(|| n.to_string(), number),
        // A record (e.g. one term of a check) leads with its name, if it has one.
        Value::Object(entries) => {
            let label = entries
                .get("name")
                .map(|name| format!("{:<LABEL_WIDTH$}", inline(name)));
            let rest = entries
                .iter()
                .filter(|(k, _)| k.as_str() != "name")
                .map(|(k, v)| format!("{k}={}", inline(v)));
            label.into_iter().chain(rest).collect::<Vec<_>>().join("  ")
        }
        Value::Array(items) => items.iter().map(inline).collect::<Vec<_>>().join(" "),
        other => other.to_string(),
    }
}

/// A float to 10 significant digits: positional for ordinary magnitudes, scientific
/// for very small or large ones, trailing zeros dropped.
fn number(x: f64) -> String {
    let magnitude = x.abs();
    if magnitude == 0.0 {
        return "0".into();
    }
    if (1e-4..1e7).contains(&magnitude) {
        let decimals = (9 - magnitude.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{x:.9e}")
    }
}
