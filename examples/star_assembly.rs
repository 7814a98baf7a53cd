//! The shipped assembly policy fills a five-pointed star: critic ARMs at three steps, the critic inside vs
//! outside the shape over time, an animated GIF of the run and a summary, in `runs/star_assembly/`.
//!
//! `cargo run --release --example star_assembly`
use std::path::Path;

fn main() {
    let out = Path::new("runs/star_assembly");
    match swarmlens::explain::report::run_report(
        Path::new("worlds/star_assembly.toml"),
        Path::new("models/assembly"),
        out,
        1,
        300,
        &[10, 60, 200],
        "robot",
        "critic",
    ) {
        Ok(s) => {
            println!("star assembly, 30 robots, 300 steps: coverage {:.3}, robots inside {:.3}, reward collisions {}", s["final_metrics"]["coverage"], s["final_metrics"]["inside"], s["final_metrics"]["reward_collisions"]);
            println!(
                "wrote {} (critic ARMs {}, stats.png, run.gif, summary.json) in {:.1} s",
                out.display(),
                s["maps"],
                s["seconds"].as_f64().unwrap_or(0.0)
            );
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    }
}
