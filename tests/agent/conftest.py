"""Shared fixtures of the agent tests: small runs with the shipped controller."""

import pytest

from snap_behav.agent.policy import default_controller
from snap_behav.catalog import Venue, load_venue
from snap_behav.layouts.ascii import parse_ascii
from snap_behav.layouts.tasks import Task
from tests.conftest import ascii_plan

OPEN_ROOM = ascii_plan("openroom", cell_size=1.0, P="role: start, name: start",
                       G="role: goal, name: goal", rows="""
    ##################
    #................#
    #................#
    #..P.............#
    #................#
    #............G...#
    #................#
    ##################
    """)


@pytest.fixture(scope="session")
def controller():
    return default_controller()


@pytest.fixture(scope="session")
def deepmind():
    return load_venue("deepmind")


@pytest.fixture(scope="session")
def open_room():
    layout = parse_ascii(OPEN_ROOM, source="<open room>")
    task = Task("V1", layout.point("start"), layout.point("goal"), time_limit=30.0)
    return Venue(layout, (task,))
