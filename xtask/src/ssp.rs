//! An SSP 1.0 archive (System Structure and Parameterization) of a chain train as GearPair.fmu
//! stages in the flange coupling: `SystemStructure.ssd` with one component per stage, their
//! plain connections and parameter values, and the FMU under `resources/`.

use anyhow::{Context, Result};
use std::fmt::Write;

use gearphase::params::rad_s_to_rpm;
use gearphase::train::coupling::chain_stages;
use gearphase::train::TrainConfig;
use gearphase_fmu::vars::{Causality, Kind, Params, Role, VARIABLES};

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The connectors a stage shows: the flange variables, the head's speed and the DTE and force.
const CONNECTORS: &[(&str, &str, &str)] = &[
    ("input_speed", "input", "rad/s"),
    ("input_angle", "input", "rad"),
    ("load_torque", "input", "N.m"),
    ("output_angle", "output", "rad"),
    ("output_speed", "output", "rad/s"),
    ("input_flange_torque", "output", "N.m"),
    ("dte", "output", "m"),
    ("mesh_force", "output", "N"),
];

/// `SystemStructure.ssd` of `train` (named `name`) at input speed `speed` rad/s and
/// communication step `step` s.
pub fn system_structure(train: &TrainConfig, name: &str, speed: f64, step: f64) -> Result<String> {
    let stages = chain_stages(train).context("the train is not a chain of flange stages")?;
    let defaults = Params::default();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<ssd:SystemStructureDescription \
         xmlns:ssc=\"http://ssp-standard.org/SSP1/SystemStructureCommon\" \
         xmlns:ssd=\"http://ssp-standard.org/SSP1/SystemStructureDescription\" \
         xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\" \
         xmlns:osp=\"http://opensimulationplatform.com/SSP/OSPAnnotations\" version=\"1.0\" \
         name=\"{name}\" generationTool=\"gearphase {}\">",
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        s,
        "  <ssd:System name=\"{name}\" description=\"{} GearPair.fmu stages in the flange \
         coupling, chained by plain connections: stage k output_angle/output_speed to stage k+1 \
         input_angle/input_speed, stage k+1 input_flange_torque to stage k load_torque; the \
         head's input_speed is held ({:.1} rpm), its input angle integrated\">",
        stages.len(),
        rad_s_to_rpm(speed)
    );
    s.push_str("    <ssd:Elements>\n");
    let mut w = speed;
    for (k, st) in stages.iter().enumerate() {
        let params = Params::from_config(&st.config, st.coupling);
        let _ = writeln!(
            s,
            "      <ssd:Component name=\"stage{}\" source=\"resources/GearPair.fmu\" \
             type=\"application/x-fmu-sharedlibrary\">\n        <ssd:Connectors>",
            k + 1
        );
        for (c, kind, unit) in CONNECTORS {
            let _ = writeln!(
                s,
                "          <ssd:Connector name=\"{c}\" kind=\"{kind}\"><ssc:Real unit=\"{}\"/></ssd:Connector>",
                esc(unit)
            );
        }
        s.push_str("        </ssd:Connectors>\n");
        let _ = writeln!(
            s,
            "        <ssd:ParameterBindings>\n          <ssd:ParameterBinding>\n            \
             <ssd:ParameterValues>\n              <ssv:ParameterSet version=\"1.0\" \
             name=\"stage{}\">\n                <ssv:Parameters>",
            k + 1
        );
        // Parameters that differ from GearPair's defaults (enumerations through their Integer
        // twins, which every master takes), then the inputs' start values.
        for v in VARIABLES.iter() {
            let Role::Param(p) = v.role else { continue };
            if v.causality != Causality::Parameter || v.enumeration.is_some() {
                continue;
            }
            let x = params.get(p);
            if x == defaults.get(p) {
                continue;
            }
            let value = match v.kind {
                Kind::Real => format!("<ssv:Real value=\"{x:?}\"/>"),
                _ => format!("<ssv:Integer value=\"{}\"/>", x as i64),
            };
            let _ = writeln!(
                s,
                "                  <ssv:Parameter name=\"{}\">{value}</ssv:Parameter>",
                esc(&v.name)
            );
        }
        for (name, x) in [
            ("input_speed", w),
            ("load_torque", st.config.load_torque_n_m()),
        ] {
            let _ = writeln!(
                s,
                "                  <ssv:Parameter name=\"{name}\"><ssv:Real value=\"{x:?}\"/></ssv:Parameter>"
            );
        }
        s.push_str(
            "                </ssv:Parameters>\n              </ssv:ParameterSet>\n            \
             </ssd:ParameterValues>\n          </ssd:ParameterBinding>\n        \
             </ssd:ParameterBindings>\n      </ssd:Component>\n",
        );
        let g = &st.config.gear;
        w *= g.base_radius_pinion_m / g.base_radius_gear_m;
    }
    s.push_str("    </ssd:Elements>\n    <ssd:Connections>\n");
    for k in 1..stages.len() {
        let (a, b) = (format!("stage{k}"), format!("stage{}", k + 1));
        for (from, fc, to, tc) in [
            (&a, "output_angle", &b, "input_angle"),
            (&a, "output_speed", &b, "input_speed"),
            (&b, "input_flange_torque", &a, "load_torque"),
        ] {
            let _ = writeln!(
                s,
                "      <ssd:Connection startElement=\"{from}\" startConnector=\"{fc}\" \
                 endElement=\"{to}\" endConnector=\"{tc}\"/>"
            );
        }
    }
    s.push_str("    </ssd:Connections>\n  </ssd:System>\n");
    let _ = writeln!(
        s,
        "  <ssd:DefaultExperiment startTime=\"0.0\" stopTime=\"1.0\">\n    <ssd:Annotations>\n      \
         <ssc:Annotation type=\"com.opensimulationplatform\">\n        <osp:Algorithm>\n          \
         <osp:FixedStepAlgorithm baseStepSize=\"{step:e}\"/>\n        </osp:Algorithm>\n      \
         </ssc:Annotation>\n    </ssd:Annotations>\n  </ssd:DefaultExperiment>\n\
         </ssd:SystemStructureDescription>"
    );
    Ok(s)
}
