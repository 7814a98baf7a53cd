//! The kinematic mode against the literature: Vicsek et al. (1995) Fig. 2a and the collective states of
//! Couzin et al. (2002). Sized to run in seconds; `write_docs_figures` (ignored) writes the documented,
//! longer runs into `docs/img/`.

use swarmlens::baseline::couzin::Regime;
use swarmlens::baseline::kinematic::{
    couzin_regimes, validation_markdown, vicsek_curves, write_validation, CouzinSettings,
    VicsekPoint, VicsekSettings,
};

fn curve(points: &[VicsekPoint], n: usize) -> Vec<VicsekPoint> {
    points.iter().filter(|p| p.n == n).copied().collect()
}

#[test]
fn vicsek_order_parameter_follows_the_1995_figure_2a() {
    let s = VicsekSettings {
        runs: 3,
        warmup: 400,
        measure: 300,
        ..VicsekSettings::default()
    };
    let pts = vicsek_curves(&s);
    println!("{}", validation_markdown(&pts, &[]));
    let at =
        |c: &[VicsekPoint], eta: f64| c.iter().find(|p| (p.eta - eta).abs() < 1e-9).unwrap().order;
    let big = curve(&pts, 400);
    assert!(at(&big, 0.5) >= 0.9, "N = 400, eta 0.5: {}", at(&big, 0.5));
    assert!(at(&big, 5.0) <= 0.2, "N = 400, eta 5: {}", at(&big, 5.0));
    for n in [40, 100, 400] {
        let c = curve(&pts, n);
        for w in c.windows(2) {
            let err = 2.0 * (w[0].sem.powi(2) + w[1].sem.powi(2)).sqrt() + 0.005;
            assert!(
                w[1].order <= w[0].order + err,
                "N = {n}: order rises from {} at eta {} to {} at eta {}",
                w[0].order,
                w[0].eta,
                w[1].order,
                w[1].eta
            );
        }
    }
    // sharper for larger N: the steepest fall is steeper and the high-noise tail lower
    let steepest = |c: &[VicsekPoint]| {
        c.windows(2)
            .map(|w| (w[0].order - w[1].order) / (w[1].eta - w[0].eta))
            .fold(0.0, f64::max)
    };
    let (small, mid) = (curve(&pts, 40), curve(&pts, 100));
    assert!(
        steepest(&big) > steepest(&small),
        "steepest fall N = 400: {}, N = 40: {}",
        steepest(&big),
        steepest(&small)
    );
    assert!(
        at(&big, 5.0) < at(&mid, 5.0) && at(&mid, 5.0) < at(&small, 5.0),
        "tails at eta 5: N = 40 {}, 100 {}, 400 {}",
        at(&small, 5.0),
        at(&mid, 5.0),
        at(&big, 5.0)
    );
}

#[test]
fn couzin_shows_the_2002_swarm_torus_and_parallel_states() {
    let s = CouzinSettings {
        runs: 3,
        warmup: 1500,
        measure: 300,
        ..CouzinSettings::default()
    };
    let pts = couzin_regimes(&s);
    println!("{}", validation_markdown(&[], &pts));
    for p in &pts {
        match p.regime {
            Regime::Swarm => assert!(
                p.polarisation < 0.3 && p.milling < 0.3,
                "swarm: polarisation {} milling {}",
                p.polarisation,
                p.milling
            ),
            Regime::Torus => assert!(p.milling > 0.6, "torus: milling {}", p.milling),
            Regime::Parallel => assert!(
                p.polarisation > 0.8,
                "parallel: polarisation {}",
                p.polarisation
            ),
        }
    }
}

/// The documented runs: `cargo test --release --test baseline_validation -- --ignored write_docs_figures`
/// writes `docs/img/{vicsek_order,couzin_regimes,couzin_series}.{csv,png}` and `docs/img/validation.md`.
#[test]
#[ignore]
fn write_docs_figures() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/img");
    let v = VicsekSettings {
        runs: 8,
        warmup: 1000,
        measure: 1000,
        ..VicsekSettings::default()
    };
    let c = CouzinSettings {
        runs: 8,
        warmup: 2000,
        measure: 1000,
        ..CouzinSettings::default()
    };
    let out = write_validation(&dir, &v, &c).unwrap();
    println!("{}", validation_markdown(&out.vicsek, &out.couzin));
}
