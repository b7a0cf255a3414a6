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
