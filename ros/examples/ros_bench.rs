//! Benchmarks of gear_pair_node over DDS (not a test): the real-time factor reached unpaced
//! with every topic on and subscribed, and the command-to-output latency at 1000 Hz.
//!
//! ```text
//! cargo build --release -p gearphase-ros --examples --bins
//! scripts/netns-run target/release/examples/ros_bench [target/release/gear_pair_node]
//! ```
//! The node runs pinned to CPU 1 and the peer to CPU 0 when `taskset` is available.

use gearphase_ros::harness::{diagnostic, wait_for, NodeProcess, Peer};
use gearphase_ros::msg::Float64;
use std::time::{Duration, Instant};

fn main() {
    if std::env::var("GEARPHASE_NETNS").as_deref() != Ok("1") {
        eprintln!("ros_bench speaks DDS: run it inside scripts/netns-run");
        std::process::exit(2);
    }
    let node_exe = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "target/release/gear_pair_node".into());
    let pin = std::process::Command::new("taskset")
        .arg("-V")
        .output()
        .is_ok();
    if pin {
        let _ = std::process::Command::new("taskset")
            .args(["-p", "-c", "0", &std::process::id().to_string()])
            .output();
    }

    // 1. Unpaced real-time factor.
    let node = start(
        &node_exe,
        pin,
        &["-p", "real_time_factor:=0.0", "--disable-stdout-logs"],
    );
    let peer = Peer::new(0, "/gear_pair").expect("peer");
    let mut rtfs = Vec::new();
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(8) {
        if let Some(d) = wait_for(&peer.diagnostics, Duration::from_secs(2), |_| true) {
            if let Some(v) = diagnostic(&d, "real_time_factor").and_then(|v| v.parse::<f64>().ok())
            {
                rtfs.push(v);
            }
        }
        while let Ok(Some(_)) = peer.dte.take() {}
        while let Ok(Some(_)) = peer.joints.take() {}
    }
    drop(node);
    rtfs.sort_by(f64::total_cmp);
    // The first window includes start-up and discovery.
    let steady: Vec<f64> = rtfs.iter().copied().skip(1).collect();
    println!(
        "unpaced, internal step 1e-5 s, all topics on: real-time factor median {:.1}x (min {:.1}x, max {:.1}x, {} one-second windows)",
        median(&steady),
        steady.first().copied().unwrap_or(f64::NAN),
        steady.last().copied().unwrap_or(f64::NAN),
        steady.len()
    );
    drop(peer);

    // 2. Command-to-output latency, paced at real time, publish_rate 1000 Hz.
    let node = start(&node_exe, pin, &["--disable-stdout-logs"]);
    let peer = Peer::new(0, "/gear_pair").expect("peer");
    assert!(
        peer.wait_for_node(Duration::from_secs(15)),
        "node not discovered"
    );
    let _ = wait_for(&peer.joints, Duration::from_secs(5), |_| true);
    let mut lat = Vec::new();
    for i in 0..400 {
        let torque = 150.0 + (i % 2) as f64 + 0.001 * i as f64;
        let sent = Instant::now();
        peer.cmd_torque.publish(Float64 { data: torque }).unwrap();
        if wait_for(&peer.joints, Duration::from_secs(1), |m| {
            m.effort[0] == torque
        })
        .is_some()
        {
            lat.push(sent.elapsed().as_secs_f64() * 1e3);
        }
        // Not a whole number of publish periods, so that commands arrive at every phase of
        // the node's 1 ms cycle.
        std::thread::sleep(Duration::from_micros(7000 + (i * 377) % 1000));
    }
    drop(node);
    lat.sort_by(f64::total_cmp);
    println!(
        "command -> first ~/joint_states reflecting it, publish_rate 1000 Hz: median {:.3} ms, p99 {:.3} ms, max {:.3} ms ({} of 400 answered)",
        median(&lat),
        percentile(&lat, 0.99),
        lat.last().copied().unwrap_or(f64::NAN),
        lat.len()
    );
}

fn start(exe: &str, pin: bool, args: &[&str]) -> NodeProcess {
    if pin {
        let mut all = vec!["-c", "1", exe, "--ros-args"];
        all.extend_from_slice(args);
        NodeProcess::spawn_command("taskset", &all).expect("start gear_pair_node under taskset")
    } else {
        NodeProcess::spawn(exe, args).expect("start gear_pair_node")
    }
}

fn median(v: &[f64]) -> f64 {
    percentile(v, 0.5)
}

fn percentile(v: &[f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * p).round() as usize]
}
