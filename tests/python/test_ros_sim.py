"""gear_pair_node as a simulation component: the simulation_interfaces services and the
SimulateSteps action, /clock, and the lifecycle (managed) node, against independent peers
(PyPI cyclonedds for DDS, rosbags for CDR and MCAP).

Must run inside a private network namespace (scripts/netns-run), as test_ros.py.
"""
import math
import os
import subprocess
import time
import uuid

import numpy as np
import pytest

import ros_types as T
from test_ros import CLI, RELIABLE, ROSOUT_QOS, Peer, Service, rosbags_typestore, run_node  # noqa: F401
from cyclonedds.core import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

FQN = "/gear_pair"
ACTION = FQN + "/simulate_steps/_action"
STATUS_QOS = Qos(Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
                 Policy.Durability.TransientLocal, Policy.History.KeepLast(1))
# simulation_interfaces/msg/Result codes, SetSimulationState's own codes, states, features.
FEATURE_UNSUPPORTED, OK, NOT_FOUND, INCORRECT_STATE, OPERATION_FAILED = 0, 1, 2, 3, 4
ALREADY_IN_TARGET_STATE = 101
STOPPED, PLAYING, PAUSED = 0, 1, 2
FEATURES = {20, 21, 22, 24, 25, 26, 31, 32, 33}
# action_msgs/msg/GoalStatus
SUCCEEDED, CANCELED, ABORTED = 4, 5, 6


def readers_matched(peer, timeout=10.0):
    """Waits until every reader of the peer has matched a writer (the node's side may still be
    matching: a volatile sample published before that is never delivered), plus a grace
    period."""
    t0 = time.monotonic()
    for r in list(peer.readers.values()):
        while not r.get_matched_publications() and time.monotonic() - t0 < timeout:
            time.sleep(0.02)
    time.sleep(0.2)


def warm_up(sim, peer, names, timeout=10.0):
    """One step whose messages prove that the node's writers reach the peer's readers (DDS
    matching completes on each side in its own time), then forget them."""
    assert sim.step(1).result == OK
    for n in names:
        peer.wait_for(n, timeout=timeout)
    settle(peer, names)
    for n in names:
        peer.clear(n)


class Sim:
    """A simulation_interfaces client of the node (created once the peer's readers matched)."""

    def __init__(self, peer, fqn=FQN):
        readers_matched(peer)
        self.features = Service(peer, fqn, "get_simulator_features", T.GetSimulatorFeaturesRequest,
                                T.GetSimulatorFeaturesResponse)
        self.get = Service(peer, fqn, "get_simulation_state", T.GetSimulationStateRequest,
                           T.GetSimulationStateResponse)
        self.set = Service(peer, fqn, "set_simulation_state", T.SetSimulationStateRequest,
                           T.SetSimulationStateResponse)
        self.reset_srv = Service(peer, fqn, "reset_simulation", T.ResetSimulationRequest,
                                 T.ResetSimulationResponse)
        self.step_srv = Service(peer, fqn, "step_simulation", T.StepSimulationRequest,
                                T.StepSimulationResponse)

    def state(self):
        return self.get.call(T.GetSimulationStateRequest()).state.state

    def set_state(self, s):
        return self.set.call(T.SetSimulationStateRequest(T.SimulationState(s))).result

    def reset(self, scope=0):
        return self.reset_srv.call(T.ResetSimulationRequest(scope)).result

    def step(self, n, timeout=30.0):
        return self.step_srv.call(T.StepSimulationRequest(n), timeout=timeout).result


# A reader that keeps every sample of a burst of steps (the node's writers keep the last
# `qos_depth` samples for it).
DEEP = Qos(Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)),
           Policy.History.KeepLast(10000))


def stepped_peer():
    peer = Peer()
    for name, cls in [("/gear_pair/dte", T.Float64), ("/gear_pair/dte_batch", T.Float64MultiArray),
                      ("/clock", T.Clock), ("/gear_pair/joint_states", T.JointState)]:
        peer.read(name, cls, qos=DEEP)
    return peer


def settle(peer, names, quiet=0.3, timeout=10.0):
    """Waits until nothing new arrived on the topics for `quiet` seconds."""
    t0 = time.monotonic()
    last = None
    while time.monotonic() - t0 < timeout:
        now = tuple(len(peer.get(n)) for n in names)
        if now == last:
            return
        last = now
        time.sleep(quiet)


def wait_count(peer, name, n, timeout=10.0):
    """Waits until at least `n` messages arrived on topic `name` (then for any more to settle)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout and len(peer.get(name)) < n:
        time.sleep(0.02)
    settle(peer, [name])


def stamp_s(t):
    return t.sec + t.nanosec * 1e-9


def test_features_and_paused_start(run_node):
    """GetSimulatorFeatures lists exactly what is implemented; a node started paused reports
    STATE_PAUSED and publishes nothing, /clock included, until stepped."""
    node = run_node("-p", "start_state:=paused")
    peer = stepped_peer().start()
    try:
        sim = Sim(peer)
        f = sim.features.call(T.GetSimulatorFeaturesRequest()).features
        assert set(f.features) == FEATURES and len(f.features) == len(FEATURES)
        assert list(f.spawn_formats) == [] and "publish period" in f.custom_info
        assert sim.state() == PAUSED
        time.sleep(0.5)
        for name in ("/gear_pair/dte", "/clock", "/gear_pair/dte_batch"):
            assert peer.get(name) == [], name
    finally:
        peer.close()
    assert node.stop() == 0


def test_step_publishes_exactly_that_step(run_node):
    """StepSimulation(3) at publish_rate 1 kHz and step 1e-5 s (after a first step): three DTE
    messages, three /clock stamps 2, 3, 4 ms, 300 batch samples at 1e-5 s spacing, then the
    answer; nothing more."""
    node = run_node("-p", "start_state:=paused")
    peer = stepped_peer().start()
    try:
        sim = Sim(peer)
        topics = ["/gear_pair/dte", "/clock", "/gear_pair/dte_batch", "/gear_pair/joint_states"]
        warm_up(sim, peer, topics)
        r = sim.step(3)
        assert r.result == OK, r.error_message
        settle(peer, topics)
        assert len(peer.get("/gear_pair/dte")) == 3
        clocks = [stamp_s(s.msg.clock) for _, s in peer.get("/clock")]
        assert clocks == pytest.approx([0.002, 0.003, 0.004], abs=1e-12)
        rows = np.concatenate([np.array(s.msg.data).reshape(-1, 2) for _, s in peer.get("/gear_pair/dte_batch")])
        assert len(rows) == 300
        assert np.allclose(np.diff(rows[:, 0]), 1e-5, rtol=1e-9)
        js = [stamp_s(s.msg.header.stamp) for _, s in peer.get("/gear_pair/joint_states")]
        assert js == pytest.approx([0.002, 0.003, 0.004], abs=1e-12)
        assert "t = 0.004" in r.error_message
        time.sleep(0.3)
        assert len(peer.get("/gear_pair/dte")) == 3, "published while paused"
    finally:
        peer.close()
    assert node.stop() == 0


def cli_trace(rpm, samples):
    out = subprocess.run([CLI, "trace", "--rpm", str(rpm), "--discard", "0", "--samples", str(samples)],
                         check=True, capture_output=True, text=True).stdout.splitlines()
    return np.array([[float(v) for v in line.split(",")[:2]] for line in out[1:]])


def test_reset_and_steps_equal_a_fresh_trace(run_node):
    """After a speed command, ResetSimulation and K steps, the DTE series is `gearphase trace`
    at that speed, sample by sample (same core, same RK5 from the same static equilibrium with
    mesh phase 0; tolerance 1e-12 of the mean DTE), with times from 0."""
    k = 40
    node = run_node("-p", "start_state:=paused")
    peer = stepped_peer().start()
    cmd = peer.writer("/gear_pair/cmd_speed")
    try:
        sim = Sim(peer)
        warm_up(sim, peer, ["/gear_pair/dte_batch"])
        assert sim.step(4).result == OK  # some history to reset
        cmd.write(T.Float64(3000 * 2 * math.pi / 60))
        time.sleep(0.3)
        assert sim.reset().result == OK
        settle(peer, ["/gear_pair/dte_batch"])
        peer.clear("/gear_pair/dte_batch")
        r = sim.step(k)
        assert r.result == OK, r.error_message
        settle(peer, ["/gear_pair/dte_batch"])
        rows = np.concatenate([np.array(s.msg.data).reshape(-1, 2) for _, s in peer.get("/gear_pair/dte_batch")])
        ref = cli_trace(3000, k * 100)
        assert rows.shape == ref.shape
        scale = abs(ref[:, 1].mean())
        assert np.max(np.abs(rows[:, 1] - ref[:, 1])) <= 1e-12 * scale
        assert np.max(np.abs(rows[:, 0] - ref[:, 0])) <= 1e-12
    finally:
        peer.close()
    assert node.stop() == 0


def test_state_machine_and_refusals(run_node):
    """SetSimulationState through stopped, playing and paused, with the standard's codes for
    the same state, worlds and unknown values; steps refused while playing; stop resets time."""
    node = run_node("-p", "start_state:=stopped")
    peer = stepped_peer().start()
    try:
        sim = Sim(peer)
        assert sim.state() == STOPPED
        assert sim.step(1).result == OPERATION_FAILED
        assert sim.set_state(STOPPED).result == ALREADY_IN_TARGET_STATE
        assert sim.set_state(PLAYING).result == OK
        peer.wait_for("/gear_pair/dte", timeout=5)
        r = sim.step(1)
        assert r.result == OPERATION_FAILED and "playing" in r.error_message
        assert sim.set_state(PAUSED).result == OK
        settle(peer, ["/gear_pair/dte"])
        n = len(peer.get("/gear_pair/dte"))
        time.sleep(0.3)
        assert len(peer.get("/gear_pair/dte")) == n, "advanced while paused"
        assert sim.get.call(T.GetSimulationStateRequest()).result.error_message != "t = 0.000000000 s"
        assert sim.set_state(4).result == FEATURE_UNSUPPORTED
        r = sim.set_state(9)
        assert r.result == OPERATION_FAILED and "9" in r.error_message
        assert sim.set_state(STOPPED).result == OK
        assert sim.get.call(T.GetSimulationStateRequest()).result.error_message == "t = 0.000000000 s"
        r = sim.reset(4)
        assert r.result == FEATURE_UNSUPPORTED and "SPAWNED" in r.error_message
        assert sim.reset(1).result == OK
        # Stopped can be paused, then stepped from the start.
        assert sim.set_state(PAUSED).result == OK
        assert sim.step(2).result == OK
    finally:
        peer.close()
    assert node.stop() == 0


def test_bad_step_requests_keep_the_node(run_node):
    """steps = 0, a 'negative' count (uint64 of -1) and an old uint16 layout: refused (the last
    not even readable, logged); the node then steps normally."""
    node = run_node("-p", "start_state:=paused")
    peer = stepped_peer().start()
    log = peer.read("/rosout", T.Log, qos=ROSOUT_QOS)
    try:
        sim = Sim(peer)
        r = sim.step(0)
        assert r.result == OPERATION_FAILED and "at least 1" in r.error_message
        r = sim.step(2**64 - 1)
        assert r.result == OPERATION_FAILED and "18446744073709551615" in r.error_message
        old = Service(peer, FQN, "step_simulation", T.StepSimulationRequestU16, T.StepSimulationResponse)
        with pytest.raises(AssertionError, match="no reply"):
            old.call(T.StepSimulationRequestU16(5), timeout=1.0)
        log.wait_for("/rosout", lambda m: "step_simulation" in m.msg, timeout=5)
        warm_up(sim, peer, ["/gear_pair/dte"])
        assert sim.step(4).result == OK
        settle(peer, ["/gear_pair/dte"])
        assert len(peer.get("/gear_pair/dte")) == 4
    finally:
        peer.close()
    assert node.stop() == 0


class StepsAction:
    """A SimulateSteps action client: send_goal, get_result, cancel_goal, feedback, status."""

    def __init__(self, peer):
        self.peer = peer
        self.send = Service(peer, ACTION, "send_goal", T.SimulateStepsSendGoalRequest,
                            T.SimulateStepsSendGoalResponse)
        self.result = Service(peer, ACTION, "get_result", T.SimulateStepsGetResultRequest,
                              T.SimulateStepsGetResultResponse)
        self.cancel = Service(peer, ACTION, "cancel_goal", T.CancelGoalRequest, T.CancelGoalResponse)
        peer.read(ACTION + "/feedback", T.SimulateStepsFeedbackMessage, qos=DEEP)
        peer.read(ACTION + "/status", T.GoalStatusArray, qos=STATUS_QOS)

    def goal(self, steps):
        gid = T.UUID(list(uuid.uuid4().bytes))
        resp = self.send.call(T.SimulateStepsSendGoalRequest(gid, steps))
        return gid, resp

    def feedback(self, gid):
        return [s.msg for _, s in self.peer.get(ACTION + "/feedback") if list(s.msg.goal_id.uuid) == list(gid.uuid)]


def test_simulate_steps_action(run_node):
    """A goal of 200 steps: accepted, feedback after every step (completed + remaining = 200),
    SUCCEEDED with an OK result; a long goal canceled midway ends CANCELED with fewer steps;
    while it runs, reset and StepSimulation are refused and the node keeps stepping."""
    node = run_node("-p", "start_state:=paused")
    peer = stepped_peer()
    act = StepsAction(peer)
    peer.start()
    try:
        sim = Sim(peer)
        warm_up(sim, peer, ["/gear_pair/dte"])
        gid0, _ = act.goal(1)
        peer.wait_for(ACTION + "/feedback", timeout=10)
        act.result.call(T.SimulateStepsGetResultRequest(gid0))
        settle(peer, [ACTION + "/feedback", "/gear_pair/dte"])
        peer.clear(ACTION + "/feedback")
        peer.clear("/gear_pair/dte")
        gid, resp = act.goal(200)
        assert resp.accepted
        res = act.result.call(T.SimulateStepsGetResultRequest(gid), timeout=30)
        assert res.status == SUCCEEDED and res.result.result == OK, res
        settle(peer, [ACTION + "/feedback", "/gear_pair/dte"])
        fb = act.feedback(gid)
        assert [f.completed_steps for f in fb] == list(range(1, 201))
        assert all(f.completed_steps + f.remaining_steps == 200 for f in fb)
        assert len(peer.get("/gear_pair/dte")) == 200

        gid2, resp = act.goal(1_000_000)
        assert resp.accepted
        peer.wait_for(ACTION + "/feedback", lambda m: list(m.goal_id.uuid) == list(gid2.uuid), timeout=10)
        r = sim.reset()
        assert r.result == INCORRECT_STATE, r
        r = sim.step(1)
        assert r.result == INCORRECT_STATE, r
        assert sim.set_state(PLAYING).result == INCORRECT_STATE
        zero = T.Time(0, 0)
        c = act.cancel.call(T.CancelGoalRequest(T.GoalInfo(gid2, zero)))
        assert c.return_code == 0 and [list(g.goal_id.uuid) for g in c.goals_canceling] == [list(gid2.uuid)]
        res = act.result.call(T.SimulateStepsGetResultRequest(gid2), timeout=10)
        assert res.status == CANCELED, res
        done = int(res.result.error_message.split()[2])
        assert 0 < done < 1_000_000
        # Canceling a finished goal, and an unknown one.
        c = act.cancel.call(T.CancelGoalRequest(T.GoalInfo(gid2, zero)))
        assert c.return_code == 3  # ERROR_GOAL_TERMINATED
        c = act.cancel.call(T.CancelGoalRequest(T.GoalInfo(T.UUID([7] * 16), zero)))
        assert c.return_code == 2  # ERROR_UNKNOWN_GOAL_ID
        # A goal while playing: accepted, then aborted with the standard's OPERATION_FAILED.
        assert sim.set_state(PLAYING).result == OK
        gid3, resp = act.goal(5)
        res = act.result.call(T.SimulateStepsGetResultRequest(gid3))
        assert res.status == ABORTED and res.result.result == OPERATION_FAILED
        def final(m):
            ids = {bytes(s.goal_info.goal_id.uuid): s.status for s in m.status_list}
            return ids.get(bytes(gid3.uuid)) == ABORTED

        status = peer.wait_for(ACTION + "/status", final)
        by_id = {bytes(s.goal_info.goal_id.uuid): s.status for s in status.status_list}
        assert by_id[bytes(gid.uuid)] == SUCCEEDED and by_id[bytes(gid2.uuid)] == CANCELED
        r = act.result.call(T.SimulateStepsGetResultRequest(T.UUID([9] * 16)))
        assert r.status == 0 and r.result.result == NOT_FOUND
    finally:
        peer.close()
    assert node.stop() == 0


def test_quitting_ends_the_node(run_node):
    """SetSimulationState STATE_QUITTING is answered, then the node exits cleanly."""
    node = run_node("-p", "start_state:=paused")
    peer = Peer().start()
    try:
        assert Sim(peer).set_state(3).result == OK
        assert node.proc.wait(timeout=10) == 0
    finally:
        peer.close()


def test_quitting_answers_a_running_step_request(run_node):
    """STATE_QUITTING while a StepSimulation request of 1e6 steps executes: the request is
    answered (OPERATION_FAILED, naming the steps done), then the quit, then the node exits
    cleanly (it used to quit with the step request never answered)."""
    import threading

    node = run_node("-p", "start_state:=paused")
    peer = stepped_peer().start()
    try:
        stepper, control = Sim(peer), Sim(peer)
        warm_up(stepper, peer, ["/gear_pair/dte"])
        out = {}
        th = threading.Thread(target=lambda: out.setdefault("r", stepper.step(1_000_000, timeout=60)))
        th.start()
        peer.wait_for("/gear_pair/dte", timeout=10)  # the long request is executing
        assert control.set_state(3).result == OK
        th.join(timeout=30)
        r = out["r"]
        assert r.result == OPERATION_FAILED and "quitting" in r.error_message, r
        assert 0 < int(r.error_message.split("after ")[1].split()[0]) < 1_000_000, r
        assert node.proc.wait(timeout=10) == 0
    finally:
        peer.close()


def test_stepped_run_recorded_to_mcap(run_node, tmp_path):
    """A stepped run recorded into an MCAP bag (rosbags writer) and read back equals the
    stepped outputs as they arrived, message by message."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer

    node = run_node("-p", "start_state:=paused")
    peer = stepped_peer().start()
    cmd = peer.writer("/gear_pair/cmd_speed")
    try:
        sim = Sim(peer)
        warm_up(sim, peer, ["/gear_pair/dte", "/clock"])
        cmd.write(T.Float64(2000 * 2 * math.pi / 60))
        time.sleep(0.3)
        assert sim.step(50).result == OK
        settle(peer, ["/gear_pair/dte", "/clock"])
    finally:
        peer.close()
    assert node.stop() == 0
    ts = rosbags_typestore()
    got = {n: peer.get(n) for n in ("/gear_pair/dte", "/clock")}
    assert len(got["/gear_pair/dte"]) == 50 and len(got["/clock"]) == 50
    bag = tmp_path / "stepped"
    types = {"/gear_pair/dte": "std_msgs/msg/Float64", "/clock": "rosgraph_msgs/msg/Clock"}
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        for name, msgtype in types.items():
            conn = w.add_connection(name, msgtype, typestore=ts)
            for _, s in got[name]:
                clock = got["/clock"][0][1].msg.clock
                w.write(conn, clock.sec * 10**9 + clock.nanosec, s.raw)
    back = {n: [] for n in types}
    with Reader(bag) as r:
        for conn, _, raw in r.messages():
            back[conn.topic].append(ts.deserialize_cdr(raw, conn.msgtype))
    assert [m.data for m in back["/gear_pair/dte"]] == [s.msg.data for _, s in got["/gear_pair/dte"]]
    assert [(m.clock.sec, m.clock.nanosec) for m in back["/clock"]] == \
        [(s.msg.clock.sec, s.msg.clock.nanosec) for _, s in got["/clock"]]


# --- lifecycle ------------------------------------------------------------------------------

class Lifecycle:
    def __init__(self, peer, fqn=FQN):
        readers_matched(peer)
        self.change = Service(peer, fqn, "change_state", T.ChangeStateRequest, T.ChangeStateResponse)
        self.get = Service(peer, fqn, "get_state", T.GetStateRequest, T.GetStateResponse)
        self.states = Service(peer, fqn, "get_available_states", T.GetAvailableStatesRequest,
                              T.GetAvailableStatesResponse)
        self.transitions = Service(peer, fqn, "get_available_transitions", T.GetAvailableTransitionsRequest,
                                   T.GetAvailableTransitionsResponse)
        self.graph = Service(peer, fqn, "get_transition_graph", T.GetAvailableTransitionsRequest,
                             T.GetAvailableTransitionsResponse)

    def state(self):
        return self.get.call(T.GetStateRequest()).current_state

    def do(self, tid=0, label=""):
        return self.change.call(T.ChangeStateRequest(T.LcTransition(tid, label))).success

    def available(self):
        return [(t.transition.id, t.transition.label, t.goal_state.label)
                for t in self.transitions.call(T.GetAvailableTransitionsRequest()).available_transitions]


def test_lifecycle_transitions(run_node):
    """managed:=true: unconfigured and silent; every valid transition of the standard machine
    (configure, activate, deactivate, cleanup, shutdown) with its transition_event pair, three
    invalid ones refused (success false, state kept, no event); publishing only while active."""
    node = run_node("-p", "managed:=true")
    peer = stepped_peer().read(FQN + "/transition_event", T.TransitionEvent, qos=DEEP).start()
    try:
        lc = Lifecycle(peer)
        assert (lc.state().id, lc.state().label) == (1, "unconfigured")
        states = lc.states.call(T.GetAvailableStatesRequest()).available_states
        assert {s.label for s in states} >= {"unconfigured", "inactive", "active", "finalized", "configuring"}
        assert lc.available() == [(1, "configure", "configuring"), (50, "shutdown", "shuttingdown")]
        assert len(lc.graph.call(T.GetAvailableTransitionsRequest()).available_transitions) == 25
        # Restart-only parameters may change while unconfigured (configure builds the model).
        setp = Service(peer, FQN, "set_parameters", T.SetParametersRequest, T.SetParametersResponse)
        res = setp.call(T.SetParametersRequest([T.Parameter("gear.inertia_pinion_kg_m2",
                                                            T.ParameterValue(type=3, double_value=0.01))]))
        assert res.results[0].successful, res.results[0].reason
        time.sleep(0.3)
        assert peer.get("/gear_pair/dte") == [] and peer.get("/clock") == []

        # Invalid: activate from unconfigured, deactivate (by label) from inactive, and
        # configure after shutdown (below).
        assert not lc.do(3)
        assert lc.state().id == 1
        assert lc.do(1)
        assert lc.state().label == "inactive"
        assert not lc.do(0, "deactivate")
        assert lc.state().label == "inactive"
        time.sleep(0.3)
        assert peer.get("/gear_pair/dte") == [], "published while inactive"
        assert lc.do(0, "activate")
        peer.wait_for("/gear_pair/dte", timeout=5)
        assert lc.do(4)
        settle(peer, ["/gear_pair/dte"])
        n = len(peer.get("/gear_pair/dte"))
        time.sleep(0.3)
        assert len(peer.get("/gear_pair/dte")) == n, "published after deactivate"
        assert lc.do(2)
        assert lc.state().label == "unconfigured"
        assert lc.do(1) and lc.do(0, "shutdown")
        assert lc.state().label == "finalized"
        assert not lc.do(1)
        assert lc.available() == []
        # Twelve events (six transitions, each its request and its outcome); the last may come
        # after the answer to the shutdown request on a loaded machine.
        wait_count(peer, FQN + "/transition_event", 12)
        ev = [(e.msg.transition.id, e.msg.start_state.label, e.msg.goal_state.label)
              for _, e in peer.get(FQN + "/transition_event")]
        assert ev == [
            (1, "unconfigured", "configuring"), (10, "configuring", "inactive"),
            (3, "inactive", "activating"), (30, "activating", "active"),
            (4, "active", "deactivating"), (40, "deactivating", "inactive"),
            (2, "inactive", "cleaningup"), (20, "cleaningup", "unconfigured"),
            (1, "unconfigured", "configuring"), (10, "configuring", "inactive"),
            (51, "inactive", "shuttingdown"), (53, "shuttingdown", "finalized"),
        ]
    finally:
        peer.close()
    assert node.stop() == 0


def test_transition_spam(run_node):
    """200 change_state requests in a burst (deactivate, activate, ...): the node answers those
    its request history kept (services are keep-last 10, as in ROS 2), each transition it takes
    shows in transition_event, it ends in the state the last event names, and it still steps."""
    node = run_node("-p", "managed:=true", "-p", "start_state:=paused")
    peer = stepped_peer().read(FQN + "/transition_event", T.TransitionEvent, qos=DEEP).start()
    try:
        lc = Lifecycle(peer)
        assert lc.do(1) and lc.do(3)
        w = lc.change.w
        r = DataReader(peer.dp, Topic(peer.dp, f"rr{FQN}/change_stateReply", T.ChangeStateResponse), qos=DEEP)
        time.sleep(0.5)
        for i in range(200):
            w.write(T.ChangeStateRequest(T.LcTransition(4 if i % 2 == 0 else 3, "")))
        answers = []
        quiet_since = time.monotonic()
        while time.monotonic() - quiet_since < 1.0:
            got = r.take(N=256)
            if got:
                answers.extend(got)
                quiet_since = time.monotonic()
            time.sleep(0.01)
        assert len(answers) >= 10
        settle(peer, [FQN + "/transition_event"], quiet=1.0)
        ev = [e.msg for _, e in peer.get(FQN + "/transition_event")]
        # Every taken transition is a request/outcome pair; successes equal the answers' trues.
        assert len(ev) % 2 == 0
        assert len(ev) // 2 == 2 + sum(a.success for a in answers)
        assert lc.state().label == ev[-1].goal_state.label
        if lc.state().label != "active":
            assert lc.do(3)
        assert Sim(peer).step(3).result == OK
    finally:
        peer.close()
    assert node.stop() == 0


# --- flanges, chains and trains --------------------------------------------------------------

GEARBOX = "examples/trains/gearbox.toml"


def ac_rms(x):
    return float(np.sqrt(np.mean((x - x.mean()) ** 2)))


def test_two_chained_nodes_in_lockstep_reproduce_the_train(run_node):
    """The two stages of examples/trains/gearbox.toml as two nodes (chain_stage 1 and 2),
    chained by remapping (stage 1's ~/output_flange is stage 2's ~/input_flange, stage 2's
    ~/input_flange_torque is stage 1's ~/cmd_load_torque) and stepped in lockstep (stage 1,
    then stage 2, at a 2e-5 s exchange) from static equilibrium at 3000 rpm. Reference: the
    core's monolithic train (`gearphase trace --train`), each mesh's DTE over 0.1 s after 0.5 s.
    Tolerance: docs/COSIM.md's figures for the in-process chain with held torques at this step
    (AC RMS 4.66e-3, mean 3.58e-5 relative, worst mesh, at 3000 rpm) with a quarter of margin:
    the nodes couple as GearPair.fmu's stages do (flange samples at their time, the flange
    torque a feedthrough of the flange's motion)."""
    import gearbox_ref
    rate = "50000.0"
    common = ["-p", f"config_file:={GEARBOX}", "-p", "start_state:=paused", "-p", f"publish_rate:={rate}"]
    n1 = run_node(*common, "-p", "chain_stage:=1", "-r", "__node:=stage1",
                  "-r", "~/cmd_load_torque:=/stage2/input_flange_torque")
    n2 = run_node(*common, "-p", "chain_stage:=2", "-r", "__node:=stage2",
                  "-r", "~/input_flange:=/stage1/output_flange")
    peer = Peer()
    for st in ("stage1", "stage2"):
        peer.read(f"/{st}/dte_batch", T.Float64MultiArray, qos=DEEP)
    peer.start()
    w = 3000 * 2 * math.pi / 60
    try:
        s1, s2 = Sim(peer, "/stage1"), Sim(peer, "/stage2")
        warm_up(s1, peer, ["/stage1/dte_batch"])
        warm_up(s2, peer, ["/stage2/dte_batch"])
        peer.writer("/stage1/cmd_speed").write(T.Float64(w))
        peer.writer("/stage2/cmd_speed").write(T.Float64(w * 20 / 50))
        time.sleep(0.3)
        # Stage 2 first: stage 1's reset publishes its output flange at the start, which stage 2
        # then starts from.
        assert s2.reset().result == OK and s1.reset().result == OK
        settle(peer, ["/stage1/dte_batch", "/stage2/dte_batch"])
        for st in ("stage1", "stage2"):
            peer.clear(f"/{st}/dte_batch")
        steps = 30000  # 0.6 s at 2e-5 s
        for _ in range(steps):
            r1 = s1.step(1)
            r2 = s2.step(1)
            assert r1.result == OK and r2.result == OK, (r1, r2)
        settle(peer, ["/stage1/dte_batch", "/stage2/dte_batch"])
        ref = gearbox_ref.train_trace(3000)
        for k, st in enumerate(("stage1", "stage2")):
            rows = np.concatenate([np.array(s.msg.data).reshape(-1, 2) for _, s in peer.get(f"/{st}/dte_batch")])
            assert len(rows) == steps * 2, (st, len(rows))
            x = rows[(rows[:, 0] > 0.5 + 1e-9), 1]
            assert len(x) == len(ref[k])
            e_ac = abs(ac_rms(x) - ac_rms(ref[k])) / ac_rms(ref[k])
            e_mean = abs(x.mean() - ref[k].mean()) / abs(ref[k].mean())
            print(f"{st}: AC RMS {e_ac:.3e}, mean {e_mean:.3e} relative")
            assert e_ac <= 1.25 * 4.66e-3 and e_mean <= 1.25 * 3.58e-5, (st, e_ac, e_mean)
    finally:
        peer.close()
    assert n1.stop() == 0 and n2.stop() == 0


def test_train_file_topics_per_mesh_and_flanges(run_node):
    """config_file:=gearbox.toml runs the whole train: ~/stage_1/dte and ~/stage_2/dte, joint
    states of all five bodies, the output flange (gear 2: angle, speed, the 300 N m load), the
    input flange torque in static balance (300 * 20/50 * 25/60 = 50 N m), a batch with both
    meshes; model parameters are refused (the train file is the model)."""
    node = run_node("-p", f"config_file:={GEARBOX}", "-p", "start_state:=paused")
    peer = Peer()
    for name, cls in [("/gear_pair/stage_1/dte", T.Float64), ("/gear_pair/stage_2/dte", T.Float64),
                      ("/gear_pair/joint_states", T.JointState), ("/gear_pair/output_flange", T.JointState),
                      ("/gear_pair/input_flange_torque", T.Float64), ("/gear_pair/dte_batch", T.Float64MultiArray)]:
        peer.read(name, cls, qos=DEEP)
    peer.start()
    try:
        sim = Sim(peer)
        warm_up(sim, peer, ["/gear_pair/stage_1/dte", "/gear_pair/stage_2/dte"])
        assert sim.step(50).result == OK
        settle(peer, ["/gear_pair/joint_states"])
        assert len(peer.get("/gear_pair/stage_1/dte")) == 50 and len(peer.get("/gear_pair/stage_2/dte")) == 50
        js = peer.get("/gear_pair/joint_states")[-1][1].msg
        assert list(js.name) == ["motor", "pinion 1", "gear 1", "pinion 2", "gear 2"]
        of = peer.get("/gear_pair/output_flange")[-1][1].msg
        assert list(of.name) == ["gear 2"] and of.effort[0] == 300.0
        tq = peer.get("/gear_pair/input_flange_torque")[-1][1].msg.data
        assert abs(tq - 50.0) < 1e-5 * 50
        b = peer.get("/gear_pair/dte_batch")[-1][1].msg
        assert b.layout.dim[1].size == 3 and b.layout.dim[1].label == "time_s,mesh_1_dte_m,mesh_2_dte_m"
        setp = Service(peer, FQN, "set_parameters", T.SetParametersRequest, T.SetParametersResponse)
        res = setp.call(T.SetParametersRequest([T.Parameter("mesh.damping_ratio", T.ParameterValue(type=3, double_value=0.1))]))
        assert not res.results[0].successful and "train" in res.results[0].reason
    finally:
        peer.close()
    assert node.stop() == 0


@pytest.mark.parametrize("args,needle", [
    (["-p", "chain_stage:=3", "-p", f"config_file:={GEARBOX}"], "has 2 stages"),
    (["-p", "chain_stage:=1"], "needs a chain train"),
    (["-p", f"config_file:={GEARBOX}", "-p", "mesh.damping_ratio:=0.1"], "the file is the model"),
    (["-p", "coupling.mode:=torque-driven"], "coupling.mode"),
    (["-p", "coupling.shaft_stiffness_n_m_rad:=-1.0"], "coupling.shaft_stiffness_n_m_rad"),
])
def test_bad_train_arguments_exit_2(args, needle):
    out = subprocess.run([os.environ.get("GEARPHASE_ROS_NODE", "target/debug/gear_pair_node"), "--ros-args", *args],
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 2 and needle in out.stderr, out.stderr


# --- wire layouts against an independent serializer -----------------------------------------

# The standard's definitions, field lines as in simulation_interfaces 1.x's .msg/.srv/.action
# files (constants left out: they are not on the wire). Service and action parts are
# registered under msg/ names: only their layout is compared.
SIM_DEFS = {
    "simulation_interfaces/msg/Result": "uint8 result\nstring error_message",
    "simulation_interfaces/msg/SimulationState": "uint8 state",
    "simulation_interfaces/msg/SimulatorFeatures": "uint16[] features\nstring[] spawn_formats\nstring custom_info",
    "simulation_interfaces/msg/GetSimulatorFeatures_Response": "simulation_interfaces/msg/SimulatorFeatures features",
    "simulation_interfaces/msg/GetSimulationState_Response":
        "simulation_interfaces/msg/SimulationState state\nsimulation_interfaces/msg/Result result",
    "simulation_interfaces/msg/StepSimulation_Response": "simulation_interfaces/msg/Result result",
    "simulation_interfaces/action/SimulateSteps_FeedbackMessage":
        "unique_identifier_msgs/msg/UUID goal_id\nuint64 completed_steps\nuint64 remaining_steps",
    "simulation_interfaces/action/SimulateSteps_GetResult_Response":
        "int8 status\nsimulation_interfaces/msg/Result result",
    "lifecycle_msgs/msg/GetAvailableTransitions_Response":
        "lifecycle_msgs/msg/TransitionDescription[] available_transitions",
}


def sim_typestore():
    from rosbags.typesys import get_types_from_msg
    ts = rosbags_typestore()
    types = {}
    for name, text in SIM_DEFS.items():
        types.update(get_types_from_msg(text, name))
    ts.register(types)
    return ts


def to_ros(ts, value, msgtype):
    """The IDL value as a rosbags message of `msgtype`, field by field."""
    dtypes = {"uint8": np.uint8, "uint16": np.uint16, "int8": np.int8, "uint64": np.uint64,
              "float64": np.float64}
    kw = {}
    for fname, (node, sub) in ts.fielddefs[msgtype][1]:
        v = getattr(value, fname)
        if node.name == "NAME":
            kw[fname] = to_ros(ts, v, sub)
        elif node.name in ("SEQUENCE", "ARRAY"):
            (elem_node, elem), _ = sub
            if elem_node.name == "NAME":
                kw[fname] = [to_ros(ts, x, elem) for x in v]
            elif elem[0] == "string":
                kw[fname] = list(v)
            else:
                kw[fname] = np.array(list(v), dtype=dtypes[elem[0]])
        else:
            kw[fname] = v
    return ts.types[msgtype](**kw)


def test_wire_layouts_equal_rosbags(run_node):
    """The replies, feedback and events as they arrive equal rosbags' CDR of the same values
    under the standard's definitions (simulation_interfaces' written out here, lifecycle_msgs'
    and action_msgs' from rosbags' ROS 2 Jazzy store)."""
    from test_ros import _Capture
    ts = sim_typestore()
    node = run_node("-p", "start_state:=paused", "-p", "managed:=true")
    peer = Peer()
    captures = {}

    def capture(topic, cls, qos=DEEP):
        r = DataReader(peer.dp, Topic(peer.dp, topic, cls), qos=qos)
        r._topic.data_type = _Capture(cls)
        captures[topic] = r
        return r

    capture(f"rr{FQN}/get_simulator_featuresReply", T.GetSimulatorFeaturesResponse)
    capture(f"rr{FQN}/get_simulation_stateReply", T.GetSimulationStateResponse)
    capture(f"rr{FQN}/step_simulationReply", T.StepSimulationResponse)
    capture(f"rr{FQN}/get_available_transitionsReply", T.GetAvailableTransitionsResponse)
    capture(f"rt{ACTION}/feedback", T.SimulateStepsFeedbackMessage)
    capture(f"rr{ACTION}/get_resultReply", T.SimulateStepsGetResultResponse)
    capture(f"rt{FQN}/transition_event", T.TransitionEvent)
    act = StepsAction(peer)
    peer.start()
    try:
        sim, lc = Sim(peer), Lifecycle(peer)
        lc.transitions.call(T.GetAvailableTransitionsRequest())
        assert lc.do(1) and lc.do(3)
        sim.features.call(T.GetSimulatorFeaturesRequest())
        sim.get.call(T.GetSimulationStateRequest())
        sim.step(1)
        gid, _ = act.goal(3)
        act.result.call(T.SimulateStepsGetResultRequest(gid))
        time.sleep(0.5)
        types = {
            f"rr{FQN}/get_simulator_featuresReply": "simulation_interfaces/msg/GetSimulatorFeatures_Response",
            f"rr{FQN}/get_simulation_stateReply": "simulation_interfaces/msg/GetSimulationState_Response",
            f"rr{FQN}/step_simulationReply": "simulation_interfaces/msg/StepSimulation_Response",
            f"rr{FQN}/get_available_transitionsReply": "lifecycle_msgs/msg/GetAvailableTransitions_Response",
            f"rt{ACTION}/feedback": "simulation_interfaces/action/SimulateSteps_FeedbackMessage",
            f"rr{ACTION}/get_resultReply": "simulation_interfaces/action/SimulateSteps_GetResult_Response",
            f"rt{FQN}/transition_event": "lifecycle_msgs/msg/TransitionEvent",
        }
        for topic, msgtype in types.items():
            got = captures[topic].take(N=64)
            assert got, f"nothing on {topic}"
            for s in got:
                want = bytes(ts.serialize_cdr(to_ros(ts, s.msg, msgtype), msgtype))
                raw = s.raw
                assert raw[: len(want)] == want and set(raw[len(want):]) <= {0} and len(raw) - len(want) < 4, (
                    topic, raw.hex(), want.hex())
    finally:
        peer.close()
    assert node.stop() == 0


def test_pair_in_the_flange_coupling(run_node):
    """coupling.mode:=flange makes the pair a flange stage (input flange - input shaft - pinion |
    gear): at rest the input flange carries the input torque (static balance: Ti = 150 N m), the
    output flange the load (To = r2/r1 Ti = 150 N m); an ~/input_flange sample turning at
    100 rad/s drives it (after 0.2 s the output turns at 100 rad/s, z1 = z2, within 1 %); a
    flange sample without a velocity is refused and the node goes on."""
    node = run_node("-p", "coupling.mode:=flange", "-p", "start_state:=paused")
    peer = Peer()
    for name, cls in [("/gear_pair/output_flange", T.JointState), ("/gear_pair/input_flange_torque", T.Float64),
                      ("/gear_pair/joint_states", T.JointState)]:
        peer.read(name, cls, qos=DEEP)
    log = peer.read("/rosout", T.Log, qos=ROSOUT_QOS)
    flange = peer.writer("/gear_pair/input_flange", T.JointState)
    peer.start()
    try:
        sim = Sim(peer)
        assert sim.step(10).result == OK
        settle(peer, ["/gear_pair/output_flange"])
        assert abs(peer.get("/gear_pair/input_flange_torque")[-1][1].msg.data - 150.0) < 1e-3
        of = peer.get("/gear_pair/output_flange")[-1][1].msg
        assert list(of.name) == ["gear"] and of.effort[0] == 150.0
        assert list(peer.get("/gear_pair/joint_states")[-1][1].msg.name) == ["input", "pinion", "gear"]
        stamp = T.Time(0, 10_000_000)
        flange.write(T.JointState(T.Header(stamp, ""), ["input"], [0.0], [100.0], []))
        time.sleep(0.3)
        assert sim.step(200).result == OK
        settle(peer, ["/gear_pair/output_flange"])
        of = peer.get("/gear_pair/output_flange")[-1][1].msg
        assert abs(of.velocity[0] - 100.0) < 1.0, of
        flange.write(T.JointState(T.Header(stamp, ""), ["input"], [0.0], [], []))
        log.wait_for("/rosout", lambda m: "input_flange" in m.msg and "velocity" in m.msg, timeout=5)
        assert sim.step(1).result == OK
    finally:
        peer.close()
    assert node.stop() == 0


@pytest.mark.parametrize("path,shutdown", [([], 50), ([1, 3], 52)])
def test_shutdown_from_unconfigured_and_active(run_node, path, shutdown):
    """The two shutdown transitions not taken above: from unconfigured (50) and from active
    (52), each followed by on_shutdown_success (53) into finalized."""
    node = run_node("-p", "managed:=true")
    peer = Peer().read(FQN + "/transition_event", T.TransitionEvent, qos=DEEP).start()
    try:
        lc = Lifecycle(peer)
        for t in path:
            assert lc.do(t)
        assert lc.do(0, "shutdown")
        assert lc.state().label == "finalized"
        wait_count(peer, FQN + "/transition_event", 2 * (len(path) + 1))
        ev = [(e.msg.transition.id, e.msg.goal_state.label) for _, e in peer.get(FQN + "/transition_event")]
        assert ev[-2:] == [(shutdown, "shuttingdown"), (53, "finalized")], ev
    finally:
        peer.close()
    assert node.stop() == 0
