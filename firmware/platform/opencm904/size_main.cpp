// A bare-metal image of the firmware core for the size check: the Controller with every path reachable
// (so --gc-sections keeps what the board would run), over stand-in ports. It is not the board program (the
// sketch is, through Arduino's core); it measures what the core costs in flash and RAM.
#include <cstddef>
#include <cstdint>
#include <new>

#include "controller.hpp"

namespace {

// Memory-mapped stand-ins: volatile so the compiler keeps every access.
volatile uint32_t g_ticks_ms = 0;
volatile uint32_t g_ticks_us = 0;
volatile uint8_t g_rx = 0;
volatile uint8_t g_tx = 0;
volatile bool g_pin = false;
volatile uint16_t g_pwm = 0;

struct Port : pp::ByteStream {
  int available() override { return g_rx; }
  int read() override { return g_rx; }
  size_t write(const uint8_t* d, size_t n) override {
    for (size_t i = 0; i < n; ++i) g_tx = d[i];
    return n;
  }
};
struct Tick : pp::Clock {
  uint32_t millis() override { return g_ticks_ms; }
  uint32_t micros() override { return g_ticks_us; }
};
struct Pin : pp::DigitalOut {
  void write(bool h) override { g_pin = h; }
};
struct Pwm : pp::PwmOut {
  void pulse_us(uint16_t us) override { g_pwm = us; }
};

Port host, bus;
Tick tick;
Pin knife;
Pwm twist, gripper;
alignas(pp::Controller) unsigned char storage[sizeof(pp::Controller)];

}  // namespace

int main() {
  const pp::BoardIo io{host, bus, nullptr, tick, knife, twist, gripper, 1000000};
  auto* ctl = new (storage) pp::Controller(io);
  ctl->begin();
  for (;;) ctl->poll();
}

// No heap anywhere: deleting destructors must not pull in malloc/free.
void operator delete(void*) noexcept {}
void operator delete(void*, size_t) noexcept {}

extern "C" {
extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
[[noreturn]] void Reset_Handler() {
  for (uint32_t *src = &_sidata, *dst = &_sdata; dst < &_edata;) *dst++ = *src++;
  for (uint32_t* dst = &_sbss; dst < &_ebss;) *dst++ = 0;
  for (auto* f = __init_array_start; f < __init_array_end; ++f) (*f)();
  main();
  for (;;) {
  }
}
__attribute__((section(".isr_vector"), used)) void* const g_vectors[2] = {
    &_estack, reinterpret_cast<void*>(Reset_Handler)};
}
