//! The simulation as a controllable component, after the ROS 2 `simulation_interfaces`
//! standard: its states (stopped, playing, paused), what SetSimulationState, ResetSimulation and
//! StepSimulation may do from each, and the bookkeeping of SimulateSteps goals. No DDS here:
//! the node asks these functions what to do and answers with what they return.
//!
//! A *step* is one publish period (`1 / publish_rate` of simulated time): the node advances the
//! plant by it, then publishes exactly that step's messages and `/clock`.

use crate::msg::sim::{result, scope, state, SimResult};

/// Most steps one StepSimulation request or SimulateSteps goal may ask for. At the default
/// 1 kHz publish rate this is 1000 s of simulated time; a request is executed in slices so that
/// the node keeps serving other requests meanwhile.
pub const MAX_STEPS_PER_REQUEST: u64 = 1_000_000;

/// Finished SimulateSteps goals kept for late `get_result` requests and the status topic.
pub const KEPT_GOALS: usize = 16;

/// The simulation's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimState {
    /// At the start (time 0, static equilibrium), not advancing.
    Stopped,
    /// Advancing (paced, or as fast as possible).
    Playing,
    /// Not advancing; steps on request.
    Paused,
}

impl SimState {
    /// The `simulation_interfaces/msg/SimulationState` value.
    pub fn code(self) -> u8 {
        match self {
            SimState::Stopped => state::STOPPED,
            SimState::Playing => state::PLAYING,
            SimState::Paused => state::PAUSED,
        }
    }

    /// Lower-case name, for messages.
    pub fn name(self) -> &'static str {
        match self {
            SimState::Stopped => "stopped",
            SimState::Playing => "playing",
            SimState::Paused => "paused",
        }
    }
}

/// What an accepted SetSimulationState asks the node to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetAction {
    /// Start (or resume) advancing.
    Play,
    /// Stop advancing, keep the state.
    Pause,
    /// Reset everything to the start and stop advancing.
    Stop,
    /// Answer, then shut the node down.
    Quit,
}

/// SetSimulationState from `current` to the requested `target` value. `busy` is true while a
/// StepSimulation request or SimulateSteps goal executes. Stopped can be paused (the standard's
/// SimulationState: "starting simulation in a paused state immediately").
pub fn set_state(current: SimState, target: u8, busy: bool) -> Result<SetAction, SimResult> {
    let wanted = match target {
        state::STOPPED => SimState::Stopped,
        state::PLAYING => SimState::Playing,
        state::PAUSED => SimState::Paused,
        state::QUITTING => return Ok(SetAction::Quit),
        state::NO_WORLD | state::LOADING_WORLD => {
            return Err(SimResult::fail(
                result::FEATURE_UNSUPPORTED,
                format!(
                    "state {target} concerns worlds, which this simulator does not have (it \
                     simulates one model)"
                ),
            ))
        }
        other => {
            return Err(SimResult::fail(
                result::OPERATION_FAILED,
                format!(
                    "state {other} is not a SimulationState (0 stopped, 1 playing, 2 paused, 3 \
                     quitting)"
                ),
            ))
        }
    };
    if wanted == current {
        return Err(SimResult::fail(
            result::ALREADY_IN_TARGET_STATE,
            format!("already {}", current.name()),
        ));
    }
    if busy {
        return Err(SimResult::fail(
            result::INCORRECT_STATE,
            format!(
                "cannot become {} while a step request executes: wait for it, or cancel the \
                 SimulateSteps goal",
                wanted.name()
            ),
        ));
    }
    Ok(match wanted {
        SimState::Playing => SetAction::Play,
        SimState::Paused => SetAction::Pause,
        SimState::Stopped => SetAction::Stop,
    })
}

/// What a ResetSimulation asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ResetScope {
    /// Simulated time back to 0.
    pub time: bool,
    /// State back to the start: static equilibrium, mesh phase 0 (the commands stay in force).
    pub state: bool,
}

/// The scope of a ResetSimulation request, or the refusal. SCOPE_SPAWNED is not supported
/// (nothing is ever spawned, and the node does not claim the feature).
pub fn reset_scope(bits: u8, busy: bool) -> Result<ResetScope, SimResult> {
    if busy {
        return Err(SimResult::fail(
            result::INCORRECT_STATE,
            "cannot reset while a step request executes: wait for it, or cancel the SimulateSteps \
             goal",
        ));
    }
    if bits == scope::DEFAULT || bits == scope::ALL {
        return Ok(ResetScope {
            time: true,
            state: true,
        });
    }
    if bits & !(scope::TIME | scope::STATE | scope::SPAWNED) != 0 {
        return Err(SimResult::fail(
            result::OPERATION_FAILED,
            format!("scope {bits:#04x} has bits the standard does not define (1 time, 2 state, 4 spawned, 255 all)"),
        ));
    }
    if bits & scope::SPAWNED != 0 {
        return Err(SimResult::fail(
            result::FEATURE_UNSUPPORTED,
            format!("scope {bits}: SCOPE_SPAWNED is not supported (nothing is spawned here)"),
        ));
    }
    Ok(ResetScope {
        time: bits & scope::TIME != 0,
        state: bits & scope::STATE != 0,
    })
}

/// Whether `steps` may start now, in simulation state `current`, with the node `active`
/// (lifecycle) and `busy` (another request executing). The standard's StepSimulation and
/// SimulateSteps answer OPERATION_FAILED when the simulation is not paused.
pub fn check_steps(
    steps: u64,
    current: SimState,
    active: bool,
    busy: bool,
) -> Result<(), SimResult> {
    let fail = |code, msg: String| Err(SimResult::fail(code, msg));
    if !active {
        return fail(
            result::INCORRECT_STATE,
            "the node is not active (lifecycle): activate it first".into(),
        );
    }
    if current != SimState::Paused {
        return fail(
            result::OPERATION_FAILED,
            format!(
                "the simulation is {}: steps are taken only while paused (SetSimulationState \
                 STATE_PAUSED = 2)",
                current.name()
            ),
        );
    }
    if steps == 0 {
        return fail(
            result::OPERATION_FAILED,
            "steps = 0: ask for at least 1".into(),
        );
    }
    if steps > MAX_STEPS_PER_REQUEST {
        return fail(
            result::OPERATION_FAILED,
            format!(
                "steps = {steps} is more than one request may take ({MAX_STEPS_PER_REQUEST}); \
                 split it into several requests"
            ),
        );
    }
    if busy {
        return fail(
            result::INCORRECT_STATE,
            "another step request is executing: wait for its answer".into(),
        );
    }
    Ok(())
}

/// `action_msgs/msg/GoalStatus` values.
pub mod goal_status {
    /// Unknown goal.
    pub const UNKNOWN: i8 = 0;
    /// Accepted, not yet executing.
    pub const ACCEPTED: i8 = 1;
    /// Executing.
    pub const EXECUTING: i8 = 2;
    /// A cancel was accepted; it stops at the next step.
    pub const CANCELING: i8 = 3;
    /// Done.
    pub const SUCCEEDED: i8 = 4;
    /// Canceled.
    pub const CANCELED: i8 = 5;
    /// Ended by the node (not paused, reset, shutdown).
    pub const ABORTED: i8 = 6;
}

/// One SimulateSteps goal.
#[derive(Debug, Clone, PartialEq)]
pub struct Goal<Id> {
    /// The client's goal id.
    pub id: Id,
    /// Acceptance time, ns (wall clock).
    pub stamp_ns: i64,
    /// Steps asked for.
    pub total: u64,
    /// Steps taken.
    pub done: u64,
    /// One of [`goal_status`].
    pub status: i8,
    /// The result, once terminal.
    pub result: Option<SimResult>,
}

impl<Id> Goal<Id> {
    /// Succeeded, canceled or aborted.
    pub fn terminal(&self) -> bool {
        matches!(
            self.status,
            goal_status::SUCCEEDED | goal_status::CANCELED | goal_status::ABORTED
        )
    }
}

/// The goals of the SimulateSteps action server: at most one executing, the last
/// [`KEPT_GOALS`] finished ones kept.
#[derive(Debug, Clone)]
pub struct Goals<Id> {
    /// Goals, oldest first.
    pub list: Vec<Goal<Id>>,
}

impl<Id> Default for Goals<Id> {
    fn default() -> Self {
        Goals { list: Vec::new() }
    }
}

impl<Id: Copy + PartialEq> Goals<Id> {
    /// Adds a goal, dropping the oldest finished ones beyond [`KEPT_GOALS`].
    pub fn add(&mut self, goal: Goal<Id>) {
        self.list.push(goal);
        while self.list.len() > KEPT_GOALS + 1 {
            match self.list.iter().position(|g| g.terminal()) {
                Some(i) => {
                    self.list.remove(i);
                }
                None => break,
            }
        }
    }

    /// The goal of `id`.
    pub fn get_mut(&mut self, id: &Id) -> Option<&mut Goal<Id>> {
        self.list.iter_mut().find(|g| g.id == *id)
    }

    /// The goal of `id`.
    pub fn get(&self, id: &Id) -> Option<&Goal<Id>> {
        self.list.iter().find(|g| g.id == *id)
    }

    /// The goal that is executing or canceling, if any.
    pub fn running(&mut self) -> Option<&mut Goal<Id>> {
        self.list.iter_mut().find(|g| !g.terminal())
    }

    /// Whether a goal executes.
    pub fn busy(&self) -> bool {
        self.list.iter().any(|g| !g.terminal())
    }

    /// The action_msgs CancelGoal policy: a zero id and zero stamp cancel every goal; a zero id
    /// and a stamp cancel the goals accepted at or before it; an id cancels that goal (and,
    /// with a stamp, also those accepted at or before it). Returns the ids now canceling, and
    /// whether an id was named that no goal has.
    pub fn cancel(&mut self, id: Option<Id>, stamp_ns: i64) -> (Vec<(Id, i64)>, bool) {
        let unknown = id.is_some_and(|i| self.get(&i).is_none());
        let mut out = Vec::new();
        for g in self.list.iter_mut().filter(|g| !g.terminal()) {
            let by_id = id.is_some_and(|i| i == g.id);
            let by_stamp = stamp_ns != 0 && g.stamp_ns <= stamp_ns;
            let all = id.is_none() && stamp_ns == 0;
            if by_id || by_stamp || all {
                g.status = goal_status::CANCELING;
                out.push((g.id, g.stamp_ns));
            }
        }
        (out, unknown)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The state machine of simulation_interfaces' SimulationState.msg: stopped can be played
    /// or paused, playing paused or stopped, paused played or stopped; the same state is
    /// ALREADY_IN_TARGET_STATE; worlds are unsupported; nothing changes while stepping.
    #[test]
    fn set_state_follows_the_standard() {
        use SimState::*;
        assert_eq!(set_state(Stopped, 1, false), Ok(SetAction::Play));
        assert_eq!(set_state(Stopped, 2, false), Ok(SetAction::Pause));
        assert_eq!(set_state(Playing, 2, false), Ok(SetAction::Pause));
        assert_eq!(set_state(Playing, 0, false), Ok(SetAction::Stop));
        assert_eq!(set_state(Paused, 1, false), Ok(SetAction::Play));
        assert_eq!(set_state(Paused, 0, false), Ok(SetAction::Stop));
        assert_eq!(set_state(Paused, 3, true), Ok(SetAction::Quit));
        let code = |r: Result<SetAction, SimResult>| r.unwrap_err().result;
        assert_eq!(
            code(set_state(Paused, 2, false)),
            result::ALREADY_IN_TARGET_STATE
        );
        assert_eq!(
            code(set_state(Paused, 4, false)),
            result::FEATURE_UNSUPPORTED
        );
        assert_eq!(code(set_state(Paused, 9, false)), result::OPERATION_FAILED);
        assert_eq!(code(set_state(Paused, 1, true)), result::INCORRECT_STATE);
    }

    #[test]
    fn reset_scopes() {
        let all = ResetScope {
            time: true,
            state: true,
        };
        assert_eq!(reset_scope(0, false), Ok(all));
        assert_eq!(reset_scope(255, false), Ok(all));
        assert_eq!(
            reset_scope(1, false),
            Ok(ResetScope {
                time: true,
                state: false
            })
        );
        assert_eq!(reset_scope(3, false), Ok(all));
        assert_eq!(
            reset_scope(4, false).unwrap_err().result,
            result::FEATURE_UNSUPPORTED
        );
        assert_eq!(
            reset_scope(8, false).unwrap_err().result,
            result::OPERATION_FAILED
        );
        assert_eq!(
            reset_scope(0, true).unwrap_err().result,
            result::INCORRECT_STATE
        );
    }

    #[test]
    fn steps_only_while_paused_and_bounded() {
        use SimState::*;
        assert!(check_steps(1, Paused, true, false).is_ok());
        assert!(check_steps(MAX_STEPS_PER_REQUEST, Paused, true, false).is_ok());
        let code = |r: Result<(), SimResult>| r.unwrap_err().result;
        assert_eq!(
            code(check_steps(1, Playing, true, false)),
            result::OPERATION_FAILED
        );
        assert_eq!(
            code(check_steps(1, Stopped, true, false)),
            result::OPERATION_FAILED
        );
        assert_eq!(
            code(check_steps(0, Paused, true, false)),
            result::OPERATION_FAILED
        );
        assert_eq!(
            code(check_steps(u64::MAX, Paused, true, false)),
            result::OPERATION_FAILED
        );
        assert_eq!(
            code(check_steps(1, Paused, false, false)),
            result::INCORRECT_STATE
        );
        assert_eq!(
            code(check_steps(1, Paused, true, true)),
            result::INCORRECT_STATE
        );
    }

    fn goal(id: u8, stamp_ns: i64, status: i8) -> Goal<u8> {
        Goal {
            id,
            stamp_ns,
            total: 10,
            done: 0,
            status,
            result: None,
        }
    }

    /// action_msgs/srv/CancelGoal's policy, case by case.
    #[test]
    fn cancel_policy() {
        let mut g = Goals::default();
        g.add(goal(1, 100, goal_status::SUCCEEDED));
        g.add(goal(2, 200, goal_status::EXECUTING));
        let (c, unknown) = g.cancel(Some(7), 0);
        assert!(c.is_empty() && unknown);
        let (c, unknown) = g.cancel(Some(1), 0);
        assert!(c.is_empty() && !unknown, "a finished goal is not canceled");
        let (c, _) = g.cancel(None, 150);
        assert!(c.is_empty(), "goal 2 was accepted after the stamp");
        let (c, _) = g.cancel(None, 0);
        assert_eq!(c, vec![(2, 200)]);
        assert_eq!(g.get(&2).unwrap().status, goal_status::CANCELING);
    }

    #[test]
    fn finished_goals_are_bounded() {
        let mut g = Goals::default();
        for i in 0..100u8 {
            g.add(goal(i, i as i64, goal_status::SUCCEEDED));
        }
        assert!(g.list.len() <= KEPT_GOALS + 1);
        assert_eq!(g.list.last().unwrap().id, 99);
    }
}
