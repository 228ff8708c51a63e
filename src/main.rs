//! The `servotest` binary: a thin layer over the library's `cli` module.
fn main() {
    std::process::exit(servotest::cli::main_with_args(std::env::args_os()));
}
