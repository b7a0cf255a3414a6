import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
LEAP_DATA = Path(os.environ.get("PALMPICK_LEAP_DATA", REPO.parent / "shared" / "data" / "leap"))


@pytest.fixture(scope="session")
def arm():
    from palmpick.config import load_config

    return load_config().arm


@pytest.fixture(scope="session")
def config():
    from palmpick.config import load_config

    return load_config()


def run_cli(*args: str, stdin: str | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    """Run the installed `palmpick` entry point as a user would."""
    exe = Path(sys.executable).with_name("palmpick")
    return subprocess.run(
        [str(exe), *args], input=stdin, capture_output=True, text=True, timeout=timeout, cwd=REPO
    )


@pytest.fixture(scope="module")
def live_sim_dragged(tmp_path_factory):
    """A live session as `palmpick serve --hand dragged` runs it: the real loop on the MuJoCo arm, the
    page on a free port, recorded to a temporary MCAP. One per test module: the tests of a module share
    it in the order they are written, and no module sees another's modes, picks or hand."""
    from palmpick.config import load_config
    from palmpick.hmi.live import start_live
    from palmpick.hmi.server import ServeOptions

    session = start_live(
        load_config(),
        "sim",
        "dragged",
        ServeOptions(port=0),
        tmp_path_factory.mktemp("hmi") / "s.mcap",
        fruits=3,
    )
    yield session
    session.close(park=False)
