"""The communication settings of the paper's interface (2.8.3, Fig. 12): port, baud rate, connect.

Connect opens the robot the port field names (`sim`, a device path = the lower computer, `serial:PORT`,
`dynamixel:PORT`) at the chosen baud and makes it the one the loop drives; Disconnect stops it (knife off,
hold) and lets go of the port. Both run in a thread of their own: connecting to a board takes up to a few
seconds (hello, parameters), and the page, its emergency stop first, must answer meanwhile. The ports found
on this machine are listed (an OpenCM 9.04 enumerates as /dev/ttyACM*, a U2D2 as /dev/ttyUSB*).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

from palmpick.config import PROTOCOL1_BAUDS

log = logging.getLogger(__name__)


def serial_ports() -> list[str]:
    """The serial ports the OS lists, with their description (pyserial); [] without pyserial."""
    try:
        from serial.tools import list_ports
    except ImportError:
        return []
    return [
        f"{p.device} ({p.description})" if p.description not in ("", "n/a") else p.device
        for p in sorted(list_ports.comports(), key=lambda p: p.device)
    ]


class CommunicationPanel:
    def __init__(
        self,
        gui: Any,  # viser's GUI handle (viser is read without types: pyproject.toml)
        port: str,
        baud: int,
        connect: Callable[[str, int], str] | None,
        disconnect: Callable[[], str] | None,
        connected_name: str,
        label: str = "Port",
        hint: str = "sim, a serial port (the lower computer), or dynamixel:PORT (a U2D2 bus)",
        found: Callable[[], list[str]] = serial_ports,
    ) -> None:
        self._connect_fn, self._disconnect_fn = connect, disconnect
        self._busy = threading.Lock()
        fixed = "the robot is chosen when palmpick starts (--robot)" if connect is None else None
        self.port_text = gui.add_text(label, port, hint=hint)
        bauds = tuple(str(b) for b in PROTOCOL1_BAUDS)
        self.baud = gui.add_dropdown(
            "Baud rate", bauds, initial_value=str(baud) if str(baud) in bauds else bauds[0]
        )
        self.connect_button = gui.add_button("Connect", disabled=connect is None, hint=fixed)
        self.disconnect_button = gui.add_button("Disconnect", disabled=disconnect is None, hint=fixed)
        self.status_md = gui.add_markdown(f"connected: {connected_name}" if port else connected_name)
        seen = found()
        self.ports_md = gui.add_markdown(
            f"{label.lower()}s found: " + (", ".join(f"`{p}`" for p in seen) if seen else "none")
        )
        self.connect_button.on_click(lambda _: self._start(self._connect))
        self.disconnect_button.on_click(lambda _: self._start(self._disconnect))

    def _start(self, job: Callable[[], str]) -> None:
        if not self._busy.acquire(blocking=False):
            self.status_md.content = "refused: a connection change is already under way"
            return
        self.connect_button.disabled = self.disconnect_button.disabled = True

        def run() -> None:
            try:
                self.status_md.content = job()
            except Exception as exc:  # noqa: BLE001 - shown on the page; the robot in use stays in use
                log.warning("communication: %s", exc)
                self.status_md.content = f"refused, not changed: {exc}"
            finally:
                self.connect_button.disabled = self._connect_fn is None
                self.disconnect_button.disabled = self._disconnect_fn is None
                self._busy.release()

        threading.Thread(target=run, name="hmi-connect", daemon=True).start()

    def _connect(self) -> str:
        assert self._connect_fn is not None
        port, baud = self.port_text.value.strip(), int(self.baud.value)
        self.status_md.content = f"connecting to `{port}` at {baud} bps…"
        return self._connect_fn(port, baud)

    def _disconnect(self) -> str:
        assert self._disconnect_fn is not None
        self.status_md.content = "disconnecting…"
        return self._disconnect_fn()

    def busy(self) -> bool:
        return self._busy.locked()
