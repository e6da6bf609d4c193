"""Records pinned byte for byte: ``result.csv`` of ``wmr-cosim run`` hashed before the issue-12 refactor.

The reference is the project as it was before the modules moved into layered packages (commit
76e7124, every hash below taken from ``wmr-cosim run ARGS --no-plots --quiet`` there). A
behaviour-preserving refactor keeps every CSV byte: any change of arithmetic order in the law,
the master, the native loop or the writer changes a hash. ``bsv`` ends in a non-finite value
after 8 rows (exit 2): the kept rows are pinned too. On a change that is meant to alter results,
re-take the hashes and say why in the commit.

Re-taken since: ``cs2``, ``eng`` and ``bsc`` (the cases on Co-Simulation FMUs) when the CS FMUs'
fixed 1 ms RK4 became an error-controlled Dormand-Prince 5(4) at tolerance 1e-9 (issue 22): the
kinematic records moved by <= 8e-14 of a signal's range, the cascade on MotorDriven_CS3 by up to
4e-3 of the range of its current-tracking error (the RK4's error on the 0.93 ms armature); every
Model Exchange case kept its hash.

Issue 22 made CVode the default solver of a Model Exchange plant, and a plant swapped in with
``--plant`` (no ``--solver``) runs on it; the cases on other ME plants than the default scenario's name
``--solver rk4`` so that they still pin the fixed-step arithmetic they were taken with (``bsv``, which
diverges under RK4 at 10 ms, completes under CVode: tests/cosim/test_integrators.py).
"""

from __future__ import annotations

import hashlib

import pytest

from orchestrate.cli import main

CASES = [
    pytest.param([], 0, "90bcf682721eb83fa70a63a457d4d621f55754e3672b4501c5bef017c87436f9", id="default"),
    pytest.param(['--compiled'], 0, "90bcf682721eb83fa70a63a457d4d621f55754e3672b4501c5bef017c87436f9", id="compiled"),
    pytest.param(['--plant', 'Kinematic_ME2.fmu', '--compiled', '--loop', 'native', '--solver', 'rk4'], 0, "90bcf682721eb83fa70a63a457d4d621f55754e3672b4501c5bef017c87436f9", id="me2native"),
    pytest.param(['--plant', 'Kinematic_CS2.fmu'], 0, "e1a4738723d33c0a905ee857967b3c22410390fb71be40e2f4847eb3ad0dd2e1", id="cs2"),
    pytest.param(['--mode', 'continuous', '--stop-time', '10'], 0, "7bbcf55285dfeabbc3abdd7285f70e3c13ed15cbeaeffb77e16f99bdd7c6d87a", id="cont"),
    pytest.param(['--engine', 'compiled', '--stop-time', '10'], 0, "65d44565287d87f11cd15c4867eec57254f928d44dd545b032aa86cce35a4cbe", id="eng"),
    pytest.param(['--controller', 'aicardi', '--stop-time', '10'], 0, "8686e6eca8d0a03d8838fc5844b49bdc72d7866a81e82e2ff89a67ccbaa65786", id="aicardi"),
    pytest.param(['--controller', 'teel', '--stop-time', '10'], 0, "75f4e2201c2290724a73ba18f24c01340e2f104374c1a144113d57436b4682dc", id="tee"),
    pytest.param(['--controller', 'canudas_sordalen', '--stop-time', '10'], 0, "00df0c7db3ba0142385ac49e1acd2bbb093af4bbe07477223d0c033d3de99aa2", id="cs"),
    pytest.param(['--controller', 'mcloskey_murray', '--stop-time', '10'], 0, "a995bbe5f5b95efd3e490dbc41a459998cdcddca0e9d867e2274ea91ad5f3f2a", id="mm"),
    pytest.param(['--controller', 'backstepping', '--plant', 'RigidBody_ME3.fmu', '--stop-time', '10', '--solver', 'rk4'], 0, "4bd745b409af567152420a0bd986ee4330813d58520599cecbff235e9d4940f5", id="bs"),
    pytest.param(['--controller', 'backstepping-voltage', '--plant', 'MotorDriven_ME3.fmu', '--stop-time', '5', '--solver', 'rk4'], 2, "a6c1c2ae1cfe832f786bb97a4919b5887c30af15eede27d7366fd044a86c5934", id="bsv"),
    pytest.param(['--controller', 'backstepping-current', '--plant', 'MotorDriven_CS3.fmu', '--stop-time', '3', '--step', '0.001'], 0, "ef69b3458315fe2a75c0b7383fc5506d31327a3fc7cf0bb4faf2f575541562e5", id="bsc"),
]


@pytest.mark.parametrize("args, exit_code, sha256", CASES)
def test_result_csv_is_byte_identical_to_before_the_refactor(built_fmus, tmp_path, args, exit_code, sha256):
    out = tmp_path / "out"
    assert main(["run", *args, "--out", str(out), "--no-plots", "--quiet"]) == exit_code
    assert hashlib.sha256((out / "result.csv").read_bytes()).hexdigest() == sha256
