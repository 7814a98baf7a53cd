//! The shipped walled-arena predator-prey policies: the prey's a_R ARM at three steps (with the
//! predators' Voronoi cells implied by the triangles), collective metrics over time, a GIF and a summary,
//! in `runs/pursuit_walled/`.
//!
//! `cargo run --release --example pursuit_walled`
use std::path::Path;

fn main() {
    let out = Path::new("runs/pursuit_walled");
    match swarmlens::explain::report::run_report(
        Path::new("worlds/pursuit_walled.toml"),
        Path::new("models/pursuit_walled"),
        out,
        1,
        500,
        &[50, 150, 400],
        "prey",
        "a_R",
    ) {
        Ok(s) => {
            println!(
                "walled arena, 3 predators and 50 prey, 500 steps: milling {:.3}, wall contacts {}",
                s["final_metrics"]["milling"], s["final_metrics"]["wall_contacts"]
            );
            println!(
                "wrote {} in {:.1} s",
                out.display(),
                s["seconds"].as_f64().unwrap_or(0.0)
            );
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    }
}
