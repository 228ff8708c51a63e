//! The `servotest` binary: the command line over the `servotest` library.
//! It parses, calls the library, prints, and maps outcomes to exit codes;
//! nothing here computes a result.
mod cli;

fn main() {
    std::process::exit(cli::main_with_args(std::env::args_os()));
}
