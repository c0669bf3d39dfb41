"""`gearphase scenario run` as CI systems see it: exit status, summary, per-case files, and the
JUnit XML report read by an independent JUnit parser (PyPI junitparser)."""
import os
import sys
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
    resonance within a block of where the 10-rpm up sweep does (2660-2670 rpm), and coast-downs
    at 100 to 1000 rpm/s drop off it within a block of where the down sweep does (1480-1490
    rpm); a coast-down's order track has falling speeds."""
    out = tmp_path / "runs"
    r = run(EXAMPLES / "runup-rates.toml", "--out", out)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "7 cases: 7 passed" in r.stdout
    # The order track: speeds rising from 2400 to 3000 rpm, order 1 dominating the AC RMS.
    rows = (out / "run-up_100_rpm_per_s_orders.csv").read_text().splitlines()
    assert rows[0] == "rpm,dte_ac_rms_m,order_0.5_m,order_1_m,order_2_m,order_3_m"
    vals = [[float(v) for v in line.split(",")] for line in rows[1:]]
    assert 2400 <= vals[0][0] < vals[-1][0] <= 3000
    assert all(v[3] > v[4] for v in vals if v[0] > 2700), "order 1 above order 2 on the resonance branch"
    down = [float(line.split(",")[0]) for line in (out / "coast-down_300_rpm_per_s_orders.csv").read_text().splitlines()[1:]]
    assert down[0] > 2900 and down[-1] < 1300 and all(b <= a + 1e-9 for a, b in zip(down, down[1:]))
    assert (out / "coast-down_300_rpm_per_s_waterfall.png").stat().st_size > 1000


def test_every_shipped_scenario_is_valid():
    for f in sorted(EXAMPLES.glob("*.toml")):
        out = subprocess.run([CLI, "scenario", "check", str(f)], capture_output=True, text=True)
        assert out.returncode == 0 and "valid" in out.stdout, (f, out.stderr)


# --- The FMU target (`--target fmu:PATH.fmu`, gearphase-master) -------------------------------

GEARPAIR = Path(os.environ.get("GEARPAIR_FMU", "target/fmu/GearPair.fmu"))
GEARTRAIN = GEARPAIR.with_name("GearTrain.fmu")


def columns(path):
    """A per-case CSV as {column: numpy array}."""
    import numpy as np
    names = path.read_text().split("\n", 1)[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {n: data[:, i] for i, n in enumerate(names)}


def outcomes(report):
    """{case name: (passed, [(kind, message)])} from a JUnit report."""
    s = list(JUnitXml.fromfile(str(report)))[0]
    return {c.name: (c.is_passed, [(type(x).__name__, x.message) for x in c.result]) for c in s}


@pytest.mark.parametrize("name,fmu", [
    ("phasing-acceptance", GEARPAIR),
    ("normal-gear", GEARPAIR),
    ("runup-rates", GEARPAIR),
    ("two-stage-train", GEARTRAIN),
])
def test_fmu_target_gives_the_cores_verdicts_and_numbers(tmp_path, name, fmu):
    """Reference: the core target, the same model and steps in process. On GearPair.fmu (and
    GearTrain.fmu for the train scenario, packaged from the same train file) every case has the
    core's verdict and every recorded sample agrees within 1e-12 of its column's largest
    magnitude (the FMU runs the same core: they are equal in practice)."""
    runs = {}
    for target in ("core", f"fmu:{fmu}"):
        out, report = tmp_path / target.split(":")[0], tmp_path / (target.split(":")[0] + ".xml")
        r = run(EXAMPLES / f"{name}.toml", "--target", target, "--out", out, "--junit", report)
        assert r.returncode == 0, r.stdout + r.stderr
        props = {p.name: p.value for p in list(JUnitXml.fromfile(str(report)))[0].properties()}
        assert props["target"] == target
        runs[target] = (out, outcomes(report))
    (core_out, core_v), (fmu_out, fmu_v) = runs.values()
    assert core_v == fmu_v and core_v
    csvs = sorted(p.name for p in core_out.glob("*.csv") if not p.name.endswith("_orders.csv"))
    assert csvs and csvs == sorted(p.name for p in fmu_out.glob("*.csv") if not p.name.endswith("_orders.csv"))
    for f in csvs:
        a, b = columns(core_out / f), columns(fmu_out / f)
        assert a.keys() == b.keys() and len(a["time"]) == len(b["time"]) > 1
        for col in a:
            scale = max(float(abs(a[col]).max()), 1e-300)
            worst = float(abs(a[col] - b[col]).max())
            assert worst <= 1e-12 * scale, (f, col, worst, scale)


SPRING = '''
from pythonfmu import Fmi2Causality, Fmi2Variability, Fmi2Slave, Real


class Spring(Fmi2Slave):
    """A torsional spring-damper J x'' = T - k x - c x' by semi-implicit Euler. It refuses
    (do_step returns False) a step that ends after fail_after_s."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k, self.c, self.j, self.fail_after_s = 100.0, 1.0, 0.01, 1e9
        self.torque, self.angle, self.speed = 0.0, 0.0, 0.0
        for n in ("k", "c", "j", "fail_after_s"):
            self.register_variable(Real(n, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("torque", causality=Fmi2Causality.input))
        self.register_variable(Real("angle", causality=Fmi2Causality.output))
        self.register_variable(Real("speed", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if current_time + step_size > self.fail_after_s:
            return False
        self.speed += (self.torque - self.k * self.angle - self.c * self.speed) / self.j * step_size
        self.angle += self.speed * step_size
        return True
'''

SPRING_SCENARIO = '''
[[case]]
name = "torque step"
duration_s = 2.0
step_s = 1e-3
record = ["angle", "speed"]
input = [{ signal = "torque", kind = "step", t_s = 0.1, before = 0.0, after = 5.0 }]
assert = [
  { signal = "angle", stat = "mean", window = [1.5, 2.0], expected = 0.05, rel_tolerance = 1e-6 },
  { signal = "angle", stat = "settling_time", band = [0.049, 0.051], max = 1.5 },
]

[[case]]
name = "refused step"
duration_s = 1.0
step_s = 1e-3
set = { fail_after_s = 0.5 }
input = [{ signal = "torque", kind = "hold", value = 1.0 }]
assert = [{ signal = "angle", stat = "no_divergence", min = 1.0 }]

[[case]]
name = "stiffer"
duration_s = 1.0
step_s = 1e-3
set = { k = 1000 }
input = [{ signal = "torque", kind = "hold", value = 5.0 }]
assert = [{ signal = "angle", stat = "mean", window = [0.8, 1.0], expected = 0.005, rel_tolerance = 1e-6 }]
'''


@pytest.fixture(scope="module")
def spring_fmu(tmp_path_factory):
    """Spring.fmu built by PyPI's pythonfmu (another tool's FMU: a C++ wrapper around an
    embedded Python interpreter), and the environment its binary needs in a process that is
    not Python: libpython preloaded (the binary leaves the Python C API to the host), and the
    interpreter's home."""
    import sysconfig
    d = tmp_path_factory.mktemp("pythonfmu")
    (d / "Spring.py").write_text(SPRING)
    build = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(d / "Spring.py"), "-d", str(d)],
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    lib = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    assert lib.exists(), f"{lib}: the test interpreter needs a shared libpython"
    env = dict(os.environ, LD_PRELOAD=str(lib), PYTHONHOME=sys.base_prefix)
    return d / "Spring.fmu", env


def test_fmu_target_runs_another_tools_fmu_and_reports_its_refusal(tmp_path, spring_fmu):
    """A pythonfmu FMU: closed forms (static angle T/k: 0.05 rad, then 0.005 rad with k =
    1000, to 1e-6) pass; the case whose FMU refuses fmi2DoStep at 0.5 s is an error naming
    the call and its status, and the other cases still run (exit 1)."""
    fmu, env = spring_fmu
    sc = tmp_path / "spring.toml"
    sc.write_text(SPRING_SCENARIO)
    report = tmp_path / "r.xml"
    r = subprocess.run([CLI, "scenario", "run", str(sc), "--target", f"fmu:{fmu}", "--junit", str(report),
                        "--out", str(tmp_path / "out"), "--quiet"], capture_output=True, text=True, env=env,
                       timeout=600)
    assert r.returncode == 1, r.stdout + r.stderr
    v = outcomes(report)
    assert v["torque step"][0] and v["stiffer"][0], v
    passed, results = v["refused step"]
    assert not passed
    kinds = dict(results)
    assert "fmi2DoStep" in kinds["Error"] and "fmi2Discard" in kinds["Error"], results
    angle = columns(tmp_path / "out" / "stiffer.csv")["angle"]
    assert abs(angle[-1] - 0.005) < 1e-6


def zip_with(path, members):
    import zipfile
    with zipfile.ZipFile(path, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)


def test_bad_fmu_targets_exit_2_before_anything_runs(tmp_path, spring_fmu):
    """Every unusable target or mismatch is a usage error (exit 2) naming what is wrong: a
    missing file, a file that is not a zip, FMI 3.0, Model Exchange only, an entry leaving the
    archive, no Linux binary; then, on a good FMU, a signal, an input or a parameter it does not
    have, and a setting of the wrong type (file:line: field)."""
    import zipfile
    fmu, env = spring_fmu
    md = zipfile.ZipFile(fmu).read("modelDescription.xml").decode()
    sc = tmp_path / "spring.toml"
    sc.write_text(SPRING_SCENARIO)
    (tmp_path / "junk.fmu").write_text("not a zip")
    zip_with(tmp_path / "fmi3.fmu", {"modelDescription.xml": md.replace('fmiVersion="2.0"', 'fmiVersion="3.0"')})
    zip_with(tmp_path / "me.fmu", {"modelDescription.xml": md.replace("CoSimulation", "ModelExchange")})
    zip_with(tmp_path / "slip.fmu", {"modelDescription.xml": md, "../../evil.txt": "x"})
    zip_with(tmp_path / "nobin.fmu", {"modelDescription.xml": md})
    cases = [
        (tmp_path / "missing.fmu", "No such file"),
        (tmp_path / "junk.fmu", "not a zip archive"),
        (tmp_path / "fmi3.fmu", 'fmiVersion "3.0"'),
        (tmp_path / "me.fmu", "no <CoSimulation> element"),
        (tmp_path / "slip.fmu", "leaves the archive's directory"),
        (tmp_path / "nobin.fmu", "binaries/linux64/Spring.so: not in the archive"),
    ]
    for path, why in cases:
        r = subprocess.run([CLI, "scenario", "run", str(sc), "--target", f"fmu:{path}", "--quiet"],
                           capture_output=True, text=True, env=env, timeout=120)
        assert r.returncode == 2 and why in r.stderr and "--target" in r.stderr, (path, r.stderr)
    assert not (tmp_path.parent / "evil.txt").exists() and not Path("/tmp/evil.txt").exists()
    for old, new, where in [
        ('record = ["angle", "speed"]', 'record = ["angle", "dte"]', ':6: case[1].record[2]: unknown signal "dte"'),
        ('signal = "torque", kind = "step"', 'signal = "angle", kind = "step"', ':7: case[1].input[1].signal: "angle" is not an input'),
        ("set = { k = 1000 }", "set = { spring_rate = 1000 }", ':25: case[3].set.spring_rate: '),
        ("set = { k = 1000 }", 'set = { k = "stiff" }', ':25: case[3].set.k: expects a number (Real), not the string "stiff"'),
    ]:
        bad = tmp_path / "bad.toml"
        bad.write_text(SPRING_SCENARIO.replace(old, new))
        report = tmp_path / "bad.xml"
        r = subprocess.run([CLI, "scenario", "run", str(bad), "--target", f"fmu:{fmu}", "--junit", str(report),
                            "--quiet"], capture_output=True, text=True, env=env, timeout=120)
        assert r.returncode == 2 and f"{bad}{where}" in r.stderr, (where, r.stderr)
        assert "spring_rate" not in new or 'has no parameter "spring_rate"; parameters: k, c, j' in r.stderr
        assert not report.exists()
    for target in ("fmu:", "gazebo", "ros:", "core:x"):
        r = run(sc, "--target", target)
        assert r.returncode == 2 and "--target" in r.stderr, r.stderr


def test_shipped_scenarios_check_against_the_fmus():
    """`scenario check --target fmu:...` validates a file against an FMU's variables."""
    for f, fmu in [("phasing-acceptance", GEARPAIR), ("two-stage-train", GEARTRAIN)]:
        out = subprocess.run([CLI, "scenario", "check", str(EXAMPLES / f"{f}.toml"), "--target", f"fmu:{fmu}"],
                             capture_output=True, text=True)
        assert out.returncode == 0 and f"valid for {fmu}" in out.stdout, out.stderr
    out = subprocess.run([CLI, "scenario", "check", str(EXAMPLES / "two-stage-train.toml"), "--target",
                          f"fmu:{GEARPAIR}"], capture_output=True, text=True)
    assert out.returncode == 2 and "unknown signal" in out.stderr
