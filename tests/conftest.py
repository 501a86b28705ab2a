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


@pytest.fixture
def tmp_cache(tmp_path, monkeypatch):
    """A fresh, empty disk cache for one test (``SNAP_BEHAV_CACHE`` set to a folder not made
    yet); returns that folder. Modules about the cache use it for every test through
    ``pytestmark = pytest.mark.usefixtures("tmp_cache")``."""
    from snap_behav import cache

    monkeypatch.setenv(cache.ENV, str(tmp_path / "cache"))
    return tmp_path / "cache"


def refused(fn, *args, **kw) -> str:
    """The message of the :class:`~snap_behav.errors.LayoutError` that ``fn(*args, **kw)``
    raises, asserted to be one line."""
    from snap_behav.errors import LayoutError

    with pytest.raises(LayoutError) as exc:
        fn(*args, **kw)
    text = str(exc.value)
    assert "\n" not in text, text
    return text


def ascii_plan(name: str, rows: str, *, cell_size: float | None = None, **legend: str) -> str:
    """The text of an ASCII map file: the front-matter header (``name``, ``cell_size`` when
    given, one legend line per keyword, e.g. ``D="role: door, name: gate"``), then ``rows``
    (dedented, leading blank lines dropped)."""
    import textwrap

    head = ["---", f"name: {name}"]
    if cell_size is not None:
        head.append(f"cell_size: {cell_size}")
    head += ["legend:", *(f"  {k}: {{{v}}}" for k, v in legend.items()), "---"]
    return "\n".join(head) + "\n" + textwrap.dedent(rows).lstrip("\n")


def load_benchmark(name: str):
    """The module ``benchmarks/<name>.py`` (benchmarks are scripts, not a package)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
