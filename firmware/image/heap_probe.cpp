// What Dynamixel2Arduino's constructor takes from the heap, as this build compiles it: read by check_image.py
// from this object's .pp_probe section (the object is not linked into the image).
//   Dynamixel2Arduino(port, dir_pin) : Master(2.0, DEFAULT_DXL_BUF_LENGTH)  -> new uint8_t[buf] (master.cpp)
//   p_dxl_port_ = new SerialPortHandler(port, dir_pin)                       (Dynamixel2Arduino.cpp)
// and what the board's USB stack takes when the host configures the CDC device (usbd_cdc.c USBD_CDC_Init:
// USBD_malloc = malloc, usbd_conf.h; freed at a disconnect and taken again, the same size, at the next).
#include <Dynamixel2Arduino.h>

#include "usbd_cdc.h"

extern "C" __attribute__((used, section(".pp_probe"))) const uint32_t pp_heap_probe[3] = {
    sizeof(DYNAMIXEL::SerialPortHandler), DEFAULT_DXL_BUF_LENGTH, sizeof(USBD_CDC_HandleTypeDef)};
