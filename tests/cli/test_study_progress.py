"""The studies' progress bars (issue 23: sweep and robustness had ``progress(done, total)`` callbacks the
CLI never connected). Reference: what a terminal receives -- the command runs on a pseudo-terminal and
its stderr bytes are read back; in a pipe (a CI log) and with ``--quiet`` there is no bar."""

from __future__ import annotations

import subprocess
import sys

import pytest

from terminal import run_on_terminal

STUDIES = {
    "sweep": ["sweep", "--n", "3", "--stop-time", "1", "--workers", "0", "--no-plots"],
    "robustness": ["robustness", "--controller", "dixon", "--noise", "1e-4", "1e-3", "--seeds", "1",
                   "--stop-time", "1", "--workers", "0", "--no-plots"],
}


def _on_terminal(args, tmp_path) -> tuple[int, str]:
    run = run_on_terminal([*args, "--out", str(tmp_path / "out")], timeout=120)   # tqdm draws in its 100 columns
    return run.rc, run.stderr


@pytest.mark.parametrize("study", sorted(STUDIES))
def test_a_study_draws_a_bar_of_runs_on_a_terminal(study, built_fmus, tmp_path):
    rc, err = _on_terminal(STUDIES[study], tmp_path)
    assert rc in (0, 1), err
    assert f"{study}:" in err and "run" in err and "/" in err, err       # tqdm's "sweep: 2/3 [..., run/s]"
    rc, quiet = _on_terminal(STUDIES[study] + ["--quiet"], tmp_path)
    assert rc in (0, 1) and f"{study}:" not in quiet, quiet


def test_no_bar_in_a_pipe(built_fmus, tmp_path):
    r = subprocess.run([sys.executable, "-m", "orchestrate.cli", *STUDIES["sweep"], "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode in (0, 1), r.stderr
    assert "sweep:" not in r.stderr and "\r" not in r.stderr, r.stderr
