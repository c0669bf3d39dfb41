//! Benchmark of gear-train simulation (a benchmark, not a test): a 121-point up sweep of
//! `examples/trains/two-stage.toml` at the paper's solver settings on one core, the paper pair
//! as a train against the pair's own solver, and ns per RK5 step for chains of 2, 4, 8 and 16
//! bodies (pairs of the paper's stage joined by shafts).
//!
//! `cargo run --release --example train_bench`

use std::time::Instant;

use gearphase::sweep::{sweep, Direction, SpeedGrid};
use gearphase::train::sim::TrainSim;
use gearphase::train::sweep::sweep as train_sweep;
use gearphase::train::{Body, Shaft, TrainConfig, TrainModel};
use gearphase::Config;

fn main() {
    let grid: SpeedGrid = "500:6500:50".parse().expect("grid");
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/trains/two-stage.toml"
    );
    let text = std::fs::read_to_string(path).expect("two-stage.toml");
    let two = TrainConfig::from_toml_str(&text, path).expect("valid train");
    let steps = |c: &TrainConfig| (c.sweep.discard + c.sweep.average) as f64 * 121.0;

    // The paper pair three ways, interleaved round by round (medians of 5 rounds, so that a
    // busy machine slows all of them alike): the pair's own solver, the pair as a train (the
    // pair kernel) and the same train forced onto the generic kernel.
    let cfg = Config::default();
    let as_train = TrainConfig::from_pair(&cfg);
    let model = std::sync::Arc::new(TrainModel::new(&as_train).expect("model"));
    let mut ex_pair = cfg.clone();
    ex_pair.solver.method = gearphase::params::Method::Exact;
    let ex_train = TrainConfig::from_pair(&ex_pair);
    let time = |f: &mut dyn FnMut()| {
        let t = Instant::now();
        f();
        t.elapsed().as_secs_f64()
    };
    let mut rounds: [Vec<f64>; 5] = Default::default();
    for _ in 0..5 {
        rounds[0].push(time(&mut || {
            sweep(&cfg, &grid, Direction::Up).expect("pair sweep");
        }));
        rounds[1].push(time(&mut || {
            train_sweep(&as_train, &grid, Direction::Up).expect("train sweep");
        }));
        rounds[2].push(time(&mut || {
            let mut generic = TrainSim::generic(std::sync::Arc::clone(&model));
            gearphase::train::sweep::sweep_with(&mut generic, &grid, Direction::Up, |_| {
                Ok::<(), gearphase::SimError>(())
            })
            .expect("generic sweep");
        }));
        rounds[3].push(time(&mut || {
            sweep(&ex_pair, &grid, Direction::Up).expect("exact pair sweep");
        }));
        rounds[4].push(time(&mut || {
            train_sweep(&ex_train, &grid, Direction::Up).expect("exact train sweep");
        }));
    }
    let [pair_s, as_train_s, generic_s, ex_pair_s, ex_train_s] = rounds.map(|mut r| {
        r.sort_by(f64::total_cmp);
        r[2]
    });
    println!(
        "paper pair, 121-point up sweep (medians of 5 interleaved rounds): pair solver \
         {pair_s:.3} s, as a train {as_train_s:.3} s (pair kernel), on the generic kernel \
         {generic_s:.3} s ({:.1} ns/step)",
        generic_s / steps(&as_train) * 1e9
    );
    println!(
        "paper pair, the same sweep, exact solver: pair solver {ex_pair_s:.3} s, as a train \
         {ex_train_s:.3} s (pair kernel)"
    );

    let t = Instant::now();
    train_sweep(&two, &grid, Direction::Up).expect("two-stage sweep");
    let s = t.elapsed().as_secs_f64();
    println!(
        "two-stage reducer (6 bodies, 3 shafts, 2 meshes), 121-point up sweep, RK5 at 1e-5 s: {s:.3} s ({:.1} ns/step)",
        s / steps(&two) * 1e9
    );

    // The exact solver: the same sweep, and accuracy against the reference mode at 1e-7 s
    // sub-steps, point by point from static equilibrium.
    let mut ex = two.clone();
    ex.solver.method = gearphase::params::Method::Exact;
    let t = Instant::now();
    train_sweep(&ex, &grid, Direction::Up).expect("exact sweep");
    let s_ex = t.elapsed().as_secs_f64();
    println!(
        "two-stage reducer, the same sweep, exact solver: {s_ex:.3} s ({:.1} ns/step)",
        s_ex / steps(&ex) * 1e9
    );
    let point = |c: &TrainConfig, rpm: f64| -> (Vec<f64>, f64) {
        let g = SpeedGrid::from_points(vec![rpm]).expect("point");
        let t = Instant::now();
        let p = train_sweep(c, &g, Direction::Up).expect("point sweep");
        let s = t.elapsed().as_secs_f64();
        (p[0].meshes.iter().map(|m| m.dte_rms_ac_m).collect(), s)
    };
    let mut reference = two.clone();
    reference.solver.method = gearphase::params::Method::Reference;
    reference.solver.reference_substeps = 100;
    let mut rk5_fine = two.clone();
    rk5_fine.solver.step_s = 2.5e-6;
    rk5_fine.sweep.discard *= 4;
    rk5_fine.sweep.average *= 4;
    let mut rk5_finer = two.clone();
    rk5_finer.solver.step_s = 6.25e-7;
    rk5_finer.sweep.discard *= 16;
    rk5_finer.sweep.average *= 16;
    let solvers = [
        ("RK5 at 1e-5 s", &two),
        ("RK5 at 2.5e-6 s", &rk5_fine),
        ("RK5 at 6.25e-7 s", &rk5_finer),
        ("exact at 1e-5 s", &ex),
    ];
    let mut worst = [0.0_f64; 4];
    let mut time = [0.0_f64; 4];
    for rpm in [1500.0, 3000.0, 4500.0] {
        let (want, _) = point(&reference, rpm);
        for (k, (_, c)) in solvers.iter().enumerate() {
            let (got, s) = point(c, rpm);
            time[k] += s;
            for (a, b) in got.iter().zip(&want) {
                worst[k] = worst[k].max((a - b).abs() / b);
            }
        }
    }
    for (k, (name, _)) in solvers.iter().enumerate() {
        println!(
            "AC RMS DTE vs the reference mode at 1e-7 s (1500, 3000, 4500 rpm, both meshes): \
             {name}: worst relative error {:.2e}, {:.3} s",
            worst[k], time[k]
        );
    }

    for bodies in [2usize, 4, 8, 16] {
        let mut c = TrainConfig::from_pair(&cfg);
        let stage = c.train.mesh[0].clone();
        let ti = c.train.body[0].boundary.clone();
        let to = c.train.body[1].boundary.clone();
        c.train.body.clear();
        c.train.mesh.clear();
        for p in 0..bodies / 2 {
            for side in ["a", "b"] {
                c.train.body.push(Body {
                    name: format!("{side}{p}"),
                    inertia_kg_m2: 0.01575,
                    boundary: None,
                });
            }
            let mut m = stage.clone();
            m.driver = format!("a{p}");
            m.driven = format!("b{p}");
            m.name = None;
            c.train.mesh.push(m);
            if p > 0 {
                c.train.shaft.push(Shaft {
                    name: None,
                    from: format!("b{}", p - 1),
                    to: format!("a{p}"),
                    stiffness_n_m_rad: 1e5,
                    damping_n_m_s_rad: None,
                    damping_ratio: Some(0.02),
                });
            }
        }
        c.train.input = Some("a0".into());
        c.train.body[0].boundary = ti;
        let last = c.train.body.len() - 1;
        c.train.body[last].boundary = to;
        let mut sim = TrainSim::new(&c).expect("valid chain");
        sim.set_speed_rad_s(300.0).expect("speed");
        let n = 200_000;
        let t = Instant::now();
        sim.advance_steps(n).expect("steps");
        let ns = t.elapsed().as_secs_f64() / n as f64 * 1e9;
        println!(
            "chain of {bodies:2} bodies ({} meshes): {ns:.1} ns per RK5 step",
            bodies / 2
        );
    }
}
