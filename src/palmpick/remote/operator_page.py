"""What the operator's station adds to the browser page (`palmpick operator --serve`): the remote robot's
camera, and the Communication panel as the robot switch: its field is the robot's id on the network, the
robots that answer are listed, Connect leaves the current robot (its lease released: it holds) and takes
the lease of the one named; Disconnect releases the lease (the robot holds)."""

from __future__ import annotations

from palmpick.hmi.robot_view import RobotView
from palmpick.hmi.server import Extras, OperatorInterface
from palmpick.remote import keys
from palmpick.remote.operator_station import OperatorStation, discover_robots


class RobotSwitch:
    def __init__(self, station: OperatorStation) -> None:
        self.station = station
        self.interface: OperatorInterface | None = None  # the page, once built: told of each switch

    def connect(self, text: str, _baud: int | None = None) -> str:
        robot = keys.check_name(text.strip(), "robot id")
        if robot == self.station.robot_id and self.station.has_lease:
            return f"connected: remote {robot} (already)"
        if robot not in discover_robots(self.station.session, 0.5):
            raise ValueError(f"no robot {robot!r} answers on the network")
        self.station.switch(robot)
        if self.interface is not None:
            self.interface.robot_changed(self.view())
        return f"connected: remote {robot}"

    def disconnect(self) -> str:
        self.station.release()
        return f"released remote {self.station.robot_id} (it holds)"

    def found(self) -> list[str]:
        return discover_robots(self.station.session, 0.5)

    def view(self) -> RobotView:
        return RobotView(
            name=f"remote {self.station.robot_id}",
            spec=self.station.robot_id,
            camera=lambda: self.station.camera_image,
            camera_note="the robot station's camera, over the network",
        )


def operator_extras(switch: RobotSwitch, hand_name: str) -> Extras:
    return Extras(
        robot=switch.view(),
        hand_name=hand_name,
        connect=switch.connect,
        disconnect=switch.disconnect,
        port_label="Robot id",
        port_hint="the id of a robot station on the network (palmpick robot-station --id ...)",
        ports_found=switch.found,
    )
