//! The node's command line: the ROS 2 `--ros-args` conventions (`-p name:=value`,
//! `--params-file`, `-r from:=to`, `__ns`, `__node`, `--log-level`, rosout/stdout switches), the
//! parameter YAML files of `ros2 param dump`, and name expansion and remapping (`~/dte` ->
//! `/gear_pair/dte`).

use ros2_client::ParameterValue;
use serde_yaml_ng::Value as Yaml;
use std::path::{Path, PathBuf};

/// A command-line or parameter-file error, naming what was wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ArgError(pub String);

fn bad(msg: impl Into<String>) -> ArgError {
    ArgError(msg.into())
}

/// Log severities, lowest first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// Debug.
    Debug,
    /// Info (default).
    Info,
    /// Warn.
    Warn,
    /// Error.
    Error,
    /// Fatal.
    Fatal,
}

impl Severity {
    fn parse(s: &str) -> Result<Severity, ArgError> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "debug" => Severity::Debug,
            "info" => Severity::Info,
            "warn" | "warning" => Severity::Warn,
            "error" => Severity::Error,
            "fatal" => Severity::Fatal,
            other => {
                return Err(bad(format!(
                    "--log-level {other:?}: expected one of debug, info, warn, error, fatal"
                )))
            }
        })
    }
}

/// Everything after `--ros-args` (and the node's own flags).
#[derive(Debug, Clone, PartialEq)]
pub struct RosArgs {
    /// `-p name:=value` in order.
    pub params: Vec<(String, ParameterValue)>,
    /// `--params-file FILE` in order (applied before the `-p` values).
    pub params_files: Vec<PathBuf>,
    /// `-r from:=to` topic remaps, each optionally prefixed `node:`.
    pub remaps: Vec<(Option<String>, String, String)>,
    /// `-r __ns:=/ns`.
    pub namespace: Option<String>,
    /// `-r __node:=name`.
    pub node_name: Option<String>,
    /// `--log-level`.
    pub log_level: Severity,
    /// Log to /rosout (default on).
    pub rosout_logs: bool,
    /// Log to stdout (default on).
    pub stdout_logs: bool,
}

impl Default for RosArgs {
    fn default() -> Self {
        RosArgs {
            params: Vec::new(),
            params_files: Vec::new(),
            remaps: Vec::new(),
            namespace: None,
            node_name: None,
            log_level: Severity::Info,
            rosout_logs: true,
            stdout_logs: true,
        }
    }
}

/// What the command line asks for.
#[derive(Debug, Clone, PartialEq)]
pub enum Cli {
    /// Print the help (with the parameter table) and exit.
    Help,
    /// Print the version and exit.
    Version,
    /// Run the node.
    Run(RosArgs),
}

fn split_assign<'a>(flag: &str, s: &'a str) -> Result<(&'a str, &'a str), ArgError> {
    s.split_once(":=")
        .filter(|(k, _)| !k.is_empty())
        .ok_or_else(|| bad(format!("{flag} {s:?}: expected NAME:=VALUE")))
}

/// Parses the arguments after the program name.
pub fn parse(args: impl IntoIterator<Item = String>) -> Result<Cli, ArgError> {
    let mut out = RosArgs::default();
    let mut it = args.into_iter();
    let mut in_ros = false;
    while let Some(a) = it.next() {
        if !in_ros {
            match a.as_str() {
                "--ros-args" => in_ros = true,
                "-h" | "--help" => return Ok(Cli::Help),
                "-V" | "--version" => return Ok(Cli::Version),
                other => {
                    return Err(bad(format!(
                    "unexpected argument {other:?}: node options go after --ros-args (see --help)"
                )))
                }
            }
            continue;
        }
        let mut value = |flag: &str| {
            it.next()
                .ok_or_else(|| bad(format!("{flag} needs a value")))
        };
        match a.as_str() {
            "--" => in_ros = false,
            "--ros-args" => {}
            "-p" | "--param" => {
                let v = value(&a)?;
                let (name, text) = split_assign(&a, &v)?;
                let pv = parse_value(text).map_err(|e| bad(format!("-p {name}:={text}: {e}")))?;
                out.params.push((name.to_owned(), pv));
            }
            "--params-file" => out.params_files.push(PathBuf::from(value(&a)?)),
            "-r" | "--remap" => {
                let v = value(&a)?;
                let (from, to) = split_assign(&a, &v)?;
                let (node, from) = match from.split_once(':') {
                    Some((n, f)) => (Some(n.to_owned()), f),
                    None => (None, from),
                };
                match from {
                    "__ns" => out.namespace = Some(to.to_owned()),
                    "__node" | "__name" => out.node_name = Some(to.to_owned()),
                    _ => out.remaps.push((node, from.to_owned(), to.to_owned())),
                }
            }
            "--log-level" => {
                let v = value(&a)?;
                // `--log-level name:=level` sets one logger; this node has one.
                let level = v.rsplit_once(":=").map_or(v.as_str(), |(_, l)| l);
                out.log_level = Severity::parse(level)?;
            }
            "--enable-rosout-logs" => out.rosout_logs = true,
            "--disable-rosout-logs" => out.rosout_logs = false,
            "--enable-stdout-logs" => out.stdout_logs = true,
            "--disable-stdout-logs" => out.stdout_logs = false,
            "--enable-external-lib-logs" | "--disable-external-lib-logs" => {}
            "-e" | "--enclave" => {
                return Err(bad(format!(
                    "{a}: DDS security enclaves are not supported by this node"
                )))
            }
            other => {
                return Err(bad(format!(
                "unknown ROS argument {other:?} (supported: -p, --params-file, -r, --log-level, \
                     --enable/--disable-rosout-logs, --enable/--disable-stdout-logs)"
            )))
            }
        }
    }
    Ok(Cli::Run(out))
}

/// A parameter value written as YAML, as `ros2 run ... -p` reads it: `true`, `3`, `2.5`,
/// `[1.0, 2.0]`, `text`.
pub fn parse_value(text: &str) -> Result<ParameterValue, ArgError> {
    let y: Yaml =
        serde_yaml_ng::from_str(text).map_err(|e| bad(format!("not a YAML value: {e}")))?;
    yaml_to_param(&y)
}

fn yaml_to_param(y: &Yaml) -> Result<ParameterValue, ArgError> {
    use ParameterValue as P;
    Ok(match y {
        Yaml::Bool(b) => P::Boolean(*b),
        Yaml::Number(n) => match n.as_i64() {
            Some(i) => P::Integer(i),
            None => P::Double(
                n.as_f64()
                    .ok_or_else(|| bad(format!("{n} is out of range")))?,
            ),
        },
        Yaml::String(s) => P::String(s.clone()),
        Yaml::Null => return Err(bad("empty value")),
        Yaml::Sequence(items) => {
            if items.is_empty() {
                return Ok(P::StringArray(Vec::new()));
            }
            let scalars: Vec<ParameterValue> =
                items.iter().map(yaml_to_param).collect::<Result<_, _>>()?;
            if let Some(b) = scalars
                .iter()
                .map(|v| match v {
                    P::Boolean(b) => Some(*b),
                    _ => None,
                })
                .collect::<Option<Vec<_>>>()
            {
                P::BooleanArray(b)
            } else if let Some(i) = scalars
                .iter()
                .map(|v| match v {
                    P::Integer(i) => Some(*i),
                    _ => None,
                })
                .collect::<Option<Vec<_>>>()
            {
                P::IntegerArray(i)
            } else if let Some(d) = scalars
                .iter()
                .map(|v| match v {
                    P::Integer(i) => Some(*i as f64),
                    P::Double(d) => Some(*d),
                    _ => None,
                })
                .collect::<Option<Vec<_>>>()
            {
                P::DoubleArray(d)
            } else if let Some(s) = scalars
                .iter()
                .map(|v| match v {
                    P::String(s) => Some(s.clone()),
                    _ => None,
                })
                .collect::<Option<Vec<_>>>()
            {
                P::StringArray(s)
            } else {
                return Err(bad("a list must hold values of one type"));
            }
        }
        Yaml::Mapping(_) | Yaml::Tagged(_) => return Err(bad("expected a scalar or a list")),
    })
}

/// The parameters a ROS 2 parameter file gives the node `fqn` (e.g. `/gear_pair`): the
/// `ros__parameters` of every matching top-level key (`/**`, `**`, the node's base or full name,
/// `/**/name`), nested maps flattened with dots, in file order.
pub fn load_params_file(path: &Path, fqn: &str) -> Result<Vec<(String, ParameterValue)>, ArgError> {
    let text =
        gearphase::files::read_config(path).map_err(|e| bad(format!("--params-file: {e}")))?;
    let doc: Yaml = serde_yaml_ng::from_str(&text)
        .map_err(|e| bad(format!("--params-file {}: {e}", path.display())))?;
    let Yaml::Mapping(top) = doc else {
        return Err(bad(format!(
            "--params-file {}: expected a map of node names to ros__parameters",
            path.display()
        )));
    };
    let base = fqn.rsplit('/').next().unwrap_or(fqn);
    let mut out = Vec::new();
    for (key, body) in &top {
        let Some(key) = key.as_str() else { continue };
        let matches = key == "/**"
            || key == "**"
            || key == fqn
            || key == base
            || key == format!("/**/{base}")
            || key.trim_start_matches('/') == fqn.trim_start_matches('/');
        if !matches {
            continue;
        }
        let params = body.get("ros__parameters").ok_or_else(|| {
            bad(format!(
                "--params-file {}: node {key:?} has no ros__parameters",
                path.display()
            ))
        })?;
        flatten(path, "", params, &mut out)?;
    }
    Ok(out)
}

fn flatten(
    path: &Path,
    prefix: &str,
    y: &Yaml,
    out: &mut Vec<(String, ParameterValue)>,
) -> Result<(), ArgError> {
    if let Yaml::Mapping(m) = y {
        for (k, v) in m {
            let k = k.as_str().ok_or_else(|| {
                bad(format!(
                    "--params-file {}: parameter names must be strings",
                    path.display()
                ))
            })?;
            let name = if prefix.is_empty() {
                k.to_owned()
            } else {
                format!("{prefix}.{k}")
            };
            flatten(path, &name, v, out)?;
        }
        return Ok(());
    }
    let v = yaml_to_param(y)
        .map_err(|e| bad(format!("--params-file {}: {prefix}: {e}", path.display())))?;
    out.push((prefix.to_owned(), v));
    Ok(())
}

/// The node's names: namespace, base name and remap rules.
#[derive(Debug, Clone, PartialEq)]
pub struct Names {
    /// Namespace, "/" or "/a/b".
    pub namespace: String,
    /// Base name of the node.
    pub node: String,
    remaps: Vec<(String, String)>,
}

fn check_name(what: &str, s: &str) -> Result<(), ArgError> {
    let ok = !s.is_empty()
        && s.split('/').filter(|t| !t.is_empty()).all(|t| {
            t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                && !t.starts_with(|c: char| c.is_ascii_digit())
        })
        && !s.contains("//");
    if ok {
        Ok(())
    } else {
        Err(bad(format!(
            "{what} {s:?} is not a valid ROS name (letters, digits and _ between slashes, not \
             starting with a digit)"
        )))
    }
}

impl Names {
    /// Names from the defaults and the `--ros-args` given.
    pub fn new(default_node: &str, args: &RosArgs) -> Result<Names, ArgError> {
        let node = args
            .node_name
            .clone()
            .unwrap_or_else(|| default_node.to_owned());
        check_name("__node", &node)?;
        if node.contains('/') {
            return Err(bad(format!("__node {node:?} must not contain '/'")));
        }
        let mut namespace = args.namespace.clone().unwrap_or_else(|| "/".to_owned());
        if !namespace.starts_with('/') {
            namespace.insert(0, '/');
        }
        if namespace.len() > 1 {
            namespace = namespace.trim_end_matches('/').to_owned();
            check_name("__ns", &namespace)?;
        }
        let mut names = Names {
            namespace,
            node,
            remaps: Vec::new(),
        };
        for (target, from, to) in &args.remaps {
            if target
                .as_deref()
                .is_some_and(|t| t != default_node && t != names.node)
            {
                continue;
            }
            let from = names.expand(from)?;
            let to = names.expand(to)?;
            names.remaps.push((from, to));
        }
        Ok(names)
    }

    /// The node's fully qualified name, e.g. `/gear_pair`.
    pub fn fqn(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.node)
        } else {
            format!("{}/{}", self.namespace, self.node)
        }
    }

    /// `name` made absolute: `~/x` -> `<fqn>/x`, `x` -> `<ns>/x`, `/x` stays.
    pub fn expand(&self, name: &str) -> Result<String, ArgError> {
        let full = if let Some(rest) = name.strip_prefix("~/") {
            format!("{}/{rest}", self.fqn())
        } else if name == "~" {
            self.fqn()
        } else if name.starts_with('/') {
            name.to_owned()
        } else if self.namespace == "/" {
            format!("/{name}")
        } else {
            format!("{}/{name}", self.namespace)
        };
        check_name("name", &full)?;
        Ok(full)
    }

    /// The topic `name` expanded and remapped (the first matching rule wins).
    pub fn resolve(&self, name: &str) -> Result<String, ArgError> {
        let full = self.expand(name)?;
        Ok(self
            .remaps
            .iter()
            .find(|(from, _)| *from == full)
            .map_or(full, |(_, to)| to.clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(args: &[&str]) -> RosArgs {
        match parse(args.iter().map(|s| s.to_string())).unwrap() {
            Cli::Run(r) => r,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn ros_args_parse() {
        let r = run(&[
            "--ros-args",
            "-p",
            "mesh.contact_ratio:=1.4",
            "-p",
            "publish_batch:=false",
            "-p",
            "joint_names:=[a, b]",
            "-r",
            "__ns:=/rig",
            "-r",
            "__node:=gp",
            "-r",
            "~/dte:=/dte_out",
            "--params-file",
            "p.yaml",
            "--log-level",
            "warn",
        ]);
        assert_eq!(
            r.params[0],
            ("mesh.contact_ratio".into(), ParameterValue::Double(1.4))
        );
        assert_eq!(r.params[1].1, ParameterValue::Boolean(false));
        assert_eq!(
            r.params[2].1,
            ParameterValue::StringArray(vec!["a".into(), "b".into()])
        );
        assert_eq!(r.namespace.as_deref(), Some("/rig"));
        assert_eq!(r.node_name.as_deref(), Some("gp"));
        assert_eq!(r.log_level, Severity::Warn);
        let n = Names::new("gear_pair", &r).unwrap();
        assert_eq!(n.fqn(), "/rig/gp");
        assert_eq!(n.resolve("~/dte").unwrap(), "/dte_out");
        assert_eq!(n.resolve("~/mesh_force").unwrap(), "/rig/gp/mesh_force");
        assert_eq!(n.resolve("/clock").unwrap(), "/clock");
        assert_eq!(n.resolve("rel").unwrap(), "/rig/rel");
    }

    #[test]
    fn bad_arguments_name_the_problem() {
        let e = |a: &[&str]| parse(a.iter().map(|s| s.to_string())).unwrap_err().0;
        assert!(e(&["--foo"]).contains("--foo"));
        assert!(e(&["--ros-args", "-p"]).contains("-p needs a value"));
        assert!(e(&["--ros-args", "-p", "x=1"]).contains("NAME:=VALUE"));
        assert!(e(&["--ros-args", "--log-level", "loud"]).contains("loud"));
        assert!(e(&["--ros-args", "--bogus"]).contains("--bogus"));
        let r = run(&["--ros-args", "-r", "__ns:=/a b"]);
        assert!(Names::new("gear_pair", &r).unwrap_err().0.contains("__ns"));
    }

    #[test]
    fn params_file_flattens_matching_nodes() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("p.yaml");
        std::fs::write(
            &p,
            "/**:\n  ros__parameters:\n    publish_rate: 500.0\ngear_pair:\n  ros__parameters:\n    mesh:\n      contact_ratio: 1.6\n      gear: phasing\nother:\n  ros__parameters:\n    x: 1\n",
        )
        .unwrap();
        let v = load_params_file(&p, "/gear_pair").unwrap();
        assert_eq!(
            v,
            vec![
                ("publish_rate".into(), ParameterValue::Double(500.0)),
                ("mesh.contact_ratio".into(), ParameterValue::Double(1.6)),
                ("mesh.gear".into(), ParameterValue::String("phasing".into())),
            ]
        );
        std::fs::write(&p, "gear_pair: [1, 2]\n").unwrap();
        assert!(load_params_file(&p, "/gear_pair")
            .unwrap_err()
            .0
            .contains("ros__parameters"));
        assert!(load_params_file(&dir.path().join("none.yaml"), "/x").is_err());
    }
}
