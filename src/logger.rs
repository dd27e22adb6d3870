//! The program's logger: records of the `log` facade (the studies' progress) go to
//! stderr as `LEVEL target: message`, one line each, at or above the level the user
//! chose (`vesicle validate -v`, or VESICLE_LOG = off, error, warn, info, debug, trace).
//! Stdout stays for the report; a record never interleaves within another's line,
//! because each is written with one locked call.

use log::{LevelFilter, Log, Metadata, Record};
use std::io::Write as _;

struct Stderr;

impl Log for Stderr {
    fn enabled(&self, metadata: &Metadata) -> bool {
        metadata.level() <= log::max_level()
    }

    fn log(&self, record: &Record) {
        if self.enabled(record.metadata()) {
            let line = format!(
                "{} {}: {}\n",
                record.level(),
                record.target(),
                record.args()
            );
            // A closed stderr must not stop a study: the record is dropped.
            let _ = std::io::stderr().lock().write_all(line.as_bytes());
        }
    }

    fn flush(&self) {
        let _ = std::io::stderr().flush();
    }
}

static LOGGER: Stderr = Stderr;

/// Installs the logger at `level` (a second call only changes the level: the
/// facade takes one logger per process).
pub fn install(level: LevelFilter) {
    let _ = log::set_logger(&LOGGER);
    log::set_max_level(level);
}

/// `base` raised by `verbose` steps (each `-v`: info → debug → trace).
pub fn raised(base: LevelFilter, verbose: u8) -> LevelFilter {
    LevelFilter::iter()
        .find(|l| *l as usize >= base as usize + usize::from(verbose))
        .unwrap_or(LevelFilter::Trace)
}

#[cfg(test)]
mod tests {
    use super::raised;
    use log::LevelFilter;

    #[test]
    fn each_verbose_step_raises_the_level_up_to_trace() {
        assert_eq!(raised(LevelFilter::Info, 0), LevelFilter::Info);
        assert_eq!(raised(LevelFilter::Info, 1), LevelFilter::Debug);
        assert_eq!(raised(LevelFilter::Info, 2), LevelFilter::Trace);
        assert_eq!(raised(LevelFilter::Warn, 9), LevelFilter::Trace);
        assert_eq!(raised(LevelFilter::Off, 1), LevelFilter::Error);
    }
}
