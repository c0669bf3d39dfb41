//! The DDS side: topics, QoS, parameter, simulation_interfaces and lifecycle services, the
//! SimulateSteps action, logging, and the loop around a [`Model`] (the pair or a train). One
//! thread runs the simulation and all message handling; the ros2-client spinner (discovery,
//! graph) runs on its own thread.

use crate::args::{self, Names, RosArgs, Severity};
use crate::model::Model;
use crate::msg::lifecycle as lc;
use crate::msg::sim::{self as si, SimResult};
use crate::msg::{
    self, level, time_of, Clock, DiagnosticArray, DiagnosticStatus, Float64, Float64MultiArray,
    Header, JointState, KeyValue, MultiArrayDimension, MultiArrayLayout, TypeName,
};
use crate::params::{Mapping, ParamError, QosChoice, Settings, StartState};
use crate::plant::Limits;
use crate::simctl::{self, goal_status, Goal, Goals, SetAction, SimState};
use gearphase::Config;
use ros2_client::action::{
    ActionServer, ActionServerQosPolicies, CancelGoalResponse, GetResultResponse, GoalId, GoalInfo,
    GoalStatusEnum, SendGoalResponse,
};
use ros2_client::action_msgs::{CancelGoalResponseEnum, GoalStatus, GoalStatusArray};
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
    ActionTypeName, Context, ContextOptions, Name, Node, NodeName, NodeOptions, ParameterValue,
    Publisher, QosProfile, ServiceTypeName, Subscription,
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
        let text = gearphase::files::read_config(std::path::Path::new(path))
            .map_err(|e| usage(format!("config_file: {e}")))?;
        gearphase::files::check_toml_budget(&text, path).map_err(usage)?;
        // A train file has a [train] table; anything else is the pair's config.
        let is_train = text
            .parse::<toml::Table>()
            .is_ok_and(|t| t.contains_key("train"));
        if is_train {
            base.train =
                Some(gearphase::train::TrainConfig::from_toml_str(&text, path).map_err(usage)?);
        } else {
            base.config = Config::from_toml_str(&text, path).map_err(usage)?;
        }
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

/// The simulation_interfaces services and the SimulateSteps action.
struct SimServers {
    features: Server<msg::Empty, si::GetSimulatorFeaturesResponse>,
    get_state: Server<msg::Empty, si::GetSimulationStateResponse>,
    set_state: Server<si::SetSimulationStateRequest, si::ResultResponse>,
    reset: Server<si::ResetSimulationRequest, si::ResultResponse>,
    step: Server<si::Steps, si::ResultResponse>,
    action: ActionServer<si::Steps, si::ResultResponse, si::StepsFeedback>,
}

/// The lifecycle_msgs services and the transition_event topic of a managed node.
struct LifecycleServers {
    change_state: Server<lc::ChangeStateRequest, lc::ChangeStateResponse>,
    get_state: Server<msg::Empty, lc::GetStateResponse>,
    get_available_states: Server<msg::Empty, lc::GetAvailableStatesResponse>,
    get_available_transitions: Server<msg::Empty, lc::GetAvailableTransitionsResponse>,
    get_transition_graph: Server<msg::Empty, lc::GetAvailableTransitionsResponse>,
    events: Publisher<lc::TransitionEvent>,
}

/// Most SimulateSteps `get_result` requests held until their goal ends.
const MAX_PENDING_RESULTS: usize = 64;

/// Longest a slice of stepping runs before the loop serves requests again.
const STEP_SLICE: Duration = Duration::from_millis(2);

/// Longest wait for a request while nothing advances (also bounds the delay of shutdown).
const IDLE_WAIT: Duration = Duration::from_millis(20);

/// A train's outputs beyond the pair's: per-mesh topics (when it has more than one mesh), the
/// flanges.
struct TrainOutputs {
    meshes: Vec<(Publisher<Float64>, Publisher<Float64>)>,
    input_flange_torque: Publisher<Float64>,
    output_flange: Publisher<JointState>,
    output_name: String,
    body_names: Vec<String>,
}

struct Outputs {
    train: Option<TrainOutputs>,
    dte: Publisher<Float64>,
    force: Publisher<Float64>,
    batch: Publisher<Float64MultiArray>,
    joints: Publisher<JointState>,
    clock: Publisher<Clock>,
    diagnostics: Publisher<DiagnosticArray>,
    param_events: Publisher<raw::ParameterEvent>,
}

struct Inputs {
    /// `~/input_flange` of a train or flange stage.
    input_flange: Option<Subscription<JointState>>,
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

impl Stats {
    /// Counts and logs a refused command (the previous one stays in force).
    fn reject(&mut self, log: &Logger, e: &crate::plant::Rejected) {
        self.rejected += 1;
        self.last_reject = e.to_string();
        log.warn(&e.to_string());
    }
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
        self.subscription_of::<msg::Command>(name)
    }

    fn subscription_of<T: TypeName + serde::de::DeserializeOwned + 'static>(
        &mut self,
        name: &str,
    ) -> Result<Subscription<T>, StartError> {
        let full = self.names.resolve(name).map_err(usage)?;
        let qos = command_qos();
        let topic = self
            .node
            .create_topic(&topic_name(&full)?, msg::type_name::<T>(), &qos)
            .map_err(|e| dds(&format!("topic {full}"), e))?;
        self.node
            .create_subscription::<T>(&topic, Some(qos))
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
        self.server_of(mapping, service, "rcl_interfaces", ty)
    }

    fn server_of<Req, Resp>(
        &mut self,
        mapping: ServiceMapping,
        service: &str,
        package: &str,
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
                &ServiceTypeName::new(package, ty),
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
    let mut plant = Model::build(&settings, limits).map_err(usage)?;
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
    let (outputs, mut inputs, mut servers, mut sim_servers, mut lifecycle_servers) = {
        let mut w = Wiring {
            node: &mut node,
            names: &names,
        };
        // Keep-last 10 as the other outputs: a burst of steps keeps every tick for a reader
        // that keeps up (best-effort clock readers match too).
        let clock_qos = QosProfile::publisher_default()
            .reliability(Reliability::Reliable {
                when_full: WhenFull::Fail,
            })
            .history(History::KeepLast { depth: 10 });
        let diag_qos = output_qos(QosChoice::Reliable);
        let train = match &plant {
            Model::Pair(_) => None,
            Model::Train(tp) => {
                let cfg = tp.config();
                let mut meshes = Vec::new();
                if cfg.train.mesh.len() > 1 {
                    let mut seen: Vec<String> = Vec::new();
                    for (g, m) in cfg.train.mesh.iter().enumerate() {
                        let seg = crate::train_plant::ros_segment(
                            &m.name.clone().unwrap_or_else(|| format!("mesh_{}", g + 1)),
                        );
                        if seen.contains(&seg) {
                            return Err(usage(format!(
                                "mesh {} of the train: its topic name ~/{seg} is another \
                                 mesh's; give the meshes distinct names",
                                g + 1
                            )));
                        }
                        meshes.push((
                            w.publisher(&format!("~/{seg}/dte"), &out_qos)?,
                            w.publisher(&format!("~/{seg}/mesh_force"), &out_qos)?,
                        ));
                        seen.push(seg);
                    }
                }
                let names = tp.body_names();
                let output_name = tp
                    .config()
                    .train
                    .body
                    .iter()
                    .rev()
                    .find(|b| {
                        b.boundary.as_ref().map(|x| x.law) == Some(gearphase::train::Law::Torque)
                    })
                    .map_or_else(String::new, |b| b.name.clone());
                Some(TrainOutputs {
                    meshes,
                    input_flange_torque: w.publisher("~/input_flange_torque", &out_qos)?,
                    output_flange: w.publisher("~/output_flange", &out_qos)?,
                    output_name,
                    body_names: names,
                })
            }
        };
        let outputs = Outputs {
            train,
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
            input_flange: match &plant {
                Model::Train(tp) if tp.is_flange() => {
                    Some(w.subscription_of::<JointState>("~/input_flange")?)
                }
                _ => None,
            },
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
        let sim_servers = {
            let reliable = QosProfile::publisher_default()
                .reliability(Reliability::Reliable {
                    when_full: WhenFull::DEFAULT,
                })
                .history(History::KeepLast { depth: 10 });
            let status_qos = QosProfile::publisher_default()
                .reliability(Reliability::Reliable {
                    when_full: WhenFull::DEFAULT,
                })
                .durability(Durability::TransientLocal)
                .history(History::KeepLast { depth: 1 });
            let pkg = "simulation_interfaces";
            let action_name = Name::new(&names.fqn(), "simulate_steps")
                .map_err(|e| usage(format!("simulate_steps: {e:?}")))?;
            SimServers {
                features: w.server_of(
                    mapping,
                    "get_simulator_features",
                    pkg,
                    "GetSimulatorFeatures",
                )?,
                get_state: w.server_of(
                    mapping,
                    "get_simulation_state",
                    pkg,
                    "GetSimulationState",
                )?,
                set_state: w.server_of(
                    mapping,
                    "set_simulation_state",
                    pkg,
                    "SetSimulationState",
                )?,
                reset: w.server_of(mapping, "reset_simulation", pkg, "ResetSimulation")?,
                step: w.server_of(mapping, "step_simulation", pkg, "StepSimulation")?,
                action: w
                    .node
                    .create_action_server(
                        mapping,
                        &action_name,
                        &ActionTypeName::new(pkg, "SimulateSteps"),
                        ActionServerQosPolicies {
                            goal_service: reliable.clone(),
                            result_service: reliable.clone(),
                            cancel_service: reliable.clone(),
                            feedback_publisher: reliable.clone(),
                            status_publisher: status_qos,
                        },
                    )
                    .map_err(|e| dds("action simulate_steps", e))?,
            }
        };
        let lifecycle_servers = if settings.node.managed {
            let pkg = "lifecycle_msgs";
            Some(LifecycleServers {
                change_state: w.server_of(mapping, "change_state", pkg, "ChangeState")?,
                get_state: w.server_of(mapping, "get_state", pkg, "GetState")?,
                get_available_states: w.server_of(
                    mapping,
                    "get_available_states",
                    pkg,
                    "GetAvailableStates",
                )?,
                get_available_transitions: w.server_of(
                    mapping,
                    "get_available_transitions",
                    pkg,
                    "GetAvailableTransitions",
                )?,
                get_transition_graph: w.server_of(
                    mapping,
                    "get_transition_graph",
                    pkg,
                    "GetAvailableTransitions",
                )?,
                events: w.publisher("~/transition_event", &output_qos(QosChoice::Reliable))?,
            })
        } else {
            None
        };
        (outputs, inputs, servers, sim_servers, lifecycle_servers)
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

    // Wake-ups for the idle wait: every request and command reader.
    let poll = mio::Poll::new().map_err(|e| dds("poll", e))?;
    {
        use mio::{Interest, Token};
        let r = poll.registry();
        let i = Interest::READABLE;
        let reg = |src: &mut dyn mio::event::Source| r.register(src, Token(0), i);
        let regs = [
            reg(&mut inputs.speed),
            reg(&mut inputs.torque),
            reg(&mut inputs.load),
            reg(&mut servers.get),
            reg(&mut servers.types),
            reg(&mut servers.set),
            reg(&mut servers.set_atomic),
            reg(&mut servers.list),
            reg(&mut servers.describe),
            reg(&mut sim_servers.features),
            reg(&mut sim_servers.get_state),
            reg(&mut sim_servers.set_state),
            reg(&mut sim_servers.reset),
            reg(&mut sim_servers.step),
            reg(sim_servers.action.goal_server()),
            reg(sim_servers.action.cancel_server()),
            reg(sim_servers.action.result_server()),
        ];
        let mut all: Vec<std::io::Result<()>> = regs.into_iter().collect();
        if let Some(f) = inputs.input_flange.as_mut() {
            all.push(reg(f));
        }
        if let Some(l) = lifecycle_servers.as_mut() {
            all.extend([
                reg(&mut l.change_state),
                reg(&mut l.get_state),
                reg(&mut l.get_available_states),
                reg(&mut l.get_available_transitions),
                reg(&mut l.get_transition_graph),
            ]);
        }
        if let Some(Err(e)) = all.into_iter().find(|r| r.is_err()) {
            return Err(dds("poll registration", e));
        }
    }

    let managed = settings.node.managed;
    let sim_state = match settings.node.start_state {
        StartState::Playing => SimState::Playing,
        StartState::Paused => SimState::Paused,
        StartState::Stopped => SimState::Stopped,
    };
    let mut lp = Loop {
        plant: &mut plant,
        settings: &mut settings,
        outputs: &outputs,
        inputs: &inputs,
        servers: &servers,
        sim_servers: &sim_servers,
        lifecycle_servers: lifecycle_servers.as_ref(),
        log: &log,
        names: &names,
        stats: Stats::default(),
        rebuild: None,
        peers,
        warned_duplicate: false,
        sim: sim_state,
        lifecycle: if managed {
            crate::lifecycle::state::UNCONFIGURED
        } else {
            crate::lifecycle::state::ACTIVE
        },
        job: None,
        goals: Goals::default(),
        pending_results: Vec::new(),
        quit: false,
        reanchor: true,
        t_pub: 0.0,
        poll,
        events: mio::Events::with_capacity(64),
    };
    lp.t_pub = lp.plant.time_s();
    if managed {
        log.info("managed node: unconfigured; configure and activate it through ~/change_state");
    }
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

/// What is executing steps: a StepSimulation request (answered at the end) or a
/// SimulateSteps goal.
#[derive(Debug, Clone, Copy)]
enum JobSource {
    Service(RmwRequestId),
    Action(GoalId),
}

/// Steps being executed, a slice per tick.
#[derive(Debug, Clone, Copy)]
struct Job {
    source: JobSource,
    total: u64,
    done: u64,
    /// Divergences (resets to rest) met on the way.
    resets: u64,
}

struct Loop<'a> {
    plant: &'a mut Model,
    settings: &'a mut Settings,
    outputs: &'a Outputs,
    inputs: &'a Inputs,
    servers: &'a ParamServers,
    sim_servers: &'a SimServers,
    lifecycle_servers: Option<&'a LifecycleServers>,
    log: &'a Logger,
    names: &'a Names,
    stats: Stats,
    rebuild: Option<Rebuild>,
    /// Fully qualified names of the nodes other participants announced since the last call.
    peers: Box<dyn FnMut() -> Vec<String> + 'a>,
    warned_duplicate: bool,
    /// simulation_interfaces state.
    sim: SimState,
    /// Lifecycle primary state (always active for an unmanaged node).
    lifecycle: u8,
    job: Option<Job>,
    goals: Goals<GoalId>,
    /// `get_result` requests waiting for their goal to end.
    pending_results: Vec<(RmwRequestId, GoalId)>,
    /// SetSimulationState STATE_QUITTING was answered: leave the loop.
    quit: bool,
    /// Pacing starts afresh at the next playing tick (after a pause, a reset, a step).
    reanchor: bool,
    /// Simulated time of the last publication, s.
    t_pub: f64,
    poll: mio::Poll,
    events: mio::Events,
}

/// What one round of request serving changed.
#[derive(Debug, Default, Clone, Copy)]
struct Served {
    /// A parameter changed.
    params: bool,
    /// The simulation or lifecycle state changed, or time was reset.
    control: bool,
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
        let taken = match &mut *self.plant {
            Model::Pair(p) => got.and_then(|m| p.reconfigure_with(m, torque)),
            Model::Train(_) => Err("a train's model parameters are fixed".into()),
        };
        match taken {
            Ok(()) => self.log.info("new model in force"),
            Err(e) => self.log.error(&format!(
                "could not take the new model ({e}); the previous one runs on"
            )),
        }
    }

    /// Whether the node simulates and publishes (lifecycle active, or unmanaged).
    fn active(&self) -> bool {
        self.lifecycle == crate::lifecycle::state::ACTIVE
    }

    /// Serves every pending request of every service (a bounded number each).
    fn serve_all(&mut self) -> Served {
        let params = self.serve_parameters();
        let mut control = self.serve_simulation();
        control |= self.serve_lifecycle();
        Served { params, control }
    }

    /// Waits until a request or command arrives, or `limit` passes.
    fn wait_idle(&mut self, limit: Duration) {
        // Readiness is a hint (edge-triggered); the limit bounds any missed wake-up.
        let _ = self.poll.poll(&mut self.events, Some(limit));
    }

    fn run(&mut self, stop: &AtomicBool) {
        let mut wall0 = Instant::now();
        let mut sim0 = self.plant.time_s();
        let mut rtf = self.settings.node.real_time_factor;
        let mut diag_wall = Instant::now();
        let mut diag_sim = self.plant.time_s();
        while !stop.load(Ordering::Relaxed) && !self.quit {
            self.serve_all();
            if self.quit {
                break;
            }
            self.take_commands();
            self.finish_rebuild();
            // Every tick: discovery events queue only 8 deep and are dropped beyond.
            self.check_duplicate_name();
            // A change served here or during the last pacing wait.
            if self.settings.node.real_time_factor != rtf {
                rtf = self.settings.node.real_time_factor;
                self.reanchor = true;
            }
            if self.job.is_some() {
                self.step_slice();
                self.reanchor = true;
                continue;
            }
            if !(self.active() && self.sim == SimState::Playing) {
                self.wait_idle(IDLE_WAIT);
                self.reanchor = true;
                continue;
            }
            if self.reanchor {
                self.reanchor = false;
                wall0 = Instant::now();
                sim0 = self.plant.time_s();
                self.t_pub = sim0;
                diag_wall = Instant::now();
                diag_sim = sim0;
            }
            let period = 1.0 / self.settings.node.publish_rate_hz;
            let t_next = self.t_pub + period;
            if rtf > 0.0 {
                // Both spans are bounded (rtf >= 1e-6, publish_rate >= 1 Hz); saturate anyway.
                let span = |s: f64| {
                    Duration::try_from_secs_f64(s.max(0.0)).unwrap_or(Duration::from_secs(1 << 32))
                };
                let due = wall0
                    .checked_add(span((t_next - sim0) / rtf))
                    .unwrap_or(wall0);
                let now = Instant::now();
                if due > now {
                    // In slices, so that a slow pacing (real_time_factor 1e-6 at 1 Hz is a
                    // wait of 1e6 s) never delays shutdown, or a request, by more than a
                    // slice; a parameter or state change ends the wait (the next tick
                    // re-anchors the pacing if it must).
                    let mut interrupted = false;
                    while !stop.load(Ordering::Relaxed) {
                        let left = due.saturating_duration_since(Instant::now());
                        if left.is_zero() {
                            break;
                        }
                        self.wait_idle(left.min(Duration::from_millis(50)));
                        let got = self.serve_all();
                        if got.params || got.control || self.quit {
                            interrupted = true;
                            break;
                        }
                    }
                    if interrupted || stop.load(Ordering::Relaxed) {
                        // Serve the change at the top of the loop; nothing advanced.
                        continue;
                    }
                } else if now - due > span(period / rtf) {
                    self.stats.overruns += 1;
                    // Far behind (a stall, a slow step): start pacing afresh instead of racing.
                    if now - due > Duration::from_millis(100) {
                        self.stats.resyncs += 1;
                        self.reanchor = true;
                    }
                }
                self.take_commands();
            }
            self.t_pub = t_next;
            self.advance_and_publish(rtf == 0.0);
            let elapsed = diag_wall.elapsed();
            if elapsed >= Duration::from_secs(1) {
                let measured = (self.plant.time_s() - diag_sim) / elapsed.as_secs_f64();
                self.publish_diagnostics(measured, rtf);
                diag_wall = Instant::now();
                diag_sim = self.plant.time_s();
            }
        }
        // Goals still executing end with the node.
        self.abort_job("the node is shutting down");
    }

    /// Advances the plant to `t_pub` and publishes that instant; on divergence the plant
    /// resets to rest and publishing goes on from the time it kept. Returns whether it diverged.
    fn advance_and_publish(&mut self, own_clock: bool) -> bool {
        let mut diverged = false;
        if let Err(r) = self.plant.advance_to(self.t_pub) {
            diverged = true;
            self.stats.resets += 1;
            self.stats.reset_in_window = true;
            self.stats.last_reset = format!("t = {:.6} s at {} rad/s", r.time_s, r.speed_rad_s);
            self.log.error(&format!(
                "{}; reset to rest (speed 0, torques kept): send a new ~/cmd_speed",
                r.message
            ));
            // The plant kept the time; publish from there.
            self.t_pub = self.plant.time_s();
        }
        self.publish(self.t_pub, own_clock);
        diverged
    }

    /// Executes steps of the current job for one slice of wall time, then returns so that the
    /// loop serves requests; answers the request (or ends the goal) when the job is done.
    fn step_slice(&mut self) {
        let Some(mut job) = self.job else { return };
        let t_end = Instant::now() + STEP_SLICE;
        let period = 1.0 / self.settings.node.publish_rate_hz;
        loop {
            if let JobSource::Action(id) = job.source {
                if self
                    .goals
                    .get(&id)
                    .is_some_and(|g| g.status == goal_status::CANCELING)
                {
                    self.job = None;
                    let r = SimResult::ok(format!(
                        "canceled after {} of {} steps",
                        job.done, job.total
                    ));
                    self.end_goal(id, goal_status::CANCELED, r);
                    return;
                }
            }
            // Commands sent before the step request apply from this step on.
            self.take_commands();
            self.finish_rebuild();
            self.t_pub += period;
            job.resets += self.advance_and_publish(true) as u64;
            job.done += 1;
            if let JobSource::Action(id) = job.source {
                if let Some(g) = self.goals.get_mut(&id) {
                    g.done = job.done;
                }
                let fb = si::StepsFeedback {
                    completed_steps: job.done,
                    remaining_steps: job.total - job.done,
                };
                if self.sim_servers.action.send_feedback(id, fb).is_err() {
                    self.stats.publish_failures += 1;
                }
            }
            if job.done == job.total {
                self.job = None;
                let msg = if job.resets > 0 {
                    format!(
                        "{} steps to t = {:.9} s; the model diverged {} time(s) and was reset to rest (see /rosout)",
                        job.total, self.t_pub, job.resets
                    )
                } else {
                    format!("{} steps to t = {:.9} s", job.total, self.t_pub)
                };
                match job.source {
                    JobSource::Service(id) => self.respond(
                        self.sim_servers.step.send_response(
                            id,
                            si::ResultResponse {
                                result: SimResult::ok(msg),
                            },
                        ),
                        "step_simulation",
                    ),
                    JobSource::Action(id) => {
                        self.end_goal(id, goal_status::SUCCEEDED, SimResult::ok(msg))
                    }
                }
                return;
            }
            if Instant::now() >= t_end {
                self.job = Some(job);
                return;
            }
        }
    }

    /// Ends the executing job early (deactivation, shutdown), answering its requester.
    fn abort_job(&mut self, why: &str) {
        let Some(job) = self.job.take() else { return };
        let r = SimResult::fail(
            si::result::OPERATION_FAILED,
            format!("{why}: stopped after {} of {} steps", job.done, job.total),
        );
        match job.source {
            JobSource::Service(id) => self.respond(
                self.sim_servers
                    .step
                    .send_response(id, si::ResultResponse { result: r }),
                "step_simulation",
            ),
            JobSource::Action(id) => self.end_goal(id, goal_status::ABORTED, r),
        }
    }

    /// Puts a goal in a terminal status, answers the `get_result` requests waiting for it and
    /// publishes the statuses.
    fn end_goal(&mut self, id: GoalId, status: i8, result: SimResult) {
        if let Some(g) = self.goals.get_mut(&id) {
            g.status = status;
            g.result = Some(result.clone());
        }
        let (ready, waiting): (Vec<_>, Vec<_>) =
            self.pending_results.drain(..).partition(|(_, g)| *g == id);
        self.pending_results = waiting;
        for (req, _) in ready {
            self.send_result(req, status, result.clone());
        }
        self.publish_goal_statuses();
    }

    fn send_result(&self, req: RmwRequestId, status: i8, result: SimResult) {
        let status = match status {
            goal_status::ACCEPTED => GoalStatusEnum::Accepted,
            goal_status::EXECUTING => GoalStatusEnum::Executing,
            goal_status::CANCELING => GoalStatusEnum::Canceling,
            goal_status::SUCCEEDED => GoalStatusEnum::Succeeded,
            goal_status::CANCELED => GoalStatusEnum::Canceled,
            goal_status::ABORTED => GoalStatusEnum::Aborted,
            _ => GoalStatusEnum::Unknown,
        };
        self.respond(
            self.sim_servers.action.send_result(
                req,
                GetResultResponse {
                    status,
                    result: si::ResultResponse { result },
                },
            ),
            "simulate_steps get_result",
        );
    }

    fn publish_goal_statuses(&mut self) {
        let status_list = self
            .goals
            .list
            .iter()
            .map(|g| GoalStatus {
                goal_info: GoalInfo {
                    goal_id: g.id,
                    stamp: ros2_client::builtin_interfaces::Time::from_nanos(g.stamp_ns),
                },
                status: match g.status {
                    goal_status::ACCEPTED => GoalStatusEnum::Accepted,
                    goal_status::EXECUTING => GoalStatusEnum::Executing,
                    goal_status::CANCELING => GoalStatusEnum::Canceling,
                    goal_status::SUCCEEDED => GoalStatusEnum::Succeeded,
                    goal_status::CANCELED => GoalStatusEnum::Canceled,
                    goal_status::ABORTED => GoalStatusEnum::Aborted,
                    _ => GoalStatusEnum::Unknown,
                },
            })
            .collect();
        if self
            .sim_servers
            .action
            .send_goal_statuses(GoalStatusArray { status_list })
            .is_err()
        {
            self.stats.publish_failures += 1;
        }
    }

    /// After a reset: the reset instant's outputs and `/clock` (time may have gone back), so
    /// that followers and chained stages start from it.
    fn publish_reset(&mut self) {
        if self.active() {
            self.publish(self.t_pub, true);
        }
    }

    fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Answers the simulation_interfaces services and the SimulateSteps action; true if the
    /// simulation state changed or time was reset.
    fn serve_simulation(&mut self) -> bool {
        let mut changed = false;
        let sv = self.sim_servers;
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, _)) = self.next_request(&sv.features, "get_simulator_features") else {
                break;
            };
            self.respond(
                sv.features.send_response(id, simulator_features()),
                "get_simulator_features",
            );
        }
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, _)) = self.next_request(&sv.get_state, "get_simulation_state") else {
                break;
            };
            let resp = si::GetSimulationStateResponse {
                state: si::SimulationState {
                    state: self.sim.code(),
                },
                result: SimResult::ok(format!("t = {:.9} s", self.plant.time_s())),
            };
            self.respond(sv.get_state.send_response(id, resp), "get_simulation_state");
        }
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, req)) = self.next_request(&sv.set_state, "set_simulation_state") else {
                break;
            };
            let result = match simctl::set_state(self.sim, req.state.state, self.busy()) {
                Err(r) => r,
                Ok(action) => {
                    changed = true;
                    match action {
                        SetAction::Play => self.sim = SimState::Playing,
                        SetAction::Pause => self.sim = SimState::Paused,
                        SetAction::Stop => {
                            self.plant.reset(true, true);
                            self.reanchor = true;
                            self.t_pub = self.plant.time_s();
                            self.sim = SimState::Stopped;
                            self.publish_reset();
                        }
                        SetAction::Quit => {
                            // A running request is answered before the node goes.
                            self.abort_job("the simulation is quitting");
                            self.quit = true
                        }
                    }
                    self.log.info(&format!(
                        "simulation {}",
                        if self.quit {
                            "quitting"
                        } else {
                            self.sim.name()
                        }
                    ));
                    SimResult::ok(String::new())
                }
            };
            self.respond(
                sv.set_state
                    .send_response(id, si::ResultResponse { result }),
                "set_simulation_state",
            );
        }
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, req)) = self.next_request(&sv.reset, "reset_simulation") else {
                break;
            };
            let result = match simctl::reset_scope(req.scope, self.busy()) {
                Err(r) => r,
                Ok(scope) => {
                    changed = true;
                    self.plant.reset(scope.time, scope.state);
                    self.reanchor = true;
                    self.t_pub = self.plant.time_s();
                    self.publish_reset();
                    self.log.info(&format!(
                        "simulation reset (time: {}, state: {}); t = {} s",
                        scope.time, scope.state, self.t_pub
                    ));
                    SimResult::ok(String::new())
                }
            };
            self.respond(
                sv.reset.send_response(id, si::ResultResponse { result }),
                "reset_simulation",
            );
        }
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, req)) = self.next_request(&sv.step, "step_simulation") else {
                break;
            };
            match simctl::check_steps(req.steps, self.sim, self.active(), self.busy()) {
                Err(result) => {
                    self.log.warn(&format!(
                        "step_simulation refused: {}",
                        result.error_message
                    ));
                    self.respond(
                        sv.step.send_response(id, si::ResultResponse { result }),
                        "step_simulation",
                    );
                }
                Ok(()) => {
                    self.job = Some(Job {
                        source: JobSource::Service(id),
                        total: req.steps,
                        done: 0,
                        resets: 0,
                    });
                }
            }
        }
        self.serve_action();
        changed
    }

    fn serve_action(&mut self) {
        let action = &self.sim_servers.action;
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let (id, req) = match action.receive_goal() {
                Ok(Some(r)) => r,
                Ok(None) => break,
                Err(e) => {
                    self.log
                        .warn(&format!("unreadable simulate_steps goal: {e:?}"));
                    break;
                }
            };
            let stamp = ros2_client::builtin_interfaces::Time::now();
            let check = simctl::check_steps(req.goal.steps, self.sim, self.active(), self.busy());
            let duplicate = self.goals.get(&req.goal_id).is_some();
            self.respond(
                action.send_goal_response(
                    id,
                    SendGoalResponse {
                        accepted: !duplicate,
                        stamp,
                    },
                ),
                "simulate_steps send_goal",
            );
            if duplicate {
                self.log
                    .warn("simulate_steps: a goal with this id exists; rejected");
                continue;
            }
            // A goal the simulation cannot take now is accepted and aborted at once, so that
            // its result says why (the standard's OPERATION_FAILED).
            self.goals.add(Goal {
                id: req.goal_id,
                stamp_ns: stamp.to_nanos(),
                total: req.goal.steps,
                done: 0,
                status: goal_status::EXECUTING,
                result: None,
            });
            match check {
                Ok(()) => {
                    self.job = Some(Job {
                        source: JobSource::Action(req.goal_id),
                        total: req.goal.steps,
                        done: 0,
                        resets: 0,
                    });
                    self.publish_goal_statuses();
                }
                Err(r) => {
                    self.log
                        .warn(&format!("simulate_steps goal aborted: {}", r.error_message));
                    self.end_goal(req.goal_id, goal_status::ABORTED, r);
                }
            }
        }
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let (id, req) = match action.receive_cancel_request() {
                Ok(Some(r)) => r,
                Ok(None) => break,
                Err(e) => {
                    self.log
                        .warn(&format!("unreadable simulate_steps cancel: {e:?}"));
                    break;
                }
            };
            let info = cancel_target(&req);
            let (goal, stamp_ns) = match &info {
                Some(i) => (
                    (i.goal_id != GoalId::ZERO).then_some(i.goal_id),
                    i.stamp.to_nanos(),
                ),
                None => (None, 0),
            };
            let (canceling, unknown) = self.goals.cancel(goal, stamp_ns);
            let return_code = if !canceling.is_empty() {
                CancelGoalResponseEnum::None
            } else if unknown {
                CancelGoalResponseEnum::UnknownGoal
            } else if goal.is_some() {
                CancelGoalResponseEnum::GoalTerminated
            } else {
                CancelGoalResponseEnum::Rejected
            };
            let goals_canceling = canceling
                .iter()
                .map(|(g, t)| GoalInfo {
                    goal_id: *g,
                    stamp: ros2_client::builtin_interfaces::Time::from_nanos(*t),
                })
                .collect();
            self.respond(
                action.send_cancel_response(
                    id,
                    CancelGoalResponse {
                        return_code,
                        goals_canceling,
                    },
                ),
                "simulate_steps cancel_goal",
            );
            if !canceling.is_empty() {
                self.publish_goal_statuses();
            }
        }
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let (id, req) = match action.receive_result_request() {
                Ok(Some(r)) => r,
                Ok(None) => break,
                Err(e) => {
                    self.log
                        .warn(&format!("unreadable simulate_steps get_result: {e:?}"));
                    break;
                }
            };
            match self.goals.get(&req.goal_id) {
                Some(g) if g.terminal() => {
                    let (st, r) = (
                        g.status,
                        g.result.clone().unwrap_or_else(|| SimResult::ok("")),
                    );
                    self.send_result(id, st, r);
                }
                Some(_) if self.pending_results.len() < MAX_PENDING_RESULTS => {
                    self.pending_results.push((id, req.goal_id));
                }
                Some(_) => self.send_result(
                    id,
                    goal_status::UNKNOWN,
                    SimResult::fail(
                        si::result::OPERATION_FAILED,
                        format!(
                            "{MAX_PENDING_RESULTS} result requests already wait; ask again later"
                        ),
                    ),
                ),
                None => self.send_result(
                    id,
                    goal_status::UNKNOWN,
                    SimResult::fail(si::result::NOT_FOUND, "no goal with this id"),
                ),
            }
        }
    }

    /// Answers the lifecycle services of a managed node; true if its state changed.
    fn serve_lifecycle(&mut self) -> bool {
        use crate::lifecycle as lcm;
        let Some(sv) = self.lifecycle_servers else {
            return false;
        };
        let mut changed = false;
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, _)) = self.next_request(&sv.get_state, "get_state") else {
                break;
            };
            let current_state = lcm::state_msg(self.lifecycle);
            self.respond(
                sv.get_state
                    .send_response(id, lc::GetStateResponse { current_state }),
                "get_state",
            );
        }
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, _)) = self.next_request(&sv.get_available_states, "get_available_states")
            else {
                break;
            };
            let available_states = lcm::STATES.iter().map(|s| lcm::state_msg(*s)).collect();
            self.respond(
                sv.get_available_states
                    .send_response(id, lc::GetAvailableStatesResponse { available_states }),
                "get_available_states",
            );
        }
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, _)) =
                self.next_request(&sv.get_available_transitions, "get_available_transitions")
            else {
                break;
            };
            let available_transitions = lcm::available(self.lifecycle);
            self.respond(
                sv.get_available_transitions.send_response(
                    id,
                    lc::GetAvailableTransitionsResponse {
                        available_transitions,
                    },
                ),
                "get_available_transitions",
            );
        }
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, _)) = self.next_request(&sv.get_transition_graph, "get_transition_graph")
            else {
                break;
            };
            self.respond(
                sv.get_transition_graph.send_response(
                    id,
                    lc::GetAvailableTransitionsResponse {
                        available_transitions: lcm::graph(),
                    },
                ),
                "get_transition_graph",
            );
        }
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, req)) = self.next_request(&sv.change_state, "change_state") else {
                break;
            };
            let success = match lcm::resolve(self.lifecycle, &req.transition) {
                Err(e) => {
                    self.log.warn(&format!("change_state refused: {e}"));
                    false
                }
                Ok((tid, label, via)) => {
                    changed = true;
                    self.transition_event(sv, tid, label, self.lifecycle, via);
                    let ok = self.on_transition(via);
                    let (oid, olabel, goal) = lcm::outcome(via, ok);
                    self.transition_event(sv, oid, olabel, via, goal);
                    self.lifecycle = goal;
                    self.log
                        .info(&format!("lifecycle: {label} -> {}", lcm::state_label(goal)));
                    ok
                }
            };
            self.respond(
                sv.change_state
                    .send_response(id, lc::ChangeStateResponse { success }),
                "change_state",
            );
        }
        changed
    }

    fn transition_event(&self, sv: &LifecycleServers, id: u8, label: &str, from: u8, to: u8) {
        use crate::lifecycle as lcm;
        let ev = lc::TransitionEvent {
            timestamp: ros2_client::builtin_interfaces::Time::now()
                .to_nanos()
                .max(0) as u64,
            transition: lc::Transition {
                id,
                label: label.to_owned(),
            },
            start_state: lcm::state_msg(from),
            goal_state: lcm::state_msg(to),
        };
        if sv.events.publish(ev).is_err() {
            self.log.warn("could not publish ~/transition_event");
        }
    }

    /// The callback of transition state `via`; true on success.
    fn on_transition(&mut self, via: u8) -> bool {
        use crate::lifecycle::state;
        match via {
            state::CONFIGURING => {
                // The parameters in force now (set while unconfigured) build the model.
                let limits = limits_of(self.settings);
                match Model::build(self.settings, limits) {
                    Ok(mut p) => {
                        p.set_batch(self.settings.node.publish_batch);
                        *self.plant = p;
                        self.rebuild = None;
                        self.t_pub = self.plant.time_s();
                        self.sim = match self.settings.node.start_state {
                            StartState::Playing => SimState::Playing,
                            StartState::Paused => SimState::Paused,
                            StartState::Stopped => SimState::Stopped,
                        };
                        true
                    }
                    Err(e) => {
                        self.log.error(&format!("configure failed: {e}"));
                        false
                    }
                }
            }
            state::ACTIVATING => {
                self.reanchor = true;
                true
            }
            state::DEACTIVATING => {
                self.abort_job("the node was deactivated");
                true
            }
            state::CLEANINGUP => true,
            state::SHUTTINGDOWN => {
                self.abort_job("the node was shut down");
                true
            }
            _ => true,
        }
    }

    fn take_commands(&mut self) {
        if let (Some(sub), Model::Train(tp)) = (&self.inputs.input_flange, &mut *self.plant) {
            for _ in 0..MAX_TAKES_PER_TICK {
                match sub.take() {
                    Ok(Some((m, _))) => {
                        let r = match (m.position.first(), m.velocity.first()) {
                            (Some(a), Some(w)) => {
                                // A stamp within a step and a half of the node's time is taken
                                // as the sample's time; any other (zero, wall clock, stale)
                                // means now.
                                let t = m.header.stamp.to_nanos() as f64 * 1e-9;
                                let horizon = 1.5 / self.settings.node.publish_rate_hz;
                                let stamp = ((t - tp.time_s()).abs() <= horizon).then_some(t);
                                tp.input_flange(*a, *w, stamp)
                            }
                            _ => Err(crate::plant::Rejected {
                                what: "input_flange",
                                value: f64::NAN,
                                reason: format!(
                                    "needs position[0] and velocity[0]; got {} positions and {} \
                                     velocities",
                                    m.position.len(),
                                    m.velocity.len()
                                ),
                                kept: tp.speed_rad_s(),
                            }),
                        };
                        if let Err(e) = r {
                            self.stats.reject(self.log, &e);
                        }
                    }
                    Ok(None) => break,
                    Err(e) => {
                        self.stats.rejected += 1;
                        self.log.warn(&format!("unreadable input_flange: {e:?}"));
                    }
                }
            }
        }
        type Cmd = fn(&mut Model, f64) -> Result<(), crate::plant::Rejected>;
        let subs: [(&Subscription<msg::Command>, Cmd); 3] = [
            (&self.inputs.speed, Model::command_speed),
            (&self.inputs.torque, Model::command_torque),
            (&self.inputs.load, Model::command_load_torque),
        ];
        for (sub, apply) in subs {
            for _ in 0..MAX_TAKES_PER_TICK {
                match sub.take() {
                    Ok(Some((m, _))) => {
                        if let Err(e) = apply(self.plant, m.data) {
                            self.stats.reject(self.log, &e);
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
        let stamp = time_of(t);
        let header = Header {
            stamp,
            frame_id: self.settings.node.frame_id.clone(),
        };
        let mut fails = 0;
        let f64_msg =
            |p: &Publisher<Float64>, data: f64| p.publish(Float64 { data }).is_err() as u64;
        match &mut *self.plant {
            Model::Pair(plant) => {
                let o = plant.outputs();
                fails += f64_msg(&self.outputs.dte, o.dte_m);
                fails += f64_msg(&self.outputs.force, o.mesh_force_n);
                let j = plant.joints();
                let js = JointState {
                    header,
                    name: self.settings.node.joint_names.to_vec(),
                    position: j.position_rad.to_vec(),
                    velocity: j.velocity_rad_s.to_vec(),
                    effort: j.effort_n_m.to_vec(),
                };
                fails += self.outputs.joints.publish(js).is_err() as u64;
                if self.settings.node.publish_batch {
                    let samples = plant.take_batch();
                    fails += self.outputs.batch.publish(batch_message(&samples)).is_err() as u64;
                }
            }
            Model::Train(plant) => {
                if plant.meshes() == 1 {
                    let m = plant.mesh(0);
                    fails += f64_msg(&self.outputs.dte, m.dte_m);
                    fails += f64_msg(&self.outputs.force, m.force_n);
                }
                if let Some(tp) = &self.outputs.train {
                    for (g, (dte, force)) in tp.meshes.iter().enumerate() {
                        let m = plant.mesh(g);
                        fails += f64_msg(dte, m.dte_m);
                        fails += f64_msg(force, m.force_n);
                    }
                    fails += f64_msg(&tp.input_flange_torque, plant.input_flange_torque_n_m());
                    if let Some(f) = plant.output_flange() {
                        let js = JointState {
                            header: header.clone(),
                            name: vec![tp.output_name.clone()],
                            position: vec![f.angle_rad],
                            velocity: vec![f.speed_rad_s],
                            effort: vec![f.torque_n_m],
                        };
                        fails += tp.output_flange.publish(js).is_err() as u64;
                    }
                    let j = plant.joints();
                    let js = JointState {
                        header,
                        name: tp.body_names.clone(),
                        position: j.position_rad,
                        velocity: j.velocity_rad_s,
                        effort: j.effort_n_m,
                    };
                    fails += self.outputs.joints.publish(js).is_err() as u64;
                }
                if self.settings.node.publish_batch {
                    let cols = 1 + plant.meshes();
                    let rows = plant.take_batch();
                    fails += self
                        .outputs
                        .batch
                        .publish(train_batch_message(&rows, cols))
                        .is_err() as u64;
                }
            }
        }
        if own_clock || self.settings.node.publish_clock {
            fails += self.outputs.clock.publish(Clock { clock: stamp }).is_err() as u64;
        }
        self.stats.publish_failures += fails;
    }

    fn publish_diagnostics(&mut self, measured_rtf: f64, rtf: f64) {
        let s = &self.stats;
        let (speed, input_torque) = (self.plant.speed_rad_s(), self.plant.input_torque_n_m());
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
            kv("speed_rad_s", format!("{speed}")),
            kv("input_torque_n_m", format!("{input_torque}")),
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
        // An unconfigured managed node has no running model: configure builds one from
        // whatever is set, so parameters that need a restart may change too.
        let unconfigured = self.lifecycle == crate::lifecycle::state::UNCONFIGURED;
        let outcome = (|| {
            for (name, _) in change {
                if let Err(e) = Settings::check_live(name) {
                    let restart = crate::params::spec_of(name)
                        .is_some_and(|s| s.live == crate::params::Live::Restart);
                    if !(unconfigured && restart) {
                        return Err(e);
                    }
                }
            }
            let new = self.settings.with(change)?;
            if new.config != self.settings.config && self.plant.is_train() {
                return Err(ParamError {
                    name: change.first().map_or_else(String::new, |c| c.0.clone()),
                    reason: "the node runs a train (config_file, chain_stage or coupling.mode): \
                             its model is the train file's, not these parameters"
                        .into(),
                });
            }
            if new.config != self.settings.config && !unconfigured {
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

/// The GetSimulatorFeatures answer: exactly what this node implements.
fn simulator_features() -> si::GetSimulatorFeaturesResponse {
    use si::feature::*;
    si::GetSimulatorFeaturesResponse {
        features: si::SimulatorFeatures {
            features: vec![
                SIMULATION_RESET,
                SIMULATION_RESET_TIME,
                SIMULATION_RESET_STATE,
                SIMULATION_STATE_GETTING,
                SIMULATION_STATE_SETTING,
                SIMULATION_STATE_PAUSE,
                STEP_SIMULATION_SINGLE,
                STEP_SIMULATION_MULTIPLE,
                STEP_SIMULATION_ACTION,
            ],
            spawn_formats: Vec::new(),
            custom_info: format!(
                "gearphase gear_pair_node {}: one step is one publish period (1/publish_rate s of \
                 simulated time), after which the step's messages and /clock are published; at \
                 most {} steps per request",
                env!("CARGO_PKG_VERSION"),
                simctl::MAX_STEPS_PER_REQUEST
            ),
        },
    }
}

/// The goal id and stamp of a CancelGoal request (ros2-client keeps the field private; its
/// serde form is public).
fn cancel_target(req: &ros2_client::action::CancelGoalRequest) -> Option<GoalInfo> {
    #[derive(serde::Deserialize)]
    struct Target {
        goal_info: GoalInfo,
    }
    let v = serde_json::to_value(req).ok()?;
    serde_json::from_value::<Target>(v)
        .ok()
        .map(|t| t.goal_info)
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

/// A train's `~/dte_batch`: rows of `(time s, DTE of each mesh m)`, `cols` values each.
pub fn train_batch_message(flat: &[f64], cols: usize) -> Float64MultiArray {
    let n = (flat.len() / cols.max(1)) as u32;
    let c = cols as u32;
    Float64MultiArray {
        layout: MultiArrayLayout {
            dim: vec![
                MultiArrayDimension {
                    label: "sample".into(),
                    size: n,
                    stride: c * n,
                },
                MultiArrayDimension {
                    label: format!(
                        "time_s{}",
                        (1..cols)
                            .map(|g| format!(",mesh_{g}_dte_m"))
                            .collect::<String>()
                    ),
                    size: c,
                    stride: c,
                },
            ],
            data_offset: 0,
        },
        data: flat.to_vec(),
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

    /// The goal id and stamp of a CancelGoal request survive the serde round trip that reads
    /// them (reference: the request's own CDR bytes, decoded by the serializer the server uses).
    #[test]
    fn cancel_target_reads_id_and_stamp() {
        use ros2_client::dds::rustdds::RepresentationIdentifier as R;
        use ros2_client::dds::rustdds::{no_key::DeserializerAdapter, CDRDeserializerAdapter};
        type Req = ros2_client::action::CancelGoalRequest;
        let id = [7u8; 16];
        let mut cdr = id.to_vec();
        cdr.extend_from_slice(&12i32.to_le_bytes());
        cdr.extend_from_slice(&345u32.to_le_bytes());
        let req =
            <CDRDeserializerAdapter<Req> as DeserializerAdapter<Req>>::from_bytes(&cdr, R::CDR_LE)
                .unwrap();
        let info = cancel_target(&req).unwrap();
        assert_eq!(info.goal_id.uuid.as_bytes(), &id);
        assert_eq!(info.stamp.to_nanos(), 12_000_000_345);
    }

    #[test]
    fn features_are_the_implemented_ones() {
        let f = simulator_features().features.features;
        assert_eq!(f, vec![20, 21, 22, 24, 25, 26, 31, 32, 33]);
    }

    #[test]
    fn batch_rows_are_time_and_dte() {
        let m = batch_message(&[[0.1, 1.0], [0.2, 2.0]]);
        assert_eq!(m.data, vec![0.1, 1.0, 0.2, 2.0]);
        assert_eq!(m.layout.dim[0].size, 2);
        assert_eq!(m.layout.dim[1].size, 2);
    }
}
