"""The onboard core's own GoogleTest suite, plain and under ASan + UBSan, through `cmdash core test`."""

import os

import pytest

from tests.conftest import run_cli


@pytest.mark.parametrize("sanitize", [False, True], ids=["plain", "asan-ubsan"])
def test_core_googletest_suite(sanitize):
    if os.environ.get("CMDASH_SKIP_CORE_TESTS"):
        pytest.skip("CMDASH_SKIP_CORE_TESTS set")
    args = ["core", "test"] + (["--sanitize"] if sanitize else [])
    r = run_cli(args)
    assert r.exit_code == 0, r.stdout + r.stderr
    assert "100% tests passed" in r.stdout
