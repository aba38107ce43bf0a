"""The lazy re-exports and the lazy logger of ``mbd.lazy``: the names resolve, the messages arrive."""

from __future__ import annotations

import logging
import subprocess
import sys

import pytest

from mbd.lazy import LazyLogger, lazy_exports, lazy_logger


def test_a_lazy_logger_is_the_named_logger_once_used() -> None:
    log = lazy_logger("mbd.tests.lazy")
    assert isinstance(log, LazyLogger)
    assert log.name == "mbd.tests.lazy"
    assert log.getEffectiveLevel() == logging.getLogger("mbd.tests.lazy").getEffectiveLevel()
    assert object.__getattribute__(log, "logger") is logging.getLogger("mbd.tests.lazy")


def test_a_library_user_who_configures_logging_gets_the_observer_agents_messages(
    caplog: pytest.LogCaptureFixture,
) -> None:
    log = lazy_logger("mbd.observers.agent")
    with caplog.at_level(logging.INFO, logger="mbd.observers.agent"):
        log.info("observer agent: publish failed: %s", "no route")
        log.warning("observer agent: %s", "lost")
    assert [(r.name, r.levelno, r.getMessage()) for r in caplog.records] == [
        ("mbd.observers.agent", logging.INFO, "observer agent: publish failed: no route"),
        ("mbd.observers.agent", logging.WARNING, "observer agent: lost"),
    ]


@pytest.mark.live  # a fresh interpreter
def test_logging_is_imported_on_the_first_message_only() -> None:
    probe = (
        "import sys\nfrom mbd.lazy import lazy_logger\nlog = lazy_logger('x')\n"
        "before = 'logging' in sys.modules\nlog.debug('nothing')\nprint(before, 'logging' in sys.modules)"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, check=True)
    assert done.stdout.split() == ["False", "True"]


def test_lazy_exports_resolve_on_first_use_and_refuse_unknown_names() -> None:
    getattr_, dir_ = lazy_exports("mbd", {"Diagnoser": "mbd.search.diagnose"})
    from mbd.search.diagnose import Diagnoser

    assert getattr_("Diagnoser") is Diagnoser
    assert "Diagnoser" in dir_()
    with pytest.raises(AttributeError, match="no attribute 'Nothing'"):
        getattr_("Nothing")
