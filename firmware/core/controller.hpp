// The lower computer's main program: reads the host's lines, validates them, drives the Dynamixel bus, the
// harvest sequence and the watchdog, and acknowledges every command with the present joint positions and the
// servos' error bytes (docs/protocol.md). Hardware only through BoardIo; no heap; poll() never blocks longer
// than one bus transaction set.
#pragma once

#include <cstddef>
#include <cstdint>

#include "dxl_bus.hpp"
#include "hal.hpp"
#include "harvest.hpp"
#include "knife.hpp"
#include "line_protocol.hpp"
#include "params.hpp"
#include "servo_models.hpp"

namespace pp {

constexpr const char* kFirmwareVersion = "0.1.0";
constexpr int kProtocolVersion = 1;
constexpr int kJoints = 4;
// The `pins` parameter (docs/protocol.md): knife, twist, gripper, DXL DIR pin, two decimal digits each.
constexpr uint32_t kPaperWiring = 6070822;

struct BoardIo {
  ByteStream& host;      // USB CDC (Serial) on the board, a pty in the emulator
  ByteStream& bus_port;  // Serial3 of the 485 EXP on the board, the emulated servo bus on the host
  DigitalOut* bus_dir;   // 485 direction pin, null when the port handler drives it
  Clock& clock;
  DigitalOut& knife_gate;
  PwmOut& twist;
  PwmOut& gripper;
  uint32_t bus_baud;
};

// Acknowledgement flags (hex in every 'A' line).
enum AckFlag : uint8_t {
  kFlagKnife = 0x01,
  kFlagHold = 0x02,     // the watchdog holds the arm
  kFlagFault = 0x04,    // a servo reported overload or overheating: arm held, picks refused
  kFlagMoving = 0x08,   // a servo's Moving flag (status reads only)
  kFlagParams = 0x10,   // the host's parameters are set and consistent
  kFlagStopped = 0x20,  // an 'x' stop holds the arm
  kFlagBus = 0x40,      // a servo did not answer the last read
};

struct JointState {
  const ServoModel* model = nullptr;
  uint8_t id = 0;
  bool present = false;  // answered the last read
  bool usable = false;   // found at init with the expected model number
  uint8_t error = 0;
  int32_t cdeg = 0;
  int32_t goal_cdeg = 0;
  bool moving = false;
  uint8_t temperature = 0;
};

class Controller : public ArmMotion {
 public:
  // board_pins: the image's [board] wiring; a host sending another `pins` is refused (docs/protocol.md).
  // Not a BoardIo member: BoardIo stays an aggregate under arduino-cli's -std=gnu++11 (platform.txt).
  explicit Controller(const BoardIo& io, uint32_t board_pins = kPaperWiring);
  void begin();
  void poll();

  // The emulator logs every executed command through this hook (the fault tests compare it with what the
  // host sent); the board leaves it unset.
  using ExecHook = void (*)(void* ctx, const char* line, size_t len);
  void set_exec_hook(ExecHook hook, void* ctx) {
    exec_hook_ = hook;
    exec_ctx_ = ctx;
  }

  bool move_to(const int32_t* servo_cdeg, int32_t speed_cdeg_s) override;
  bool arrived(int32_t tolerance_cdeg) override;
  void present(int32_t* servo_cdeg) override;

  const JointState& joint(int j) const { return joints_[j]; }
  const Harvest& harvest() const { return harvest_; }
  bool holding() const { return hold_; }
  bool faulted() const { return fault_; }
  uint32_t bad_lines() const { return bad_lines_; }
  uint32_t watchdog_holds() const { return watchdog_holds_; }

 private:
  void handle_line(const char* line, size_t len);
  void execute(const Command& c, const char* line, size_t len);
  void exec_control(const Command& c, const char* line, size_t len);
  bool exec_params(const Command& c);
  bool motion_allowed(uint16_t seq);
  bool pose_in_limits(const int32_t* pose) const;
  void init_servos();
  bool read_positions(bool full);
  void react_to_errors();
  void hold_here();
  bool write_goals(const int32_t* cdeg, const uint16_t* speed_values);
  uint8_t flags() const;
  void ack_begin(LineWriter& w, uint16_t seq);
  void send(LineWriter& w, bool cache_for_seq, uint16_t seq, char cmd);
  void nak(uint16_t seq, const char* code, const char* detail = nullptr, char cmd = 0);
  void report_harvest_end();

  BoardIo io_;
  uint32_t board_pins_;
  DxlBus bus_;
  Knife knife_;
  Harvest harvest_;
  Params params_;
  LineFramer framer_;
  JointState joints_[kJoints];
  bool hold_ = true;  // boot: the arm holds where it is until the host commands it
  bool stopped_ = false;
  bool fault_ = false;
  bool params_from_host_ = false;
  bool servos_ready_ = false;
  uint8_t fault_bits_ = 0;
  uint16_t harvest_seq_ = 0;
  uint32_t last_valid_ms_ = 0;
  uint32_t last_monitor_ms_ = 0;
  uint32_t bad_lines_ = 0;
  uint32_t watchdog_holds_ = 0;
  // At-most-once: a retransmitted line (same seq, letter and CRC) gets the same reply, and is not run twice.
  uint16_t last_seq_ = 0;
  uint16_t last_crc_ = 0;
  uint16_t current_crc_ = 0;
  char last_cmd_ = 0;
  char last_reply_[kLineMax + 8] = {};
  size_t last_reply_len_ = 0;
  ExecHook exec_hook_ = nullptr;
  void* exec_ctx_ = nullptr;
};

}  // namespace pp
