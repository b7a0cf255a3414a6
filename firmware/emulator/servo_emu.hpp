// Emulated Dynamixel Protocol 1.0 servos: a register memory per model (core/servo_models.cpp's control
// tables), motion toward Goal Position at a constant Moving Speed (joint mode has no acceleration profile in
// Protocol 1.0 firmware; Moving Speed 0 = the no-load speed), the Moving flag, Alarm Shutdown on overload /
// overheating, and the wire time a real bus spends at its baud rate and Return Delay Time.
#pragma once

#include <cstdint>
#include <vector>

#include "dxl_protocol1.hpp"
#include "servo_models.hpp"

namespace pp::emu {

class EmulatedServo {
 public:
  EmulatedServo(const ServoModel& model, uint8_t id, uint64_t now_us);
  uint8_t id() const { return mem_[addr::kId]; }
  const ServoModel& model() const { return model_; }
  uint32_t baud() const { return baud_from_register(mem_[addr::kBaudRate]); }
  uint32_t return_delay_us() const { return 2u * mem_[addr::kReturnDelay]; }
  uint8_t status_return_level() const { return mem_[addr::kStatusReturnLevel]; }
  uint16_t reg16(uint8_t a) const { return dxl::le16(&mem_[a]); }
  uint8_t reg8(uint8_t a) const { return mem_[a]; }
  double position_ticks() const { return pos_; }

  void update(uint64_t now_us);
  // Handles an instruction addressed to this servo. Returns the status packet's error byte and fills
  // params/n; returns false when no status packet is due (status return level, broadcast, sync write).
  bool handle(const dxl::Packet& p, bool broadcast, uint64_t now_us, uint8_t* err, uint8_t* params,
              uint8_t* n);
  // Applies a SYNC_WRITE slice for this servo.
  void sync_write(uint8_t address, const uint8_t* data, uint8_t len, uint64_t now_us);
  void apply_pending();

  // Fault injection (emulator's stdin control): overload and overheating are persistent until cleared.
  void inject(uint8_t error_bits);
  void clear_faults();
  void set_position_ticks(double t) { pos_ = t; }

 private:
  uint8_t write_block(uint8_t address, const uint8_t* data, uint8_t len, uint64_t now_us);
  uint8_t error_byte(uint8_t transient) const;
  void factory_reset();

  const ServoModel& model_;
  uint8_t mem_[128] = {};
  double pos_ = 0;  // ticks, continuous
  uint64_t last_us_ = 0;
  uint8_t persistent_errors_ = 0;
  uint8_t pending_id_ = 0xFF;
  uint8_t pending_baud_ = 0xFF;
};

// Sleeps until an absolute deadline on CLOCK_MONOTONIC (so wire times add up without drift).
uint64_t now_us();
void sleep_until_us(uint64_t deadline_us);
// UART time of n bytes at a baud rate: 10 bits per byte (start, 8 data, stop).
inline uint64_t wire_us(size_t bytes, uint32_t baud) {
  return (bytes * 10ull * 1000000ull + baud - 1) / baud;
}

// A bus of emulated servos. process() takes one parsed instruction and returns the status packets the
// servos would put on the wire, with when each would finish arriving.
class ServoBus {
 public:
  void add(const ServoModel& model, uint8_t id, uint8_t baud_register, uint8_t return_delay_units);
  std::vector<EmulatedServo>& servos() { return servos_; }
  EmulatedServo* find(uint8_t id);
  void update(uint64_t now);
  // line_baud: the rate the master talks at; servos at another rate do not understand it.
  // Appends the reply bytes to out; returns the extra time (us) the replies take after the instruction's end.
  uint64_t process(const dxl::Packet& p, uint32_t line_baud, std::vector<uint8_t>* out);
  uint64_t process_bad_checksum(uint8_t id, uint32_t line_baud, std::vector<uint8_t>* out);

 private:
  std::vector<EmulatedServo> servos_;
};

bool baud_matches(uint32_t a, uint32_t b);

}  // namespace pp::emu
