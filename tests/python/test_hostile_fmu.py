"""`gearphase scenario run --target fmu:` against FMUs that misbehave as untrusted code may: a
crash (SIGSEGV, abort, a stack overflow) in fmi2DoStep or fmi2FreeInstance, exit(0) in the
middle of a step, a step that never returns, NaN outputs, and model descriptions built to
exhaust the parser. Each misbehaviour is its own case's error; the other cases are judged, the
JUnit report (read by junitparser) and the summary are written, the exit status is 1, and no
unpacked FMU is left behind."""
import os
import subprocess
import textwrap
import zipfile
from pathlib import Path

import pytest
from junitparser import Error, Failure, JUnitXml

CLI = os.environ.get("GEARPHASE_BIN", "target/debug/gearphase")

# A one-state FMU whose parameter `mode` picks how it misbehaves (0: not at all). Its output x
# is the time; u is an input it ignores.
SOURCE = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
typedef struct { double t, mode, u; } M;
static int deep(int n) { volatile char pad[4096]; pad[0] = (char)n; return deep(n + 1) + pad[0]; }
void *fmi2Instantiate(const char *n, int k, const char *g, const char *r, const void *f, int v, int l) {
    return calloc(1, sizeof(M));
}
static void maybe(M *m, double when) {
    int mode = (int)m->mode;
    if (m->t < when) return;
    if (mode == 1) { volatile int *p = 0; *p = 1; }
    if (mode == 3) exit(0);
    if (mode == 4) for (;;) sleep(1);
    if (mode == 5) deep(0);
    if (mode == 7) abort();
    if (mode == 10) for (;;) fputs("spam spam spam\n", stderr);
}
void fmi2FreeInstance(void *c) { M *m = c; if ((int)m->mode == 2) abort(); free(c); }
int fmi2SetupExperiment(void *c, int a, double b, double t0, int d, double t1) { return 0; }
int fmi2EnterInitializationMode(void *c) { return 0; }
int fmi2ExitInitializationMode(void *c) { return 0; }
int fmi2Terminate(void *c) { return 0; }
int fmi2GetReal(void *c, const unsigned *vr, size_t n, double *v) {
    M *m = c;
    for (size_t i = 0; i < n; i++)
        v[i] = vr[i] == 0 ? ((int)m->mode == 6 && m->t > 0.005 ? NAN : m->t) : vr[i] == 1 ? m->mode : m->u;
    return 0;
}
int fmi2SetReal(void *c, const unsigned *vr, size_t n, const double *v) {
    M *m = c;
    for (size_t i = 0; i < n; i++) { if (vr[i] == 1) m->mode = v[i]; if (vr[i] == 2) m->u = v[i]; }
    return 0;
}
int fmi2GetInteger(void *c, const unsigned *vr, size_t n, int *v) { return 0; }
int fmi2SetInteger(void *c, const unsigned *vr, size_t n, const int *v) { return 0; }
int fmi2GetBoolean(void *c, const unsigned *vr, size_t n, int *v) { return 0; }
int fmi2SetBoolean(void *c, const unsigned *vr, size_t n, const int *v) { return 0; }
int fmi2SetString(void *c, const unsigned *vr, size_t n, const char **v) { return 0; }
int fmi2DoStep(void *c, double t, double h, int x) {
    M *m = c; maybe(m, 0.01);
    if ((int)m->mode == 8 && t >= 0.01) { m->mode = 9; return 4; }
    m->t = t + h; return 0;
}
"""

DESCRIPTION = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Hostile" guid="{hostile}">
  <CoSimulation modelIdentifier="Hostile"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="1" causality="parameter" variability="fixed"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="2" causality="input"><Real start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/></Outputs></ModelStructure>
</fmiModelDescription>
"""

CASES = [
    ("healthy", 0, "x", "max", "max = 1.0"),
    ("segfault in fmi2DoStep", 1, "x", "max", "max = 1.0"),
    ("abort in fmi2FreeInstance", 2, "x", "max", "max = 1.0"),
    ("exit(0) in fmi2DoStep", 3, "x", "max", "max = 1.0"),
    ("fmi2DoStep never returns", 4, "x", "max", "max = 1.0"),
    ("stack overflow in fmi2DoStep", 5, "x", "max", "max = 1.0"),
    ("NaN output", 6, "x", "max", "max = 1.0"),
    ("abort in fmi2DoStep", 7, "x", "max", "max = 1.0"),
    ("fmi2Fatal from fmi2DoStep", 8, "x", "max", "max = 1.0"),
    ("-healthy again", 0, "x", "max", "max = 1.0"),
]


@pytest.fixture(scope="module")
def hostile_fmu(tmp_path_factory):
    d = tmp_path_factory.mktemp("hostile")
    (d / "hostile.c").write_text(SOURCE)
    so = d / "Hostile.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O0", "-o", str(so), str(d / "hostile.c"), "-lm"], check=True)
    fmu = d / "Hostile.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", DESCRIPTION)
        z.write(so, "binaries/linux64/Hostile.so")
    return fmu


def scenario(path, cases):
    text = ""
    for name, mode, signal, stat, bound in cases:
        text += textwrap.dedent(f"""
            [[case]]
            name = "{name}"
            duration_s = 0.02
            step_s = 0.001
            set = {{ mode = {mode} }}
            record = ["{signal}"]
            assert = [{{ signal = "{signal}", stat = "{stat}", {bound} }}]
            """)
    path.write_text(text)
    return path


def gearphase_temps():
    return {p.name for p in Path(os.environ.get("TMPDIR", "/tmp")).glob("gearphase-*")}


def test_misbehaving_fmus_are_their_cases_errors_and_the_report_is_written(tmp_path, hostile_fmu):
    sc = scenario(tmp_path / "hostile.toml", CASES)
    report = tmp_path / "report.xml"
    before = gearphase_temps()
    r = subprocess.run([CLI, "scenario", "run", str(sc), "--target", f"fmu:{hostile_fmu}", "--junit", str(report),
                        "--out", str(tmp_path / "out"), "--call-timeout", "2", "--jobs", "2", "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, (r.returncode, r.stdout, r.stderr)
    assert "10 cases: 2 passed, 8 failed" in r.stdout, r.stdout
    suite = next(iter(JUnitXml.fromfile(str(report))))
    got = {}
    for case in suite:
        kinds = [(type(x).__name__, x.message) for x in case.result]
        got[case.name] = kinds
    assert got["healthy"] == [] and got["-healthy again"] == [], got
    expect = {
        "segfault in fmi2DoStep": "killed by SIGSEGV",
        "abort in fmi2FreeInstance": "after the case ran, in fmi2Terminate or fmi2FreeInstance",
        "exit(0) in fmi2DoStep": "exited with status 0 before the case was judged",
        "fmi2DoStep never returns": "fmi2DoStep at t = 0.01 s did not return within",
        "stack overflow in fmi2DoStep": "killed by SIG",
        "abort in fmi2DoStep": "killed by SIGABRT",
        # FMI 2.0: after fmi2Fatal every instance of the library is corrupt. That case's
        # process ends with it; the next case loads the library afresh in its own.
        "fmi2Fatal from fmi2DoStep": "returned fmi2Fatal",
    }
    for name, why in expect.items():
        (kind, message), = got[name]
        assert kind == "Error" and why in message, (name, got[name])
    # NaN is a failure of its assertion, naming the first non-finite sample.
    (kind, message), = got["NaN output"]
    assert kind == "Failure" and "non-finite sample (NaN) at t = 0.006 s" in message, got["NaN output"]
    assert (tmp_path / "out" / "healthy.csv").exists()
    assert gearphase_temps() <= before, gearphase_temps() - before


def test_a_case_over_its_time_limit_is_killed(tmp_path, hostile_fmu):
    """The per-case limit holds even when each call is within the per-call one."""
    sc = scenario(tmp_path / "slow.toml", [("fmi2DoStep never returns", 4, "x", "max", "max = 1.0"),
                                           ("healthy", 0, "x", "max", "max = 1.0")])
    report = tmp_path / "slow.xml"
    r = subprocess.run([CLI, "scenario", "run", str(sc), "--target", f"fmu:{hostile_fmu}", "--junit", str(report),
                        "--call-timeout", "100", "--case-timeout", "1.5", "--quiet"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1, r.stderr
    suite = next(iter(JUnitXml.fromfile(str(report))))
    msgs = {c.name: [x.message for x in c.result] for c in suite}
    assert msgs["healthy"] == [] and "per-case limit" in msgs["fmi2DoStep never returns"][0], msgs
    for bad in ("0", "-1", "nan", "1e9", "x"):
        r = subprocess.run([CLI, "scenario", "run", str(sc), "--target", f"fmu:{hostile_fmu}", f"--case-timeout={bad}"],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and "--case-timeout" in r.stderr, (bad, r.stderr)


@pytest.mark.parametrize("description, why", [
    ("<a>" * 20000 + "</a>" * 20000, "nested deeper than 64 levels"),
    ('<fmiModelDescription fmiVersion="2.0" x="/>' + "<a x='/>'>" * 20000, "nested deeper than 64 levels"),
    (DESCRIPTION.replace('name="u"', 'name="x"'), 'two variables are named "x"'),
    (DESCRIPTION.replace('name="u" valueReference="2"', 'name="u" valueReference="0"'),
     "share valueReference 0: an input has no alias"),
])
def test_hostile_model_descriptions_are_refused_before_anything_runs(tmp_path, hostile_fmu, description, why):
    fmu = tmp_path / "bad.fmu"
    with zipfile.ZipFile(hostile_fmu) as src, zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", description)
        z.writestr("binaries/linux64/Hostile.so", src.read("binaries/linux64/Hostile.so"))
    sc = scenario(tmp_path / "s.toml", CASES[:1])
    for action in ("check", "run"):
        r = subprocess.run([CLI, "scenario", action, str(sc), "--target", f"fmu:{fmu}"],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and why in r.stderr, (action, r.returncode, r.stderr[-500:])


def test_a_huge_model_description_is_refused_unread(tmp_path, hostile_fmu):
    fmu = tmp_path / "huge.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", DESCRIPTION + " " * (65 << 20))
    sc = scenario(tmp_path / "s.toml", CASES[:1])
    r = subprocess.run(["/usr/bin/time", "-f", "%M", CLI, "scenario", "check", str(sc), "--target", f"fmu:{fmu}"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "more than 64 MiB" in r.stderr, r.stderr
    peak_kib = int(r.stderr.strip().splitlines()[-1])
    assert peak_kib < 200 * 1024, peak_kib


@pytest.mark.parametrize("change, why", [
    (lambda c: c.replace("int fmi2DoStep(", "int notDoStep("), "fmi2DoStep"),
    (lambda c: c + "\n__attribute__((constructor)) static void bye(void) { exit(0); }\n",
     "loading its binary, the process exited with status 0"),
    (lambda c: c + "\n__attribute__((constructor)) static void boom(void) { abort(); }\n",
     "loading its binary, the process was killed by SIGABRT"),
])
def test_an_fmu_whose_binary_does_not_load_is_a_bad_target(tmp_path, change, why):
    """The binary is loaded in a worker before any case (the runner never loads it): one
    that lacks a function, or whose initialisers exit or crash, is a usage error (exit 2)
    naming --target and why, for `check` and `run` alike."""
    (tmp_path / "h.c").write_text(change(SOURCE))
    so = tmp_path / "Hostile.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-o", str(so), str(tmp_path / "h.c"), "-lm"], check=True)
    fmu = tmp_path / "Bad.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", DESCRIPTION)
        z.write(so, "binaries/linux64/Hostile.so")
    sc = scenario(tmp_path / "s.toml", CASES[:1])
    for action in ("check", "run"):
        r = subprocess.run([CLI, "scenario", action, str(sc), "--target", f"fmu:{fmu}"],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and "--target" in r.stderr and why in r.stderr, (action, r.stderr)


def test_bad_outputs_are_found_before_any_case_runs(tmp_path, hostile_fmu):
    """A --out or --cross-check that is a file, or a --junit that is a directory, is a usage
    error (exit 2) before any case runs: the case here would hang in fmi2DoStep until its
    per-call limit and then fail (exit 1)."""
    sc = scenario(tmp_path / "s.toml", [("fmi2DoStep never returns", 4, "x", "max", "max = 1.0")])
    (tmp_path / "file").write_text("x")
    for flag, value in [("--out", tmp_path / "file"), ("--cross-check", tmp_path / "file"),
                        ("--junit", tmp_path)]:
        r = subprocess.run([CLI, "scenario", "run", str(sc), "--target", f"fmu:{hostile_fmu}",
                            "--call-timeout", "20", flag, str(value), "--quiet"],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and flag in r.stderr, (flag, r.returncode, r.stderr)


def test_memory_does_not_grow_with_the_case_count(tmp_path):
    """Each case's samples are dropped when it ends (its files written): six cases of 1e5
    samples peak no higher than one by more than half of one case's share (holding every case
    until the end, as before, took about six times one case's samples)."""
    def peak_kib(n):
        sc = tmp_path / f"m{n}.toml"
        sc.write_text("".join(textwrap.dedent(f"""
            [[case]]
            name = "c{i}"
            duration_s = 1.0
            record = ["dte", "dte_velocity", "mesh_force", "mesh_stiffness"]
            input = [{{ signal = "input_speed", kind = "hold", value = 300.0 }}]
            assert = [{{ signal = "dte", stat = "no_divergence", min = 1.0 }}]
            """) for i in range(n)))
        r = subprocess.run(["/usr/bin/time", "-f", "%M", CLI, "scenario", "run", str(sc), "--jobs", "1",
                            "--quiet"], capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
        return int(r.stderr.strip().splitlines()[-1])

    one, six = peak_kib(1), peak_kib(6)
    # One case of 1e5 samples and six columns holds some 10 MB: six held at once would add
    # 50 MB more.
    assert six - one < 15 * 1024, (one, six)


def test_an_fmu_that_prints_without_end_fills_nothing(tmp_path, hostile_fmu):
    """Its output is read from a pipe and only the last few hundred bytes kept: a step that
    prints forever ends at its per-call limit, the error quotes the end of the output, and
    the runner's memory stays flat (no log file grows on disk)."""
    sc = scenario(tmp_path / "s.toml", [("chatty", 10, "x", "max", "max = 1.0")])
    report = tmp_path / "r.xml"
    r = subprocess.run(["/usr/bin/time", "-f", "%M", CLI, "scenario", "run", str(sc), "--target",
                        f"fmu:{hostile_fmu}", "--call-timeout", "2", "--junit", str(report), "--quiet"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1, r.stderr
    (case,) = next(iter(JUnitXml.fromfile(str(report))))
    (err,) = case.result
    assert "did not return within" in err.message and "its last output: ...spam spam" in err.message
    assert len(err.message) < 1500, len(err.message)
    assert int(r.stderr.strip().splitlines()[-1]) < 100 * 1024
