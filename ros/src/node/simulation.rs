//! The simulation_interfaces services: features, getting and setting the simulation state,
//! resets and StepSimulation (the SimulateSteps action is `action`'s).

use super::tick::{Job, JobSource, Loop};
use super::MAX_REQUESTS_PER_TICK;
use crate::msg::sim::{self as si, SimResult};
use crate::simctl::{self, SetAction, SimState};

impl Loop<'_> {
    /// Answers the simulation_interfaces services and the SimulateSteps action; true if the
    /// simulation state changed or time was reset.
    pub(super) fn serve_simulation(&mut self) -> bool {
        let mut changed = false;
        let sv = self.sim_servers;
        self.serve(&sv.features, "get_simulator_features", |_, _| {
            simulator_features()
        });
        self.serve(&sv.get_state, "get_simulation_state", |lp, _| {
            si::GetSimulationStateResponse {
                state: si::SimulationState {
                    state: lp.sim.code(),
                },
                result: SimResult::ok(format!("t = {:.9} s", lp.plant.time_s())),
            }
        });
        self.serve(&sv.set_state, "set_simulation_state", |lp, req| {
            let result = match simctl::set_state(lp.sim, req.state.state, lp.busy()) {
                Err(r) => r,
                Ok(action) => {
                    changed = true;
                    match action {
                        SetAction::Play => lp.sim = SimState::Playing,
                        SetAction::Pause => lp.sim = SimState::Paused,
                        SetAction::Stop => {
                            lp.plant.reset(true, true);
                            lp.reanchor = true;
                            lp.t_pub = lp.plant.time_s();
                            lp.sim = SimState::Stopped;
                            lp.publish_reset();
                        }
                        SetAction::Quit => {
                            // A running request is answered before the node goes.
                            lp.abort_job("the simulation is quitting");
                            lp.quit = true
                        }
                    }
                    lp.log.info(&format!(
                        "simulation {}",
                        if lp.quit { "quitting" } else { lp.sim.name() }
                    ));
                    SimResult::ok(String::new())
                }
            };
            si::ResultResponse { result }
        });
        self.serve(&sv.reset, "reset_simulation", |lp, req| {
            let result = match simctl::reset_scope(req.scope, lp.busy()) {
                Err(r) => r,
                Ok(scope) => {
                    changed = true;
                    lp.plant.reset(scope.time, scope.state);
                    lp.reanchor = true;
                    lp.t_pub = lp.plant.time_s();
                    lp.publish_reset();
                    lp.log.info(&format!(
                        "simulation reset (time: {}, state: {}); t = {} s",
                        scope.time, scope.state, lp.t_pub
                    ));
                    SimResult::ok(String::new())
                }
            };
            si::ResultResponse { result }
        });
        // Not `serve`: an accepted request is answered when its steps are done.
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, req)) =
                self.received(sv.step.receive_request(), "step_simulation", "request")
            else {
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

    /// After a reset: the reset instant's outputs and `/clock` (time may have gone back), so
    /// that followers and chained stages start from it.
    fn publish_reset(&mut self) {
        if self.active() {
            self.publish(self.t_pub, true);
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn features_are_the_implemented_ones() {
        let f = simulator_features().features.features;
        assert_eq!(f, vec![20, 21, 22, 24, 25, 26, 31, 32, 33]);
    }
}
