"""GearPair.fmu under fmpy, an independent FMI master.

Run by scripts/test.sh after `cargo xtask fmu`; GEARPAIR_FMU and GEARPHASE_BIN point at the
FMU and the CLI.
"""

import csv
import io
import os
import pickle
import subprocess
import sys
import tempfile
import zipfile

import numpy as np
import fmpy
from fmpy.validation import validate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy import read_model_description, extract

FMU = os.environ.get("GEARPAIR_FMU", "target/fmu/GearPair.fmu")
BIN = os.environ.get("GEARPHASE_BIN", "target/release/gearphase")
OMEGA_3000 = 3000.0 * 2.0 * np.pi / 60.0


def test_validator_reports_nothing():
    assert validate_fmu(FMU) == []


def test_cosimulation_at_3000_rpm_matches_cli_trace():
    # The CLI trace: from rest at 3000 rpm, 1e5 steps discarded, then 2e4 samples at 1e-5 s.
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "trace.csv")
        subprocess.run([BIN, "trace", "--rpm", "3000", "--quiet", "--out", out], check=True)
        rows = list(csv.DictReader(open(out)))
    cli = np.array([float(r["dte_m"]) for r in rows])
    # The FMU: the same start, stepped at 1e-4 s for 1.2 s; samples at t = 1.0001 .. 1.2.
    r = fmpy.simulate_fmu(FMU, fmi_type="CoSimulation", start_time=0.0, stop_time=1.2,
                          output_interval=1e-4, start_values={"input_speed": OMEGA_3000},
                          output=["dte", "mesh_force", "contact_state"])
    t = r["time"]
    fmu = r["dte"][t > 1.0 + 5e-5]
    cli_at = cli[9::10]  # CLI sample i is at t = 1.0 + (i + 1) 1e-5
    n = min(len(fmu), len(cli_at))
    assert n >= 1990
    # Same solver steps in both: the trajectories agree to round-off.
    np.testing.assert_allclose(fmu[:n], cli_at[:n], rtol=1e-9, atol=1e-15)
    ac_fmu = np.std(fmu[:n])
    assert 3e-6 < ac_fmu < 1e-5  # near the primary resonance, contact is lost part of the time
    assert set(np.unique(r["contact_state"][t > 1.0])) <= {0, 1}


def test_shipped_reference_result_is_reproduced():
    with zipfile.ZipFile(FMU) as z:
        ref = z.read("extra/reference/GearPair_ref.csv").decode()
        opt = dict(line.split(",") for line in z.read("extra/reference/GearPair_ref.opt").decode().split())
        inp = z.read("extra/reference/GearPair_in.csv").decode()
    rows = list(csv.reader(io.StringIO(ref)))
    names = [n.strip('"') for n in rows[0]]
    data = np.array([[float(x) for x in row] for row in rows[1:]])
    speed = float(inp.splitlines()[1].split(",")[1])
    r = fmpy.simulate_fmu(FMU, fmi_type="CoSimulation", start_time=float(opt["StartTime"]),
                          stop_time=float(opt["StopTime"]), output_interval=float(opt["StepSize"]),
                          start_values={"input_speed": speed}, output=names[1:])
    assert len(r) == len(data)
    for j, name in enumerate(names[1:], start=1):
        np.testing.assert_allclose(r[name], data[:, j], rtol=1e-12, atol=1e-18, err_msg=name)


def _slave(unzipdir, md):
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="GearPair", instanceName="g")
    s.instantiate()
    return s


CONTINUE = r"""
import pickle, sys
from fmpy.fmi2 import FMU2Slave
unzipdir, guid, blob = pickle.load(sys.stdin.buffer)
s = FMU2Slave(guid=guid, unzipDirectory=unzipdir, modelIdentifier="GearPair", instanceName="fresh")
s.instantiate()
s.setFMUstate(s.deSerializeFMUstate(blob))
t, out = 0.05, []
for _ in range(200):
    s.doStep(t, 1e-4); t += 1e-4
    out.append(s.getReal([10, 11, 12]))
pickle.dump(out, sys.stdout.buffer)
"""


def test_serialized_state_continues_bit_identically_in_a_fresh_process():
    md = read_model_description(FMU)
    unzipdir = extract(FMU)
    s = _slave(unzipdir, md)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([1], [OMEGA_3000])
    s.exitInitializationMode()
    t = 0.0
    for _ in range(500):
        s.doStep(t, 1e-4)
        t += 1e-4
    blob = s.serializeFMUstate(s.getFMUstate())
    here = []
    for _ in range(200):
        s.doStep(t, 1e-4)
        t += 1e-4
        here.append(s.getReal([10, 11, 12]))
    p = subprocess.run([sys.executable, "-c", CONTINUE], input=pickle.dumps((unzipdir, md.guid, blob)),
                       capture_output=True, check=True)
    there = pickle.loads(p.stdout)
    assert there == here  # exact equality: bit-identical continuation
    s.terminate()
    s.freeInstance()


def test_bad_calls_raise_instead_of_crashing():
    md = read_model_description(FMU)
    unzipdir = extract(FMU)
    s = _slave(unzipdir, md)
    try:
        s.doStep(0.0, 1e-3)  # before initialization
        raise AssertionError("doStep before init was accepted")
    except Exception as e:
        assert "fmi2DoStep" in str(e) or "3" in str(e)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    for bad in (float("nan"), float("inf")):
        try:
            s.setReal([1], [bad])
            raise AssertionError("non-finite speed accepted")
        except Exception:
            pass
    s.doStep(0.0, 1e-3)  # still usable
    s.reset()
    s.freeInstance()
