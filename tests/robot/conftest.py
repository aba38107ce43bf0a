"""Fixtures for the robot stack's integration tests: a real stack on a free loopback endpoint."""

from __future__ import annotations

from typing import Iterator

import pytest

from mbd.models.reader import load_model
from mbd.observers.session import free_endpoint
from mbd.robot.launcher.stack import DEFAULT_MODEL, Stack

from .robot_watch import Watch


@pytest.fixture
def stack(tmp_path) -> Iterator[Stack]:
    running = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=tmp_path / "logs")
    running.start()
    try:
        yield running
    finally:
        running.stop()


@pytest.fixture(scope="module")
def shared_stack(tmp_path_factory) -> Iterator[Stack]:
    """One stack for the tests that inject no fault."""
    running = Stack(DEFAULT_MODEL, endpoint=free_endpoint(), log_dir=tmp_path_factory.mktemp("logs"))
    running.start()
    try:
        yield running
    finally:
        running.stop()


@pytest.fixture
def shared_watch(shared_stack: Stack) -> Iterator[Watch]:
    with Watch(load_model(DEFAULT_MODEL), shared_stack.endpoint) as watching:
        yield watching


@pytest.fixture
def watch(stack: Stack) -> Iterator[Watch]:
    with Watch(load_model(DEFAULT_MODEL), stack.endpoint) as watching:
        yield watching
