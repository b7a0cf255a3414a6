// palmpick lower computer for the ROBOTIS OpenCM 9.04 + OpenCM 485 EXP (paper 2.1, Fig. 2).
// The program is the firmware core (firmware/core, copied into src/palmpick by the build steps in
// docs/flashing.md); this sketch only binds it to the board's pins and ports. The pins come from the robot
// config's [board] section through palmpick_board.h (generated: firmware/image/gen_board_header.py).
#include <Arduino.h>
#include <Dynamixel2Arduino.h>

#include <new>

#include "opencm904_io.h"
#include "palmpick_board.h"
#include "src/palmpick/controller.hpp"

namespace {

constexpr unsigned long kBusBaud = 1000000;   // [bus] baud of the robot config; the host checks it at connect
constexpr unsigned long kHostBaud = 1000000;  // USB CDC ignores it; kept for an RS232 adapter (paper 2.1)
constexpr float kDxlProtocol = 1.0f;          // MX-28 / AX-12A firmware speaks Protocol 1.0 (library: 2.0)
constexpr uint32_t kWiring = pp::board::pins::kWiring;  // the `pins` parameter: the host must send this

// Serial3 is the OpenCM 485 EXP's Dynamixel bus; the library's constructor allocates its
// DYNAMIXEL::SerialPortHandler for it (with the DIR pin) and the packet buffer, once, before setup().
Dynamixel2Arduino dxl(Serial3, pp::board::pins::kDxlDirPin);
pp::board::UsbStream host(Serial);
pp::board::ArduinoClock clock_source;
pp::board::ServoPwm twist(pp::board::pins::kTwistPin);
pp::board::ServoPwm gripper(pp::board::pins::kGripperPin);
pp::board::PinOut* knife_gate = nullptr;
pp::board::DxlPortStream* bus_port = nullptr;
pp::Controller* controller = nullptr;

// Static storage instead of the heap: placement into these buffers happens once in setup().
alignas(pp::board::PinOut) unsigned char knife_storage[sizeof(pp::board::PinOut)];
alignas(pp::board::DxlPortStream) unsigned char port_storage[sizeof(pp::board::DxlPortStream)];
alignas(pp::Controller) unsigned char controller_storage[sizeof(pp::Controller)];

}  // namespace

void setup() {
  Serial.begin(kHostBaud);
  dxl.begin(kBusBaud);
  dxl.setPortProtocolVersion(kDxlProtocol);
  twist.begin();
  gripper.begin();
  knife_gate = new (knife_storage) pp::board::PinOut(pp::board::pins::kKnifePin);
  bus_port = new (port_storage) pp::board::DxlPortStream(*dxl.getPort());
  const pp::BoardIo io{host, *bus_port, nullptr, clock_source, *knife_gate, twist, gripper, kBusBaud};
  controller = new (controller_storage) pp::Controller(io, kWiring);
  controller->begin();
}

void loop() {
  controller->poll();
}
