"""`gearphase scenario run --target ros`: the scenario runner drives gear_pair_node over DDS (one
node process per case, paused, stepped through simulation_interfaces, inputs on its command
topics). Run inside a private network namespace (scripts/netns-run), as scripts/test.sh does."""
import os
import subprocess
from pathlib import Path

from junitparser import JUnitXml

CLI = os.environ.get("GEARPHASE_BIN", "target/debug/gearphase")
NODE = os.environ.get("GEARPHASE_ROS_NODE", "target/debug/gear_pair_node")
EXAMPLES = Path("examples/scenarios")


def run(*args, timeout=900):
    return subprocess.run([CLI, "scenario", "run", *map(str, args), "--quiet"], capture_output=True, text=True,
                          timeout=timeout)


def columns(path):
    """A per-case CSV as {column: numpy array}."""
    import numpy as np
    names = path.read_text().split("\n", 1)[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {n: data[:, i] for i, n in enumerate(names)}


def outcomes(report):
    s = list(JUnitXml.fromfile(str(report)))[0]
    return {c.name: (c.is_passed, [(type(x).__name__, x.message) for x in c.result]) for c in s}


def compare_targets(tmp_path, scenario, *extra):
    """Runs `scenario` on the core and on the node; returns both outcomes and checks every CSV
    sample by sample (reference: the core target; tolerance 1e-12 of each column's largest
    magnitude: the node runs the same core with the same calls, so they are equal in practice)."""
    runs = []
    for target in ("core", f"ros:{NODE}"):
        tag = target.split(":")[0]
        out, report = tmp_path / tag, tmp_path / f"{tag}.xml"
        r = run(scenario, "--target", target, "--out", out, "--junit", report, *extra)
        assert r.returncode in (0, 1), r.stdout + r.stderr
        runs.append((out, outcomes(report), r.returncode))
    (core_out, core_v, core_rc), (ros_out, ros_v, ros_rc) = runs
    assert core_v == ros_v and core_rc == ros_rc, (core_v, ros_v)
    csvs = sorted(p.name for p in core_out.glob("*.csv") if not p.name.endswith("_orders.csv"))
    assert csvs == sorted(p.name for p in ros_out.glob("*.csv") if not p.name.endswith("_orders.csv"))
    for f in csvs:
        a, b = columns(core_out / f), columns(ros_out / f)
        assert a.keys() == b.keys() and len(a["time"]) == len(b["time"]) > 1, f
        for col in a:
            scale = max(float(abs(a[col]).max()), 1e-300)
            worst = float(abs(a[col] - b[col]).max())
            assert worst <= 1e-12 * scale, (f, col, worst, scale)
    return core_v


def test_shipped_scenarios_give_the_cores_verdicts_on_the_node(tmp_path):
    """examples/scenarios/normal-gear.toml (a torque step on the command topics, and a run-up
    commanded at every 1e-4 s sample) and phasing-acceptance.toml (five speeds, 1.2 s each) on
    the node: the core's verdicts, sample for sample the core's DTE, mesh force and contact
    state (the node's DTE classified as the core does)."""
    v = compare_targets(tmp_path / "normal", EXAMPLES / "normal-gear.toml")
    assert len(v) == 2 and all(p for p, _ in v.values())
    v = compare_targets(tmp_path / "phasing", EXAMPLES / "phasing-acceptance.toml", "--jobs", "2")
    assert len(v) == 5 and all(p for p, _ in v.values())


def test_a_case_the_node_refuses_is_an_error_and_the_run_goes_on(tmp_path):
    """A sample interval the node cannot publish at (2 s: under its 1 Hz least rate) makes that
    case's node exit at start: the case is an error naming it; the next case passes (exit 1)."""
    sc = tmp_path / "s.toml"
    sc.write_text('''
[[case]]
name = "too slow for the node"
duration_s = 4.0
step_s = 2.0
assert = [{ signal = "dte", stat = "no_divergence", min = 1.0 }]

[[case]]
name = "fine"
duration_s = 0.01
record = ["dte", "contact_state"]
input = [{ signal = "input_speed", kind = "hold", value = 100.0 }]
assert = [{ signal = "dte", stat = "no_divergence", min = 1.0 }]
''')
    report = tmp_path / "r.xml"
    r = run(sc, "--target", f"ros:{NODE}", "--junit", report)
    assert r.returncode == 1, r.stdout + r.stderr
    v = outcomes(report)
    assert v["fine"][0], v
    passed, results = v["too slow for the node"]
    assert not passed and "exited at start" in dict(results)["Error"], results


def test_what_the_node_does_not_have_exits_2(tmp_path):
    """Signals the node does not publish, a train model (its per-mesh topics are not a pair's),
    a node that is not there and a DDS domain out of range: usage errors (exit 2) before
    anything runs."""
    for text, where in [
        ('[[case]]\nname = "a"\nduration_s = 0.01\nrecord = ["mesh_stiffness"]\n',
         ':4: case[1].record[1]: unknown signal "mesh_stiffness"; gear_pair_node has dte, mesh_force, contact_state'),
    ]:
        sc = tmp_path / "s.toml"
        sc.write_text(text)
        r = run(sc, "--target", f"ros:{NODE}")
        assert r.returncode == 2 and f"{sc}{where}" in r.stderr, r.stderr
    r = run(EXAMPLES / "two-stage-train.toml", "--target", f"ros:{NODE}")
    assert r.returncode == 2 and "unknown signal" in r.stderr, r.stderr
    r = run(EXAMPLES / "normal-gear.toml", "--target", f"ros:{tmp_path / 'no_node'}")
    assert r.returncode == 2 and "is not a file" in r.stderr, r.stderr
    bad_domain = subprocess.run([CLI, "scenario", "run", str(EXAMPLES / "normal-gear.toml"), "--target",
                                 f"ros:{NODE}", "--quiet"], capture_output=True, text=True, timeout=60,
                                env=dict(os.environ, ROS_DOMAIN_ID="999"))
    assert bad_domain.returncode == 2 and 'ROS_DOMAIN_ID = "999"' in bad_domain.stderr, bad_domain.stderr
