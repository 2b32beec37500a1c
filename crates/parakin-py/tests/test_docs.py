"""The documentation's Python runs as written: docs/python.md's session from the repository's
root, and docs/formats.md's reading of a `.npy` file on one the command wrote."""

import os
import pathlib
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[3]


def block(page, opening):
    """The first fenced block of `page` that opens with `opening`."""
    text = (ROOT / page).read_text()
    return text.split(opening, 1)[1].split("```", 1)[0]


def test_the_python_pages_session_runs_as_written(monkeypatch):
    monkeypatch.chdir(ROOT)
    names = {}
    exec(block("docs/python.md", "## A session\n\n```python\n"), names)
    # what the session's lines say they give
    assert names["q"].shape[1] == 4 and names["x"].shape[1] == 3
    assert len(names["status"]) == len(names["q"])
    assert "summary" in names["run"]


def test_the_formats_pages_npy_reading_runs_as_written(tmp_path, parakin_bin):
    import numpy as np

    # (the binary's path may be relative to the folder pytest started in: CI's is)
    binary = os.path.abspath(parakin_bin)

    def run(*args):
        subprocess.run([binary, *args], cwd=tmp_path, check=True, capture_output=True)

    run("plan", "--path", "demo", "--ts", "0.01", "--output", "traj.csv")
    run("ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.csv")
    run("fk", "--robot", "paper", "--input", "joints.csv", "--output", "poses.npy")
    names = {}
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        exec(block("docs/formats.md", "```python\n"), names)
    finally:
        os.chdir(cwd)
    df = names["df"]
    assert list(df["status"].unique()) == ["ok"], df["status"].unique()
    assert np.allclose(df["x"].to_numpy(), names["a"]["x"])
