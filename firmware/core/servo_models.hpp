// Servo models as data: the Protocol 1.0 control tables and unit conversions of the MX-28 and AX-12A
// (ROBOTIS e-manual; the host keeps the same numbers in palmpick/arm/servo_models.toml and
// palmpick/robots/dynamixel/control_tables.toml, and a test reads the emulated tables back through the bus).
#pragma once

#include <cstddef>
#include <cstdint>

namespace pp {

// Control table addresses common to both models (Protocol 1.0 firmware).
namespace addr {
constexpr uint8_t kModelNumber = 0;
constexpr uint8_t kId = 3;
constexpr uint8_t kBaudRate = 4;
constexpr uint8_t kReturnDelay = 5;
constexpr uint8_t kCwLimit = 6;
constexpr uint8_t kCcwLimit = 8;
constexpr uint8_t kMaxTorque = 14;
constexpr uint8_t kStatusReturnLevel = 16;
constexpr uint8_t kAlarmShutdown = 18;
constexpr uint8_t kTorqueEnable = 24;
constexpr uint8_t kGoalPosition = 30;
constexpr uint8_t kMovingSpeed = 32;
constexpr uint8_t kTorqueLimit = 34;
constexpr uint8_t kPresentPosition = 36;
constexpr uint8_t kPresentSpeed = 38;
constexpr uint8_t kPresentLoad = 40;
constexpr uint8_t kPresentVoltage = 42;
constexpr uint8_t kPresentTemperature = 43;
constexpr uint8_t kMoving = 46;
}  // namespace addr

enum Access : uint8_t { kRO = 0, kRW = 1 };

struct ControlItem {
  uint8_t address;
  uint8_t size;  // 1 or 2 bytes, little endian
  Access access;
  uint16_t initial;
  uint16_t min;
  uint16_t max;
  const char* name;
};

struct ServoModel {
  const char* name;
  uint16_t model_number;
  uint16_t resolution;         // ticks over the angle span
  uint32_t span_cdeg;          // angle span in 0.01 deg
  uint16_t centre_tick;        // the servo's zero angle
  uint16_t speed_unit_mrpm;    // Moving Speed unit, milli-rpm
  uint16_t max_speed_value;    // Moving Speed register maximum
  uint16_t no_load_speed_rpm;  // at 12 V
  uint8_t table_size;          // bytes of register memory
  const ControlItem* items;
  size_t item_count;
};

const ServoModel* find_model(uint16_t model_number);
const ServoModel* find_model(const char* name);
const ControlItem* find_item(const ServoModel& m, uint8_t address);

// Unit conversions. Servo angles are 0.01 deg relative to the centre tick.
int32_t ticks_to_cdeg(const ServoModel& m, uint16_t tick);
// Returns false when the angle is outside the ticks 0 .. resolution-1.
bool cdeg_to_ticks(const ServoModel& m, int32_t cdeg, uint16_t* tick);
// Moving Speed value for a speed in 0.01 deg/s; never 0, which means "no speed control" (full speed).
uint16_t speed_value(const ServoModel& m, uint32_t cdeg_s);
uint32_t speed_cdeg_s(const ServoModel& m, uint16_t value);
// Baud Rate register (addr 4): bps = 2,000,000 / (value + 1).
uint32_t baud_from_register(uint8_t value);
bool register_from_baud(uint32_t bps, uint8_t* value);

}  // namespace pp
