"""`gearphase scenario run` as CI systems see it: exit status, summary, per-case files, and the
JUnit XML report read by an independent JUnit parser (PyPI junitparser)."""
import os
import subprocess
from pathlib import Path

import pytest
from junitparser import Error, Failure, JUnitXml

CLI = os.environ.get("GEARPHASE_BIN", "target/debug/gearphase")
EXAMPLES = Path("examples/scenarios")


def run(*args):
    return subprocess.run([CLI, "scenario", "run", *map(str, args), "--quiet"], capture_output=True, text=True,
                          timeout=600)


def test_acceptance_scenario_passes_with_a_junit_report(tmp_path):
    """The shipped phasing-gear acceptance scenario passes; the report has one testsuite for the
    file, one testcase per case with its time, no failures, and the target as a property; each
    case left its CSV and plot."""
    report = tmp_path / "report.xml"
    r = run(EXAMPLES / "phasing-acceptance.toml", "--junit", report, "--out", tmp_path / "out")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "5 cases: 5 passed, 0 failed" in r.stdout
    xml = JUnitXml.fromfile(str(report))
    suites = list(xml)
    assert len(suites) == 1
    s = suites[0]
    assert s.name == "phasing-acceptance" and s.tests == 5 and s.failures == 0 and s.errors == 0
    cases = list(s)
    assert [c.name for c in cases] == [f"phasing {rpm} rpm" for rpm in (1000, 2000, 3000, 4000, 5000)]
    assert all(c.is_passed and c.time > 0 for c in cases)
    props = {p.name: p.value for p in s.properties()}
    assert props["target"] == "core"
    for rpm in (1000, 5000):
        stem = tmp_path / "out" / f"phasing_{rpm}_rpm"
        assert stem.with_suffix(".csv").read_text().startswith("time,dte,contact_state,input_speed")
        assert stem.with_suffix(".png").stat().st_size > 1000 and stem.with_suffix(".svg").exists()


def test_failures_and_errors_are_reported_with_measured_and_expected(tmp_path):
    """A wrong expectation fails (exit 1) with measured against expected and the file and line
    in the failure; a run that diverges is an error of its case; the other cases still run."""
    sc = tmp_path / "bad.toml"
    sc.write_text('''
[[case]]
name = "wrong expectation"
duration_s = 0.01
assert = [{ signal = "dte", stat = "mean", expected = 1.0, tolerance = 1e-9 }]

[[case]]
name = "diverges"
duration_s = 200.0
step_s = 1e-3
set = { "gear.backlash_m" = 0.0, "mesh.damping_ratio" = 0.0 }
input = [{ signal = "input_speed", kind = "hold", value = 341.4 }]
assert = [{ signal = "dte", stat = "no_divergence", min = 1.0 }]

[[case]]
name = "fine"
duration_s = 0.01
assert = [{ signal = "dte", stat = "max", max = 1.0 }]
''')
    report = tmp_path / "r.xml"
    r = run(sc, "--junit", report)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "2 of 3 cases failed" in r.stderr
    s = list(JUnitXml.fromfile(str(report)))[0]
    assert (s.tests, s.failures, s.errors) == (3, 1, 1)
    by = {c.name: c for c in s}
    (f,) = by["wrong expectation"].result
    assert isinstance(f, Failure) and "measured" in f.message and "expected 1e0" in f.message
    assert f"{sc}:5" in f.text
    (e,) = by["diverges"].result
    assert isinstance(e, Error) and "diverged" in e.message
    assert by["fine"].is_passed


@pytest.mark.parametrize("text,where", [
    ('[[case]]\nname = "a"\nduration_s = 1.0\nrecord = ["dtee"]\n', ":4: case[1].record[1]: unknown signal"),
    ('[[case]]\nname = "a"\nduration_s = 1.0\nassert = [{ signal = "dte", stat = "mean", window = [0.5, 2.0], max = 1.0 }]\n',
     ":4: case[1].assert[1].window"),
    ('[[case]]\nname = "a"\nduration_s = 1.0\nassert = [{ signal = "dte", stat = "mean", expected = 1.0, tolerance = -1.0 }]\n',
     ":4: case[1].assert[1].tolerance"),
])
def test_bad_scenarios_exit_2_naming_file_line_and_field(tmp_path, text, where):
    sc = tmp_path / "s.toml"
    sc.write_text(text)
    report = tmp_path / "r.xml"
    r = run(sc, "--junit", report)
    assert r.returncode == 2 and f"{sc}{where}" in r.stderr, r.stderr
    assert not report.exists(), "nothing runs before the scenario is valid"


def test_cross_check_package_and_reference_tube(tmp_path):
    """`--cross-check DIR` writes CASE_ref.csv, CASE_in.csv and CASE_ref.opt as the FMI
    cross-check rules name them, and fmpy's cross-check readers take them. A scenario then
    judges runs against that reference: the same case is inside a 1e-12 tube, one with more
    damping leaves it. (fmpy's own comparison resamples the reference to 1000 points, too few
    for vibration at the mesh frequency: the reference against itself fails there.)"""
    from fmpy.util import read_csv, read_ref_opt_file

    cc = tmp_path / "xc"
    r = run(EXAMPLES / "normal-gear.toml", "--cross-check", cc)
    assert r.returncode == 0, r.stdout + r.stderr
    stem = cc / "torque_step_at_3000_rpm"
    opt = read_ref_opt_file(str(stem) + "_ref.opt")
    assert (opt["StartTime"], opt["StopTime"], opt["StepSize"]) == (0.0, 0.6, 1e-5)
    ref = read_csv(str(stem) + "_ref.csv")
    assert ref.dtype.names == ("time", "dte", "mesh_force")
    inp = read_csv(str(stem) + "_in.csv")
    assert inp.dtype.names == ("time", "input_speed", "input_torque", "load_torque")
    assert inp["input_torque"][0] == 150.0 and inp["input_torque"][-1] == 300.0

    body = '''
[[case]]
name = "{name}"
duration_s = 0.6
set = {{ "mesh.damping_ratio" = {zeta} }}
input = [
  {{ signal = "input_speed", kind = "hold", value = 314.159265 }},
  {{ signal = "input_torque", kind = "step", t_s = 0.3, before = 150.0, after = 300.0 }},
  {{ signal = "load_torque", kind = "step", t_s = 0.3, before = 150.0, after = 300.0 }},
]
assert = [{{ signal = "dte", stat = "reference", file = "{ref}", tolerance = 1e-18, rel_tolerance = 1e-12 }}]
'''
    sc = tmp_path / "against_ref.toml"
    sc.write_text(body.format(name="same", zeta=0.07, ref=str(stem) + "_ref.csv")
                  + body.format(name="more damping", zeta=0.1, ref=str(stem) + "_ref.csv"))
    report = tmp_path / "r.xml"
    r = run(sc, "--junit", report)
    assert r.returncode == 1, r.stdout + r.stderr
    by = {c.name: c for c in list(JUnitXml.fromfile(str(report)))[0]}
    assert by["same"].is_passed
    (f,) = by["more damping"].result
    assert "dte reference" in f.message and "inside the reference's tube" in f.message


def test_run_up_rates_jump_where_the_sweep_does(tmp_path):
    """examples/scenarios/runup-rates.toml: run-ups at 100 to 3000 rpm/s jump onto the primary
    resonance within a block of where the 10-rpm up sweep does (2660-2670 rpm)."""
    out = tmp_path / "runs"
    r = run(EXAMPLES / "runup-rates.toml", "--out", out)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "4 cases: 4 passed" in r.stdout
    # The order track: speeds rising from 2400 to 3000 rpm, order 1 dominating the AC RMS.
    rows = (out / "run-up_100_rpm_per_s_orders.csv").read_text().splitlines()
    assert rows[0] == "rpm,dte_ac_rms_m,order_0.5_m,order_1_m,order_2_m,order_3_m"
    vals = [[float(v) for v in line.split(",")] for line in rows[1:]]
    assert 2400 <= vals[0][0] < vals[-1][0] <= 3000
    assert all(v[3] > v[4] for v in vals if v[0] > 2700), "order 1 above order 2 on the resonance branch"


def test_every_shipped_scenario_is_valid():
    for f in sorted(EXAMPLES.glob("*.toml")):
        out = subprocess.run([CLI, "scenario", "check", str(f)], capture_output=True, text=True)
        assert out.returncode == 0 and "valid" in out.stdout, (f, out.stderr)
