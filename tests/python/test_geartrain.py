"""GearTrain.fmu (`cargo xtask fmu`: examples/trains/gearbox.toml as one FMU) under fmpy and
fmi-sim: the third way of the two-stage gearbox. Its prescribed-speed mode runs the core's
train itself, so it equals the CLI's trace --train sample by sample; its flange mode driven
by a constant speed is the same motion.

Run by scripts/test.sh after `cargo xtask fmu`.
"""

import csv
import os
import subprocess
import tempfile

import numpy as np
import pytest
import fmpy
from fmpy.validation import validate_fmu

from gearbox_ref import DISCARD, RECORD, train_trace

FMU = os.path.join(os.path.dirname(os.environ.get("GEARPAIR_FMU", "target/fmu/GearPair.fmu")),
                   "GearTrain.fmu")
FMI_SIM = os.environ.get("FMI_SIM")
STEP = 1e-5
MESHES = ["stage_1.dte", "stage_2.dte"]


def fmpy_run(rpm, **start):
    w = rpm * 2 * np.pi / 60
    r = fmpy.simulate_fmu(FMU, fmi_type="CoSimulation", start_time=0.0,
                          stop_time=(DISCARD + RECORD) * STEP, output_interval=STEP,
                          start_values={"input_speed": w, **start}, output=MESHES)
    # Row k is at t = k STEP; the trace's samples are at t = (DISCARD + 1 .. DISCARD + RECORD) STEP.
    return [r[m][DISCARD + 1:DISCARD + 1 + RECORD] for m in MESHES]


def test_validator_reports_nothing():
    assert validate_fmu(FMU) == []


def test_variables_are_named_from_the_train():
    md = fmpy.read_model_description(FMU)
    names = {v.name: v for v in md.modelVariables}
    for n in ["stage_1.dte", "stage_2.mesh_force", "input_shaft.torque",
              "intermediate_shaft.torque", "motor.angle", "gear_2.speed", "gear_2.torque",
              "input_angle", "input_flange_torque", "coupling.mode"]:
        assert n in names, n
    assert names["gear_2.torque"].causality == "input"
    assert float(names["gear_2.torque"].start) == -300.0


@pytest.mark.parametrize("rpm", [3000, 10500, 18500])
def test_fmpy_equals_the_monolithic_train(rpm):
    ours, ref = fmpy_run(rpm), train_trace(rpm)
    for a, b in zip(ours, ref):
        assert len(a) == len(b) == RECORD
        # The same core, the same steps: equal to round-off.
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-18)


def test_flange_mode_at_constant_speed_is_the_same_motion():
    # A head that only holds input_speed: the FMU integrates the input angle, so the input
    # body turns exactly as at prescribed speed.
    ours = fmpy_run(3000, **{"coupling.mode": 2})
    ref = train_trace(3000)
    for a, b in zip(ours, ref):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-15)


@pytest.mark.skipif(not FMI_SIM, reason="FMI_SIM not set (scripts/test.sh builds it)")
def test_fmi_sim_equals_fmpy():
    w = 3000 * 2 * np.pi / 60
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "out.csv")
        subprocess.run([FMI_SIM, "--model", FMU, "-o", out, "co-simulation", "-s", "0", "-f",
                        "0.05", "--step", "1e-5", "--output-interval", "1e-5",
                        "--init-values", f"input_speed={w!r}"], check=True)
        rows = list(csv.DictReader(open(out)))
    cols = {k.strip().strip('"'): k for k in rows[0]}
    t = np.array([float(r[cols["time"]]) for r in rows])
    dte = np.array([float(r[cols["stage_2.dte"]]) for r in rows])
    ref = fmpy.simulate_fmu(FMU, fmi_type="CoSimulation", stop_time=0.05, output_interval=1e-5,
                            start_values={"input_speed": w}, output=["stage_2.dte"])
    assert len(t) > 4900
    np.testing.assert_allclose(dte, np.interp(t, ref["time"], ref["stage_2.dte"]), rtol=1e-9,
                               atol=1e-15)
