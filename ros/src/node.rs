//! The DDS side: topics, QoS, parameter services, logging and the paced main loop around a
//! [`Plant`]. One thread runs the simulation and all message handling; the ros2-client spinner
//! (discovery, graph) runs on its own thread.

use crate::args::{self, Names, RosArgs, Severity};
use crate::msg::{
    self, level, time_of, Clock, DiagnosticArray, DiagnosticStatus, Float64, Float64MultiArray,
    Header, JointState, KeyValue, MultiArrayDimension, MultiArrayLayout, TypeName,
};
use crate::params::{Mapping, ParamError, QosChoice, Settings};
use crate::plant::{Limits, Plant};
use gearphase::Config;
use ros2_client::parameters::raw;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, ListParametersResult, SetParametersAtomicallyResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::ros2::LogLevel;
use ros2_client::rosout::{NodeLoggingHandle, RosoutRaw};
use ros2_client::service::{Server, ServiceMapping};
use ros2_client::RmwRequestId;
use ros2_client::{
    Context, ContextOptions, Name, Node, NodeName, NodeOptions, ParameterValue, Publisher,
    QosProfile, ServiceTypeName, Subscription,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The node's default base name.
pub const NODE_NAME: &str = "gear_pair";

/// Most messages taken from one command topic per loop iteration, so that a flood of commands
/// cannot stall the simulation (the reader's history holds the rest, keep-last 10).
const MAX_TAKES_PER_TICK: usize = 64;
/// Most requests served per service in one tick; the rest wait for the next tick, so a flood
/// of parameter requests cannot stall publishing.
const MAX_REQUESTS_PER_TICK: usize = 8;

/// A model being built off the loop for an accepted parameter change.
struct Rebuild {
    rx: std::sync::mpsc::Receiver<Result<Arc<gearphase::Model>, String>>,
    /// The change made the configured input torque the torque command.
    torque: bool,
}

/// Start-up failure, with the exit code the binary returns.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// A bad argument, parameter or config file (exit 2).
    #[error("{0}")]
    Usage(String),
    /// DDS could not be set up (exit 1).
    #[error("{0}")]
    Dds(String),
}

fn usage(e: impl ToString) -> StartError {
    StartError::Usage(e.to_string())
}

fn dds(what: &str, e: impl std::fmt::Debug) -> StartError {
    StartError::Dds(format!("{what}: {e:?}"))
}

/// The settings a command line describes: the config file (if any), then the parameter files,
/// then the `-p` values, validated as a whole.
pub fn settings_from_args(args: &RosArgs, names: &Names) -> Result<Settings, StartError> {
    let mut changes = Vec::new();
    for f in &args.params_files {
        changes.extend(args::load_params_file(f, &names.fqn()).map_err(usage)?);
    }
    changes.extend(args.params.iter().cloned());
    let mut base = Settings::default();
    if let Some((_, v)) = changes.iter().rev().find(|(n, _)| n == "config_file") {
        let ParameterValue::String(path) = v else {
            return Err(usage("parameter config_file: expected a string path"));
        };
        let text =
            std::fs::read_to_string(path).map_err(|e| usage(format!("config_file {path}: {e}")))?;
        base.config = Config::from_toml_str(&text, path).map_err(usage)?;
    }
    base.with(&changes).map_err(usage)
}

/// `ROS_DOMAIN_ID` (0 when unset or empty).
pub fn domain_id_from_env() -> Result<u16, StartError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => Ok(0),
        Ok(s) if s.trim().is_empty() => Ok(0),
        Ok(s) => match s.trim().parse::<u16>() {
            Ok(d) if d <= 232 => Ok(d),
            _ => Err(usage(format!(
                "ROS_DOMAIN_ID={s:?}: expected an integer in 0..=232"
            ))),
        },
    }
}

/// Logs to stdout and /rosout at or above a threshold.
struct Logger {
    handle: NodeLoggingHandle,
    threshold: Severity,
    stdout: bool,
    name: String,
}

impl Logger {
    fn log(&self, sev: Severity, msg: &str) {
        if sev < self.threshold {
            return;
        }
        let (tag, lvl) = match sev {
            Severity::Debug => ("DEBUG", LogLevel::Debug),
            Severity::Info => ("INFO", LogLevel::Info),
            Severity::Warn => ("WARN", LogLevel::Warn),
            Severity::Error => ("ERROR", LogLevel::Error),
            Severity::Fatal => ("FATAL", LogLevel::Fatal),
        };
        if self.stdout {
            let t = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64());
            println!("[{tag}] [{t:.6}] [{}]: {msg}", self.name);
        }
        self.handle.rosout_raw(
            ros2_client::builtin_interfaces::Time::now(),
            lvl,
            &self.name,
            msg,
            file!(),
            "gear_pair_node",
            line!(),
        );
    }
    fn info(&self, m: &str) {
        self.log(Severity::Info, m)
    }
    fn warn(&self, m: &str) {
        self.log(Severity::Warn, m)
    }
    fn error(&self, m: &str) {
        self.log(Severity::Error, m)
    }
}

struct ParamServers {
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomic: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
    list: Server<ListParametersRequest, ListParametersResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
}

struct Outputs {
    dte: Publisher<Float64>,
    force: Publisher<Float64>,
    batch: Publisher<Float64MultiArray>,
    joints: Publisher<JointState>,
    clock: Publisher<Clock>,
    diagnostics: Publisher<DiagnosticArray>,
    param_events: Publisher<raw::ParameterEvent>,
}

struct Inputs {
    speed: Subscription<msg::Command>,
    torque: Subscription<msg::Command>,
    load: Subscription<msg::Command>,
}

/// Counters reported on /diagnostics.
#[derive(Default)]
struct Stats {
    overruns: u64,
    resyncs: u64,
    rejected: u64,
    resets: u64,
    publish_failures: u64,
    last_reject: String,
    last_reset: String,
    reset_in_window: bool,
}

fn output_qos(q: QosChoice) -> QosProfile {
    match q {
        QosChoice::Reliable => QosProfile::publisher_default()
            .reliability(Reliability::Reliable {
                when_full: WhenFull::Fail,
            })
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 10 }),
        QosChoice::SensorData => QosProfile::publisher_default()
            .reliability_best_effort()
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 5 }),
    }
}

/// QoS of the command subscriptions: reliable, volatile, keep last 10 (the ROS default).
pub(crate) fn command_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

fn topic_name(full: &str) -> Result<Name, StartError> {
    Name::parse(full).map_err(|e| usage(format!("topic name {full:?}: {e:?}")))
}

struct Wiring<'a> {
    node: &'a mut Node,
    names: &'a Names,
}

impl Wiring<'_> {
    fn publisher<T: TypeName + serde::Serialize + 'static>(
        &mut self,
        name: &str,
        qos: &QosProfile,
    ) -> Result<Publisher<T>, StartError> {
        let full = self.names.resolve(name).map_err(usage)?;
        let topic = self
            .node
            .create_topic(&topic_name(&full)?, msg::type_name::<T>(), qos)
            .map_err(|e| dds(&format!("topic {full}"), e))?;
        self.node
            .create_publisher::<T>(&topic, Some(qos.clone()))
            .map_err(|e| dds(&format!("publisher {full}"), e))
    }

    fn subscription(&mut self, name: &str) -> Result<Subscription<msg::Command>, StartError> {
        let full = self.names.resolve(name).map_err(usage)?;
        let qos = command_qos();
        let topic = self
            .node
            .create_topic(&topic_name(&full)?, msg::type_name::<msg::Command>(), &qos)
            .map_err(|e| dds(&format!("topic {full}"), e))?;
        self.node
            .create_subscription::<msg::Command>(&topic, Some(qos))
            .map_err(|e| dds(&format!("subscription {full}"), e))
    }

    fn server<Req, Resp>(
        &mut self,
        mapping: ServiceMapping,
        service: &str,
        ty: &str,
    ) -> Result<Server<Req, Resp>, StartError>
    where
        Req: ros2_client::Message + Clone + 'static,
        Resp: ros2_client::Message + 'static,
    {
        let qos = QosProfile::publisher_default()
            .reliability(Reliability::Reliable {
                when_full: WhenFull::DEFAULT,
            })
            .history(History::KeepLast { depth: 10 });
        let name = Name::new(&self.names.fqn(), service)
            .map_err(|e| usage(format!("{service}: {e:?}")))?;
        self.node
            .create_server(
                mapping,
                &name,
                &ServiceTypeName::new("rcl_interfaces", ty),
                qos.clone(),
                qos,
            )
            .map_err(|e| dds(&format!("service {service}"), e))
    }
}

/// Runs the node until SIGINT or SIGTERM.
pub fn run(args: RosArgs) -> Result<(), StartError> {
    let names = Names::new(NODE_NAME, &args).map_err(usage)?;
    let mut settings = settings_from_args(&args, &names)?;
    let domain = domain_id_from_env()?;
    let limits = limits_of(&settings);
    let mut plant = Plant::new(&settings.config, limits).map_err(usage)?;
    plant.set_batch(settings.node.publish_batch);

    let context = Context::with_options(ContextOptions::new().domain_id(domain))
        .map_err(|e| dds("DDS participant", e))?;
    let node_name = NodeName::new(&names.namespace, &names.node)
        .map_err(|e| usage(format!("node name: {e:?}")))?;
    let mut node = context
        .new_node(
            node_name,
            NodeOptions::new()
                .enable_rosout(args.rosout_logs)
                .start_parameter_services(false),
        )
        .map_err(|e| dds("node", e))?;

    let out_qos = output_qos(settings.node.qos);
    let mapping = match settings.node.mapping {
        Mapping::Enhanced => ServiceMapping::Enhanced,
        Mapping::Cyclone => ServiceMapping::Cyclone,
    };
    let (outputs, inputs, servers) = {
        let mut w = Wiring {
            node: &mut node,
            names: &names,
        };
        let clock_qos = QosProfile::publisher_default()
            .reliability(Reliability::Reliable {
                when_full: WhenFull::Fail,
            })
            .history(History::KeepLast { depth: 1 });
        let diag_qos = output_qos(QosChoice::Reliable);
        let outputs = Outputs {
            dte: w.publisher("~/dte", &out_qos)?,
            force: w.publisher("~/mesh_force", &out_qos)?,
            batch: w.publisher("~/dte_batch", &out_qos)?,
            joints: w.publisher("~/joint_states", &out_qos)?,
            clock: w.publisher("/clock", &clock_qos)?,
            diagnostics: w.publisher("/diagnostics", &diag_qos)?,
            param_events: {
                let topic = context.get_parameter_events_topic();
                w.node
                    .create_publisher::<raw::ParameterEvent>(&topic, None)
                    .map_err(|e| dds("publisher /parameter_events", e))?
            },
        };
        let inputs = Inputs {
            speed: w.subscription("~/cmd_speed")?,
            torque: w.subscription("~/cmd_torque")?,
            load: w.subscription("~/cmd_load_torque")?,
        };
        let servers = ParamServers {
            get: w.server(mapping, "get_parameters", "GetParameters")?,
            types: w.server(mapping, "get_parameter_types", "GetParameterTypes")?,
            set: w.server(mapping, "set_parameters", "SetParameters")?,
            set_atomic: w.server(
                mapping,
                "set_parameters_atomically",
                "SetParametersAtomically",
            )?,
            list: w.server(mapping, "list_parameters", "ListParameters")?,
            describe: w.server(mapping, "describe_parameters", "DescribeParameters")?,
        };
        (outputs, inputs, servers)
    };

    let log = Logger {
        handle: node.logging_handle(),
        threshold: args.log_level,
        stdout: args.stdout_logs,
        name: names.fqn().trim_start_matches('/').replace('/', "."),
    };

    let spinner = node.spinner().map_err(|e| dds("spinner", e))?;
    std::thread::Builder::new()
        .name("ros-spinner".into())
        .spawn(move || {
            let _ = smol::block_on(spinner.spin());
        })
        .map_err(|e| dds("spinner thread", e))?;

    // Discovery events, to notice another node of the same name (as ROS 2 tools warn).
    let own_gid = context.participant_entities_info().gid();
    let events = node.status_receiver();
    let peers: Box<dyn FnMut() -> Vec<String>> = Box::new(move || {
        let mut names = Vec::new();
        if let Some(rx) = &events {
            for _ in 0..64 {
                match rx.try_recv() {
                    Ok(ros2_client::NodeEvent::ParticipantEntities(info))
                        if info.gid() != own_gid =>
                    {
                        names.extend(info.nodes().iter().map(|n| n.fully_qualified_name()));
                    }
                    Ok(_) => {}
                    Err(_) => break,
                }
            }
        }
        names
    });

    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .map_err(|e| dds("signal handler", e))?;
    }

    log.info(&format!(
        "{} up on ROS domain {domain}: step {:e} s, publish_rate {} Hz, real_time_factor {}, {} parameters ({} service mapping)",
        names.fqn(),
        plant.step_s(),
        settings.node.publish_rate_hz,
        settings.node.real_time_factor,
        crate::params::SPECS.len(),
        match settings.node.mapping {
            Mapping::Enhanced => "enhanced",
            Mapping::Cyclone => "cyclone",
        }
    ));

    let mut lp = Loop {
        plant: &mut plant,
        settings: &mut settings,
        outputs: &outputs,
        inputs: &inputs,
        servers: &servers,
        log: &log,
        names: &names,
        stats: Stats::default(),
        rebuild: None,
        peers,
        warned_duplicate: false,
    };
    lp.run(&stop);
    log.info("shutting down");
    node.stop_spinner();
    Ok(())
}

fn limits_of(s: &Settings) -> Limits {
    Limits {
        min_speed_rad_s: s.node.min_speed_rad_s,
        max_speed_rad_s: s.node.max_speed_rad_s,
        max_torque_n_m: s.node.max_torque_n_m,
    }
}

struct Loop<'a> {
    plant: &'a mut Plant,
    settings: &'a mut Settings,
    outputs: &'a Outputs,
    inputs: &'a Inputs,
    servers: &'a ParamServers,
    log: &'a Logger,
    names: &'a Names,
    stats: Stats,
    rebuild: Option<Rebuild>,
    /// Fully qualified names of the nodes other participants announced since the last call.
    peers: Box<dyn FnMut() -> Vec<String> + 'a>,
    warned_duplicate: bool,
}

impl Loop<'_> {
    /// Warns (once) when another participant announces a node of this node's name: its
    /// topics and services would interleave with these.
    fn check_duplicate_name(&mut self) {
        if self.warned_duplicate {
            return;
        }
        let seen = (self.peers)();
        if seen.is_empty() {
            return;
        }
        let fqn = self.names.fqn();
        if seen.contains(&fqn) {
            self.warned_duplicate = true;
            self.log.warn(&format!(
                "another node named {fqn} is on this ROS domain: its topics and services \
                 interleave with these; give each node its own name (--ros-args -r __node:=NAME) \
                 or namespace (-r __ns:=/NS)"
            ));
        }
    }

    /// Swaps in a model built off the loop, once it is ready.
    fn finish_rebuild(&mut self) {
        let Some(r) = &self.rebuild else { return };
        let got = match r.rx.try_recv() {
            Err(std::sync::mpsc::TryRecvError::Empty) => return,
            Ok(got) => got,
            Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                Err("the model builder stopped".to_string())
            }
        };
        let torque = r.torque;
        self.rebuild = None;
        match got.and_then(|m| self.plant.reconfigure_with(m, torque)) {
            Ok(()) => self.log.info("new model in force"),
            Err(e) => self.log.error(&format!(
                "could not take the new model ({e}); the previous one runs on"
            )),
        }
    }

    fn run(&mut self, stop: &AtomicBool) {
        let mut wall0 = Instant::now();
        let mut sim0 = self.plant.time_s();
        let mut rtf = self.settings.node.real_time_factor;
        let mut t_pub = self.plant.time_s();
        let mut diag_wall = Instant::now();
        let mut diag_sim = self.plant.time_s();
        while !stop.load(Ordering::Relaxed) {
            let period = 1.0 / self.settings.node.publish_rate_hz;
            t_pub += period;
            let mut params_changed = false;
            if rtf > 0.0 {
                // Both spans are bounded (rtf >= 1e-6, publish_rate >= 1 Hz); saturate anyway.
                let span = |s: f64| {
                    Duration::try_from_secs_f64(s.max(0.0)).unwrap_or(Duration::from_secs(1 << 32))
                };
                let due = wall0
                    .checked_add(span((t_pub - sim0) / rtf))
                    .unwrap_or(wall0);
                let now = Instant::now();
                if due > now {
                    // In slices, so that a slow pacing (real_time_factor 1e-6 at 1 Hz is a
                    // wait of 1e6 s) never delays shutdown, or a parameter request, by more
                    // than a slice; a parameter change ends the wait (pacing re-anchors below
                    // if it changed).
                    while !stop.load(Ordering::Relaxed) {
                        let left = due.saturating_duration_since(Instant::now());
                        if left.is_zero() {
                            break;
                        }
                        std::thread::sleep(left.min(Duration::from_millis(50)));
                        if self.serve_parameters() | params_changed {
                            params_changed = true;
                            break;
                        }
                    }
                    if stop.load(Ordering::Relaxed) {
                        break;
                    }
                } else if now - due > span(period / rtf) {
                    self.stats.overruns += 1;
                    // Far behind (a stall, a slow step): start pacing afresh instead of racing.
                    if now - due > Duration::from_millis(100) {
                        self.stats.resyncs += 1;
                        wall0 = now;
                        sim0 = self.plant.time_s();
                        t_pub = sim0 + period;
                    }
                }
            }
            self.take_commands();
            self.finish_rebuild();
            // Every tick: discovery events queue only 8 deep and are dropped beyond.
            self.check_duplicate_name();
            if self.serve_parameters() | params_changed {
                let new_rtf = self.settings.node.real_time_factor;
                if new_rtf != rtf {
                    rtf = new_rtf;
                    wall0 = Instant::now();
                    sim0 = self.plant.time_s();
                    t_pub = sim0 + 1.0 / self.settings.node.publish_rate_hz;
                }
            }
            if let Err(r) = self.plant.advance_to(t_pub) {
                self.stats.resets += 1;
                self.stats.reset_in_window = true;
                self.stats.last_reset = format!("t = {:.6} s at {} rad/s", r.time_s, r.speed_rad_s);
                self.log.error(&format!(
                    "{}; reset to rest (speed 0, torques kept): send a new ~/cmd_speed",
                    r.message
                ));
                // The plant kept the time; publish from there.
                t_pub = self.plant.time_s();
            }
            self.publish(t_pub, rtf == 0.0);
            let elapsed = diag_wall.elapsed();
            if elapsed >= Duration::from_secs(1) {
                let measured = (self.plant.time_s() - diag_sim) / elapsed.as_secs_f64();
                self.publish_diagnostics(measured, rtf);
                diag_wall = Instant::now();
                diag_sim = self.plant.time_s();
            }
        }
    }

    fn take_commands(&mut self) {
        type Cmd = fn(&mut Plant, f64) -> Result<(), crate::plant::Rejected>;
        let subs: [(&Subscription<msg::Command>, Cmd); 3] = [
            (&self.inputs.speed, Plant::command_speed),
            (&self.inputs.torque, Plant::command_torque),
            (&self.inputs.load, Plant::command_load_torque),
        ];
        for (sub, apply) in subs {
            for _ in 0..MAX_TAKES_PER_TICK {
                match sub.take() {
                    Ok(Some((m, _))) => {
                        if let Err(e) = apply(self.plant, m.data) {
                            self.stats.rejected += 1;
                            self.stats.last_reject = e.to_string();
                            self.log.warn(&e.to_string());
                        }
                    }
                    Ok(None) => break,
                    Err(e) => {
                        self.stats.rejected += 1;
                        self.log.warn(&format!("unreadable command: {e:?}"));
                    }
                }
            }
        }
    }

    fn publish(&mut self, t: f64, own_clock: bool) {
        let o = self.plant.outputs();
        let stamp = time_of(t);
        let header = Header {
            stamp,
            frame_id: self.settings.node.frame_id.clone(),
        };
        let mut fails = 0;
        fails += self.outputs.dte.publish(Float64 { data: o.dte_m }).is_err() as u64;
        fails += self
            .outputs
            .force
            .publish(Float64 {
                data: o.mesh_force_n,
            })
            .is_err() as u64;
        let j = self.plant.joints();
        let js = JointState {
            header,
            name: self.settings.node.joint_names.to_vec(),
            position: j.position_rad.to_vec(),
            velocity: j.velocity_rad_s.to_vec(),
            effort: j.effort_n_m.to_vec(),
        };
        fails += self.outputs.joints.publish(js).is_err() as u64;
        if self.settings.node.publish_batch {
            let samples = self.plant.take_batch();
            fails += self.outputs.batch.publish(batch_message(&samples)).is_err() as u64;
        }
        if own_clock || self.settings.node.publish_clock {
            fails += self.outputs.clock.publish(Clock { clock: stamp }).is_err() as u64;
        }
        self.stats.publish_failures += fails;
    }

    fn publish_diagnostics(&mut self, measured_rtf: f64, rtf: f64) {
        let s = &self.stats;
        let c = self.plant.commands();
        let lvl = if s.reset_in_window {
            level::ERROR
        } else if rtf > 0.0 && measured_rtf < 0.9 * rtf {
            level::WARN
        } else {
            level::OK
        };
        let message = match lvl {
            level::ERROR => format!("diverged and reset to rest ({})", s.last_reset),
            level::WARN => format!("behind real time: {measured_rtf:.3} of {rtf}"),
            _ => "running".to_owned(),
        };
        let kv = |k: &str, v: String| KeyValue {
            key: k.to_owned(),
            value: v,
        };
        let values = vec![
            kv("real_time_factor", format!("{measured_rtf:.4}")),
            kv("target_real_time_factor", format!("{rtf}")),
            kv("overruns", s.overruns.to_string()),
            kv("resyncs", s.resyncs.to_string()),
            kv("sim_time_s", format!("{:.6}", self.plant.time_s())),
            kv("internal_step_s", format!("{:e}", self.plant.step_s())),
            kv("speed_rad_s", format!("{}", c.speed_rad_s)),
            kv("input_torque_n_m", format!("{}", c.input_torque_n_m)),
            kv("rejected_commands", s.rejected.to_string()),
            kv("last_rejected", s.last_reject.clone()),
            kv("resets", s.resets.to_string()),
            kv("publish_failures", s.publish_failures.to_string()),
            kv(
                "batch_samples_dropped",
                self.plant.batch_dropped().to_string(),
            ),
        ];
        let msg = DiagnosticArray {
            header: Header {
                stamp: time_of(self.plant.time_s()),
                frame_id: String::new(),
            },
            status: vec![DiagnosticStatus {
                level: lvl,
                name: format!("{}: simulation", self.names.fqn().trim_start_matches('/')),
                message,
                hardware_id: "gearphase".into(),
                values,
            }],
        };
        if self.outputs.diagnostics.publish(msg).is_err() {
            self.stats.publish_failures += 1;
        }
        self.stats.reset_in_window = false;
    }

    /// Answers pending parameter requests; true if a parameter changed.
    fn serve_parameters(&mut self) -> bool {
        let mut changed = false;
        let sv = self.servers;
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, req)) = self.next_request(&sv.get, "get_parameters") else {
                break;
            };
            let values = req
                .names
                .iter()
                .map(|n| {
                    self.settings
                        .get(n)
                        .unwrap_or(ParameterValue::NotSet)
                        .into()
                })
                .collect();
            self.respond(
                sv.get.send_response(id, GetParametersResponse { values }),
                "get_parameters",
            );
        }
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, req)) = self.next_request(&sv.types, "get_parameter_types") else {
                break;
            };
            let values = req
                .names
                .iter()
                .map(|n| {
                    ParameterValue::to_parameter_type_raw(
                        &self.settings.get(n).unwrap_or(ParameterValue::NotSet),
                    )
                })
                .collect();
            self.respond(
                sv.types
                    .send_response(id, GetParameterTypesResponse { values }),
                "get_parameter_types",
            );
        }
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, req)) = self.next_request(&sv.list, "list_parameters") else {
                break;
            };
            let result = list_parameters(&req.prefixes, req.depth);
            self.respond(
                sv.list.send_response(id, ListParametersResponse { result }),
                "list_parameters",
            );
        }
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, req)) = self.next_request(&sv.describe, "describe_parameters") else {
                break;
            };
            let values = req.names.iter().map(|n| Settings::descriptor(n)).collect();
            self.respond(
                sv.describe
                    .send_response(id, DescribeParametersResponse { values }),
                "describe_parameters",
            );
        }
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, req)) = self.next_request(&sv.set, "set_parameters") else {
                break;
            };
            let mut results = Vec::new();
            for p in req.parameter {
                let change = vec![(p.name.clone(), ParameterValue::from(p.value))];
                let r = self.apply(&change);
                changed |= r.is_ok();
                results.push(set_result(r));
            }
            self.respond(
                sv.set.send_response(id, SetParametersResponse { results }),
                "set_parameters",
            );
        }
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, req)) = self.next_request(&sv.set_atomic, "set_parameters_atomically")
            else {
                break;
            };
            let change: Vec<_> = req
                .parameter
                .into_iter()
                .map(|p| (p.name, ParameterValue::from(p.value)))
                .collect();
            let r = self.apply(&change);
            changed |= r.is_ok();
            self.respond(
                sv.set_atomic.send_response(
                    id,
                    SetParametersAtomicallyResponse {
                        result: set_result(r),
                    },
                ),
                "set_parameters_atomically",
            );
        }
        changed
    }

    fn next_request<Q, R>(&self, server: &Server<Q, R>, service: &str) -> Option<(RmwRequestId, Q)>
    where
        Q: ros2_client::Message + Clone + 'static,
        R: ros2_client::Message + 'static,
    {
        match server.receive_request() {
            Ok(r) => r,
            Err(e) => {
                self.log
                    .warn(&format!("unreadable {service} request: {e:?}"));
                None
            }
        }
    }

    fn respond(&self, r: Result<(), impl std::fmt::Debug>, service: &str) {
        if let Err(e) = r {
            self.log.warn(&format!("could not answer {service}: {e:?}"));
        }
    }

    /// Applies parameter changes to the running node, all or nothing.
    fn apply(&mut self, change: &[(String, ParameterValue)]) -> Result<(), ParamError> {
        let outcome = (|| {
            for (name, _) in change {
                Settings::check_live(name)?;
            }
            let new = self.settings.with(change)?;
            if new.config != self.settings.config {
                // Validated already; the model (a stiffness table of up to 2000 Fourier terms)
                // is built on a worker thread and swapped in when ready, so that publishing
                // never waits for it. The previous model runs meanwhile.
                let torque = self.rebuild.as_ref().is_some_and(|r| r.torque)
                    || new.config.load.input_torque_n_m
                        != self.settings.config.load.input_torque_n_m;
                let (tx, rx) = std::sync::mpsc::channel();
                let cfg = new.config.clone();
                std::thread::Builder::new()
                    .name("model builder".into())
                    .spawn(move || {
                        let m = gearphase::Model::new(&cfg)
                            .map(Arc::new)
                            .map_err(|e| e.to_string());
                        let _ = tx.send(m);
                    })
                    .map_err(|e| ParamError {
                        name: change.first().map_or_else(String::new, |c| c.0.clone()),
                        reason: format!("cannot start the model builder: {e}"),
                    })?;
                self.rebuild = Some(Rebuild { rx, torque });
            }
            self.plant.set_limits(limits_of(&new));
            self.plant.set_batch(new.node.publish_batch);
            *self.settings = new;
            Ok(())
        })();
        match &outcome {
            Ok(()) => {
                let list: Vec<String> =
                    change.iter().map(|(n, v)| format!("{n} = {v:?}")).collect();
                self.log
                    .info(&format!("parameters set: {}", list.join(", ")));
                let changed_parameters = change
                    .iter()
                    .map(|(n, _)| raw::Parameter {
                        name: n.clone(),
                        value: self
                            .settings
                            .get(n)
                            .unwrap_or(ParameterValue::NotSet)
                            .into(),
                    })
                    .collect();
                let ev = raw::ParameterEvent {
                    stamp: ros2_client::builtin_interfaces::Time::now(),
                    node: self.names.fqn(),
                    new_parameters: Vec::new(),
                    changed_parameters,
                    deleted_parameters: Vec::new(),
                };
                let _ = self.outputs.param_events.publish(ev);
            }
            Err(e) => self.log.warn(&format!("rejected: {e}")),
        }
        outcome
    }
}

fn set_result(r: Result<(), ParamError>) -> raw::SetParametersResult {
    match r {
        Ok(()) => raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
        Err(e) => raw::SetParametersResult {
            successful: false,
            reason: e.to_string(),
        },
    }
}

/// `rcl_interfaces/srv/ListParameters`: names under the prefixes (all when empty), at most
/// `depth` dot-separated levels below them (0 = any depth), and the prefixes of the listed names.
pub fn list_parameters(prefixes: &[String], depth: u64) -> ListParametersResult {
    let mut names = Vec::new();
    let mut found_prefixes = Vec::new();
    for s in crate::params::SPECS.iter() {
        let n = s.name.as_str();
        let rel = if prefixes.is_empty() {
            Some(n)
        } else {
            prefixes.iter().find_map(|p| {
                if n == p {
                    Some("")
                } else {
                    n.strip_prefix(&format!("{p}."))
                }
            })
        };
        let Some(rel) = rel else { continue };
        let levels = rel.matches('.').count() as u64 + 1;
        if depth != 0 && levels > depth {
            continue;
        }
        names.push(n.to_owned());
        if let Some((pre, _)) = n.rsplit_once('.') {
            if !found_prefixes.iter().any(|p: &String| p == pre) {
                found_prefixes.push(pre.to_owned());
            }
        }
    }
    ListParametersResult {
        names,
        prefixes: found_prefixes,
    }
}

/// `~/dte_batch`: the samples as rows of `(time s, DTE m)`.
pub fn batch_message(samples: &[[f64; 2]]) -> Float64MultiArray {
    let n = samples.len() as u32;
    Float64MultiArray {
        layout: MultiArrayLayout {
            dim: vec![
                MultiArrayDimension {
                    label: "sample".into(),
                    size: n,
                    stride: 2 * n,
                },
                MultiArrayDimension {
                    label: "time_s,dte_m".into(),
                    size: 2,
                    stride: 2,
                },
            ],
            data_offset: 0,
        },
        data: samples.iter().flatten().copied().collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn list_follows_prefix_and_depth() {
        let all = list_parameters(&[], 0);
        assert_eq!(all.names.len(), crate::params::SPECS.len());
        assert!(all.prefixes.contains(&"mesh".to_string()));
        let mesh = list_parameters(&["mesh".into()], 1);
        assert!(mesh.names.contains(&"mesh.contact_ratio".to_string()));
        assert!(!mesh.names.iter().any(|n| n.starts_with("mesh.sub_pairs")));
        let top = list_parameters(&[], 1);
        assert!(top.names.contains(&"publish_rate".to_string()));
        assert!(!top.names.contains(&"mesh.contact_ratio".to_string()));
    }

    #[test]
    fn batch_rows_are_time_and_dte() {
        let m = batch_message(&[[0.1, 1.0], [0.2, 2.0]]);
        assert_eq!(m.data, vec![0.1, 1.0, 0.2, 2.0]);
        assert_eq!(m.layout.dim[0].size, 2);
        assert_eq!(m.layout.dim[1].size, 2);
    }
}
