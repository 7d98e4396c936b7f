//! The `smalpets` command line: parse, run, and map every error to one line and exit code 2.

mod cli;
mod cmd;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = cli::Cli::parse();
    if let Some(n) = cli.threads {
        if !(1..=1024).contains(&n) {
            eprintln!("smalpets: error: --threads {n} is out of range (1 to 1024)");
            return std::process::ExitCode::from(2);
        }
        // The global pool is built once, before any work; it cannot fail here.
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .expect("the thread pool is built before any parallel work");
    }
    match cmd::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if e.is::<cmd::batch::ItemsFailed>() => {
            // The batch has printed each failure; this is its count, not a bad input.
            eprintln!("smalpets: {e}");
            std::process::ExitCode::from(1)
        }
        Err(e) => {
            // One line: the context chain joined, so the user sees the file and the problem.
            eprintln!("smalpets: error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}
