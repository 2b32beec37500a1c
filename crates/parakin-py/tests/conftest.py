"""Fixtures of the parakin Python tests: the command-line binary the bindings are checked against,
and the repository's example files."""

import csv
import os
import pathlib
import subprocess

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def repo():
    return REPO


@pytest.fixture(scope="session")
def parakin_bin():
    """The `parakin` binary: $PARAKIN_BIN, else built here by cargo (a no-op when up to date)."""
    path = os.environ.get("PARAKIN_BIN")
    if path:
        assert os.path.exists(path), f"PARAKIN_BIN={path} does not exist"
        return path
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "parakin-cli"], cwd=REPO, check=True)
    target = os.environ.get("CARGO_TARGET_DIR", str(REPO / "target"))
    return os.path.join(target, "release", "parakin")


@pytest.fixture(scope="session")
def run_cli(parakin_bin):
    def run(*args):
        done = subprocess.run([parakin_bin, *map(str, args)], capture_output=True, text=True)
        assert done.returncode == 0, f"parakin {' '.join(map(str, args))}: {done.stderr}"
        return done

    return run


def read_csv(path):
    """A CSV file's header and its numeric columns (text columns kept as strings)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    columns = {}
    for i, name in enumerate(header):
        values = [r[i] for r in body]
        try:
            columns[name] = np.array([float(v) if v else np.nan for v in values])
        except ValueError:
            columns[name] = np.array(values)
    return header, columns


def write_csv(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([repr(float(v)) for v in r])


def random_poses(robot, count, seed, max_condition=30.0, walk=False):
    """Random poses about home within the well-conditioned workspace (each reachable): drawn
    independently, or (walk=True) a random walk of steps up to 1 cm and 30 mrad, a log's
    samples, for Newton warm-started from the previous row."""
    rng = np.random.default_rng(seed)
    home = robot.home
    poses = []
    while len(poses) < count:
        if walk and poses:
            p = poses[-1] + rng.uniform([-0.01, -0.01, -0.03], [0.01, 0.01, 0.03])
            if np.any(np.abs(p - home) > [0.15, 0.15, 0.4]):
                continue
        else:
            p = home + rng.uniform([-0.15, -0.15, -0.4], [0.15, 0.15, 0.4])
        try:
            if robot.condition_number(p) < max_condition:
                poses.append(p)
        except ValueError:
            pass
    return np.array(poses)
