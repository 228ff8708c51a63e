//! The `servotest` binary: the command line over the `servotest` library.
//! It parses, calls the library, prints, and maps outcomes to exit codes;
//! nothing here computes a result. Every line goes through `outln!` and
//! `errln!` (cli/out.rs), which never panic on a closed or full stream;
//! the lints below keep `println!`/`eprintln!` out.
#![warn(clippy::print_stdout, clippy::print_stderr)]
mod cli;

fn main() {
    std::process::exit(cli::main_with_args(std::env::args_os()));
}
