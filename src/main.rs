//! The `vesicle` program: the command line in [`cli`], the validation studies behind
//! `vesicle validate` in [`studies`] (an application of the library's public API, so
//! it lives in the program, not in the library), and the stderr logger the studies
//! report their progress through in [`logger`]. This file only hands over the exit code.

mod cli;
mod logger;
mod studies;

fn main() -> std::process::ExitCode {
    cli::run()
}
