// Host definitions behind shim/Arduino.h: a monotonic clock and inert pins and ports.
#include "Arduino.h"

#include <chrono>

namespace {
const auto kStart = std::chrono::steady_clock::now();
}

uint32_t millis() {
  return static_cast<uint32_t>(
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - kStart)
          .count());
}
uint32_t micros() {
  return static_cast<uint32_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - kStart)
          .count());
}
void delay(uint32_t) {}
void pinMode(int, int) {}
void digitalWrite(int, int) {}

USBSerial Serial;
HardwareSerial Serial3;
