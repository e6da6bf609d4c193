"""Records pinned byte for byte where bit-identity is the feature: ``result.csv`` of ``wmr-cosim run``.

Kept (issue 24): the default scenario on the Python loop, with the compiled Dixon kernel
(``--compiled``) and on the native C loop (``me2native``) -- the three share one hash, which is the
claim that the C loop and the C kernel give the Python loop's record bit for bit -- and ``bsv``, whose
divergence after 8 rows is a property of the exact arithmetic. The other nine cases are compared
with reference records within tubes (``test_records_reference.py``), so that a change of rounding
(one scaling of (14)-(16) instead of two, say) does not need their hashes re-taken.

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

Re-taken since: ``default``, ``compiled`` and ``me2native`` when (14)-(16) became one scaling (issue 24:
the signals' ``k w / delta_d`` and ``Omega_1 delta_d`` on ``[cos phi, sin phi]`` became ``law_gains``'
``k w / delta_d^2`` and ``Omega_1`` on ``z_d``, in the Python law and the C kernel alike), from
``90bcf682...`` to ``06e10005...``: the record moved by <= 1.9e-15 of a signal's range (``w``), and the
Python loop, the compiled kernel and the native C loop still give one ``result.csv`` byte for byte,
which is what these three pins claim. ``bsv`` (whose command derivatives were already in that
scaling) kept its hash.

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
    pytest.param([], 0, "06e10005a0ce3fc88066624f7a52fd0f70849068afb7ced89ab013edcf8937fc", id="default"),
    pytest.param(['--compiled'], 0, "06e10005a0ce3fc88066624f7a52fd0f70849068afb7ced89ab013edcf8937fc", id="compiled"),
    pytest.param(['--plant', 'Kinematic_ME2.fmu', '--compiled', '--loop', 'native', '--solver', 'rk4'], 0, "06e10005a0ce3fc88066624f7a52fd0f70849068afb7ced89ab013edcf8937fc", id="me2native"),
    pytest.param(['--controller', 'backstepping-voltage', '--plant', 'MotorDriven_ME3.fmu', '--stop-time', '5', '--solver', 'rk4'], 2, "a6c1c2ae1cfe832f786bb97a4919b5887c30af15eede27d7366fd044a86c5934", id="bsv"),
]


@pytest.mark.parametrize("args, exit_code, sha256", CASES)
def test_result_csv_is_byte_identical_to_before_the_refactor(built_fmus, tmp_path, args, exit_code, sha256):
    out = tmp_path / "out"
    assert main(["run", *args, "--out", str(out), "--no-plots", "--quiet"]) == exit_code
    assert hashlib.sha256((out / "result.csv").read_bytes()).hexdigest() == sha256
