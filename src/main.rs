//! keratoplan: the desktop planner, and the headless tools as subcommands (`src/cli/`).

mod cli;

/// An error is printed as one line, context first and then its causes ("writing x.json: No such file or
/// directory (os error 2)"), exit status 1. Returned from `main`, anyhow would add a stack backtrace
/// whenever RUST_BACKTRACE is set, which tells nothing to someone who typed a wrong path.
fn main() -> std::process::ExitCode {
    match cli::run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("Error: {}", cli::one_line(&e));
            std::process::ExitCode::FAILURE
        }
    }
}
