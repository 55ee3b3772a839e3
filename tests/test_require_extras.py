"""The CI rule of ``tests/conftest.py``: with ``UUV_REQUIRE_EXTRAS=1`` a skip raised by a failed optional
import fails, wherever it is raised (collection, fixture, test); any other skip stays a skip.

Each test runs pytest in a subprocess (under a timeout) on small test files that import the hooks
of the real conftest.
"""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

CONFTEST = """
import pytest
from tests.conftest import pytest_make_collect_report, pytest_runtest_makereport  # the hooks under test

@pytest.fixture
def needs_missing():
    pytest.importorskip("uuv_no_such_module_fixture")
"""

IN_TESTS = """
import pytest

def test_import_in_test():
    pytest.importorskip("uuv_no_such_module_test")

def test_import_in_fixture(needs_missing):
    pass

def test_too_old():
    pytest.importorskip("pytest", minversion="999")

def test_other_skip():
    pytest.skip("not on this platform")

def test_present_module():
    assert pytest.importorskip("json").dumps(1) == "1"

@pytest.mark.xfail(reason="an expected failure is not an import skip", strict=True)
def test_xfail():
    raise ImportError("expected")
"""

AT_MODULE_LEVEL = """
import pytest

pytest.importorskip("uuv_no_such_module_module")

def test_never_collected():
    pass
"""


@pytest.fixture
def run(pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch):
    """Run pytest in a subprocess on the files made in ``pytester``'s folder, the real conftest's hooks loaded."""
    monkeypatch.setenv("PYTHONPATH", str(REPO))
    pytester.makeconftest(CONFTEST)

    def go(required: str | None, *args: str) -> pytest.RunResult:
        if required is None:
            monkeypatch.delenv("UUV_REQUIRE_EXTRAS", raising=False)
        else:
            monkeypatch.setenv("UUV_REQUIRE_EXTRAS", required)
        return pytester.runpytest_subprocess("-p", "no:cacheprovider", "-rA", *args, timeout=120)

    return go


def test_failed_imports_in_tests_and_fixtures_fail_when_extras_are_required(pytester, run):
    pytester.makepyfile(test_in_tests=IN_TESTS)
    result = run("1")
    # test and minversion skips fail; the fixture's is an error at setup; the rest keep their outcome
    result.assert_outcomes(failed=2, errors=1, skipped=1, passed=1, xfailed=1)
    result.stdout.fnmatch_lines(["*could not import 'uuv_no_such_module_test'*", "*UUV_REQUIRE_EXTRAS=1*"])
    result.stdout.fnmatch_lines(["*could not import 'uuv_no_such_module_fixture'*"])
    result.stdout.fnmatch_lines(["*required is: '999'*"])
    result.stdout.fnmatch_lines(["SKIPPED*not on this platform*"])
    assert result.ret == pytest.ExitCode.TESTS_FAILED


def test_failed_import_at_module_level_fails_collection_when_extras_are_required(pytester, run):
    pytester.makepyfile(test_at_module_level=AT_MODULE_LEVEL)
    result = run("1")
    result.assert_outcomes(errors=1)
    result.stdout.fnmatch_lines(["*could not import 'uuv_no_such_module_module'*"])
    assert result.ret != pytest.ExitCode.OK


@pytest.mark.parametrize("required", [None, "0"])
def test_failed_imports_skip_without_the_variable(pytester, run, required):
    pytester.makepyfile(test_in_tests=IN_TESTS, test_at_module_level=AT_MODULE_LEVEL)
    result = run(required)
    result.assert_outcomes(skipped=5, passed=1, xfailed=1)
    assert result.ret == pytest.ExitCode.OK
