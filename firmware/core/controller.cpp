#include "controller.hpp"

#include <cstring>

namespace pp {
namespace {

constexpr uint32_t kMonitorPeriodMs = 20;  // position reads while the firmware itself moves the arm
constexpr uint32_t kIdleMonitorMs = 100;   // fault watch while the host is silent
constexpr uint8_t kFaultBits = dxl::kErrOverload | dxl::kErrOverheating;

int32_t abs32(int32_t v) {
  return v < 0 ? -v : v;
}

}  // namespace

Controller::Controller(const BoardIo& io, uint32_t board_pins)
    : io_(io),
      board_pins_(board_pins),
      bus_(io.bus_port, io.clock, io.bus_dir, io.bus_baud),
      knife_(io.knife_gate),
      harvest_(knife_, io.twist, io.gripper, *this) {
  params_.set(kPins, static_cast<int32_t>(board_pins));  // so the `v` hash covers the wiring from boot
}

void Controller::begin() {
  knife_.off();
  harvest_.home_tools(params_);
  init_servos();
  hold_here();
  last_valid_ms_ = io_.clock.millis();
  LineWriter w;
  w.begin('B', 0);
  w.add_kv_str("fw", kFirmwareVersion);
  w.add_kv("proto", kProtocolVersion);
  send(w, false, 0, 0);
}

void Controller::init_servos() {
  servos_ready_ = true;
  for (int j = 0; j < kJoints; ++j) {
    JointState& js = joints_[j];
    js.id = static_cast<uint8_t>(params_.get(static_cast<ParamIndex>(kId1 + j)));
    js.model = find_model(static_cast<uint16_t>(params_.get(static_cast<ParamIndex>(kModel1 + j))));
    js.usable = false;
    uint8_t buf[2];
    uint8_t err = 0;
    if (js.model && bus_.read(js.id, addr::kModelNumber, 2, buf, &err) == BusResult::kOk &&
        dxl::le16(buf) == js.model->model_number) {
      js.usable = true;
      // Torque on holds the present position (e-manual: Goal Position follows Present Position at power-up).
      bus_.write8(js.id, addr::kTorqueEnable, 1, &err);
    }
    servos_ready_ = servos_ready_ && js.usable;
  }
}

bool Controller::read_positions(bool full) {
  bool all = true;
  for (int j = 0; j < kJoints; ++j) {
    JointState& js = joints_[j];
    if (!js.model) {
      js.present = false;
      all = false;
      continue;
    }
    // Protocol 1.0 has no SYNC_READ: one READ round trip per servo. The full read takes addr 36..46
    // (position, speed, load, voltage, temperature, registered, moving) in one packet.
    uint8_t buf[11];
    uint8_t err = 0;
    const uint8_t len = full ? 11 : 2;
    if (bus_.read(js.id, addr::kPresentPosition, len, buf, &err) != BusResult::kOk) {
      js.present = false;
      all = false;
      continue;
    }
    const uint16_t tick = dxl::le16(buf);
    if (tick >= js.model->resolution) {
      js.present = false;
      all = false;
      continue;
    }
    js.present = true;
    js.error = err;
    js.cdeg = ticks_to_cdeg(*js.model, tick);
    if (full) {
      js.temperature = buf[addr::kPresentTemperature - addr::kPresentPosition];
      js.moving = buf[addr::kMoving - addr::kPresentPosition] != 0;
    }
  }
  react_to_errors();
  return all;
}

void Controller::react_to_errors() {
  uint8_t bits = 0;
  bool all_present = true;
  for (const auto& js : joints_) {
    if (js.present) bits |= js.error;
    all_present = all_present && js.present;
  }
  if (bits & kFaultBits) {
    if (!fault_) {
      // Overload or overheating (the servo's own Alarm Shutdown drops its torque): knife off first, abort
      // the pick, hold every other joint where it is, and refuse motion until the error clears.
      knife_.off();
      harvest_.abort("servo_fault");
      fault_ = true;
      fault_bits_ = bits & kFaultBits;
      hold_here();
    }
  } else if (fault_ && all_present) {
    fault_ = false;
    fault_bits_ = 0;
    uint8_t err = 0;
    for (const auto& js : joints_)
      if (js.usable) bus_.write8(js.id, addr::kTorqueEnable, 1, &err);
    hold_here();
  }
}

bool Controller::write_goals(const int32_t* cdeg, const uint16_t* speed_values) {
  uint8_t ids[kJoints];
  uint8_t data[kJoints * 4];
  uint8_t n = 0;
  for (int j = 0; j < kJoints; ++j) {
    const JointState& js = joints_[j];
    // Only to a servo found with the configured model: another model's ticks mean another angle (an MX-28
    // told AX-12A tick 512 turns to -135 deg).
    if (!js.model || !js.usable) continue;
    uint16_t tick = 0;
    if (!cdeg_to_ticks(*js.model, cdeg[j], &tick)) return false;
    ids[n] = js.id;
    // Goal Position (30) and Moving Speed (32) are adjacent: one SYNC_WRITE of 4 bytes per servo.
    dxl::put_le16(&data[n * 4], tick);
    dxl::put_le16(&data[n * 4 + 2], speed_values[j]);
    ++n;
  }
  for (int j = 0; j < kJoints; ++j) joints_[j].goal_cdeg = cdeg[j];
  return bus_.sync_write(addr::kGoalPosition, 4, ids, data, n) == BusResult::kOk;
}

bool Controller::move_to(const int32_t* servo_cdeg, int32_t speed_cdeg_s) {
  // Joints share one speed bound: each joint's Moving Speed is scaled by its share of the largest move, so
  // all arrive together and none exceeds the bound (never 0 = "no speed control", which would jump).
  int32_t max_delta = 0;
  for (int j = 0; j < kJoints; ++j) {
    const int32_t d = abs32(servo_cdeg[j] - joints_[j].cdeg);
    if (d > max_delta) max_delta = d;
  }
  uint16_t speeds[kJoints];
  for (int j = 0; j < kJoints; ++j) {
    const JointState& js = joints_[j];
    if (!js.model) {
      speeds[j] = 1;
      continue;
    }
    const int32_t d = abs32(servo_cdeg[j] - js.cdeg);
    const uint32_t v = max_delta > 0
                           ? static_cast<uint32_t>((static_cast<int64_t>(speed_cdeg_s) * d) / max_delta)
                           : static_cast<uint32_t>(speed_cdeg_s);
    speeds[j] = speed_value(*js.model, v);
  }
  return write_goals(servo_cdeg, speeds);
}

bool Controller::arrived(int32_t tolerance_cdeg) {
  for (const auto& js : joints_) {
    if (!js.present || abs32(js.cdeg - js.goal_cdeg) > tolerance_cdeg) return false;
  }
  return true;
}

void Controller::present(int32_t* servo_cdeg) {
  // What a pick plans from and comes back to: where the arm is, clamped into the limits in force (a 'p' may
  // have narrowed them since the arm got there), so no goal the pick writes lies outside them.
  for (int j = 0; j < kJoints; ++j) {
    const int32_t v = joints_[j].present ? joints_[j].cdeg : joints_[j].goal_cdeg;
    const int32_t lo = params_.get(static_cast<ParamIndex>(kLo1 + j));
    const int32_t hi = params_.get(static_cast<ParamIndex>(kHi1 + j));
    servo_cdeg[j] = v < lo ? lo : (v > hi ? hi : v);
  }
}

bool Controller::pose_in_limits(const int32_t* pose) const {
  for (int j = 0; j < kJoints; ++j) {
    const int32_t lo = params_.get(static_cast<ParamIndex>(kLo1 + j));
    const int32_t hi = params_.get(static_cast<ParamIndex>(kHi1 + j));
    uint16_t tick = 0;
    if (pose[j] < lo || pose[j] > hi || !joints_[j].model ||
        !cdeg_to_ticks(*joints_[j].model, pose[j], &tick))
      return false;
  }
  return true;
}

void Controller::hold_here() {
  read_positions(false);
  int32_t here[kJoints];
  uint16_t speeds[kJoints];
  for (int j = 0; j < kJoints; ++j) {
    here[j] = joints_[j].present ? joints_[j].cdeg : joints_[j].goal_cdeg;
    speeds[j] =
        joints_[j].model ? speed_value(*joints_[j].model, static_cast<uint32_t>(params_.get(kVmode))) : 1;
  }
  write_goals(here, speeds);
}

uint8_t Controller::flags() const {
  uint8_t f = 0;
  if (knife_.is_on()) f |= kFlagKnife;
  if (hold_) f |= kFlagHold;
  if (fault_) f |= kFlagFault;
  if (stopped_) f |= kFlagStopped;
  if (params_from_host_ && params_.inconsistent() == kParamCount) f |= kFlagParams;
  bool bus_ok = true;
  for (const auto& js : joints_) {
    if (js.moving) f |= kFlagMoving;
    bus_ok = bus_ok && js.present;
  }
  if (!bus_ok) f |= kFlagBus;
  return f;
}

void Controller::ack_begin(LineWriter& w, uint16_t seq) {
  w.begin('A', seq);
  w.add(phase_name(harvest_.phase()));
  w.add_hex2(flags());
  for (const auto& js : joints_) {
    if (js.present) {
      w.add_int(js.cdeg);
    } else {
      w.add("x");
    }
  }
  for (const auto& js : joints_) {
    if (js.present) {
      w.add_hex2(js.error);
    } else {
      w.add("x");
    }
  }
}

void Controller::send(LineWriter& w, bool cache_for_seq, uint16_t seq, char cmd) {
  const size_t n = w.finish();
  if (n == 0) return;  // never reached: every reply is sized below kLineMax
  io_.host.write(reinterpret_cast<const uint8_t*>(w.data()), n);
  if (cache_for_seq && seq != 0) {
    std::memcpy(last_reply_, w.data(), n);
    last_reply_len_ = n;
    last_seq_ = seq;
    last_crc_ = current_crc_;
    last_cmd_ = cmd;
  }
}

void Controller::nak(uint16_t seq, const char* code, const char* detail, char cmd) {
  LineWriter w;
  w.begin('N', seq);
  w.add(code);
  if (detail) w.add(detail);
  send(w, cmd != 0, seq, cmd);
}

void Controller::poll() {
  while (io_.host.available() > 0) {
    const int c = io_.host.read();
    if (c < 0) break;
    const auto r = framer_.feed(static_cast<uint8_t>(c));
    if (r == LineFramer::kLine) {
      handle_line(framer_.line(), framer_.length());
      break;  // one command per poll: the harvest and watchdog run between commands
    }
    if (r == LineFramer::kOverflow) {
      ++bad_lines_;
      nak(0, "toolong");
    }
  }
  const uint32_t t = io_.clock.millis();
  // Watchdog (paper's loop expects a command per frame): silence for wdt_ms holds the arm, knife off.
  if (!hold_ &&
      static_cast<uint32_t>(t - last_valid_ms_) >= static_cast<uint32_t>(params_.get(kWatchdogMs))) {
    knife_.off();
    harvest_.abort("watchdog");
    hold_ = true;
    ++watchdog_holds_;
    hold_here();
  }
  const bool moving_itself = harvest_.running();
  const uint32_t period = moving_itself ? kMonitorPeriodMs : kIdleMonitorMs;
  if (static_cast<uint32_t>(t - last_monitor_ms_) >= period &&
      (moving_itself || static_cast<uint32_t>(t - last_valid_ms_) >= kIdleMonitorMs)) {
    last_monitor_ms_ = t;
    read_positions(false);
  }
  if (harvest_.step(t, params_)) report_harvest_end();
}

void Controller::report_harvest_end() {
  LineWriter w;
  w.begin('D', harvest_seq_);
  if (harvest_.phase() == Phase::kDone) {
    w.add("done");
    w.add_int(static_cast<int32_t>(harvest_.picks_done()));
  } else {
    w.add("aborted");
    w.add(harvest_.abort_reason());
  }
  send(w, false, 0, 0);
}

void Controller::handle_line(const char* line, size_t len) {
  Command c;
  uint16_t seq = 0;
  const LineError e = parse_line(line, len, &c, &seq);
  if (e != LineError::kNone) {
    ++bad_lines_;
    // A CRC failure means nothing in the line can be believed, not even its seq: answer seq 0.
    nak(e == LineError::kCrc ? 0 : seq, line_error_name(e));
    return;
  }
  last_valid_ms_ = io_.clock.millis();
  if (c.cmd == Cmd::kStop) {
    knife_.off();  // stop kills the knife before anything else
  }
  current_crc_ = c.crc;
  if (c.seq != 0 && c.seq == last_seq_ && c.crc == last_crc_ && static_cast<char>(c.cmd) == last_cmd_ &&
      c.cmd != Cmd::kStop && c.cmd != Cmd::kStatus && last_reply_len_ > 0) {
    io_.host.write(reinterpret_cast<const uint8_t*>(last_reply_), last_reply_len_);
    return;  // a retransmission: same answer, not run twice
  }
  execute(c, line, len);
}

bool Controller::motion_allowed(uint16_t seq) {
  // Nothing moves before the host has sent its parameters: a board that rebooted behind the host's back
  // must not run a retransmitted command with its compiled-in defaults.
  if (!params_from_host_) {
    nak(seq, "param", "none");
    return false;
  }
  const ParamIndex bad = params_.inconsistent();
  if (bad != kParamCount) {
    nak(seq, "param", kParamDefs[bad].key);
    return false;
  }
  if (fault_) {
    nak(seq, "fault");
    return false;
  }
  if (!servos_ready_) init_servos();
  for (int j = 0; j < kJoints; ++j) {
    if (!joints_[j].usable) {
      static const char* const kNames[kJoints] = {"1", "2", "3", "4"};
      nak(seq, "servo", kNames[j]);
      return false;
    }
  }
  return true;
}

void Controller::execute(const Command& c, const char* line, size_t len) {
  const char letter = static_cast<char>(c.cmd);
  auto executed = [&]() {
    if (exec_hook_) exec_hook_(exec_ctx_, line, len);
  };
  LineWriter w;
  switch (c.cmd) {
    case Cmd::kControl: {
      if (harvest_.running()) {
        nak(c.seq, "busy", nullptr, letter);
        return;
      }
      if (!motion_allowed(c.seq)) return;
      exec_control(c, line, len);
      return;
    }
    case Cmd::kHarvest:
      if (!motion_allowed(c.seq)) return;
      if (harvest_.running()) {
        nak(c.seq, "busy", nullptr, letter);
        return;
      }
      if (c.nargs == 4 && !pose_in_limits(c.args)) {
        nak(c.seq, "range", "pose", letter);
        return;
      }
      read_positions(false);
      harvest_seq_ = c.seq;
      hold_ = false;
      stopped_ = false;
      harvest_.start_pick(io_.clock.millis(), params_, c.nargs == 4 ? c.args : nullptr);
      executed();
      break;
    case Cmd::kZero:
    case Cmd::kReady:
    case Cmd::kDrop: {
      if (harvest_.running()) {
        nak(c.seq, "busy", nullptr, letter);
        return;
      }
      if (!motion_allowed(c.seq)) return;
      read_positions(false);
      hold_ = false;
      stopped_ = false;
      bool ok = true;
      if (c.cmd == Cmd::kDrop) {
        harvest_seq_ = c.seq;
        ok = harvest_.start_drop(io_.clock.millis(), params_);
      } else {
        int32_t pose[kJoints] = {0, 0, 0, 0};  // zero mode: every servo at its zero (paper 2.8.2)
        if (c.cmd == Cmd::kReady)
          for (int j = 0; j < kJoints; ++j)
            pose[j] = c.nargs == 4 ? c.args[j] : params_.get(static_cast<ParamIndex>(kReady1 + j));
        if (!pose_in_limits(pose)) {
          nak(c.seq, "range", "pose", letter);
          return;
        }
        ok = move_to(pose, params_.get(kVmode));
      }
      if (!ok) {
        nak(c.seq, "bus", nullptr, letter);
        return;
      }
      executed();
      break;
    }
    case Cmd::kStatus:
      read_positions(true);
      ack_begin(w, c.seq);
      w.add_kv("g", harvest_.gripper_us());
      w.add_kv("w", harvest_.twist_us());
      w.add_kv("n", static_cast<int32_t>(harvest_.picks_done() & 0xFFFF));
      w.add_kv("bad", static_cast<int32_t>(bad_lines_ & 0xFFFF));
      w.add_kv("wd", static_cast<int32_t>(watchdog_holds_ & 0xFFFF));
      {
        uint8_t tmax = 0;
        for (const auto& js : joints_)
          if (js.temperature > tmax) tmax = js.temperature;
        w.add_kv("t", tmax);
        int32_t moving = 0;  // bit j: joint j+1's Moving flag (addr 46)
        for (int j = 0; j < kJoints; ++j)
          if (joints_[j].moving) moving |= 1 << j;
        w.add_kv("mv", moving);
      }
      // Worst case 113 of the 115 characters before "*CRC" (test_line_protocol.cpp builds it).
      send(w, false, c.seq, letter);
      return;
    case Cmd::kStop:
      harvest_.abort("stop");
      stopped_ = true;
      hold_here();
      executed();
      break;
    case Cmd::kVersion:
      read_positions(false);  // every acknowledgement carries present positions and error bytes
      ack_begin(w, c.seq);
      w.add_kv_str("fw", kFirmwareVersion);
      w.add_kv("proto", kProtocolVersion);
      w.add("hash=");
      w.add_hex(params_.hash(), 8);
      send(w, true, c.seq, letter);
      return;
    case Cmd::kParams:
      if (harvest_.running()) {  // a pick's planned poses were checked against the limits it started with
        nak(c.seq, "busy", nullptr, letter);
        return;
      }
      if (exec_params(c) && exec_hook_) exec_hook_(exec_ctx_, line, len);
      return;
  }
  ack_begin(w, c.seq);
  send(w, true, c.seq, letter);
}

void Controller::exec_control(const Command& c, const char* line, size_t len) {
  // c SEQ s1 s2 s3 s4 v: servo angles (0.01 deg) inside the configured limits, speed within vmax.
  const int32_t v = c.args[4];
  if (v < 1 || v > params_.get(kVmax)) {
    nak(c.seq, "range", "speed", 'c');
    return;
  }
  for (int j = 0; j < kJoints; ++j) {
    const int32_t lo = params_.get(static_cast<ParamIndex>(kLo1 + j));
    const int32_t hi = params_.get(static_cast<ParamIndex>(kHi1 + j));
    uint16_t tick = 0;
    if (c.args[j] < lo || c.args[j] > hi || !cdeg_to_ticks(*joints_[j].model, c.args[j], &tick)) {
      static const char* const kNames[kJoints] = {"1", "2", "3", "4"};
      nak(c.seq, "range", kNames[j], 'c');
      return;
    }
  }
  hold_ = false;
  stopped_ = false;
  if (!move_to(c.args, v)) {
    nak(c.seq, "bus", nullptr, 'c');
    return;
  }
  if (exec_hook_) exec_hook_(exec_ctx_, line, len);
  read_positions(false);
  LineWriter w;
  ack_begin(w, c.seq);
  send(w, true, c.seq, 'c');
}

bool Controller::exec_params(const Command& c) {
  // Validate the whole line first: one bad pair changes nothing.
  ParamIndex idx[kMaxPairs];
  for (uint8_t i = 0; i < c.npairs; ++i) {
    idx[i] = Params::find(c.keys[i]);
    if (idx[i] == kParamCount) {
      nak(c.seq, "param", c.keys[i], 'p');
      return false;
    }
    if (!Params::in_range(idx[i], c.values[i])) {
      nak(c.seq, "range", c.keys[i], 'p');
      return false;
    }
    if (idx[i] == kBaud && static_cast<uint32_t>(c.values[i]) != bus_.baud()) {
      nak(c.seq, "param", "baud", 'p');  // the bus baud is the board's, not settable over the link
      return false;
    }
    if (idx[i] == kPins && static_cast<uint32_t>(c.values[i]) != board_pins_) {
      nak(c.seq, "param", "pins", 'p');  // the image is built for another [board] wiring
      return false;
    }
  }
  bool servos_changed = false;
  for (uint8_t i = 0; i < c.npairs; ++i) {
    if (idx[i] <= kModel4 && params_.get(idx[i]) != c.values[i]) servos_changed = true;
    params_.set(idx[i], c.values[i]);
  }
  params_from_host_ = true;
  if (servos_changed) {
    init_servos();
    hold_here();
  } else {
    read_positions(false);
  }
  LineWriter w;
  ack_begin(w, c.seq);
  w.add("hash=");
  w.add_hex(params_.hash(), 8);
  w.add_kv("ok", params_.inconsistent() == kParamCount ? 1 : 0);
  send(w, true, c.seq, 'p');
  return true;
}

}  // namespace pp
