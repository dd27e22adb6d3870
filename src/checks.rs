//! Range checks of inputs: a value outside its allowed range is an [`OutOfRange`]
//! that names the field, the value and the range, the form every such error of the
//! program takes ("tbar = -1 is outside the allowed range (0, 10]").

/// A value outside its allowed range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field} = {value} is outside the allowed range {allowed}")]
pub struct OutOfRange {
    pub field: &'static str,
    pub value: String,
    pub allowed: &'static str,
}

impl OutOfRange {
    pub fn new(field: &'static str, value: impl ToString, allowed: &'static str) -> Self {
        OutOfRange {
            field,
            value: value.to_string(),
            allowed,
        }
    }
}

/// Checks `lo < value < hi` (open) and finiteness, naming the field otherwise.
pub fn check_open_range(
    field: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    allowed: &'static str,
) -> Result<f64, OutOfRange> {
    if value.is_finite() && value > lo && value < hi {
        Ok(value)
    } else {
        Err(OutOfRange::new(field, value, allowed))
    }
}
