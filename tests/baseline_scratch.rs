use std::time::Instant;
use swarmlens::baseline::couzin::*;
use swarmlens::baseline::kinematic::*;

#[test]
#[ignore]
fn explore_vicsek() {
    let t = Instant::now();
    let s = VicsekSettings::default();
    let pts = vicsek_curves(&s);
    for p in &pts {
        println!("{} {:.1} {:.3} {:.3}", p.n, p.eta, p.order, p.sem);
    }
    println!("time {:?}", t.elapsed());
}

#[test]
#[ignore]
fn explore_couzin() {
    let t = Instant::now();
    let s = CouzinSettings::default();
    for p in couzin_regimes(&s) {
        println!("{:?}", p);
    }
    println!("time {:?}", t.elapsed());
}

#[test]
#[ignore]
fn explore_couzin_sweep() {
    let s = CouzinSettings {
        runs: 2,
        ..Default::default()
    };
    for dro in [
        0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0,
    ] {
        let mut p = CouzinParams::paper_2002(Regime::Swarm);
        p.zone_orientation = dro;
        let v: Vec<(f64, f64)> = (0..3).map(|r| couzin_run(&p, &s, 7 + r)).collect();
        println!("dro {dro}: {:?}", v);
    }
}

#[test]
#[ignore]
fn explore_speed() {
    use swarmlens::baseline::vicsek::*;
    use swarmlens::baseline::Rule;
    for n in [40usize, 100, 400] {
        let size = (n as f64 / 4.0).sqrt();
        let mut k = Kinematic::random(n, Space::Periodic { size }, 0.03, 1.0, 0.0, 1);
        let mut rule = Vicsek::new(
            VicsekParams {
                radius: 1.0,
                eta: 2.0,
                ..Default::default()
            },
            1,
            1,
        );
        let t = Instant::now();
        for _ in 0..1000 {
            k.step(&mut rule);
        }
        let e = t.elapsed();
        let mut out = vec![[0.0; 2]; n];
        let t = Instant::now();
        for _ in 0..1000 {
            rule.desired(&k.frame(), &mut out);
        }
        println!(
            "n {n}: step {:?}/step, desired {:?}",
            e / 1000,
            t.elapsed() / 1000
        );
    }
}
