"""``compare_with_compiler``'s refusals of its model list: one line of CompilerCompareError before any build,
any back end or any run (so none of them needs rumoca). The messages are the ones the CLI prints."""

from __future__ import annotations

import pytest

from orchestrate.studies.compiler_compare import CompilerCompareError, compare_with_compiler


def test_an_empty_model_list_is_refused():
    with pytest.raises(CompilerCompareError, match="the list of models is empty"):
        compare_with_compiler(models=[])


def test_another_library_needs_its_models_named(tmp_path):
    lib = tmp_path / "Lib.mo"
    lib.write_text("model M\n  Real x(start = 1);\nequation\n  der(x) = -x;\nend M;\n")
    with pytest.raises(CompilerCompareError, match="name the models of your library"):
        compare_with_compiler(library=lib)


def test_the_model_list_is_checked_before_the_back_end():
    with pytest.raises(CompilerCompareError, match="the list of models is empty"):
        compare_with_compiler(models=[], compiler="no-such-compiler")
