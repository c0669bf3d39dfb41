//! gear_pair_node with a ros2-client (RustDDS) peer. The test runs itself inside a private
//! network namespace (scripts/netns-run), so no DDS traffic leaves loopback.

use gearphase_ros::harness::{diagnostic, wait_for, NodeProcess, Peer};
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, SetParametersRequest, SetParametersResponse,
};
use ros2_client::service::ServiceMapping;
use ros2_client::{Name, QosProfile, ServiceTypeName};
use std::process::Command;
use std::time::{Duration, Instant};

const NODE: &str = env!("CARGO_BIN_EXE_gear_pair_node");

/// Re-runs `test` of this binary inside the project's network namespace wrapper; true if this
/// process is already inside one and should go on.
fn inside_private_netns(test: &str) -> bool {
    if std::env::var("GEARPHASE_NETNS").as_deref() == Ok("1") {
        return true;
    }
    let wrapper = concat!(env!("CARGO_MANIFEST_DIR"), "/../scripts/netns-run");
    let exe = std::env::current_exe().expect("test executable");
    let out = Command::new(wrapper)
        .arg(exe)
        .args(["--exact", test, "--nocapture", "--test-threads", "1"])
        .output()
        .expect("scripts/netns-run (needs unshare and ip)");
    // Indented, so that the inner run's summary line is not counted as a second test.
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        println!("    | {line}");
    }
    eprint!("{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        out.status.success(),
        "{test} failed inside the network namespace: {}",
        out.status
    );
    false
}

#[test]
fn ros2_client_peer_commands_reads_and_sets_parameters() {
    if !inside_private_netns("ros2_client_peer_commands_reads_and_sets_parameters") {
        return;
    }
    let node =
        NodeProcess::spawn(NODE, &["-p", "publish_rate:=500.0"]).expect("start gear_pair_node");
    let mut peer = Peer::new(0, "/gear_pair").expect("peer");
    let long = Duration::from_secs(15);

    let js = wait_for(&peer.joints, long, |_| true).expect("joint_states from the node");
    assert_eq!(js.name, ["pinion_joint", "gear_joint"]);
    assert_eq!(js.effort, [150.0, 150.0]);
    assert!(
        wait_for(&peer.dte, long, |m| m.data > 2e-4).is_some(),
        "DTE includes b = 200 µm"
    );

    // A torque command shows in the efforts; the load follows To = r2/r1 Ti with r1 = r2.
    assert!(
        peer.wait_for_node(long),
        "the node's command readers did not appear"
    );
    peer.cmd_torque
        .publish(gearphase_ros::msg::Float64 { data: 220.0 })
        .unwrap();
    let js = wait_for(&peer.joints, Duration::from_secs(5), |m| {
        m.effort[0] == 220.0
    })
    .expect("effort follows");
    assert_eq!(js.effort[1], 220.0);
    // A bad command is rejected and counted; the last good one stays.
    peer.cmd_torque
        .publish(gearphase_ros::msg::Float64 { data: f64::NAN })
        .unwrap();
    let d = wait_for(&peer.diagnostics, long, |d| {
        diagnostic(d, "rejected_commands") == Some("1")
    })
    .expect("diagnostics");
    assert_eq!(diagnostic(&d, "input_torque_n_m"), Some("220"));

    // Parameter services through ros2-client's own client (enhanced mapping).
    let qos = QosProfile::publisher_default();
    let set = peer
        .node
        .create_client::<SetParametersRequest, SetParametersResponse>(
            ServiceMapping::Enhanced,
            &Name::new("/gear_pair", "set_parameters").unwrap(),
            &ServiceTypeName::new("rcl_interfaces", "SetParameters"),
            qos.clone(),
            qos.clone(),
        )
        .unwrap();
    let get = peer
        .node
        .create_client::<GetParametersRequest, GetParametersResponse>(
            ServiceMapping::Enhanced,
            &Name::new("/gear_pair", "get_parameters").unwrap(),
            &ServiceTypeName::new("rcl_interfaces", "GetParameters"),
            qos.clone(),
            qos,
        )
        .unwrap();
    smol::block_on(async {
        set.wait_for_service(&peer.node).await;
        get.wait_for_service(&peer.node).await;
    });
    std::thread::sleep(Duration::from_millis(300));
    let double = |x: f64| raw::ParameterValue {
        ptype: 3,
        double_value: x,
        ..raw_default()
    };
    let req = SetParametersRequest {
        parameter: vec![
            raw::Parameter {
                name: "mesh.damping_ratio".into(),
                value: double(0.05),
            },
            raw::Parameter {
                name: "gear.inertia_gear_kg_m2".into(),
                value: double(1.0),
            },
        ],
    };
    let resp = call(
        || set.send_request(req.clone()).is_ok(),
        || set.receive_response(),
    )
    .expect("set_parameters reply");
    assert!(resp.results[0].successful, "{}", resp.results[0].reason);
    assert!(
        !resp.results[1].successful && resp.results[1].reason.contains("restart"),
        "{}",
        resp.results[1].reason
    );
    let req = GetParametersRequest {
        names: vec!["mesh.damping_ratio".into()],
    };
    let resp = call(
        || get.send_request(req.clone()).is_ok(),
        || get.receive_response(),
    )
    .expect("get_parameters reply");
    assert_eq!(resp.values[0].double_value, 0.05);

    let status = node
        .stop(Duration::from_secs(10))
        .unwrap()
        .expect("node exits on SIGTERM");
    assert!(status.success(), "{status}");
}

fn raw_default() -> raw::ParameterValue {
    raw::ParameterValue {
        ptype: 0,
        boolean_value: false,
        int_value: 0,
        double_value: 0.0,
        string_value: String::new(),
        byte_array: vec![],
        bool_array: vec![],
        int_array: vec![],
        double_array: vec![],
        string_array: vec![],
    }
}

/// Sends a request (again after a second without a reply: a request written before the server
/// matched the client is not delivered) and waits for the reply.
fn call<R>(
    mut send: impl FnMut() -> bool,
    mut recv: impl FnMut() -> ros2_client::ReadResult<Option<(ros2_client::RmwRequestId, R)>>,
) -> Option<R> {
    for _ in 0..5 {
        assert!(send());
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(1) {
            if let Ok(Some((_, r))) = recv() {
                return Some(r);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    None
}

/// A Rust harness steps the node: paused at start, StepSimulation(5) publishes five DTE
/// messages and answers after them; steps are refused while playing (the standard's
/// OPERATION_FAILED), and a stop resets time to zero.
#[test]
fn ros2_client_harness_steps_the_node() {
    use gearphase_ros::harness::SimClient;
    use gearphase_ros::msg::sim::result;
    if !inside_private_netns("ros2_client_harness_steps_the_node") {
        return;
    }
    let node = NodeProcess::spawn(NODE, &["-p", "start_state:=paused"]).expect("start");
    let mut peer = Peer::new(0, "/gear_pair").expect("peer");
    let sim = SimClient::new(&mut peer, "/gear_pair").expect("clients");
    assert!(peer.wait_for_node(Duration::from_secs(15)));
    let t = Duration::from_secs(10);
    // The first call may go out before the node's server matched this client: retry.
    let t0 = Instant::now();
    let state = loop {
        match sim.state(Duration::from_secs(1)) {
            Ok(s) => break s,
            Err(e) if t0.elapsed() > Duration::from_secs(15) => panic!("{e}"),
            Err(_) => {}
        }
    };
    assert_eq!(state, 2, "paused");
    let r = sim.step(5, t).expect("step");
    assert_eq!(r.result, result::OK, "{}", r.error_message);
    let mut n = 0;
    let t1 = Instant::now();
    while t1.elapsed() < Duration::from_millis(500) {
        match peer.dte.take() {
            Ok(Some(_)) => n += 1,
            _ => std::thread::sleep(Duration::from_millis(1)),
        }
    }
    assert_eq!(n, 5, "DTE messages of five steps");
    assert_eq!(sim.set_state(1, t).unwrap().result, result::OK);
    assert_eq!(sim.step(1, t).unwrap().result, result::OPERATION_FAILED);
    assert_eq!(sim.set_state(0, t).unwrap().result, result::OK);
    assert_eq!(sim.state(t).unwrap(), 0);
    assert_eq!(sim.reset(4, t).unwrap().result, result::FEATURE_UNSUPPORTED);
    let status = node.stop(Duration::from_secs(10)).expect("stop");
    assert!(status.is_some_and(|s| s.success()), "{status:?}");
}
