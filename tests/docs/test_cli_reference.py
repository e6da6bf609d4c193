"""docs/cli.md's option reference is each parser's current ``--help`` (tests/docs/cli_reference.py).

The reference is generated, not written: after an option is added or changed, run
``.venv/bin/python tests/docs/cli_reference.py`` and commit docs/cli.md. Two checks:

* the options of every subcommand (every ``-x``/``--xyz`` string its ``--help`` prints) are those
  the page lists for it, and the page lists every subcommand -- independent of the Python version,
  whose argparse formats the same parser a little differently (3.13 prints ``-s, --long S``);
* on the Python version the page was generated with (its header says), the text is identical.
"""

from __future__ import annotations

import re
import sys

import pytest

import cli_reference as ref

pytestmark = pytest.mark.slow   # every parser's --help (~1 s in process): the full suite runs it, the fast loop skips it

OPTION = re.compile(r"(?<![\w-])(--?[A-Za-z][\w-]*)")


def _sections(text: str) -> dict[str, str]:
    parts = re.split(r"^### `(wmr-cosim[^`]*)`\n", text, flags=re.M)
    return {parts[i]: parts[i + 1] for i in range(1, len(parts), 2)}


def _options(block: str) -> set[str]:
    body = block.split("```text", 1)[1].split("```", 1)[0] if "```text" in block else block
    return set(OPTION.findall(body))


@pytest.fixture(scope="module")
def live() -> str:
    return ref.generated()


def test_every_subcommand_has_its_options_on_the_page(live):
    page, now = _sections(ref.current()), _sections(live)
    assert set(page) == set(now), f"subcommands: page {sorted(page)}, parsers {sorted(now)}"
    assert len(now) >= 12
    for name in now:
        missing, extra = _options(now[name]) - _options(page[name]), _options(page[name]) - _options(now[name])
        assert not missing and not extra, (f"{name}: options not on the page {sorted(missing)}, on the page but "
                                           f"gone {sorted(extra)}; run .venv/bin/python tests/docs/cli_reference.py")


def test_the_page_is_the_parsers_text_on_its_python(live):
    header = re.search(r"_Python (\d+)\.(\d+), ", ref.current())
    assert header is not None
    if (int(header.group(1)), int(header.group(2))) != sys.version_info[:2]:
        pytest.skip(f"generated on Python {header.group(1)}.{header.group(2)}; the option check above still ran")
    assert ref.current() == live, "docs/cli.md is stale: run .venv/bin/python tests/docs/cli_reference.py"


def test_the_option_check_sees_a_missing_option():
    """The comparison itself: an option dropped from a section is found."""
    text = ref.current()
    page = _sections(text)
    run = page["wmr-cosim run"]
    assert "--stop-time" in _options(run)
    assert "--stop-time" not in _options(run.replace("--stop-time", "--stop_time"))
