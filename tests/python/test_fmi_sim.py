"""A second master written by others: fmi-sim (crate fmi-sim, rust-fmi) runs GearPair.fmu in
co-simulation from the command line, and its result agrees with fmpy's."""

import csv
import os
import subprocess
import tempfile

import numpy as np
import pytest
import fmpy

FMU = os.environ.get("GEARPAIR_FMU", "target/fmu/GearPair.fmu")
FMI_SIM = os.environ.get("FMI_SIM")
OMEGA = 3000.0 * 2.0 * np.pi / 60.0


@pytest.mark.skipif(not FMI_SIM, reason="FMI_SIM not set (scripts/test.sh builds it)")
def test_fmi_sim_agrees_with_fmpy():
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "out.csv")
        subprocess.run([FMI_SIM, "--model", FMU, "-o", out, "co-simulation", "-s", "0", "-f", "0.1",
                        "--step", "1e-4", "--output-interval", "1e-4",
                        "--init-values", f"input_speed={OMEGA!r}"], check=True)
        rows = list(csv.DictReader(open(out)))
    assert rows, "fmi-sim wrote no rows"
    cols = {k.strip().strip('"'): k for k in rows[0]}
    t = np.array([float(r[cols["time"]]) for r in rows])
    dte = np.array([float(r[cols["dte"]]) for r in rows])
    ref = fmpy.simulate_fmu(FMU, fmi_type="CoSimulation", stop_time=0.1, output_interval=1e-4,
                            start_values={"input_speed": OMEGA}, output=["dte"])
    ours = np.interp(t, ref["time"], ref["dte"])
    assert len(t) > 900
    np.testing.assert_allclose(dte, ours, rtol=1e-9, atol=1e-15)
