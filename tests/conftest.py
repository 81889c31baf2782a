"""Shared by both pytest suites (tests/integration, tests/python): the
`sanitize_skip` marker.

The sanitizer pass (`make test SANITIZE=1`, tests/README.md "The sanitizer
pass") runs `pytest -m "not sanitize_skip"`: a test marked so runs in the
plain pass only. Mark a test so only when the sanitizers can find nothing in
it that another test of the pass does not already run: a repeat of C paths
(the same processes with other sizes or options), or no C of ours at all
(Python tools, Java, the ARM image under QEMU). The reason says which."""
import pytest


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "sanitize_skip(reason): left out of the sanitizer pass (make test SANITIZE=1): the reason "
                   "says why the sanitizers would find nothing new in it")


def pytest_collection_modifyitems(config, items):
    for item in items:
        for mark in item.iter_markers("sanitize_skip"):
            if not mark.kwargs.get("reason"):
                raise pytest.UsageError(f"{item.nodeid}: sanitize_skip needs a reason=")
