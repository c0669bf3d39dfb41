"""GearPair.fmu and GearTrain.fmu for FMI 3.0 (target/fmu/fmi3/) under independent masters:
fmpy validates them with no problems and simulates them; fmi-sim runs them; both equal the FMI
2.0 FMUs' results at the same communication steps (the same core), and a serialized FMU state
continues bit for bit in a fresh process."""
import os
import pickle
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

FMU2 = Path(os.environ.get("GEARPAIR_FMU", "target/fmu/GearPair.fmu"))
FMU3 = FMU2.parent / "fmi3" / "GearPair.fmu"
TRAIN2 = FMU2.with_name("GearTrain.fmu")
TRAIN3 = FMU3.with_name("GearTrain.fmu")
FMI_SIM = os.environ.get("FMI_SIM")
OMEGA = 3000.0 * 2.0 * np.pi / 60.0


def test_fmpy_validates_both_fmi3_fmus_with_no_problems():
    for f in (FMU3, TRAIN3):
        assert validate_fmu(str(f)) == [], f
        md = read_model_description(str(f))
        assert md.fmiVersion == "3.0" and md.coSimulation is not None and md.modelExchange is None


def test_the_fmi3_description_has_the_fmi2_variables():
    """Reference: the FMI 2.0 description. Same names, value references, causalities (the
    coupling mode and the sub-pair count are structural parameters in FMI 3.0), start values
    and units; Reals are Float64, Integers Int32, Enumerations Enumerations of the
    same items."""
    for two, three in ((FMU2, FMU3), (TRAIN2, TRAIN3)):
        a, b = read_model_description(str(two)), read_model_description(str(three))
        va = {v.name: v for v in a.modelVariables}
        vb = {v.name: v for v in b.modelVariables}
        assert va.keys() == vb.keys()
        kinds = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Enumeration", "Boolean": "Boolean"}
        structural = {"coupling.mode", "coupling.mode_code", "mesh.sub_pair_count"}
        for n, x in va.items():
            y = vb[n]
            want = "structuralParameter" if n in structural else x.causality
            assert (x.valueReference, want) == (y.valueReference, y.causality), n
            assert kinds[x.type] == y.type, n
            assert x.start == y.start or (x.start is None and y.start is None), n
            assert (x.unit or (x.declaredType.unit if x.declaredType else None)) == \
                   (y.unit or (y.declaredType.unit if y.declaredType else None)), n
        ta = {t.name: [i.name for i in t.items] for t in a.typeDefinitions if t.type == "Enumeration"}
        tb = {t.name: [i.name for i in t.items] for t in b.typeDefinitions if t.type == "Enumeration"}
        assert ta == tb and ta


def test_only_fmi3_symbols_are_exported():
    """The FMI 3.0 library exports the standard's fmi3 functions only (no fmi2 symbol)."""
    d = extract(str(FMU3))
    so = Path(d) / "binaries" / "x86_64-linux" / "GearPair.so"
    out = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True)
    names = [line.split()[-1] for line in out.stdout.splitlines() if line.strip()]
    names = [n for n in names if not n.startswith("_")]
    assert names and all(n.startswith("fmi3") for n in names), [n for n in names if not n.startswith("fmi3")]
    for f in ("fmi3InstantiateCoSimulation", "fmi3DoStep", "fmi3SerializeFMUState", "fmi3GetInt64"):
        assert f in names


def _inputs(step_at=0.05):
    t = np.arange(0.0, 0.1 + 1e-12, 1e-4)
    sig = np.zeros(len(t), dtype=[("time", float), ("input_torque", float)])
    sig["time"], sig["input_torque"] = t, np.where(t < step_at, 150.0, 300.0)
    return sig


@pytest.mark.parametrize("gear", [1, 2])
def test_fmpy_results_equal_the_fmi2_fmu_bit_for_bit(gear):
    """fmpy at a 1e-4 s communication step, 3000 rpm, the input torque stepping at 0.05 s (an
    input set in step mode): every output of the FMI 3.0 FMU equals the FMI 2.0 FMU's."""
    kw = dict(stop_time=0.1, output_interval=1e-4, input=_inputs(),
              start_values={"input_speed": OMEGA, "mesh.gear": gear})
    outs = ["dte", "dte_velocity", "mesh_force", "mesh_stiffness", "contact_state", "omega1", "output_angle"]
    a = simulate_fmu(str(FMU2), output=outs, **kw)
    b = simulate_fmu(str(FMU3), output=outs, **kw)
    assert len(a) == len(b) == 1001
    for n in a.dtype.names:
        assert np.array_equal(a[n], b[n]), n


def test_fmpy_train_results_equal_the_fmi2_train_fmu_bit_for_bit():
    kw = dict(stop_time=0.05, output_interval=1e-4, start_values={"input_speed": OMEGA})
    outs = ["stage_1.dte", "stage_2.dte", "stage_2.mesh_force", "input_shaft.torque", "gear_2.speed"]
    a = simulate_fmu(str(TRAIN2), output=outs, **kw)
    b = simulate_fmu(str(TRAIN3), output=outs, **kw)
    for n in a.dtype.names:
        assert np.array_equal(a[n], b[n]), n


@pytest.mark.skipif(not FMI_SIM, reason="FMI_SIM not set (scripts/test.sh builds it)")
def test_fmi_sim_runs_the_fmi3_fmu_as_it_runs_the_fmi2_one(tmp_path):
    """fmi-sim (rust-fmi) on both versions at the same settings. Every output is equal bit for
    bit except the rigid-body angles (input_shaft_angle, output_angle), which integrate the
    communication step itself: fmi-sim's FMI 3.0 importer passes steps that differ from 1e-4 s
    by round-off, which these show at about 1e-14 of their value; they agree to 1e-12."""
    res = {}
    for tag, f in (("2", FMU2), ("3", FMU3)):
        out = tmp_path / f"out{tag}.csv"
        subprocess.run([FMI_SIM, "--model", str(f), "-o", str(out), "co-simulation", "-s", "0", "-f", "0.1",
                        "--step", "1e-4", "--output-interval", "1e-4", "--init-values", f"input_speed={OMEGA!r}"],
                       check=True, capture_output=True, timeout=300)
        res[tag] = np.genfromtxt(out, delimiter=",", names=True)
    a, b = res["2"], res["3"]
    assert len(a) == len(b) > 1000 and a.dtype.names == b.dtype.names
    for n in a.dtype.names:
        if n in ("input_shaft_angle", "output_angle"):
            np.testing.assert_allclose(b[n], a[n], rtol=1e-12, atol=0, err_msg=n)
        else:
            assert np.array_equal(a[n], b[n]), n


CONTINUE = r"""
import pickle, sys
from fmpy.fmi3 import FMU3Slave
unzipdir, token, blob = pickle.load(sys.stdin.buffer)
s = FMU3Slave(guid=token, unzipDirectory=unzipdir, modelIdentifier="GearPair", instanceName="fresh")
s.instantiate()
s.enterInitializationMode(startTime=0.0)
s.exitInitializationMode()
s.setFMUState(s.deserializeFMUState(blob))
t, out = 0.05, []
for _ in range(200):
    s.doStep(t, 1e-4); t += 1e-4
    out.append(s.getFloat64([10, 11, 12]))
pickle.dump(out, sys.stdout.buffer)
"""


def test_serialized_state_continues_bit_identically_in_a_fresh_process():
    md = read_model_description(str(FMU3))
    unzipdir = extract(str(FMU3))
    s = FMU3Slave(guid=md.instantiationToken, unzipDirectory=unzipdir,
                  modelIdentifier="GearPair", instanceName="g")
    s.instantiate()
    s.enterInitializationMode(startTime=0.0)
    s.setFloat64([1], [OMEGA])
    s.exitInitializationMode()
    t = 0.0
    for _ in range(500):
        s.doStep(t, 1e-4)
        t += 1e-4
    blob = s.serializeFMUState(s.getFMUState())
    here = []
    for _ in range(200):
        s.doStep(t, 1e-4)
        t += 1e-4
        here.append(s.getFloat64([10, 11, 12]))
    p = subprocess.run([sys.executable, "-c", CONTINUE], input=pickle.dumps((unzipdir, md.instantiationToken, blob)),
                       capture_output=True, timeout=120)
    assert p.returncode == 0, p.stderr.decode()
    assert pickle.loads(p.stdout) == here
    s.terminate()
    s.freeInstance()


def test_terminals_declare_the_flanges():
    """terminalsAndIcons.xml validates against the FMI 3.0 schema (fmpy's copy of
    fmi3TerminalsAndIcons.xsd) and names real variables: GearPair's input flange (input_angle,
    input_speed as signals, input_flange_torque flowing in) and output flange (output_angle,
    output_speed, load_torque flowing out); the train's input flange and gear_2's flange."""
    from lxml import etree
    import fmpy
    xsd = Path(fmpy.__file__).parent / "schema" / "fmi3" / "fmi3TerminalsAndIcons.xsd"
    schema = etree.XMLSchema(etree.parse(str(xsd)))
    expected = {
        FMU3: {"input_flange": [("input_angle", "phi", "signal"), ("input_speed", "w", "signal"),
                                ("input_flange_torque", "tau", "inflow")],
               "output_flange": [("output_angle", "phi", "signal"), ("output_speed", "w", "signal"),
                                 ("load_torque", "tau", "outflow")]},
        TRAIN3: {"input_flange": [("input_angle", "phi", "signal"), ("input_speed", "w", "signal"),
                                  ("input_flange_torque", "tau", "inflow")],
                 "gear_2": [("gear_2.angle", "phi", "signal"), ("gear_2.speed", "w", "signal"),
                            ("gear_2.torque", "tau", "inflow")]},
    }
    for f, want in expected.items():
        doc = etree.fromstring(zipfile.ZipFile(f).read("terminalsAndIcons/terminalsAndIcons.xml"))
        assert schema.validate(doc), schema.error_log
        names = {v.name for v in read_model_description(str(f)).modelVariables}
        got = {}
        for t in doc.iter("Terminal"):
            assert t.get("matchingRule") == "plug"
            assert t.get("terminalKind").startswith("org.modelica.Mechanics.Rotational.Interfaces.Flange_")
            got[t.get("name")] = [(m.get("variableName"), m.get("memberName"), m.get("variableKind"))
                                  for m in t.iter("TerminalMemberVariable")]
        assert got == want, f
        assert all(m[0] in names for ms in got.values() for m in ms)


def test_fmpy_with_early_return_gets_a_row_at_every_contact_event():
    """fmpy's FMI 3.0 master with earlyReturnAllowed, the normal gear at 3000 rpm from rest with
    the exact solver (contact lost and regained): the FMU returns early at each contact event,
    fmpy records a row there and resumes. Closed form: at those rows |DTE| is the half
    backlash b to 1e-12 of b. At the 1e-4 s grid the run agrees with the one without early
    return to 1e-9 of b (the pieces are split at other instants: round-off)."""
    kw = dict(stop_time=0.02, output_interval=1e-4, output=["dte"],
              start_values={"input_speed": OMEGA, "solver.method": 3})
    a = simulate_fmu(str(FMU3), early_return_allowed=True, **kw)
    b_run = simulate_fmu(str(FMU3), **kw)
    md = read_model_description(str(FMU3))
    b = float(next(v.start for v in md.modelVariables if v.name == "gear.backlash_m")) / 2
    on_grid = np.isclose(a["time"] / 1e-4, np.round(a["time"] / 1e-4), rtol=0, atol=1e-6)
    events = a[~on_grid]
    assert len(events) > 30, len(events)
    np.testing.assert_allclose(np.abs(events["dte"]), b, rtol=1e-12, atol=0)
    grid = a[on_grid]
    assert len(grid) == len(b_run)
    np.testing.assert_allclose(grid["dte"], b_run["dte"], rtol=0, atol=1e-9 * b)


def test_structural_parameters_through_fmpy():
    """coupling.mode is a structural parameter in FMI 3.0 (fmpy sets it in the instantiated
    state, as it may). Torque-driven coupling (input and load torques in, angles and speeds out) equals the FMI
    2.0 FMU's bit for bit."""
    md = read_model_description(str(FMU3))
    v = next(v for v in md.modelVariables if v.name == "coupling.mode")
    assert v.causality == "structuralParameter"
    kw = dict(stop_time=0.02, output_interval=1e-4, output=["dte", "output_speed"],
              start_values={"input_speed": OMEGA, "coupling.mode": 3})
    a = simulate_fmu(str(FMU2), **kw)
    b = simulate_fmu(str(FMU3), **kw)
    for n in a.dtype.names:
        assert np.array_equal(a[n], b[n]), n


@pytest.mark.skipif(not FMI_SIM, reason="FMI_SIM not set (scripts/test.sh builds it)")
def test_fmi_sim_sets_a_structural_parameter(tmp_path):
    """fmi-sim sets coupling.mode_code (the structural parameter's Int32 twin; fmi-sim reads no
    Enumerations) to torque-driven: the FMI 3.0 FMU's outputs equal the FMI 2.0 FMU's under the
    same setting, and differ from the default coupling's."""
    res = {}
    for tag, f, extra in (("2", FMU2, ["coupling.mode_code=3"]), ("3", FMU3, ["coupling.mode_code=3"]),
                          ("default", FMU3, [])):
        out = tmp_path / f"out{tag}.csv"
        args = [FMI_SIM, "--model", str(f), "-o", str(out), "co-simulation", "-s", "0", "-f", "0.01",
                "--step", "1e-4", "--output-interval", "1e-4", "--init-values", f"input_speed={OMEGA!r}"]
        for e in extra:
            args += ["--init-values", e]
        subprocess.run(args, check=True, capture_output=True, timeout=300)
        res[tag] = np.genfromtxt(out, delimiter=",", names=True)
    for n in ("dte", "output_speed", "mesh_force"):
        assert np.array_equal(res["2"][n], res["3"][n]), n
    assert not np.array_equal(res["3"]["dte"], res["default"]["dte"])
