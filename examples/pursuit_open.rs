//! The shipped open-field predator-prey policies on the torus: the prey's a_R ARM at three steps (with the
//! predators' Voronoi cells implied by the triangles), collective metrics over time, a GIF and a summary,
//! in `runs/pursuit_open/`.
//!
//! `cargo run --release --example pursuit_open`
use std::path::Path;

fn main() {
    let out = Path::new("runs/pursuit_open");
    match swarmlens::explain::report::run_report(
        Path::new("worlds/pursuit_open.toml"),
        Path::new("models/pursuit_open"),
        out,
        1,
        500,
        &[50, 150, 400],
        "prey",
        "a_R",
    ) {
        Ok(s) => {
            println!("open field, 3 predators and 50 prey, 500 steps: polarisation {:.3}, nearest-prey distance {:.3} m", s["final_metrics"]["polarisation"], s["final_metrics"]["nearest_prey_distance"]);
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
