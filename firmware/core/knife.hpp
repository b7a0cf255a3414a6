// The stalk knife: a GA12-N20 geared motor switched by an NTR4503N MOSFET (paper 2.1). The gate is only
// ever driven through this class, which enforces the interlocks: on only while the gripper is closed and a
// pick is cutting, never longer than the configured maximum on-time; off() is unconditional.
#pragma once

#include <cstdint>

#include "hal.hpp"

namespace pp {

class Knife {
 public:
  explicit Knife(DigitalOut& gate) : gate_(gate) { gate_.write(false); }
  // Returns false (and leaves the knife off) when an interlock forbids it.
  bool on(uint32_t now_ms, bool gripper_closed, bool cutting_phase, uint32_t max_on_ms);
  void off() {
    gate_.write(false);
    on_ = false;
  }
  // Enforces the maximum on-time; returns true when it had to cut the power.
  bool tick(uint32_t now_ms);
  bool is_on() const { return on_; }
  uint32_t refusals() const { return refusals_; }

 private:
  DigitalOut& gate_;
  bool on_ = false;
  uint32_t since_ = 0;
  uint32_t max_on_ = 0;
  uint32_t refusals_ = 0;
};

}  // namespace pp
