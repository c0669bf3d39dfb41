"""Stepped-mode benchmark of gear_pair_node (run by scripts/bench-ros-step, inside a private
network namespace): StepSimulation batches of 1 ms steps with every step's messages received,
the single-step round trip (request to answer with the step's DTE message in hand), and the
unpaced rate of the free-running node."""
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
import ros_types as T  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from test_ros import Node, Peer  # noqa: E402
from test_ros_sim import DEEP, Sim  # noqa: E402


def stepped(batch_samples):
    node = Node("-p", "start_state:=paused", "-p", f"publish_batch:={str(batch_samples).lower()}")
    peer = Peer().read("/gear_pair/dte", T.Float64, qos=DEEP).read("/clock", T.Clock, qos=DEEP).start()
    try:
        sim = Sim(peer)
        sim.step(10)
        time.sleep(0.3)
        # Throughput: batches of 1000 steps, until every step's DTE message arrived.
        batches, n = 20, 1000
        rates = []
        for _ in range(batches):
            before = len(peer.get("/gear_pair/dte"))
            t0 = time.perf_counter()
            r = sim.step(n)
            assert r.result == 1, r.error_message
            while len(peer.get("/gear_pair/dte")) < before + n and time.perf_counter() - t0 < 30:
                time.sleep(0.0002)
            rates.append(n / (time.perf_counter() - t0))
        got = len(peer.get("/gear_pair/dte")) - 10
        # Round trip of one step: request out, answer and the step's message in. Read in this
        # thread (a reader thread would wait for the interpreter's 5 ms switch interval).
        peer.close()
        dte = DataReader(peer.dp, Topic(peer.dp, "rt/gear_pair/dte", T.Float64), qos=DEEP)
        time.sleep(0.5)
        rtts = []
        for _ in range(500):
            dte.take(N=256)
            t0 = time.perf_counter()
            sim.step_srv.w.write(T.StepSimulationRequest(1))
            answered = stepped_msg = False
            while time.perf_counter() - t0 < 5 and not (answered and stepped_msg):
                answered = answered or bool(sim.step_srv.r.take(N=1))
                stepped_msg = stepped_msg or bool(dte.take(N=1))
            rtts.append(time.perf_counter() - t0)
        return statistics.median(rates), min(rates), got, batches * n, statistics.median(rtts), \
            sorted(rtts)[int(0.9 * len(rtts))]
    finally:
        peer.close()
        node.stop()


def unpaced(*args, seconds=3.0):
    node = Node("-p", "real_time_factor:=0.0", "-p", "publish_rate:=1000.0", *args)
    peer = Peer().read("/clock", T.Clock).start()
    try:
        peer.wait_for("/clock", timeout=10)
        a = peer.get("/clock")[-1]
        time.sleep(seconds)
        b = peer.get("/clock")[-1]
        sim_s = (b[1].msg.clock.sec + b[1].msg.clock.nanosec * 1e-9) - (a[1].msg.clock.sec + a[1].msg.clock.nanosec * 1e-9)
        return sim_s / (b[0] - a[0])
    finally:
        peer.close()
        node.stop()


if __name__ == "__main__":
    for batch in (True, False):
        med, low, got, want, rtt, rtt90 = stepped(batch)
        print(f"stepped, publish_batch={batch}: {med:,.0f} steps/s median of 20 batches of 1000 "
              f"(slowest {low:,.0f}); {got}/{want} step messages received; single-step round "
              f"trip median {rtt * 1e3:.3f} ms, 90th percentile {rtt90 * 1e3:.3f} ms")
    print(f"pair unpaced: {unpaced():.1f}x real time")
    train = ["-p", "config_file:=examples/trains/gearbox.toml"]
    print(f"two-stage train (examples/trains/gearbox.toml) unpaced: {unpaced(*train):.1f}x real time")
    print(f"  without ~/dte_batch: {unpaced(*train, '-p', 'publish_batch:=false'):.1f}x real time")
