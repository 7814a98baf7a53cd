//! The `swarmlens` command line. Errors: one line on stderr, exit code 2.
use clap::Parser;

fn main() {
    let cli = match swarmlens::cli::Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            std::process::exit(code);
        }
    };
    if let Err(e) = swarmlens::cli::run(cli) {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}
