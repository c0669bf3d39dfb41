//! gearphase scenarios on `gear_pair_node` over DDS: one node process per case, started
//! paused with the case's settings as parameters and one publish period per sample, driven by
//! its command topics and stepped through simulation_interfaces' `~/step_simulation`.
//!
//! A case: the node's commands at t = 0 (speed, input torque and load torque: the load is
//! commanded too, so it does not follow the input torque), then `~/reset_simulation` (static
//! equilibrium, the commands kept), whose published instant is the sample at t = 0; then steps.
//! While the inputs hold, up to [`MAX_BATCH`] steps go in one request (the node's outputs keep
//! the last 10 messages), and every step's `~/dte` and `~/mesh_force` message is one sample. A
//! command is published before the step request that must see it: the node takes its
//! commands after its service requests in each cycle, and both arrive in order on one
//! participant's connection.
//!
//! Run everything that speaks DDS inside a private network namespace (`scripts/netns-run`).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use gearphase::scenario::{self, Case, CaseRun, Target, TargetError, Timeline, Vocabulary};
use gearphase::schema::Value;
use ros2_client::{Context, ContextOptions, Name, Node, NodeName, NodeOptions, Publisher};
use ros2_client::{QosProfile, Subscription};

use crate::harness::{NodeProcess, SimClient};
use crate::msg::{self, Float64};

/// Most steps one request takes (the node's outputs keep the last 10 messages per topic).
pub const MAX_BATCH: u64 = 8;

/// How long the node may take to start, be discovered and answer.
const START_TIMEOUT: Duration = Duration::from_secs(30);
/// How long a request and its messages may take.
const CALL_TIMEOUT: Duration = Duration::from_secs(20);

/// The signals the node gives for a pair, besides the inputs: `~/dte`, `~/mesh_force`, and the
/// contact state, which is the DTE's region as the core classifies it (x > b drive side,
/// x < -b back side, separated between; b the half backlash).
pub const SIGNALS: [&str; 3] = ["dte", "mesh_force", "contact_state"];

/// What a scenario may use on the node: the pair's three inputs (its command topics), the DTE,
/// the mesh force (its output topics) and the contact state of the DTE, and the schema's
/// parameters.
pub fn vocabulary() -> Vocabulary {
    Vocabulary {
        name: "gear_pair_node".into(),
        inputs: scenario::INPUTS.iter().map(|x| x.0.to_string()).collect(),
        outputs: SIGNALS.iter().map(|s| s.to_string()).collect(),
        parameters: None,
    }
}

/// Where the node is and which DDS domain it joins.
#[derive(Debug, Clone)]
pub struct RosOptions {
    /// The `gear_pair_node` executable.
    pub node_exe: PathBuf,
    /// The DDS domain (ROS_DOMAIN_ID).
    pub domain: u16,
}

/// A setting as a `-p NAME:=VALUE` value (YAML, as the node reads it).
fn param_value(v: &Value) -> String {
    match v {
        Value::Real(x) => format!("{x:?}"),
        Value::Integer(i) => format!("{i}"),
        Value::Choice(s) => s.clone(),
        Value::Unset => String::new(),
    }
}

/// One case on one node process.
struct RosTarget<'a> {
    case: &'a Case,
    node: Option<NodeProcess>,
    peer: Node,
    sim: SimClient,
    dte: Subscription<Float64>,
    force: Subscription<Float64>,
    cmd: [Publisher<Float64>; 3],
    /// Inputs in force: speed, input torque, load torque.
    inputs: [f64; 3],
    sent: Option<[f64; 3]>,
    driven: Vec<usize>,
    signals: Vec<usize>,
    /// The latest sample (DTE, force), and the samples of steps taken ahead.
    now: [f64; 2],
    ahead: std::collections::VecDeque<[f64; 2]>,
    step: u64,
    teeth: f64,
    /// The model, to classify the DTE's contact region.
    model: gearphase::model::Model,
}

fn dds<E: std::fmt::Debug>(what: &str) -> impl Fn(E) -> String + '_ {
    move |e| format!("{what}: {e:?}")
}

impl<'a> RosTarget<'a> {
    fn start(opts: &RosOptions, case: &'a Case, index: usize) -> Result<RosTarget<'a>, String> {
        let model = gearphase::model::Model::new(&case.config).map_err(|e| e.to_string())?;
        let name = format!("gearphase_scenario_{}_{index}", std::process::id());
        let fqn = format!("/{name}");
        let rate = 1.0 / case.step_s;
        let mut args = vec![
            "-r".to_string(),
            format!("__node:={name}"),
            "-p".into(),
            "start_state:=paused".into(),
            "-p".into(),
            format!("publish_rate:={rate:?}"),
            "-p".into(),
            "publish_batch:=false".into(),
        ];
        for s in &case.sets {
            args.push("-p".into());
            args.push(format!("{}:={}", s.path, param_value(&s.value)));
        }
        let exe = opts.node_exe.to_string_lossy().into_owned();
        let arg_refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let node = NodeProcess::spawn_quiet(&exe, &arg_refs)
            .map_err(|e| format!("{exe}: cannot start: {e}"))?;
        let ctx = Context::with_options(ContextOptions::new().domain_id(opts.domain))
            .map_err(dds("DDS context"))?;
        let mut peer = ctx
            .new_node(
                NodeName::new("/", &format!("{name}_runner")).map_err(dds("node name"))?,
                NodeOptions::new(),
            )
            .map_err(dds("node"))?;
        let qos: QosProfile = crate::node::command_qos();
        let topic = |peer: &mut Node, n: &str| {
            let full = Name::parse(&format!("{fqn}/{n}")).map_err(dds("topic name"))?;
            peer.create_topic(&full, msg::type_name::<Float64>(), &qos)
                .map_err(dds("topic"))
        };
        let sub = |peer: &mut Node, n: &str| -> Result<Subscription<Float64>, String> {
            let t = topic(peer, n)?;
            peer.create_subscription::<Float64>(&t, Some(qos.clone()))
                .map_err(dds("subscription"))
        };
        let publ = |peer: &mut Node, n: &str| -> Result<Publisher<Float64>, String> {
            let t = topic(peer, n)?;
            peer.create_publisher::<Float64>(&t, Some(qos.clone()))
                .map_err(dds("publisher"))
        };
        let dte = sub(&mut peer, "dte")?;
        let force = sub(&mut peer, "mesh_force")?;
        let cmd = [
            publ(&mut peer, "cmd_speed")?,
            publ(&mut peer, "cmd_torque")?,
            publ(&mut peer, "cmd_load_torque")?,
        ];
        let sim = SimClient::on_node(&mut peer, &fqn)?;
        let spinner = peer.spinner().map_err(dds("spinner"))?;
        std::thread::spawn(move || {
            let _ = smol::block_on(spinner.spin());
        });
        let cfg = &case.config;
        let mut t = RosTarget {
            case,
            node: Some(node),
            peer,
            sim,
            dte,
            force,
            cmd,
            inputs: [0.0, cfg.load.input_torque_n_m, cfg.load_torque_n_m()],
            sent: None,
            driven: Vec::new(),
            signals: Vec::new(),
            now: [f64::NAN; 2],
            ahead: Default::default(),
            step: 0,
            teeth: cfg.gear.teeth_pinion as f64,
            model,
        };
        t.wait_matched()?;
        Ok(t)
    }

    /// Waits until the node's topics and services are matched both ways (a volatile sample sent
    /// earlier would be lost) and it answers.
    fn wait_matched(&mut self) -> Result<(), String> {
        let t0 = Instant::now();
        loop {
            if self.exited() {
                return Err("gear_pair_node exited at start (see its message above)".into());
            }
            let matched = self
                .cmd
                .iter()
                .all(|p| p.get_subscription_count(&self.peer) > 0)
                && self.dte.get_publisher_count(&self.peer) > 0
                && self.force.get_publisher_count(&self.peer) > 0;
            if matched && self.sim.state(Duration::from_millis(500)).is_ok() {
                // The node's readers match our writers in their own time.
                std::thread::sleep(Duration::from_millis(300));
                return Ok(());
            }
            if t0.elapsed() > START_TIMEOUT {
                return Err(format!(
                    "gear_pair_node was not discovered within {START_TIMEOUT:?} (run inside \
                     the same network namespace and DDS domain)"
                ));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn exited(&mut self) -> bool {
        self.node.as_mut().is_some_and(|n| n.exited())
    }

    /// Takes `n` samples of each output topic (those published by the last request).
    fn collect(&mut self, n: usize) -> Result<Vec<[f64; 2]>, String> {
        let mut d = Vec::with_capacity(n);
        let mut f = Vec::with_capacity(n);
        let t0 = Instant::now();
        while d.len() < n || f.len() < n {
            let mut got = false;
            if d.len() < n {
                if let Ok(Some((m, _))) = self.dte.take() {
                    d.push(m.data);
                    got = true;
                }
            }
            if f.len() < n {
                if let Ok(Some((m, _))) = self.force.take() {
                    f.push(m.data);
                    got = true;
                }
            }
            if !got {
                if t0.elapsed() > CALL_TIMEOUT {
                    return Err(format!(
                        "{} of {n} ~/dte and {} of {n} ~/mesh_force messages arrived within \
                         {CALL_TIMEOUT:?}",
                        d.len(),
                        f.len()
                    ));
                }
                std::thread::sleep(Duration::from_micros(30));
            }
        }
        Ok(d.into_iter().zip(f).map(|(a, b)| [a, b]).collect())
    }

    fn check(r: crate::msg::sim::SimResult, what: &str) -> Result<(), String> {
        if r.result == crate::msg::sim::result::OK {
            Ok(())
        } else {
            Err(format!("{what}: result {} ({})", r.result, r.error_message))
        }
    }

    /// The inputs at sample `k` (the case's timelines over the inputs in force).
    fn inputs_at(&self, k: u64) -> Vec<f64> {
        let t = k as f64 * self.case.step_s;
        self.case
            .inputs
            .iter()
            .map(|(_, tl): &(String, Timeline)| tl.at(t))
            .collect()
    }
}

/// The node's calls, their failures in the node's words ([`Target`] below wraps them).
impl RosTarget<'_> {
    fn try_bind(&mut self, inputs: &[String], signals: &[String]) -> Result<(), String> {
        let input = |n: &str| scenario::INPUTS.iter().position(|x| x.0 == n);
        self.driven = inputs
            .iter()
            .map(|n| input(n).ok_or_else(|| format!("{n} is not an input of the node")))
            .collect::<Result<_, _>>()?;
        self.signals = signals
            .iter()
            .map(|n| match SIGNALS.iter().position(|s| s == n) {
                Some(i) => Ok(i),
                None => input(n)
                    .map(|i| 3 + i)
                    .ok_or_else(|| format!("the node does not publish {n}")),
            })
            .collect::<Result<_, _>>()?;
        Ok(())
    }

    fn try_set_inputs(&mut self, t: f64, values: &[f64]) -> Result<(), String> {
        let mut x = self.inputs;
        for (&k, &v) in self.driven.iter().zip(values) {
            x[k] = v;
        }
        for (k, p) in self.cmd.iter().enumerate() {
            if self.sent.is_none_or(|s| s[k] != x[k]) {
                p.publish(Float64 { data: x[k] })
                    .map_err(|e| format!("t = {t} s: publishing a command: {e:?}"))?;
            }
        }
        self.inputs = x;
        let first = self.sent.is_none();
        self.sent = Some(x);
        if first {
            // Static equilibrium with the commands kept; its published instant is sample 0.
            let r = self.sim.reset(0, CALL_TIMEOUT)?;
            Self::check(r, "~/reset_simulation")?;
            self.now = self.collect(1)?[0];
        }
        Ok(())
    }

    fn try_read(&mut self, out: &mut [f64]) {
        for (o, &s) in out.iter_mut().zip(&self.signals) {
            *o = match s {
                0 | 1 => self.now[s],
                2 => f64::from(self.model.contact(self.now[0]).code()),
                _ => self.inputs[s - 3],
            };
        }
    }

    fn try_advance(&mut self, t: f64) -> Result<(), String> {
        if self.ahead.is_empty() {
            // Steps ahead while the inputs hold (no command falls between them).
            let n_total = (self.case.duration_s / self.case.step_s).round() as u64;
            let held = self.inputs_at(self.step);
            let mut n = 1;
            while n < MAX_BATCH && self.step + n < n_total && self.inputs_at(self.step + n) == held
            {
                n += 1;
            }
            let r = self
                .sim
                .step(n, CALL_TIMEOUT)
                .map_err(|e| format!("t = {t} s: ~/step_simulation: {e}"))?;
            Self::check(r, &format!("t = {t} s: ~/step_simulation({n})"))?;
            let samples = self
                .collect(n as usize)
                .map_err(|e| format!("t = {t} s: {e}"))?;
            self.ahead.extend(samples);
        }
        self.now = self.ahead.pop_front().unwrap_or([f64::NAN; 2]);
        self.step += 1;
        Ok(())
    }
}

impl Target for RosTarget<'_> {
    fn bind(&mut self, inputs: &[String], signals: &[String]) -> Result<(), TargetError> {
        self.try_bind(inputs, signals)
            .map_err(TargetError::external)
    }

    fn set_inputs(&mut self, t: f64, values: &[f64]) -> Result<(), TargetError> {
        self.try_set_inputs(t, values)
            .map_err(TargetError::external)
    }

    fn read(&mut self, out: &mut [f64]) -> Result<(), TargetError> {
        self.try_read(out);
        Ok(())
    }

    fn advance(&mut self, t: f64, _dt: f64) -> Result<(), TargetError> {
        self.try_advance(t).map_err(TargetError::external)
    }

    fn has(&self, name: &str) -> bool {
        name == "input_speed"
    }

    fn teeth(&self) -> f64 {
        self.teeth
    }
}

impl Drop for RosTarget<'_> {
    fn drop(&mut self) {
        if let Some(n) = self.node.take() {
            let _ = n.stop(Duration::from_secs(5));
        }
    }
}

/// Runs `case` (the `index`-th of its scenario) on a node process of its own and judges it; a
/// node that does not start, answer or publish is the case's error.
pub fn run(opts: &RosOptions, case: &Case, index: usize) -> CaseRun {
    if case.train.is_some() {
        return scenario::run::failed(
            case,
            "the ROS target runs the pair (a train file's node publishes per-mesh topics)".into(),
        );
    }
    match RosTarget::start(opts, case, index) {
        Ok(mut t) => scenario::run_on(case, &mut t),
        Err(e) => scenario::run::failed(case, e),
    }
}

/// The node executable: `GEARPHASE_ROS_NODE`, else `gear_pair_node` beside `exe` (the
/// running program).
pub fn find_node(exe: &Path) -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("GEARPHASE_ROS_NODE") {
        return Some(PathBuf::from(p));
    }
    let p = exe.parent()?.join("gear_pair_node");
    p.is_file().then_some(p)
}
