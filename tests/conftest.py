import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # tests' own helper modules


@pytest.fixture(scope="session")
def installed_venv(tmp_path_factory):
    """uvs from a wheel of this checkout plus README's example plugin, in a fresh venv (built once)."""
    from installed_wheel import create_installed_venv
    return create_installed_venv(tmp_path_factory.mktemp("installed"))


@pytest.fixture(scope="session")
def fake_host():
    """A plugin host with the built-in stages and the test fakes of realtime_fakes (fake_arm, ...);
    one for the session: it holds only the registered stage classes."""
    import realtime_fakes

    from uvs_core.testing import builtin_host
    return builtin_host(realtime_fakes)


# Tests that time things on the wall clock: the realtime schedule and its threads, the serial link's
# watchdog, live cameras, signals and kills mid-run (by file or by "realtime" in the test's id), and
# tests marked wall_clock. scripts/test.sh spreads the tests over the cores (pytest-xdist,
# --dist loadgroup); these all go to one worker, one after another, so no two of them run at once.
WALL_CLOCK_FILES = ("test_opencv_camera.py", "test_record_integrity.py", "test_exit_paths.py", "test_serial_arm.py",
                    "test_link.py", "test_viewer.py")


# Realtime runs that render with SAPIEN on the CPU: a neighbour on the other core starves their
# render and physics threads (features go stale), so scripts/test.sh runs them after the others, alone;
# they time things on the wall clock too.
ALONE_FILES = ("test_realtime_sim.py", "test_hil.py")


def pytest_configure(config):
    config.addinivalue_line("markers", "wall_clock: times things on the wall clock (one worker runs them all)")
    config.addinivalue_line("markers", "alone: a realtime run that renders (scripts/test.sh runs it alone)")


@pytest.hookimpl(tryfirst=True)  # before xdist reads the groups
def pytest_collection_modifyitems(items):
    for item in items:
        name = item.path.name
        if name in ALONE_FILES:
            item.add_marker(pytest.mark.alone)
        if (name in ALONE_FILES or name in WALL_CLOCK_FILES or "realtime" in item.nodeid
                or item.get_closest_marker("wall_clock")):
            item.add_marker(pytest.mark.wall_clock)
            item.add_marker(pytest.mark.xdist_group("wall_clock"))
        elif "installed_venv" in getattr(item, "fixturenames", ()):  # one worker builds the venv, once
            item.add_marker(pytest.mark.xdist_group("installed_venv"))
