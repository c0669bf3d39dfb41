"""`gearphase modes` against an independent eigensolver: numpy's LAPACK on the generalised
problem K v = omega^2 M v, with M and K built here from the train file (a two-stage reducer:
motor, two stages, load; 6 bodies, 3 shafts, 2 meshes)."""
import json
import os
import subprocess
import tomllib
from pathlib import Path

import numpy as np

CLI = os.environ.get("GEARPHASE_BIN", "target/debug/gearphase")
TRAIN = Path(__file__).parent / "data" / "two-stage.toml"


def matrices(t):
    t = t["train"]
    n = len(t["body"])
    index = {b["name"]: i for i, b in enumerate(t["body"])}
    m = np.diag([b["inertia_kg_m2"] for b in t["body"]])
    k = np.zeros((n, n))
    for s in t["shaft"]:
        g = np.zeros(n)
        g[index[s["from"]]], g[index[s["to"]]] = 1.0, -1.0
        k += s["stiffness_n_m_rad"] * np.outer(g, g)
    for e in t["mesh"]:
        # DTE x = r_a phi_a - r_b phi_b (the stage's pinion is the driver).
        g = np.zeros(n)
        g[index[e["driver"]]] = e["gear"]["base_radius_pinion_m"]
        g[index[e["driven"]]] = -e["gear"]["base_radius_gear_m"]
        k += e["mesh"]["mean_stiffness_n_m"] * np.outer(g, g)
    return m, k


def test_modes_match_numpy():
    t = tomllib.loads(TRAIN.read_text())
    m, k = matrices(t)
    # Cholesky reduction (a formulation of its own): A = L^-1 K L^-T, M = L L^T.
    l_inv = np.linalg.inv(np.linalg.cholesky(m))
    w2 = np.sort(np.linalg.eigvalsh(l_inv @ k @ l_inv.T))
    want = np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)
    out = subprocess.run([CLI, "modes", "--train", str(TRAIN), "--format", "json"],
                         check=True, capture_output=True, text=True)
    modes = json.loads(out.stdout)["modes"]
    got = np.array([md["frequency_hz"] for md in modes])
    assert [md["rigid"] for md in modes] == [True] + [False] * 5
    assert abs(want[0]) < 1e-6 * want[-1]
    np.testing.assert_allclose(got[1:], want[1:], rtol=1e-10)
    # Shapes: M-orthonormal, and K v = omega^2 M v.
    v = np.array([md["shape"] for md in modes]).T
    np.testing.assert_allclose(v.T @ m @ v, np.eye(len(modes)), atol=1e-9)
    w = 2 * np.pi * got
    np.testing.assert_allclose(k @ v, m @ v * w**2, atol=1e-6 * np.abs(k).max() * np.abs(v).max())
