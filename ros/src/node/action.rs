//! The SimulateSteps action: goals (accepted, executing, canceled, ended), their statuses,
//! cancel requests and the `get_result` requests that wait for a goal to end.

use super::tick::{Job, JobSource, Loop};
use super::MAX_REQUESTS_PER_TICK;
use crate::msg::sim::{self as si, SimResult};
use crate::simctl::{self, goal_status, Goal};
use ros2_client::action::{
    CancelGoalResponse, GetResultResponse, GoalId, GoalInfo, GoalStatusEnum, SendGoalResponse,
};
use ros2_client::action_msgs::{CancelGoalResponseEnum, GoalStatus, GoalStatusArray};
use ros2_client::RmwRequestId;

/// Most SimulateSteps `get_result` requests held until their goal ends.
const MAX_PENDING_RESULTS: usize = 64;

impl Loop<'_> {
    /// Answers the SimulateSteps goal, cancel and `get_result` requests (not `serve`: an
    /// action server's requests come from its own channels, and a goal's answer comes before
    /// the work it starts).
    pub(super) fn serve_action(&mut self) {
        let action = &self.sim_servers.action;
        for _ in 0..MAX_REQUESTS_PER_TICK {
            let Some((id, req)) = self.received(action.receive_goal(), "simulate_steps", "goal")
            else {
                break;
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
            let Some((id, req)) =
                self.received(action.receive_cancel_request(), "simulate_steps", "cancel")
            else {
                break;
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
            let Some((id, req)) = self.received(
                action.receive_result_request(),
                "simulate_steps",
                "get_result",
            ) else {
                break;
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

    /// Puts a goal in a terminal status, answers the `get_result` requests waiting for it and
    /// publishes the statuses.
    pub(super) fn end_goal(&mut self, id: GoalId, status: i8, result: SimResult) {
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

    /// Answers a `get_result` request.
    fn send_result(&self, req: RmwRequestId, status: i8, result: SimResult) {
        let status = status_enum(status);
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

    /// Publishes the status of every goal kept.
    pub(super) fn publish_goal_statuses(&mut self) {
        let status_list = self
            .goals
            .list
            .iter()
            .map(|g| GoalStatus {
                goal_info: GoalInfo {
                    goal_id: g.id,
                    stamp: ros2_client::builtin_interfaces::Time::from_nanos(g.stamp_ns),
                },
                status: status_enum(g.status),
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
}

/// The action_msgs status of a [`goal_status`] code.
fn status_enum(status: i8) -> GoalStatusEnum {
    match status {
        goal_status::ACCEPTED => GoalStatusEnum::Accepted,
        goal_status::EXECUTING => GoalStatusEnum::Executing,
        goal_status::CANCELING => GoalStatusEnum::Canceling,
        goal_status::SUCCEEDED => GoalStatusEnum::Succeeded,
        goal_status::CANCELED => GoalStatusEnum::Canceled,
        goal_status::ABORTED => GoalStatusEnum::Aborted,
        _ => GoalStatusEnum::Unknown,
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
