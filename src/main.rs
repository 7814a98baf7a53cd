//! The `swarmlens` command line. Errors: one line on stderr, exit code 2.

fn main() {
    let cli = match swarmlens::cli::parse() {
        Ok(c) => c,
        Err(e) if !e.use_stderr() => {
            // --help, --version
            let _ = e.print();
            std::process::exit(0);
        }
        Err(e) => {
            eprintln!("{}", swarmlens::cli::parse_error_line(&e));
            std::process::exit(2);
        }
    };
    if cli.trains() && std::env::var_os("RAYON_NUM_THREADS").is_none() {
        // candle reads this for every matrix product; set before any thread starts (Cli::trains)
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
    if let Err(e) = swarmlens::cli::run(cli) {
        eprintln!("error: {}", e.one_line());
        std::process::exit(2);
    }
}
