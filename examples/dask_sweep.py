#!/usr/bin/env python3
"""A parameter study of GearPair.fmu (or of a gear train's GearTrain.fmu) on dask.distributed.

Each study point (contact ratio x damping ratio, normal or phasing gear) is a speed staircase
driven through the FMU by fmpy: at each speed the FMU runs for a dwell time and the RMS of the
DTE about its mean over the second half of the dwell is recorded. Points are independent, so
they scale out over a dask cluster: a LocalCluster by default, or a running scheduler with
--scheduler tcp://host:8786.

    python examples/dask_sweep.py --fmu target/fmu/GearPair.fmu --out study.csv

The train study (--train-fmu) runs GearTrain.fmu (`cargo xtask fmu`: the two-stage gearbox of
examples/trains/gearbox.toml) over load torques x speeds and records every mesh's AC RMS DTE:

    python examples/dask_sweep.py --train-fmu target/fmu/GearTrain.fmu --load -200 -300 -400
"""

import argparse
import csv
import itertools
import math
import sys

import numpy as np


def value_references(md):
    """Value reference of every variable, by name (the names are the FMU's contract, the
    numbers are not)."""
    return {v.name: v.valueReference for v in md.modelVariables}


def enumeration_item(md, variable, item):
    """The integer of `item` in the enumeration type of `variable`."""
    var = next(v for v in md.modelVariables if v.name == variable)
    return next(i.value for i in var.declaredType.items if i.name == item)


def open_slave(fmu_path, name):
    """The FMU's model description, its value references by name, and an instantiated slave."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(fmu_path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu_path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    return md, value_references(md), fmu


def staircase(fmu_path, phasing, cr, zeta, rpms, dwell=0.05, step=1e-4):
    """AC RMS DTE (m) at each speed of `rpms`, one FMU run from rest with the speed stepped up."""
    md, vr, fmu = open_slave(fmu_path, "study")
    gear = enumeration_item(md, "mesh.gear", "phasing" if phasing else "normal")
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.setInteger([vr["mesh.gear"]], [int(gear)])
        fmu.setReal([vr["mesh.contact_ratio"], vr["mesh.damping_ratio"]], [cr, zeta])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        t = 0.0
        n = int(round(dwell / step))
        out = []
        for rpm in rpms:
            fmu.setReal([vr["input_speed"]], [rpm * 2.0 * math.pi / 60.0])
            xs = []
            for i in range(n):
                fmu.doStep(t, step)
                t += step
                if i >= n // 2:
                    xs.append(fmu.getReal([vr["dte"]])[0])
            out.append(float(np.std(xs)))
        fmu.terminate()
        return out
    finally:
        fmu.freeInstance()


def train_staircase(fmu_path, load, rpms, dwell=0.05, step=1e-5, load_input="gear_2.torque"):
    """Every mesh's AC RMS DTE (m) at each speed of `rpms` for a GearTrain.fmu, its torque input
    `load_input` at `load` N m; one run, the speed stepped up, the second half of each dwell."""
    md, vr, fmu = open_slave(fmu_path, "train")
    dtes = [v.name for v in md.modelVariables if v.name.endswith(".dte")]
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr[load_input], vr["input_speed"]], [load, rpms[0] * 2.0 * math.pi / 60.0])
        fmu.exitInitializationMode()
        t = 0.0
        n = int(round(dwell / step))
        out = []
        refs = [vr[d] for d in dtes]
        for rpm in rpms:
            fmu.setReal([vr["input_speed"]], [rpm * 2.0 * math.pi / 60.0])
            xs = []
            for i in range(n):
                fmu.doStep(t, step)
                t += step
                if i >= n // 2:
                    xs.append(fmu.getReal(refs))
            out.append([float(x) for x in np.std(np.array(xs), axis=0)])
        fmu.terminate()
        return dtes, out
    finally:
        fmu.freeInstance()


def run_train(client, fmu_path, loads, rpms, **kw):
    """The train study: serially when `client` is None, else one dask task per load."""
    if client is None:
        return [train_staircase(fmu_path, load, rpms, **kw) for load in loads]
    futures = [client.submit(train_staircase, fmu_path, load, rpms, pure=False, **kw) for load in loads]
    return client.gather(futures)


def study_points(crs, zetas, gears):
    return [dict(phasing=g == "phasing", cr=cr, zeta=z) for g, cr, z in itertools.product(gears, crs, zetas)]


def run_serial(fmu_path, points, rpms, **kw):
    return [staircase(fmu_path, p["phasing"], p["cr"], p["zeta"], rpms, **kw) for p in points]


def run_dask(client, fmu_path, points, rpms, **kw):
    futures = [client.submit(staircase, fmu_path, p["phasing"], p["cr"], p["zeta"], rpms, pure=False, **kw)
               for p in points]
    return client.gather(futures)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu", default="target/fmu/GearPair.fmu")
    ap.add_argument("--scheduler", help="address of a running dask scheduler (default: a LocalCluster)")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster workers")
    ap.add_argument("--cr", type=float, nargs="+", default=[1.5, 1.75, 1.9])
    ap.add_argument("--zeta", type=float, nargs="+", default=[0.04, 0.07, 0.1])
    ap.add_argument("--gear", nargs="+", default=["normal", "phasing"], choices=["normal", "phasing"])
    ap.add_argument("--rpm", type=float, nargs="+", default=[1000, 2000, 3000, 4000, 5000])
    ap.add_argument("--dwell", type=float, default=0.05, help="seconds at each speed")
    ap.add_argument("--out", help="CSV file (default: standard output)")
    ap.add_argument("--train-fmu", help="run the train study on this GearTrain.fmu instead")
    ap.add_argument("--load", type=float, nargs="+", default=[-200.0, -300.0, -400.0],
                    help="train study: torques on the load body (N m, negative resists)")
    a = ap.parse_args(argv)

    from dask.distributed import Client, LocalCluster

    if a.train_fmu:
        rpms = a.rpm if a.rpm != ap.get_default("rpm") else [3000, 6000, 9000, 10500]
        client = Client(a.scheduler) if a.scheduler else Client(
            LocalCluster(n_workers=a.workers, threads_per_worker=1, dashboard_address=None))
        with client:
            results = run_train(client, a.train_fmu, a.load, rpms, dwell=a.dwell)
        f = open(a.out, "w", newline="") if a.out else sys.stdout
        w = csv.writer(f)
        w.writerow(["load_torque_n_m", "rpm", "mesh", "dte_rms_ac_m"])
        for load, (dtes, r) in zip(a.load, results):
            for rpm, xs in zip(rpms, r):
                for d, x in zip(dtes, xs):
                    w.writerow([load, rpm, d[:-len(".dte")], x])
        if a.out:
            f.close()
        return

    points = study_points(a.cr, a.zeta, a.gear)
    if a.scheduler:
        client = Client(a.scheduler)
    else:
        client = Client(LocalCluster(n_workers=a.workers, threads_per_worker=1, dashboard_address=None))
    with client:
        results = run_dask(client, a.fmu, points, a.rpm, dwell=a.dwell)
    f = open(a.out, "w", newline="") if a.out else sys.stdout
    w = csv.writer(f)
    w.writerow(["gear", "contact_ratio", "damping_ratio", "rpm", "dte_rms_ac_m"])
    for p, r in zip(points, results):
        for rpm, x in zip(a.rpm, r):
            w.writerow(["phasing" if p["phasing"] else "normal", p["cr"], p["zeta"], rpm, x])
    if a.out:
        f.close()


if __name__ == "__main__":
    main()
