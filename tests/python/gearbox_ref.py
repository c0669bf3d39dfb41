"""The two-stage gearbox's reference for the co-simulation tests: the core's monolithic train
(the CLI's `trace --train` of examples/trains/gearbox.toml)."""

import csv
import os
import subprocess
import tempfile

import numpy as np

BIN = os.environ.get("GEARPHASE_BIN", "target/release/gearphase")
TRAIN = "examples/trains/gearbox.toml"
DISCARD, RECORD = 50_000, 10_000  # the train file's sweep.discard, then 0.1 s recorded


def train_trace(rpm):
    """Each mesh's DTE from the monolithic train: static equilibrium at the speed, the file's
    sweep.discard steps discarded, RECORD samples at the solver step."""
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "t.csv")
        subprocess.run([BIN, "trace", "--train", TRAIN, "--rpm", str(rpm), "--samples",
                        str(RECORD), "--quiet", "--out", out], check=True)
        rows = list(csv.DictReader(open(out)))
    return [np.array([float(r[f"mesh[{g}].dte_m"]) for r in rows]) for g in (1, 2)]
