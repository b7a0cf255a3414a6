// Host definitions behind shim/Arduino.h: a monotonic clock and inert pins and ports.
#include "Arduino.h"

#include <chrono>

namespace {
const auto kStart = std::chrono::steady_clock::now();
}

uint32_t millis(void) {
  return static_cast<uint32_t>(
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - kStart)
          .count());
}
uint32_t micros(void) {
  return static_cast<uint32_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - kStart)
          .count());
}
void delay(uint32_t) {}
void pinMode(uint32_t, uint32_t) {}
void digitalWrite(uint32_t, uint32_t) {}

USBSerial Serial;
UARTClass Serial3;
