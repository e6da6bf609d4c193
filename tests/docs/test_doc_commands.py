"""Every command the docs show is run (or, for the long studies, parsed) by this file.

The convention (docs/cli.md says it too): a command meant to be typed is a ``$ ...`` line in a
fenced ```` ```console ```` block of README.md, docs/*.md or fmus/README.md; ``# ...`` after it is a
comment. What happens to each ``$ wmr-cosim ...`` line, in the order of its page, in a fresh folder
per page that holds links to the project's ``fmus/``, ``modelica/`` and ``examples/``:

* ``run``, ``simulate``, ``inspect`` and ``compare`` (of two files) are **run** when every input file
  they name exists there (the project's FMUs, or a file an earlier command of the page wrote). ``run``
  and ``simulate`` get ``--stop-time 0.5 --no-plots`` appended (argparse takes the last value): what is
  tested is that the command, its options and its files work and exit 0 -- not the figures the docs
  quote, which come from the full runs and are each checked by the tests of their module. 0.5 s is
  50 steps of the default h = 0.01 s (500 of the pages' --step 0.001): every option is parsed, the
  plant loaded and initialised, the loop and the result store run, whatever the span; 2 s tested
  nothing more and cost about 1 CPU-s more per run at h = 1 ms (the friction plant's: 3.5 against 2.4). ``compare``
  may exit 1 (a signal outside the tube is its result, not a failure).
* The studies (``sweep``, ``robustness``, ``benchmark-controllers``, ``compare-cascades``,
  ``motor-analysis``), ``build`` and ``compare --toolchain`` take minutes, and a command naming a
  file the reader brings (``OtherRobot.fmu``) cannot run here: these are **parsed** by the
  subcommand's own parser, in-process, stopping right after a successful parse -- every option and
  value must be accepted, which is what goes stale in docs. Their ``--help`` is checked with the
  option reference (tests/docs/test_cli_reference.py).
* Inline mentions (`` `wmr-cosim robustness --noise 1e-3 ...` `` in a sentence) are parsed the same way.
* Any other ``$`` command must be listed in ``ELSEWHERE`` with the test that runs it.

README.md's set-up block must be the two commands ``.ci/run`` runs, verbatim.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import re
import shlex
from pathlib import Path

import pytest

from orchestrate.cli import main

ROOT = Path(__file__).resolve().parents[2]
PAGES = sorted([ROOT / "README.md", ROOT / "fmus" / "README.md", *(ROOT / "docs").glob("*.md")])
RUN = {"run", "simulate", "inspect", "compare"}
CHEAP = {"run": ["--stop-time", "0.5", "--no-plots"], "simulate": ["--stop-time", "0.5", "--no-plots"]}
OUTPUT_OPTIONS = {"--out", "--output-file", "--write-interface"}
INPUT_SUFFIXES = (".fmu", ".csv", ".toml", ".mat", ".mo", ".opt")
#: ``$`` commands that are not ``wmr-cosim``: the test that runs each.
ELSEWHERE = {
    "pytest examples/test_my_plant.py": "tests/testing/test_assertions.py::test_the_plugin_serves_a_users_test_file",
}


def console_commands(text: str) -> list[str]:
    """The ``$ `` lines of the ```` ```console ```` blocks, comments cut, in order."""
    out, inside = [], False
    for line in text.splitlines():
        fence = line.strip()
        if fence.startswith("```"):
            inside = fence == "```console" if not inside else False
            continue
        if inside and line.startswith("$ "):
            out.append(" ".join(shlex.split(line[2:], comments=True)))
    return out


def inline_commands(text: str) -> list[str]:
    """``wmr-cosim <subcommand> ...`` written in backticks inside the prose (not in a code block)."""
    prose = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    found = re.findall(r"`(?:\.venv/bin/)?(wmr-cosim [a-z][^`]*)`", prose.replace("\n", " "))
    # a subcommand's bare name (`wmr-cosim simulate`) names it; a synopsis ([--x X], FMU, ...) is no command
    return [c for c in found if len(c.split()) >= 3
            and not re.search(r"[\[\]<>{}|…]|\.\.\.|\bFMU\b|\bRESULT\b|\bSCENARIO\b|\bREFERENCE\b", c)]


def other_fences_with_commands(text: str) -> list[str]:
    """``wmr-cosim`` lines in fenced blocks that are not ``console`` (``bash``, bare ...), which this
    file would not run; README's set-up block is checked against ``.ci/run`` instead."""
    out, lang = [], None
    for line in text.splitlines():
        fence = line.strip()
        if fence.startswith("```"):
            lang = fence[3:] if lang is None else None
            continue
        if lang is not None and lang != "console" and re.match(r"^\s*(\.venv/bin/)?wmr-cosim \w", line):
            out.append(line.strip())
    return out


class _Parsed(BaseException):
    """Raised right after a successful parse: not an ``Exception``, so no handler of the CLI catches it."""


def parse_only(command: str, monkeypatch) -> argparse.Namespace:
    """Parse ``command`` (``wmr-cosim ...``) with the parser its subcommand builds, run nothing."""
    original = argparse.ArgumentParser.parse_args

    def stop(self, args=None, namespace=None):
        raise _Parsed(original(self, args, namespace))

    argv = shlex.split(command)[1:]
    with monkeypatch.context() as m:
        m.setattr(argparse.ArgumentParser, "parse_args", stop)
        err = io.StringIO()
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                code = main(argv)
        except _Parsed as done:
            return done.args[0]
    raise AssertionError(f"{command!r} was not accepted by its parser (exit {code}): {err.getvalue().strip()}")


def _inputs(argv: list[str]) -> list[str]:
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
            continue
        if a in OUTPUT_OPTIONS:
            skip = True
            continue
        if a.endswith(INPUT_SUFFIXES):
            out.append(a)
    return out


def _all_commands() -> list[tuple[Path, str]]:
    return [(p, c) for p in PAGES for c in console_commands(p.read_text(encoding="utf-8"))]


def test_the_convention_is_kept():
    """Commands are in console blocks (else this file would not see them), and there are some."""
    stray = {p.relative_to(ROOT).as_posix(): other_fences_with_commands(p.read_text(encoding="utf-8")) for p in PAGES}
    stray["README.md"] = [c for c in stray.get("README.md", []) if not c.startswith("python3 -m venv")]
    stray = {k: v for k, v in stray.items() if v}
    assert not stray, f"wmr-cosim commands outside ```console blocks (write them as '$ wmr-cosim ...'): {stray}"
    commands = _all_commands()
    assert len(commands) >= 25
    others = {c for _, c in commands if not c.startswith("wmr-cosim ")}
    assert others <= set(ELSEWHERE), f"commands no test runs: {sorted(others - set(ELSEWHERE))}"
    for where in ELSEWHERE.values():
        file, _, name = where.partition("::")
        assert re.search(rf"^def {name}\(", (ROOT / file).read_text(encoding="utf-8"), re.M), where


def test_the_readme_set_up_is_what_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    ci_commands = [ci[i + 1] for i, line in enumerate(ci) if line.startswith("# README command")]
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"## Set-up[^\n]*\n\n```bash\n(.*?)```", readme, re.S)
    assert block is not None, "README.md has no set-up block"
    assert block.group(1).strip().splitlines() == ci_commands
    assert len(ci_commands) == 2


@pytest.mark.parametrize("page, command", [(p.relative_to(ROOT).as_posix(), c) for p, c in _all_commands()
                                           if c.startswith("wmr-cosim ")] +
                         [(p.relative_to(ROOT).as_posix(), c) for p in PAGES
                          for c in inline_commands(p.read_text(encoding="utf-8"))])
def test_every_command_is_accepted_by_its_parser(page, command, monkeypatch):
    parse_only(command, monkeypatch)


def test_parse_only_refuses_a_wrong_option(monkeypatch):
    """The parse check can fail: an unknown option and a bad value are refused."""
    with pytest.raises(AssertionError, match="not accepted"):
        parse_only("wmr-cosim robustness --noises 1e-3", monkeypatch)
    with pytest.raises(AssertionError, match="not accepted"):
        parse_only("wmr-cosim run --stop-time soon", monkeypatch)
    assert parse_only("wmr-cosim robustness --seeds 2", monkeypatch).seeds == 2


def _workspace(tmp_path: Path) -> Path:
    for name in ("fmus", "modelica", "examples"):
        (tmp_path / name).symlink_to(ROOT / name, target_is_directory=True)
    return tmp_path


@pytest.mark.slow
@pytest.mark.parametrize("page", [p.relative_to(ROOT).as_posix() for p in PAGES
                                  if any(c.startswith("wmr-cosim ") for c in
                                         console_commands(p.read_text(encoding="utf-8")))])
def test_the_short_commands_run(page, tmp_path, built_fmus, monkeypatch, capsys):
    """Each command through ``main`` (what the ``wmr-cosim`` console script calls) in this process, in
    the page's folder: what is checked is its exit code, which needs no process of its own (no signal,
    no terminal, no interpreter exit); a process per command cost its interpreter start and imports."""
    cwd = _workspace(tmp_path)
    monkeypatch.chdir(cwd)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    ran = 0
    for command in console_commands((ROOT / page).read_text(encoding="utf-8")):
        argv = shlex.split(command)
        if argv[0] != "wmr-cosim" or argv[1] not in RUN or "--toolchain" in argv:
            continue
        if not all((cwd / f).exists() for f in _inputs(argv[2:])):
            continue            # a file the reader brings: parsed above
        full = argv[1:] + CHEAP.get(argv[1], [])
        capsys.readouterr()
        rc = main(full)
        ok = (0, 1) if argv[1] == "compare" else (0,)
        assert rc in ok, f"{page}: {' '.join(full)} exited {rc}: {capsys.readouterr().err.strip()[-1500:]}"
        ran += 1
    if ran == 0:
        pytest.skip(f"{page}: every command is a study, a build or names a file the reader brings (parsed above)")
