//! The Loop-subdivision limit-surface basis.
