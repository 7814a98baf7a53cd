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

#[test]
#[ignore]
fn explore_couzin_sweep2() {
    use rayon::prelude::*;
    for (spread, warm) in [(5.0, 1500u64), (10.0, 2500)] {
        let s = CouzinSettings {
            spread,
            warmup: warm,
            ..Default::default()
        };
        let dros = [1.0, 2.0, 3.0, 4.0, 13.0, 14.0, 15.0];
        let res: Vec<(f64, Vec<(f64, f64)>)> = dros
            .par_iter()
            .map(|&dro| {
                let mut p = CouzinParams::paper_2002(Regime::Swarm);
                p.zone_orientation = dro;
                (dro, (0..5).map(|r| couzin_run(&p, &s, 100 + r)).collect())
            })
            .collect();
        for (dro, v) in res {
            let ps: Vec<String> = v
                .iter()
                .map(|(p, m)| format!("{:.2}/{:.2}", p, m))
                .collect();
            println!("spread {spread} dro {dro}: {}", ps.join(" "));
        }
    }
}

#[test]
#[ignore]
fn explore_couzin_def() {
    for warmup in [1000u64, 1500, 2500] {
        let s = CouzinSettings {
            warmup,
            runs: 6,
            ..Default::default()
        };
        for p in couzin_regimes(&s) {
            println!(
                "warm {warmup} {} p {:.3}±{:.3} m {:.3}±{:.3}",
                p.regime.name(),
                p.polarisation,
                p.polarisation_sem,
                p.milling,
                p.milling_sem
            );
        }
    }
}

#[test]
#[ignore]
fn explore_rapier() {
    use swarmlens::baseline::*;
    use swarmlens::control::{act_all, Controller, Zero};
    use swarmlens::task::Env;
    for wname in ["pursuit_open.toml", "pursuit_walled.toml"] {
        let world =
            swarmlens::world::World::load(format!("{}/worlds/{wname}", env!("CARGO_MANIFEST_DIR")))
                .unwrap();
        for nopred in [true, false] {
            let w = if nopred {
                world.without_team("predator")
            } else {
                world.clone()
            };
            for b in Baseline::ALL {
                let cfg = BaselineConfig::default();
                let mut env = Env::new(&w, 3).unwrap();
                let teams = env.team_names().len();
                let prey = w.team_index("prey").unwrap();
                let mut ctls: Vec<Box<dyn Controller>> = (0..teams)
                    .map(|t| -> Box<dyn Controller> {
                        if t == prey {
                            Box::new(cfg.controller(b, t, 3))
                        } else {
                            Box::new(Zero)
                        }
                    })
                    .collect();
                let mut acts = vec![Vec::new(); teams];
                let mut catches = 0.0;
                let mut contacts = 0.0;
                let t = Instant::now();
                for _ in 0..300 {
                    act_all(&mut ctls, &mut env, &mut acts).unwrap();
                    let refs: Vec<&[f32]> = acts.iter().map(|v| v.as_slice()).collect();
                    env.step(&refs).unwrap();
                    let m = env.metrics();
                    catches += m[5];
                    contacts += m[7];
                }
                let m = env.metrics();
                println!("{wname} nopred {nopred} {}: pol {:.2} ang {:.2} nnd {:.3} disp {:.2} mill {:.2} catches {catches} contacts {contacts} walls {} ({:?})", b.name(), m[0], m[1], m[2], m[3], m[4], m[6], t.elapsed());
            }
        }
    }
}

#[test]
#[ignore]
fn explore_errors() {
    use swarmlens::baseline::BaselineConfig;
    let p = std::path::Path::new("cfg/baselines.toml");
    for t in [
        "[vicsek]\nraduis = 1.0\n",
        "[couzin]\nzone_repulsion = \"big\"\n",
        "[reynolds]\nseparation_radius = -1.0\n",
        "[vicsek]\neta = 7.0\n",
        "[boids]\n",
        "[vicsek]\nflee = { gain = 1.0, raduis = 2.0 }\n",
        "x = 1\n",
        "[vicsek]\nradius = \n",
    ] {
        println!("{}", BaselineConfig::from_toml(t, p).unwrap_err());
    }
}
