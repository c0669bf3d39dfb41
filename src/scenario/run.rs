//! A case on the core: the pair's [`Simulation`] from static equilibrium, inputs applied at
//! every `step_s` from their timelines (held in between), samples taken at the same instants.

use crate::scenario::{Case, Verdict};
use crate::Simulation;

/// A case's run: the recorded signals and the verdicts.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseRun {
    /// Column names: `time`, the recorded and asserted signals, the driven inputs, and
    /// `input_speed`.
    pub columns: Vec<String>,
    /// One row per sample (time 0 included), in column order.
    pub rows: Vec<Vec<f64>>,
    /// The verdicts, in the case's order.
    pub verdicts: Vec<Verdict>,
    /// Why the run stopped early (divergence, a refused input), if it did.
    pub error: Option<String>,
}

impl CaseRun {
    /// Every assertion passed and the run completed.
    pub fn passed(&self) -> bool {
        self.error.is_none() && self.verdicts.iter().all(|v| v.pass)
    }
}

/// The value of signal `name` now: an output of `sim` or an input in force.
fn signal(sim: &Simulation, inputs: &[f64; 3], name: &str) -> f64 {
    let o = sim.outputs();
    match name {
        "dte" => o.dte_m,
        "dte_velocity" => o.dte_velocity_m_s,
        "mesh_force" => o.mesh_force_n,
        "mesh_stiffness" => o.mesh_stiffness_n_m,
        "contact_state" => o.contact.code() as f64,
        "mesh_phase" => o.mesh_phase,
        "input_speed" => inputs[0],
        "input_torque" => inputs[1],
        "load_torque" => inputs[2],
        _ => f64::NAN,
    }
}

/// Runs `case` on the core and judges its assertions. A run that diverges or meets a refused
/// input stops there; its error is reported and the assertions judge what was recorded.
pub fn run(case: &Case) -> CaseRun {
    // The signals needed: recorded ones, asserted ones, the driven inputs, the speed for
    // dominant orders.
    let mut columns = vec!["time".to_string()];
    for s in case
        .record
        .iter()
        .chain(case.asserts.iter().map(|a| &a.signal))
        .chain(case.inputs.iter().map(|(n, _)| n))
        .chain(std::iter::once(&"input_speed".to_string()))
    {
        if !columns.contains(s) {
            columns.push(s.clone());
        }
    }
    let mut rows = Vec::new();
    let mut error = None;
    let cfg = &case.config;
    let model_inputs = [0.0, cfg.load.input_torque_n_m, cfg.load_torque_n_m()];
    let input_at = |t: f64| {
        let mut x = model_inputs;
        for (name, tl) in &case.inputs {
            let k = match name.as_str() {
                "input_speed" => 0,
                "input_torque" => 1,
                _ => 2,
            };
            x[k] = tl.at(t);
        }
        x
    };
    match Simulation::new(cfg) {
        Err(e) => error = Some(e.to_string()),
        Ok(mut sim) => {
            let h = sim.step_s();
            let per = (case.step_s / h).round().max(1.0) as u64;
            let n = (case.duration_s / case.step_s).round() as u64;
            let mut applied = [f64::NAN; 3];
            for k in 0..=n {
                let t = k as f64 * case.step_s;
                let x = input_at(t);
                if x != applied {
                    let r = sim
                        .set_speed_rad_s(x[0])
                        .and_then(|()| sim.set_torques(x[1], x[2]));
                    if let Err(e) = r {
                        error = Some(format!("t = {t} s: {e}"));
                        break;
                    }
                    applied = x;
                }
                let mut row = Vec::with_capacity(columns.len());
                row.push(t);
                for c in &columns[1..] {
                    row.push(signal(&sim, &x, c));
                }
                rows.push(row);
                if k == n {
                    break;
                }
                if let Err(e) = sim.advance_steps(per) {
                    error = Some(e.to_string());
                    break;
                }
            }
        }
    }
    let col = |name: &str| -> Vec<f64> {
        let i = columns.iter().position(|c| c == name).unwrap_or(0);
        rows.iter().map(|r| r[i]).collect()
    };
    let time = col("time");
    let speed = col("input_speed");
    let teeth = cfg.gear.teeth_pinion as f64;
    let verdicts = case
        .asserts
        .iter()
        .map(|a| a.judge(&time, &col(&a.signal), &speed, teeth, error.is_some()))
        .collect();
    CaseRun {
        columns,
        rows,
        verdicts,
        error,
    }
}
