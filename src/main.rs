//! The `vesicle` program. All of it lives in [`cli`]; this file only hands over the exit code.

mod cli;

fn main() -> std::process::ExitCode {
    cli::run()
}
