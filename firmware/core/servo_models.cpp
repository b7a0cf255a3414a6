#include "servo_models.hpp"

#include <cstring>

namespace pp {
namespace {

// MX-28 (Protocol 1.0) control table, e-manual MX-28 section 2.
constexpr ControlItem kMx28Items[] = {
    {0, 2, kRO, 29, 0, 65535, "model_number"},
    {2, 1, kRO, 36, 0, 255, "firmware_version"},
    {3, 1, kRW, 1, 0, 253, "id"},
    {4, 1, kRW, 34, 0, 254, "baud_rate"},
    {5, 1, kRW, 250, 0, 254, "return_delay_time"},
    {6, 2, kRW, 0, 0, 4095, "cw_angle_limit"},
    {8, 2, kRW, 4095, 0, 4095, "ccw_angle_limit"},
    {11, 1, kRW, 80, 0, 99, "temperature_limit"},
    {12, 1, kRW, 60, 50, 160, "min_voltage_limit"},
    {13, 1, kRW, 160, 50, 160, "max_voltage_limit"},
    {14, 2, kRW, 1023, 0, 1023, "max_torque"},
    {16, 1, kRW, 2, 0, 2, "status_return_level"},
    {17, 1, kRW, 36, 0, 127, "alarm_led"},
    {18, 1, kRW, 36, 0, 127, "shutdown"},
    {24, 1, kRW, 0, 0, 1, "torque_enable"},
    {25, 1, kRW, 0, 0, 1, "led"},
    {26, 1, kRW, 0, 0, 254, "d_gain"},
    {27, 1, kRW, 0, 0, 254, "i_gain"},
    {28, 1, kRW, 32, 0, 254, "p_gain"},
    {30, 2, kRW, 2048, 0, 4095, "goal_position"},
    {32, 2, kRW, 0, 0, 1023, "moving_speed"},
    {34, 2, kRW, 1023, 0, 1023, "torque_limit"},
    {36, 2, kRO, 2048, 0, 4095, "present_position"},
    {38, 2, kRO, 0, 0, 2047, "present_speed"},
    {40, 2, kRO, 0, 0, 2047, "present_load"},
    {42, 1, kRO, 120, 0, 255, "present_voltage"},
    {43, 1, kRO, 35, 0, 255, "present_temperature"},
    {44, 1, kRO, 0, 0, 1, "registered"},
    {46, 1, kRO, 0, 0, 1, "moving"},
    {47, 1, kRW, 0, 0, 1, "lock"},
    {48, 2, kRW, 0, 0, 1023, "punch"},
    {73, 1, kRW, 0, 0, 254, "goal_acceleration"},
};

// AX-12A control table, e-manual AX-12A section 3.
constexpr ControlItem kAx12aItems[] = {
    {0, 2, kRO, 12, 0, 65535, "model_number"},
    {2, 1, kRO, 24, 0, 255, "firmware_version"},
    {3, 1, kRW, 1, 0, 253, "id"},
    {4, 1, kRW, 1, 0, 254, "baud_rate"},
    {5, 1, kRW, 250, 0, 254, "return_delay_time"},
    {6, 2, kRW, 0, 0, 1023, "cw_angle_limit"},
    {8, 2, kRW, 1023, 0, 1023, "ccw_angle_limit"},
    {11, 1, kRW, 70, 0, 99, "temperature_limit"},
    {12, 1, kRW, 60, 50, 250, "min_voltage_limit"},
    {13, 1, kRW, 140, 50, 250, "max_voltage_limit"},
    {14, 2, kRW, 1023, 0, 1023, "max_torque"},
    {16, 1, kRW, 2, 0, 2, "status_return_level"},
    {17, 1, kRW, 36, 0, 127, "alarm_led"},
    {18, 1, kRW, 36, 0, 127, "shutdown"},
    {24, 1, kRW, 0, 0, 1, "torque_enable"},
    {25, 1, kRW, 0, 0, 1, "led"},
    {26, 1, kRW, 1, 0, 255, "cw_compliance_margin"},
    {27, 1, kRW, 1, 0, 255, "ccw_compliance_margin"},
    {28, 1, kRW, 32, 0, 254, "cw_compliance_slope"},
    {29, 1, kRW, 32, 0, 254, "ccw_compliance_slope"},
    {30, 2, kRW, 512, 0, 1023, "goal_position"},
    {32, 2, kRW, 0, 0, 1023, "moving_speed"},
    {34, 2, kRW, 1023, 0, 1023, "torque_limit"},
    {36, 2, kRO, 512, 0, 1023, "present_position"},
    {38, 2, kRO, 0, 0, 2047, "present_speed"},
    {40, 2, kRO, 0, 0, 2047, "present_load"},
    {42, 1, kRO, 120, 0, 255, "present_voltage"},
    {43, 1, kRO, 35, 0, 255, "present_temperature"},
    {44, 1, kRO, 0, 0, 1, "registered"},
    {46, 1, kRO, 0, 0, 1, "moving"},
    {47, 1, kRW, 0, 0, 1, "lock"},
    {48, 2, kRW, 32, 0, 1023, "punch"},
};

constexpr ServoModel kModels[] = {
    // 360 deg over 4096 ticks (0.088 deg), 0.114 rpm per speed unit, 55 rpm no-load.
    {"MX-28", 29, 4096, 36000, 2048, 114, 1023, 55, 74, kMx28Items,
     sizeof(kMx28Items) / sizeof(kMx28Items[0])},
    // 300 deg over 1024 ticks (0.29 deg), 0.111 rpm per speed unit, 59 rpm no-load.
    {"AX-12A", 12, 1024, 30000, 512, 111, 1023, 59, 50, kAx12aItems,
     sizeof(kAx12aItems) / sizeof(kAx12aItems[0])},
};

}  // namespace

const ServoModel* find_model(uint16_t model_number) {
  for (const auto& m : kModels)
    if (m.model_number == model_number) return &m;
  return nullptr;
}

const ServoModel* find_model(const char* name) {
  for (const auto& m : kModels)
    if (std::strcmp(m.name, name) == 0) return &m;
  return nullptr;
}

const ControlItem* find_item(const ServoModel& m, uint8_t address) {
  for (size_t i = 0; i < m.item_count; ++i)
    if (m.items[i].address == address) return &m.items[i];
  return nullptr;
}

int32_t ticks_to_cdeg(const ServoModel& m, uint16_t tick) {
  const int64_t d = static_cast<int64_t>(tick) - m.centre_tick;
  // round to nearest 0.01 deg
  const int64_t num = d * static_cast<int64_t>(m.span_cdeg);
  const int64_t half = m.resolution / 2;
  return static_cast<int32_t>(num >= 0 ? (num + half) / m.resolution : -((-num + half) / m.resolution));
}

bool cdeg_to_ticks(const ServoModel& m, int32_t cdeg, uint16_t* tick) {
  const int64_t num = static_cast<int64_t>(cdeg) * m.resolution;
  const int64_t half = m.span_cdeg / 2;
  const int64_t d = num >= 0 ? (num + half) / m.span_cdeg : -((-num + half) / m.span_cdeg);
  const int64_t t = d + m.centre_tick;
  if (t < 0 || t >= m.resolution) return false;
  *tick = static_cast<uint16_t>(t);
  return true;
}

uint16_t speed_value(const ServoModel& m, uint32_t cdeg_s) {
  // rpm = deg/s / 6; value = rpm / unit. In integers: value = cdeg_s * 1000 / (600 * unit_mrpm).
  const uint64_t den = 600ull * m.speed_unit_mrpm;
  uint64_t v = (static_cast<uint64_t>(cdeg_s) * 1000ull + den / 2) / den;
  if (v < 1) v = 1;  // 0 would mean "no speed control": the servo would jump at full speed
  if (v > m.max_speed_value) v = m.max_speed_value;
  return static_cast<uint16_t>(v);
}

uint32_t speed_cdeg_s(const ServoModel& m, uint16_t value) {
  return static_cast<uint32_t>((static_cast<uint64_t>(value) * 600ull * m.speed_unit_mrpm + 500) / 1000);
}

uint32_t baud_from_register(uint8_t value) {
  return 2000000u / (static_cast<uint32_t>(value) + 1u);
}

bool register_from_baud(uint32_t bps, uint8_t* value) {
  if (bps == 0) return false;
  const uint32_t v = (2000000u + bps / 2) / bps;
  if (v < 1 || v > 255) return false;
  const uint8_t reg = static_cast<uint8_t>(v - 1);
  const uint32_t actual = baud_from_register(reg);
  // UARTs tolerate about 3 % (57600 is really 57,143; 115200 really 117,647)
  const uint32_t diff = actual > bps ? actual - bps : bps - actual;
  if (diff * 100 > bps * 3) return false;
  *value = reg;
  return true;
}

}  // namespace pp
