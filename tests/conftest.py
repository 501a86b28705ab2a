"""Suite-wide fixtures."""

import pytest


@pytest.fixture(autouse=True, scope="session")
def _private_cache(tmp_path_factory):
    """The on-disk cache of cognitive maps (snap_behav.cache) in a folder of this test run,
    never the user's ~/.cache: tests neither read another run's entries nor leave any."""
    mp = pytest.MonkeyPatch()
    mp.setenv("SNAP_BEHAV_CACHE", str(tmp_path_factory.mktemp("snap-behav-cache")))
    yield
    mp.undo()


@pytest.fixture(autouse=True)
def _package_log_level():
    """A command run in-process sets the ``snap_behav`` logger's level (``--quiet``: ERROR);
    put it back after each test, so a later test's ``caplog`` sees the package's warnings
    whatever ran before it."""
    import logging

    logger = logging.getLogger("snap_behav")
    level = logger.level
    yield
    logger.setLevel(level)
