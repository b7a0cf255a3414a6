#include "servo_emu.hpp"

#include <time.h>

#include <cmath>
#include <cstring>

namespace pp::emu {

uint64_t now_us() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<uint64_t>(ts.tv_sec) * 1000000ull + static_cast<uint64_t>(ts.tv_nsec) / 1000ull;
}

void sleep_until_us(uint64_t deadline_us) {
  // Sleep most of the way, then spin the last stretch: a wire time of 160 us must not become 220 us.
  constexpr uint64_t kSpinUs = 80;
  if (now_us() + kSpinUs >= deadline_us) {
    while (now_us() < deadline_us) {
    }
    return;
  }
  const uint64_t wake = deadline_us - kSpinUs;
  timespec ts;
  ts.tv_sec = static_cast<time_t>(wake / 1000000ull);
  ts.tv_nsec = static_cast<long>((wake % 1000000ull) * 1000ull);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
  }
  while (now_us() < deadline_us) {
  }
}

bool baud_matches(uint32_t a, uint32_t b) {
  const uint32_t d = a > b ? a - b : b - a;
  return d * 100 <= (a < b ? a : b) * 3;  // a UART tolerates about 3 %
}

EmulatedServo::EmulatedServo(const ServoModel& model, uint8_t id, uint64_t now)
    : model_(model), last_us_(now) {
  factory_reset();
  mem_[addr::kId] = id;
  pos_ = model_.centre_tick;
  dxl::put_le16(&mem_[addr::kPresentPosition], model_.centre_tick);
  dxl::put_le16(&mem_[addr::kGoalPosition], model_.centre_tick);
}

void EmulatedServo::factory_reset() {
  const uint8_t keep_id = mem_[addr::kId];
  std::memset(mem_, 0, sizeof(mem_));
  for (size_t i = 0; i < model_.item_count; ++i) {
    const ControlItem& it = model_.items[i];
    if (it.size == 2) {
      dxl::put_le16(&mem_[it.address], it.initial);
    } else {
      mem_[it.address] = static_cast<uint8_t>(it.initial);
    }
  }
  (void)keep_id;
}

void EmulatedServo::update(uint64_t now) {
  const double dt = (now > last_us_ ? now - last_us_ : 0) * 1e-6;
  last_us_ = now;
  const double goal = reg16(addr::kGoalPosition);
  const bool torque = mem_[addr::kTorqueEnable] != 0;
  double speed_ticks_s = 0;
  if (torque) {
    const uint16_t v = reg16(addr::kMovingSpeed) & 0x3FF;
    // Moving Speed 0 means no speed control: the servo's own maximum (no-load speed).
    const double rpm = v == 0 ? model_.no_load_speed_rpm
                              : std::fmin(v * model_.speed_unit_mrpm / 1000.0,
                                          static_cast<double>(model_.no_load_speed_rpm));
    speed_ticks_s = rpm * 6.0 * model_.resolution / (model_.span_cdeg / 100.0);
    const double step = speed_ticks_s * dt;
    const double d = goal - pos_;
    pos_ = std::fabs(d) <= step ? goal : pos_ + (d > 0 ? step : -step);
  }
  const double remaining = std::fabs(goal - pos_);
  const bool moving = torque && remaining > 0.5;
  long tick = std::lround(pos_);
  if (tick < 0) tick = 0;
  if (tick >= model_.resolution) tick = model_.resolution - 1;
  dxl::put_le16(&mem_[addr::kPresentPosition], static_cast<uint16_t>(tick));
  // Present Speed: bit 10 = direction (e-manual 2.4.21); unit as Moving Speed.
  uint16_t sp = 0;
  if (moving && model_.speed_unit_mrpm) {
    const double rpm = speed_ticks_s * (model_.span_cdeg / 100.0) / model_.resolution / 6.0;
    sp = static_cast<uint16_t>(std::fmin(1023.0, rpm * 1000.0 / model_.speed_unit_mrpm));
    if (goal < pos_) sp |= 0x400;
  }
  dxl::put_le16(&mem_[addr::kPresentSpeed], sp);
  mem_[addr::kMoving] = moving ? 1 : 0;
}

uint8_t EmulatedServo::error_byte(uint8_t transient) const {
  return persistent_errors_ | transient;
}

void EmulatedServo::inject(uint8_t bits) {
  persistent_errors_ |= bits;
  if (bits & dxl::kErrOverheating) mem_[addr::kPresentTemperature] = 85;
  if (bits & dxl::kErrOverload) dxl::put_le16(&mem_[addr::kPresentLoad], 1023);
  // Alarm Shutdown (addr 18): the errors it names turn the torque off (e-manual 2.4.13).
  if (bits & mem_[addr::kAlarmShutdown]) mem_[addr::kTorqueEnable] = 0;
}

void EmulatedServo::clear_faults() {
  persistent_errors_ = 0;
  mem_[addr::kPresentTemperature] = 35;
  dxl::put_le16(&mem_[addr::kPresentLoad], 0);
}

uint8_t EmulatedServo::write_block(uint8_t address, const uint8_t* data, uint8_t len, uint64_t now) {
  if (static_cast<unsigned>(address) + len > model_.table_size) return dxl::kErrRange;
  // Check every touched item first: a read-only byte or an out-of-range value writes nothing.
  uint8_t trial[128];
  std::memcpy(trial, mem_, sizeof(trial));
  for (uint8_t i = 0; i < len; ++i) trial[address + i] = data[i];
  for (size_t k = 0; k < model_.item_count; ++k) {
    const ControlItem& it = model_.items[k];
    const unsigned a0 = it.address, a1 = it.address + it.size;
    if (a1 <= address || a0 >= static_cast<unsigned>(address) + len) continue;
    if (it.access == kRO) return dxl::kErrRange;
    const uint16_t v = it.size == 2 ? dxl::le16(&trial[it.address]) : trial[it.address];
    if (v < it.min || v > it.max) return dxl::kErrRange;
  }
  update(now);
  uint8_t transient = 0;
  for (uint8_t i = 0; i < len; ++i) {
    const uint8_t a = address + i;
    if (a == addr::kId) {
      pending_id_ = data[i];  // takes effect after the status packet
      continue;
    }
    if (a == addr::kBaudRate) {
      pending_baud_ = data[i];
      continue;
    }
    mem_[a] = data[i];
  }
  // Goal Position outside CW..CCW Angle Limit: clamp and flag (e-manual 2.4.21, Angle Limit Error).
  const uint16_t cw = reg16(addr::kCwLimit), ccw = reg16(addr::kCcwLimit);
  if (!(cw == 0 && ccw == 0)) {
    uint16_t g = reg16(addr::kGoalPosition);
    if (g < cw || g > ccw) {
      g = g < cw ? cw : ccw;
      dxl::put_le16(&mem_[addr::kGoalPosition], g);
      transient |= dxl::kErrAngleLimit;
    }
  }
  if (mem_[addr::kTorqueEnable] && (persistent_errors_ & mem_[addr::kAlarmShutdown])) {
    mem_[addr::kTorqueEnable] = 0;  // a shut-down servo cannot be re-enabled while the error persists
  }
  return transient;
}

void EmulatedServo::sync_write(uint8_t address, const uint8_t* data, uint8_t len, uint64_t now) {
  write_block(address, data, len, now);
  apply_pending();
}

void EmulatedServo::apply_pending() {
  if (pending_id_ != 0xFF) mem_[addr::kId] = pending_id_;
  if (pending_baud_ != 0xFF) mem_[addr::kBaudRate] = pending_baud_;
  pending_id_ = pending_baud_ = 0xFF;
}

bool EmulatedServo::handle(const dxl::Packet& p, bool broadcast, uint64_t now, uint8_t* err, uint8_t* params,
                           uint8_t* n) {
  update(now);
  *n = 0;
  uint8_t transient = 0;
  bool reply_allowed = false;
  const uint8_t srl = status_return_level();
  switch (p.code) {
    case dxl::kPing:
      reply_allowed = true;  // PING always answers (Status Return Level 0 still answers ping)
      break;
    case dxl::kRead: {
      reply_allowed = srl >= 1;
      if (p.n != 2 || static_cast<unsigned>(p.params[0]) + p.params[1] > model_.table_size ||
          p.params[1] == 0) {
        transient |= dxl::kErrRange;
        break;
      }
      for (uint8_t i = 0; i < p.params[1]; ++i) params[i] = mem_[p.params[0] + i];
      *n = p.params[1];
      break;
    }
    case dxl::kWrite:
      reply_allowed = srl >= 2;
      if (p.n < 2) {
        transient |= dxl::kErrInstruction;
        break;
      }
      transient |= write_block(p.params[0], &p.params[1], static_cast<uint8_t>(p.n - 1), now);
      break;
    case dxl::kFactoryReset:
      reply_allowed = srl >= 2;
      factory_reset();
      pending_id_ = 1;
      break;
    default:
      reply_allowed = srl >= 2;
      transient |= dxl::kErrInstruction;
      break;
  }
  *err = error_byte(transient);
  return reply_allowed && !broadcast;
}

void ServoBus::add(const ServoModel& model, uint8_t id, uint8_t baud_register, uint8_t return_delay_units) {
  servos_.emplace_back(model, id, now_us());
  auto& s = servos_.back();
  const uint8_t b[1] = {baud_register};
  s.sync_write(addr::kBaudRate, b, 1, now_us());
  const uint8_t r[1] = {return_delay_units};
  s.sync_write(addr::kReturnDelay, r, 1, now_us());
}

EmulatedServo* ServoBus::find(uint8_t id) {
  for (auto& s : servos_)
    if (s.id() == id) return &s;
  return nullptr;
}

void ServoBus::update(uint64_t now) {
  for (auto& s : servos_) s.update(now);
}

uint64_t ServoBus::process(const dxl::Packet& p, uint32_t line_baud, std::vector<uint8_t>* out) {
  const uint64_t now = now_us();
  uint64_t t = 0;
  uint8_t buf[dxl::packet_size(dxl::kMaxParams)];
  auto reply = [&](EmulatedServo& s, uint8_t err, const uint8_t* params, uint8_t n) {
    const size_t len = dxl::encode(s.id(), err, params, n, buf, sizeof(buf));
    t += s.return_delay_us() + wire_us(len, line_baud);
    out->insert(out->end(), buf, buf + len);
  };
  if (p.code == dxl::kSyncWrite) {
    // FE 83: addr, L, then [id, L bytes] per servo; no status packet.
    if (p.id != dxl::kBroadcastId || p.n < 2) return 0;
    const uint8_t address = p.params[0], L = p.params[1];
    for (size_t k = 2; k + 1 + L <= p.n; k += 1 + L) {
      EmulatedServo* s = find(p.params[k]);
      if (s && baud_matches(s->baud(), line_baud)) s->sync_write(address, &p.params[k + 1], L, now);
    }
    return 0;
  }
  if (p.code == dxl::kBulkRead) {
    // MX series only (e-manual 1.0 BULK_READ): params 00, then [L, id, addr] triples; replies in that order.
    if (p.id != dxl::kBroadcastId || p.n < 1) return 0;
    for (size_t k = 1; k + 2 < p.n; k += 3) {
      EmulatedServo* s = find(p.params[k + 1]);
      if (!s || !baud_matches(s->baud(), line_baud) || s->model().model_number == 12) continue;
      dxl::Packet rp;
      rp.id = s->id();
      rp.code = dxl::kRead;
      rp.n = 2;
      rp.params[0] = p.params[k + 2];
      rp.params[1] = p.params[k];
      uint8_t err = 0, n = 0;
      uint8_t params[dxl::kMaxParams];
      s->handle(rp, false, now, &err, params, &n);
      reply(*s, err, params, n);
    }
    return t;
  }
  const bool broadcast = p.id == dxl::kBroadcastId;
  for (auto& s : servos_) {
    if (!(broadcast || s.id() == p.id) || !baud_matches(s.baud(), line_baud)) continue;
    uint8_t err = 0, n = 0;
    uint8_t params[dxl::kMaxParams];
    const uint8_t old_id = s.id();
    const bool answer = s.handle(p, broadcast, now, &err, params, &n);
    if (answer) {
      const size_t len = dxl::encode(old_id, err, params, n, buf, sizeof(buf));
      t += s.return_delay_us() + wire_us(len, line_baud);
      out->insert(out->end(), buf, buf + len);
    }
    s.apply_pending();  // an ID / baud change takes effect after the reply
  }
  return t;
}

uint64_t ServoBus::process_bad_checksum(uint8_t id, uint32_t line_baud, std::vector<uint8_t>* out) {
  EmulatedServo* s = find(id);
  if (!s || !baud_matches(s->baud(), line_baud) || s->status_return_level() < 2) return 0;
  uint8_t buf[8];
  const size_t len = dxl::encode(id, dxl::kErrChecksum, nullptr, 0, buf, sizeof(buf));
  out->insert(out->end(), buf, buf + len);
  return s->return_delay_us() + wire_us(len, line_baud);
}

}  // namespace pp::emu
