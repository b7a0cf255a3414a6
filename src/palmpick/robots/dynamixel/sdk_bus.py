"""The direct Dynamixel bus through ROBOTIS' dynamixel-sdk (Protocol 1.0), e.g. a U2D2 on /dev/ttyUSB0.

A thin layer: named control-table items instead of raw addresses, errors instead of result codes, and a
configurable USB latency (the SDK assumes 16 ms; a U2D2 set to latency_timer 1, or a pty, answers in far
less, and the SDK's timeout is 2 x latency + 2 ms per packet).
"""

from __future__ import annotations

import logging
import os
import select
import time
from typing import Any

from palmpick.errors import DeviceNotFound, PalmpickError
from palmpick.robots.dynamixel.control_table import ControlItem, control_table, model_by_number

log = logging.getLogger(__name__)


class BusError(PalmpickError):
    """A servo did not answer, or answered with a corrupted packet."""


def _sdk() -> Any:  # dynamixel_sdk ships no types
    try:
        import dynamixel_sdk
    except ImportError as exc:  # the [hw] extra
        raise DeviceNotFound("dynamixel-sdk is not installed (pip install 'palmpick[hw]')") from exc
    return dynamixel_sdk


class SdkBus:
    def __init__(self, port: str, baud: int, latency_ms: float = 16.0) -> None:
        sdk = _sdk()
        if not os.path.exists(port):
            raise DeviceNotFound(f"serial port {port} does not exist (is the U2D2 / bus adapter plugged in?)")
        latency = float(latency_ms)

        owner = self

        class _Port(sdk.PortHandler):  # type: ignore[name-defined]  # a class of the untyped SDK
            def setPacketTimeout(self, packet_length):  # noqa: N802 (SDK's name)
                self.packet_start_time = self.getCurrentTime()
                self.packet_timeout = self.tx_time_per_byte * packet_length + latency * 2.0 + 2.0

            def readPort(self, length):  # noqa: N802
                # The SDK polls with a zero timeout, spinning a core until the status arrives; wait on the
                # descriptor instead (returns as soon as a byte is there), so the host does not starve
                # whatever else runs on its cores, the emulated bus included.
                if self.ser.in_waiting == 0:
                    select.select([self.ser.fileno()], [], [], 0.001)
                return super().readPort(length)

            def writePort(self, packet):  # noqa: N802
                if owner.on_send is not None:
                    owner.on_send(bytes(packet))
                return super().writePort(packet)

        # called with every packet put on the wire (tests compare it with what the servos executed)
        self.on_send = None

        self._sdk = sdk
        self.port_name = port
        self.port = _Port(port)
        self.packet = sdk.PacketHandler(1.0)
        try:
            ok = self.port.openPort() and self.port.setBaudRate(baud)
        except Exception as exc:  # pyserial raises SerialException / OSError
            raise DeviceNotFound(f"cannot open {port}: {exc}") from exc
        if not ok:
            raise DeviceNotFound(f"cannot open {port} at {baud} bps")
        self.baud = baud
        self.retries = 0  # reads asked again after a lost or corrupted status

    def set_baud(self, baud: int) -> None:
        if not self.port.setBaudRate(baud):
            raise BusError(f"{self.port_name}: cannot set {baud} bps")
        self.baud = baud

    def close(self) -> None:
        try:
            self.port.closePort()
        except Exception:  # noqa: BLE001 - closing a vanished port
            pass

    def _check(self, what: str, dxl_id: int, result: int, error: int) -> int:
        if result != self._sdk.COMM_SUCCESS:
            raise BusError(f"servo {dxl_id} {what}: {self.packet.getTxRxResult(result)}")
        return error

    def ping(self, dxl_id: int, retries: int | None = None) -> tuple[str | None, int] | None:
        """(model name or None if unknown, model number), or None when nothing answers."""
        # PING (and the READ of the model number the SDK does after it) changes nothing: asked again like a
        # read. A scan of empty ids costs (1 + read_retries) timeouts each; scan() passes retries=0.
        for _ in range(1 + (self.read_retries if retries is None else retries)):
            try:
                number, result, _error = self.packet.ping(self.port, dxl_id)
            except IndexError:  # the SDK indexes a short model-number status (a byte error that passed)
                continue
            if result == self._sdk.COMM_SUCCESS:
                return model_by_number(number), number
            self._drain()
        return None

    def _drain(self, quiet_s: float = 0.005, max_s: float = 0.2) -> None:
        """After a timeout or a corrupted status: a late status still on its way must not be taken as the
        answer to the next request (Protocol 1.0 has no sequence numbers). Wait until the line is quiet."""
        end = time.monotonic() + max_s
        while time.monotonic() < end:
            time.sleep(quiet_s)
            if self.port.getBytesAvailable() == 0:
                return
            self.port.clearPort()

    # A READ changes nothing in the servo, so a lost or corrupted status packet is simply asked for again;
    # writes are not retried here (an id or baud change that took effect would not answer the retry).
    read_retries = 2

    def read(self, dxl_id: int, item: ControlItem) -> tuple[int, int]:
        """(value, status error byte)."""
        data, err = self.read_block(dxl_id, item.address, item.size)
        return (data[0] if item.size == 1 else data[0] | (data[1] << 8)), err

    def read_block(self, dxl_id: int, address: int, length: int) -> tuple[bytes, int]:
        # readTxRx, not read2ByteTxRx: the SDK's helpers index a short status packet (one whose checksum
        # happened to pass after a byte error) and raise IndexError; here it is one more lost packet.
        for attempt in range(self.read_retries + 1):
            data, r, e = self.packet.readTxRx(self.port, dxl_id, address, length)
            if r == self._sdk.COMM_SUCCESS and len(data) == length:
                return bytes(data), e
            self._drain()
            if attempt < self.read_retries:
                self.retries += 1
        if r == self._sdk.COMM_SUCCESS:
            raise BusError(f"servo {dxl_id} read {length} bytes at {address}: got {len(data)}")
        self._check(f"read {length} bytes at {address}", dxl_id, r, e)
        raise AssertionError("unreachable")

    def write(self, dxl_id: int, item: ControlItem, value: int) -> int:
        item.check(value)
        if item.size == 1:
            r, e = self.packet.write1ByteTxRx(self.port, dxl_id, item.address, value)
        else:
            r, e = self.packet.write2ByteTxRx(self.port, dxl_id, item.address, value)
        return self._check(f"write {item.name}={value}", dxl_id, r, e)

    def sync_write(self, address: int, length: int, data: dict[int, bytes]) -> None:
        group = self._sdk.GroupSyncWrite(self.port, self.packet, address, length)
        for dxl_id, payload in data.items():
            if not group.addParam(dxl_id, list(payload)):
                raise BusError(f"sync write: bad parameter for servo {dxl_id}")
        result = group.txPacket()
        if result != self._sdk.COMM_SUCCESS:
            raise BusError(f"sync write: {self.packet.getTxRxResult(result)}")

    def item(self, model: str, name: str) -> ControlItem:
        return control_table(model)[name]
