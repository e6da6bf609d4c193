"""One error family: every project exception derives from ``WmrCosimError``, the package raises no bare
builtin on purpose, and every ``wmr-cosim`` subcommand reports through ``orchestrate.errors.run_command``
(a project error: one line, exit 2; Ctrl-C: 130; anything else: traceback + hint, exit 1)."""

from __future__ import annotations

import ast
import builtins
import importlib
import os
import sys
from pathlib import Path

import numpy as np
import pytest

import orchestrate.cli.inspect as cli_inspect_module
import orchestrate.cli.run as cli_run_module
import orchestrate.controllers.dixon.compiled as compiled
from orchestrate.cli import main
from orchestrate.cli.inspect import cli_inspect
from orchestrate.cosim.master import SimulationError, SimulationInterrupted
from orchestrate.errors import (BUG_HINT, FileAccessError, Interrupted, SignalReceived, WmrCosimError, report_exception,
                                reports_errors, run_command)
from orchestrate.results.result import SimulationResult

PACKAGE = Path(__file__).resolve().parents[2] / "orchestrate"

#: Builtin exception classes (``ValueError``, ``OSError``, ...) by name.
BUILTIN_EXCEPTIONS = {name for name, obj in vars(builtins).items()
                      if isinstance(obj, type) and issubclass(obj, BaseException)}

#: ``raise <builtin>`` statements that must stay builtin: (file, enclosing function, exception) -> reason.
ALLOWED_BUILTIN_RAISES = {
    ("__init__.py", "__getattr__", "AttributeError"):
        "PEP 562: a module __getattr__ signals a missing name by AttributeError (hasattr, from-import rely on it)",
    ("controllers/baselines/common.py", "StatelessBlock.signals", "NotImplementedError"):
        "abstract method of a base class, overridden by every baseline",
    ("controllers/baselines/mcloskey_murray.py", "ChainedLaw.excitation", "NotImplementedError"):
        "abstract method of a base class, overridden by the two chained-form laws",
    ("controllers/dixon/compiled.py", "CompiledDixonRegulator._ct_signals", "OverflowError"):
        "the exception math.exp raises in DixonRegulator: the C kernel fails exactly like the law",
    ("controllers/dixon/compiled.py", "CompiledDixonRegulator._ct_derivative", "OverflowError"):
        "the exception math.exp raises in DixonRegulator: the C kernel fails exactly like the law",
    ("controllers/dixon/compiled.py", "CompiledDixonRegulator._ct_advance", "OverflowError"):
        "the exception math.exp raises in DixonRegulator: the C kernel fails exactly like the law",
    ("cosim/native_loop.py", "_raise", "OverflowError"):
        "the Python loop's exception for the same step (simulate reports it as SimulationError)",
    ("cosim/native_loop.py", "_raise", "RuntimeError"):
        "an unknown C result code: C and Python disagree, a bug, so it must show a traceback",
    ("studies/motor_analysis.py", "_json_default", "TypeError"):
        "json.dumps' default= hook protocol: TypeError for an object it cannot encode",
}


#: Exceptions that are requests to stop, not errors: KeyboardInterrupts (SIGINT, SIGTERM, SIGHUP), so
#: that no ``except Exception`` in the package (a sweep recording a failed run, simulate keeping the
#: rows of a failure) mistakes them for a failure of the run.
STOP_REQUESTS = {SignalReceived}


def _modules() -> list[tuple[str, Path, ast.Module]]:
    """``(module name, file, AST)`` of every module of the package."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        found.append((".".join(parts), path, ast.parse(path.read_text(encoding="utf-8"), str(path))))
    return found


def _class_defs(tree: ast.Module) -> list[tuple[str, ast.ClassDef, bool]]:
    """``(qualified name, node, importable)`` of every class; classes inside functions are not importable."""
    out = []

    def walk(node: ast.AST, prefix: str, importable: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.ClassDef):
                out.append((prefix + child.name, child, importable))
                walk(child, prefix + child.name + ".", importable)
            elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                walk(child, prefix + child.name + ".<locals>.", False)
            else:
                walk(child, prefix, importable)

    walk(tree, "", True)
    return out


def _resolve(module, qualname: str):
    obj = module
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


def test_every_exception_class_derives_from_wmr_cosim_error():
    checked, bad = [], []
    for name, path, tree in _modules():
        if path.name == "__main__.py":  # importing it runs the command; it defines no class
            assert not _class_defs(tree), f"{path}: define classes in an importable module"
            continue
        module = importlib.import_module(name)
        for qualname, node, importable in _class_defs(tree):
            if not importable:
                bases = [getattr(builtins, b.id, None) or getattr(module, b.id, None)
                         for b in node.bases if isinstance(b, ast.Name)]
                if any(isinstance(b, type) and issubclass(b, BaseException) for b in bases):
                    bad.append(f"{name}.{qualname}: an exception class inside a function (define it at module level)")
                continue
            cls = _resolve(module, qualname)
            if not (isinstance(cls, type) and issubclass(cls, BaseException)):
                continue
            checked.append(cls)
            if cls in STOP_REQUESTS:
                assert not issubclass(cls, Exception), f"{cls}: a stop request must escape `except Exception`"
            elif issubclass(cls, Warning):
                if issubclass(cls, WmrCosimError):
                    bad.append(f"{name}.{qualname}: a warning, not an error")
            elif not issubclass(cls, WmrCosimError):
                bad.append(f"{name}.{qualname} ({', '.join(b.__name__ for b in cls.__mro__[1:])}) "
                           "does not derive from WmrCosimError")
    assert not bad, "\n".join(bad)
    names = {c.__name__ for c in checked}
    # the scan sees the package's errors (and its warnings), so it cannot pass by finding nothing
    assert {"GainError", "PlantError", "SimulationError", "KernelBuildError", "ScenarioError", "GainWarning"} <= names
    assert len(checked) >= 30


def test_error_classes_keep_their_builtin_bases():
    """``except ValueError`` / ``except RuntimeError`` in users' code still catches the project's errors."""
    from orchestrate.controllers.dixon.compiled import KernelBuildError
    from orchestrate.controllers.dixon.gains import GainError
    from orchestrate.cosim.master import SimulationConfigError
    from orchestrate.plant.adapter import PlantError
    from orchestrate.results.result import ColumnError

    assert issubclass(GainError, ValueError) and issubclass(SimulationConfigError, ValueError)
    assert issubclass(PlantError, RuntimeError) and issubclass(KernelBuildError, RuntimeError)
    assert issubclass(ColumnError, KeyError) and issubclass(FileAccessError, OSError)
    assert issubclass(SimulationInterrupted, SimulationError) and issubclass(SimulationInterrupted, Interrupted)


def _builtin_raises() -> list[tuple[str, str, str, int]]:
    """``(file, enclosing function, exception, line)`` of every ``raise <builtin exception>``."""
    found = []
    for _, path, tree in _modules():
        rel = path.relative_to(PACKAGE).as_posix()

        def walk(node: ast.AST, scope: tuple[str, ...]) -> None:
            for child in ast.iter_child_nodes(node):
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    walk(child, scope + (child.name,))
                    continue
                if isinstance(child, ast.Raise) and child.exc is not None:
                    exc = child.exc.func if isinstance(child.exc, ast.Call) else child.exc
                    if isinstance(exc, ast.Attribute) and isinstance(exc.value, ast.Name) and exc.value.id == "builtins":
                        exc = ast.Name(exc.attr)
                    if isinstance(exc, ast.Name) and exc.id in BUILTIN_EXCEPTIONS:
                        found.append((rel, ".".join(scope), exc.id, child.lineno))
                walk(child, scope)

        walk(tree, ())
    return found


def test_no_builtin_exception_is_raised_on_purpose():
    raises = _builtin_raises()
    bad = [f"orchestrate/{f}:{line} ({scope}): raise {exc}" for f, scope, exc, line in raises
           if (f, scope, exc) not in ALLOWED_BUILTIN_RAISES]
    assert not bad, ("raise a WmrCosimError subclass (with the builtin as a second base) instead:\n" + "\n".join(bad))
    stale = set(ALLOWED_BUILTIN_RAISES) - {(f, scope, exc) for f, scope, exc, _ in raises}
    assert not stale, f"allow-list entries that match no raise any more: {sorted(stale)}"


def test_the_scan_flags_a_builtin_raise(tmp_path, monkeypatch):
    """The raise scan is not vacuous: a module with ``raise ValueError(...)`` is reported."""
    pkg = tmp_path / "orchestrate"
    pkg.mkdir()
    (pkg / "bad.py").write_text("def f(x):\n    if x < 0:\n        raise ValueError('negative')\n    return x\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", pkg)
    assert _builtin_raises() == [("bad.py", "f", "ValueError", 3)]


# ------------------------------------------------------------------------------------------------
# the CLI: one handler for every subcommand
# ------------------------------------------------------------------------------------------------
def _stderr_lines(capsys) -> list[str]:
    return capsys.readouterr().err.strip().splitlines()


def test_kernel_build_error_is_one_line_exit_2(built_fmus, tmp_path, monkeypatch, capsys):
    """``run --compiled`` without gcc: KernelBuildError gives one line and exit code 2, not a traceback."""
    no_gcc = tmp_path / "bin"
    no_gcc.mkdir()
    monkeypatch.setenv("PATH", str(no_gcc))                      # no gcc on PATH
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))  # and no kernel built before
    monkeypatch.setattr(compiled, "_loaded", {})                  # nor one loaded by an earlier test
    rc = main(["run", "--compiled", "--stop-time", "1", "--quiet", "--no-plots", "--out", str(tmp_path / "out")])
    err = _stderr_lines(capsys)
    assert rc == 2
    assert err == ["wmr-cosim: error: cannot build the compiled Dixon controller: gcc not found on PATH "
                   "(install gcc, or use the pure-Python path)"], err


def test_unexpected_exception_is_a_bug_with_traceback_and_hint(built_fmus, tmp_path, monkeypatch, capsys):
    def broken(*args, **kwargs):
        return 1 / 0

    monkeypatch.setattr(cli_run_module, "run_scenario", broken)
    argv = ["run", "--stop-time", "1", "--quiet", "--no-plots", "--out", str(tmp_path / "out")]
    rc = main(argv)
    err = _stderr_lines(capsys)
    assert rc == 1
    assert err[0] == "Traceback (most recent call last):" and "ZeroDivisionError: division by zero" in err
    assert err[-1] == BUG_HINT == ("wmr-cosim: internal error: this is a bug in wmr-cosim; "
                                   "please report it with the traceback above")
    with pytest.raises(ZeroDivisionError):  # --debug re-raises
        main(["--debug", *argv])


def test_interrupted_run_exits_130_with_its_message(built_fmus, tmp_path, monkeypatch, capsys):
    def interrupted(*args, **kwargs):
        rows = SimulationResult(("time",), np.zeros((50, 1)))
        raise SimulationInterrupted("interrupted at t = 0.5 s; 50 rows kept", rows)

    monkeypatch.setattr(cli_run_module, "run_scenario", interrupted)
    out = tmp_path / "out"
    rc = main(["run", "--stop-time", "1", "--quiet", "--no-plots", "--out", str(out)])
    assert rc == 130
    assert _stderr_lines(capsys) == [f"wmr-cosim: interrupted at t = 0.5 s; 50 rows kept "
                                     f"(the 50 rows before it are in {out}/result.csv)"]


def test_delegated_subcommands_use_the_same_handler(monkeypatch, tmp_path, capsys):
    """``inspect`` (an entry point parsing its own argv) reports through run_command too."""
    fmu = str(tmp_path / "x.fmu")

    def raising(exc):
        def f(*args, **kwargs):
            raise exc
        return f

    monkeypatch.setattr(cli_inspect_module, "inspect_fmu", raising(ZeroDivisionError("boom")))
    assert cli_inspect([fmu]) == 1
    err = _stderr_lines(capsys)
    assert err[0] == "Traceback (most recent call last):" and err[-1] == BUG_HINT
    assert main(["inspect", fmu]) == 1
    assert _stderr_lines(capsys)[-1] == BUG_HINT
    monkeypatch.setattr(cli_inspect_module, "inspect_fmu", raising(KeyboardInterrupt()))
    assert main(["inspect", fmu]) == 130
    assert _stderr_lines(capsys) == ["wmr-cosim: interrupted"]
    monkeypatch.setattr(cli_inspect_module, "inspect_fmu", raising(PermissionError(13, "Permission denied", fmu)))
    assert main(["inspect", fmu]) == 2
    assert _stderr_lines(capsys) == [f"wmr-cosim: error: [Errno 13] Permission denied: '{fmu}'"]


def test_run_command_reports_each_kind(capsys):
    class Bad(WmrCosimError, ValueError):
        pass

    def raising(exc):
        def f():
            raise exc
        return f

    assert run_command(lambda: 0) == 0
    assert run_command(raising(Bad("first line\nsecond line"))) == 2
    assert _stderr_lines(capsys) == ["wmr-cosim: error: first line"]
    assert run_command(raising(Interrupted("interrupted; finished runs are in out/runs"))) == 130
    assert _stderr_lines(capsys) == ["wmr-cosim: interrupted; finished runs are in out/runs"]
    assert run_command(raising(KeyboardInterrupt()), debug=True) == 130   # Ctrl-C is never a traceback
    assert _stderr_lines(capsys) == ["wmr-cosim: interrupted"]
    with pytest.raises(Bad):
        run_command(raising(Bad("x")), debug=True)
    assert run_command(raising(ValueError("a builtin from a bug"))) == 1    # not a project error
    assert _stderr_lines(capsys)[-2:] == ["ValueError: a builtin from a bug", BUG_HINT]
    assert report_exception(Bad("")) == 2
    assert _stderr_lines(capsys) == ["wmr-cosim: error: Bad"]

    @reports_errors
    def entry(argv=None) -> int:
        """An entry point."""
        raise Bad(f"bad {argv}")

    assert entry(["x"]) == 2 and entry.__doc__ == "An entry point."
    assert _stderr_lines(capsys) == ["wmr-cosim: error: bad ['x']"]


def test_file_access_error_keeps_the_os_error_message(tmp_path):
    for make in (lambda: os.rename(tmp_path / "a", tmp_path / "b"), lambda: open(tmp_path),
                 lambda: (tmp_path / "no" / "x").write_text("")):
        with pytest.raises(OSError) as info:
            make()
        new = FileAccessError.from_os_error(info.value)
        assert str(new) == str(info.value) and new.errno == info.value.errno
        assert isinstance(new, OSError) and isinstance(new, WmrCosimError)
    assert str(FileAccessError.from_os_error(OSError("no errno"))) == "no errno"


def test_an_interruption_keeps_its_signal_and_names_where_the_runs_are(capsys):
    """``Interrupted.kept`` (the sweep's and the robustness study's Ctrl-C/SIGTERM path): the exit code
    is 128 + the signal that arrived (130 for Ctrl-C, 143 for SIGTERM, as a shell reports them) and the
    one line names the folder of the finished runs."""
    import signal

    def raising(exc):
        def f():
            raise Interrupted.kept(exc, "out/runs.csv")
        return f

    assert run_command(raising(SignalReceived(signal.SIGTERM))) == 128 + 15
    assert _stderr_lines(capsys) == ["wmr-cosim: terminated; finished runs are in out/runs.csv"]
    assert run_command(raising(SignalReceived(signal.SIGHUP))) == 128 + 1
    assert _stderr_lines(capsys) == ["wmr-cosim: terminated; finished runs are in out/runs.csv"]
    assert run_command(raising(KeyboardInterrupt())) == 130          # plain Ctrl-C: no signum, no word
    assert _stderr_lines(capsys) == ["wmr-cosim: interrupted; finished runs are in out/runs.csv"]
