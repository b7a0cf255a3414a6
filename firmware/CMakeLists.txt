# The lower computer: firmware core (C++17, no Arduino.h, no heap in the loop), its host emulator, the
# OpenCM 9.04 sketch compiled against a minimal Arduino shim, GoogleTest unit tests and libFuzzer targets.
#   cmake -S firmware -B firmware/build && cmake --build firmware/build && ctest --test-dir firmware/build
#   cmake -S firmware -B firmware/build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DPALMPICK_FUZZ=ON
#   cmake -S firmware -B firmware/build-arm -DCMAKE_TOOLCHAIN_FILE=platform/opencm904/arm-none-eabi.cmake
cmake_minimum_required(VERSION 3.16)
project(palmpick_firmware CXX C)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(PALMPICK_FUZZ "build the libFuzzer targets (clang)" OFF)
if(PALMPICK_FUZZ)
  # Everything instrumented (coverage for libFuzzer, ASan, UBSan); UBSan findings abort.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -g)
  add_link_options(-fsanitize=address,undefined)
endif()

set(CORE_SOURCES
  core/crc16.cpp
  core/dxl_protocol1.cpp
  core/servo_models.cpp
  core/dxl_bus.cpp
  core/line_protocol.cpp
  core/params.cpp
  core/knife.cpp
  core/harvest.cpp
  core/controller.cpp
)

add_library(pp_core STATIC ${CORE_SOURCES})
target_include_directories(pp_core PUBLIC core)
target_compile_options(pp_core PRIVATE -Wall -Wextra -Wshadow -Wconversion -Wno-sign-conversion)

if(CMAKE_CROSSCOMPILING)
  # The board build: the core alone, linked into an image with a size report (platform/opencm904).
  include(platform/opencm904/board.cmake)
  return()
endif()

# The emulator: the same core on a pty, with emulated servos.
add_library(pp_emu STATIC emulator/servo_emu.cpp emulator/pty_port.cpp emulator/bus_stream.cpp)
target_include_directories(pp_emu PUBLIC emulator)
target_link_libraries(pp_emu PUBLIC pp_core)
target_compile_options(pp_emu PRIVATE -Wall -Wextra)
add_executable(palmpick-emulator emulator/main.cpp)
target_link_libraries(palmpick-emulator PRIVATE pp_emu)

# The OpenCM 9.04 sketch against a minimal Arduino + Dynamixel2Arduino shim, so it cannot rot.
# arduino-cli sees the core as the sketch's src/palmpick (README); the host build links it there too.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/sketch_inc/src)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/core ${CMAKE_BINARY_DIR}/sketch_inc/src/palmpick SYMBOLIC)
# its pins from the robot config's [board] (firmware/image/gen_board_header.py, as the image build does)
find_package(Python3 3.11 REQUIRED COMPONENTS Interpreter)
set(PP_BOARD_CONFIG ${CMAKE_CURRENT_SOURCE_DIR}/../src/palmpick/configs/paper.toml)
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/sketch_inc/palmpick_board.h
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/image/gen_board_header.py ${PP_BOARD_CONFIG}
          ${CMAKE_BINARY_DIR}/sketch_inc/palmpick_board.h
  DEPENDS ${PP_BOARD_CONFIG} image/gen_board_header.py ../src/palmpick/board_config.py VERBATIM)
add_library(pp_sketch_check STATIC shim/sketch_check.cpp shim/Arduino.cpp ${CMAKE_BINARY_DIR}/sketch_inc/palmpick_board.h)
target_include_directories(pp_sketch_check PRIVATE shim platform/opencm904 ${CMAKE_BINARY_DIR}/sketch_inc)
target_link_libraries(pp_sketch_check PRIVATE pp_core)
target_compile_options(pp_sketch_check PRIVATE -Wall -Wextra)

if(PALMPICK_FUZZ)
  foreach(target fuzz_line fuzz_dxl)
    add_executable(${target} fuzz/${target}.cpp)
    target_link_libraries(${target} PRIVATE pp_emu)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
  return()
endif()

enable_testing()
find_package(GTest REQUIRED)
add_executable(firmware_tests
  test/test_crc16.cpp
  test/test_dxl_protocol1.cpp
  test/test_servo_models.cpp
  test/test_line_protocol.cpp
  test/test_harvest.cpp
  test/test_controller.cpp
  test/test_latch.cpp
  test/board_doubles.hpp
)
target_link_libraries(firmware_tests PRIVATE pp_emu GTest::gtest_main)
include(GoogleTest)
gtest_discover_tests(firmware_tests DISCOVERY_MODE PRE_TEST)
