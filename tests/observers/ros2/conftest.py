from __future__ import annotations

from typing import Iterator

import pytest

from tests.observers.ros2.ros2_helpers import Robot
from tests.observers.ros2.ros2_helpers import robot as _robot


@pytest.fixture
def robot() -> Iterator[Robot]:
    yield from _robot()
