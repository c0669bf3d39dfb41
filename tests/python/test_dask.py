"""examples/dask_sweep.py: the study on a dask LocalCluster equals the same points run serially."""

import importlib.util
import os

FMU = os.environ.get("GEARPAIR_FMU", "target/fmu/GearPair.fmu")
HERE = os.path.dirname(os.path.abspath(__file__))


def load_example():
    spec = importlib.util.spec_from_file_location("dask_sweep", os.path.join(HERE, "..", "..", "examples", "dask_sweep.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_dask_study_equals_serial_run():
    from dask.distributed import Client, LocalCluster

    ex = load_example()
    fmu = os.path.abspath(FMU)
    points = ex.study_points([1.5, 1.75], [0.04, 0.07], ["normal", "phasing"])
    rpms = [1500, 3000]
    serial = ex.run_serial(fmu, points, rpms, dwell=0.02)
    with Client(LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None, processes=True)) as client:
        distributed = ex.run_dask(client, fmu, points, rpms, dwell=0.02)
    assert distributed == serial  # same FMU, same inputs: identical numbers
    # The study shows physics: the phasing gear vibrates less than the normal one at CR 1.75.
    by = {(p["phasing"], p["cr"], p["zeta"]): r for p, r in zip(points, serial)}
    assert by[(True, 1.75, 0.07)][1] < by[(False, 1.75, 0.07)][1]


def test_dask_train_study_equals_serial_run():
    from dask.distributed import Client, LocalCluster

    ex = load_example()
    fmu = os.path.join(os.path.dirname(os.path.abspath(FMU)), "GearTrain.fmu")
    loads, rpms = [-200.0, -400.0], [3000, 6000]
    serial = ex.run_train(None, fmu, loads, rpms, dwell=0.01)
    with Client(LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None, processes=True)) as client:
        distributed = ex.run_train(client, fmu, loads, rpms, dwell=0.01)
    assert distributed == serial
    names, _ = serial[0]
    assert names == ["stage_1.dte", "stage_2.dte"]
    # Physics: the meshes' mean force grows with the load, and so does the stiffness-driven
    # vibration (the DTE AC RMS is proportional to the transmitted force off resonance).
    low, high = serial[0][1], serial[1][1]
    assert all(h > l for h, l in zip(high[0], low[0]))
