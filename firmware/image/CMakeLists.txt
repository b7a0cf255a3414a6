# The firmware image a user flashes on the OpenCM 9.04: the sketch, the palmpick core, Dynamixel2Arduino, the
# board package's Servo library and its cores/arduino + variants/OpenCM904, compiled and linked the way
# arduino-builder does with the recipes of the board package's platform.txt and boards.txt.
#   cmake -S firmware/image -B firmware/build-image -DCMAKE_TOOLCHAIN_FILE=toolchain.cmake
#   cmake --build firmware/build-image          (make firmware-image)
# Where the board package and Dynamixel2Arduino come from (docs/flashing.md), first found wins:
#   OPENCM_DIR / D2A_DIR (cache or environment ARDUINO_OPENCM_DIR / ARDUINO_D2A_DIR), the workplace's
#   ../shared/vendor next to the repository, arduino-cli's data folder (~/.arduino15, ~/Arduino/libraries).
# The robot config whose [board] pins the image is built for: PALMPICK_CONFIG (default: the paper's).
cmake_minimum_required(VERSION 3.16)
project(palmpick_opencm904_image C CXX ASM)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)  # tests/test_firmware_*.py compile scratch sketches with these flags

get_filename_component(FW_DIR ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)
get_filename_component(REPO_DIR ${FW_DIR}/.. ABSOLUTE)
get_filename_component(VENDOR_DIR ${REPO_DIR}/../shared/vendor ABSOLUTE)
set(SKETCH_DIR ${FW_DIR}/platform/opencm904/palmpick_opencm904 CACHE PATH "the sketch folder (a scratch copy for experiments)")

# ---- where the board package and the library are ------------------------------------------------------
set(_opencm_candidates $ENV{ARDUINO_OPENCM_DIR} ${VENDOR_DIR}/OpenCM9.04/arduino/opencm_arduino/opencm9.04
    $ENV{HOME}/.arduino15/packages/OpenCM904/hardware/OpenCM904/1.5.1)
set(_d2a_candidates $ENV{ARDUINO_D2A_DIR} ${VENDOR_DIR}/Dynamixel2Arduino $ENV{HOME}/Arduino/libraries/Dynamixel2Arduino)
if(NOT OPENCM_DIR)
  foreach(d IN LISTS _opencm_candidates)
    if(EXISTS ${d}/platform.txt)
      set(OPENCM_DIR ${d} CACHE PATH "the OpenCM 9.04 board package (the folder with platform.txt)")
      break()
    endif()
  endforeach()
endif()
if(NOT D2A_DIR)
  foreach(d IN LISTS _d2a_candidates)
    if(EXISTS ${d}/src/Dynamixel2Arduino.h)
      set(D2A_DIR ${d} CACHE PATH "the Dynamixel2Arduino library (the folder with library.properties)")
      break()
    endif()
  endforeach()
endif()
if(NOT OPENCM_DIR OR NOT EXISTS ${OPENCM_DIR}/platform.txt)
  message(FATAL_ERROR "no OpenCM 9.04 board package: set ARDUINO_OPENCM_DIR (looked in ${_opencm_candidates})")
endif()
if(NOT D2A_DIR OR NOT EXISTS ${D2A_DIR}/src/Dynamixel2Arduino.h)
  message(FATAL_ERROR "no Dynamixel2Arduino: set ARDUINO_D2A_DIR (looked in ${_d2a_candidates})")
endif()
message(STATUS "OpenCM 9.04 board package: ${OPENCM_DIR}")
message(STATUS "Dynamixel2Arduino: ${D2A_DIR}")

set(CORE_DIR ${OPENCM_DIR}/cores/arduino)
set(VARIANT_DIR ${OPENCM_DIR}/variants/OpenCM904)
set(SERVO_DIR ${OPENCM_DIR}/libraries/Servo/src)
set(LDSCRIPT ${VARIANT_DIR}/bsp/opencm/ldscript/opencm_flash.ld)  # boards.txt build.ldscript

# ---- flags: platform.txt's recipes with boards.txt's OpenCM904 values -----------------------------------
# {build.mcu} cortex-m3, {build.f_cpu} 72000000L, {build.board} OpenCM904, {build.common_flags}; ARDUINO and
# ARDUINO_ARCH_ as arduino-cli 0.3x passes them (runtime.ide.version 10607, the package's architecture).
set(BOARD_DEFINES -DARM_MATH_CM3 -DUSE_HAL_DRIVER -DBOARD_OpenCM904 -DF_CPU=72000000L -DARDUINO=10607
    -DARDUINO_OpenCM904 -DARDUINO_ARCH_OPENCM904 -DSTM32F103xB -D__OPENCM904__)
set(BOARD_CPU -mcpu=cortex-m3 -mthumb)
set(C_FLAGS -g -O2 -std=gnu11 -Wall -ffunction-sections -fdata-sections)                  # compiler.c.flags
set(CXX_FLAGS -g -O2 -std=gnu++11 -Wno-write-strings -Wall -ffunction-sections -fdata-sections -fno-rtti
    -fno-exceptions)                                                                      # compiler.cpp.flags
set(S_FLAGS -g -x assembler-with-cpp)                                                     # compiler.S.flags
# compiler.libs.c.flags: boards.txt build.inc1..inc6 under the variant
set(BOARD_INCLUDES ${VARIANT_DIR}/bsp/opencm ${VARIANT_DIR}/bsp/opencm/include ${VARIANT_DIR}/hw
    ${VARIANT_DIR}/hw/driver ${VARIANT_DIR}/hw/usb_cdc ${VARIANT_DIR}/lib/STM32F1xx_HAL_Driver/Inc
    ${CORE_DIR} ${VARIANT_DIR})
set(CMAKE_C_FLAGS "")
set(CMAKE_CXX_FLAGS "")
set(CMAKE_ASM_FLAGS "")
set(CMAKE_C_FLAGS_RELEASE "")
set(CMAKE_CXX_FLAGS_RELEASE "")
set(CMAKE_BUILD_TYPE "" CACHE STRING "" FORCE)  # the recipes' own -O2 / -Os, nothing added by cmake

function(board_flags target)
  target_compile_options(${target} PRIVATE ${BOARD_CPU}
    $<$<COMPILE_LANGUAGE:C>:${C_FLAGS}> $<$<COMPILE_LANGUAGE:CXX>:${CXX_FLAGS}>
    $<$<COMPILE_LANGUAGE:ASM>:${S_FLAGS}>)
  target_compile_definitions(${target} PRIVATE ${BOARD_DEFINES})
  target_include_directories(${target} PRIVATE ${BOARD_INCLUDES})
endfunction()

# ---- the board package: core.a (cores/arduino and the variant, .S start-up included), linked whole ----
file(GLOB_RECURSE OPENCM_CORE_SOURCES CONFIGURE_DEPENDS
  ${CORE_DIR}/*.c ${CORE_DIR}/*.cpp ${CORE_DIR}/*.S
  ${VARIANT_DIR}/*.c ${VARIANT_DIR}/*.cpp ${VARIANT_DIR}/*.S)
set_source_files_properties(${VARIANT_DIR}/bsp/opencm/startup/startup_stm32f103xb.S PROPERTIES LANGUAGE ASM)
add_library(opencm_core STATIC ${OPENCM_CORE_SOURCES})
board_flags(opencm_core)
target_compile_options(opencm_core PRIVATE -w)  # the vendor's code as published: its warnings are not ours

# ---- the sketch's libraries, found from its #includes as arduino-builder does --------------------------
file(GLOB_RECURSE D2A_SOURCES CONFIGURE_DEPENDS ${D2A_DIR}/src/*.cpp ${D2A_DIR}/src/*.c)
add_library(lib_dynamixel2arduino OBJECT ${D2A_SOURCES})
board_flags(lib_dynamixel2arduino)
target_include_directories(lib_dynamixel2arduino PRIVATE ${D2A_DIR}/src)
target_compile_options(lib_dynamixel2arduino PRIVATE -w)

add_library(lib_servo OBJECT ${SERVO_DIR}/Servo.cpp)
board_flags(lib_servo)
target_include_directories(lib_servo PRIVATE ${SERVO_DIR})
target_compile_options(lib_servo PRIVATE -w)

# ---- the sketch: its folder as arduino-cli sees it (the core in src/palmpick, the generated pin header) ----
set(SKETCH_BUILD ${CMAKE_BINARY_DIR}/sketch)
file(MAKE_DIRECTORY ${SKETCH_BUILD}/src)
file(CREATE_LINK ${FW_DIR}/core ${SKETCH_BUILD}/src/palmpick SYMBOLIC)
file(CREATE_LINK ${SKETCH_DIR}/opencm904_io.h ${SKETCH_BUILD}/opencm904_io.h SYMBOLIC)
find_package(Python3 3.11 REQUIRED COMPONENTS Interpreter)  # tomllib
if(NOT PALMPICK_CONFIG)
  set(PALMPICK_CONFIG ${REPO_DIR}/src/palmpick/configs/paper.toml CACHE FILEPATH "robot config for the pins")
endif()
add_custom_command(OUTPUT ${SKETCH_BUILD}/palmpick_board.h
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/gen_board_header.py ${PALMPICK_CONFIG}
          ${SKETCH_BUILD}/palmpick_board.h --variant ${VARIANT_DIR}/variant.cpp
  DEPENDS ${PALMPICK_CONFIG} ${CMAKE_CURRENT_SOURCE_DIR}/gen_board_header.py ${REPO_DIR}/src/palmpick/board_config.py ${REPO_DIR}/src/palmpick/fields.py
          ${VARIANT_DIR}/variant.cpp
  COMMENT "palmpick_board.h from ${PALMPICK_CONFIG} [board]" VERBATIM)
add_custom_command(OUTPUT ${SKETCH_BUILD}/palmpick_opencm904.ino.cpp
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/ino2cpp.py ${SKETCH_DIR}/palmpick_opencm904.ino
          ${SKETCH_BUILD}/palmpick_opencm904.ino.cpp
  DEPENDS ${SKETCH_DIR}/palmpick_opencm904.ino ${CMAKE_CURRENT_SOURCE_DIR}/ino2cpp.py
  COMMENT "palmpick_opencm904.ino -> .ino.cpp (Arduino.h + prototypes)" VERBATIM)

# arduino-cli compiles the sketch's src/ (the core) with the same recipe, -std=gnu++11 included: so here.
file(GLOB PP_CORE_SOURCES CONFIGURE_DEPENDS ${FW_DIR}/core/*.cpp)
add_library(sketch_objects OBJECT ${SKETCH_BUILD}/palmpick_opencm904.ino.cpp ${SKETCH_BUILD}/palmpick_board.h
  ${PP_CORE_SOURCES})
board_flags(sketch_objects)
target_include_directories(sketch_objects PRIVATE ${SKETCH_BUILD} ${D2A_DIR}/src ${SERVO_DIR})
add_executable(palmpick_opencm904.elf $<TARGET_OBJECTS:sketch_objects>)
target_link_libraries(palmpick_opencm904.elf PRIVATE lib_dynamixel2arduino lib_servo)

# recipe.c.combine.pattern, word for word (core.a as {archive_file}, lib_f103.a as build.variant_system_lib)
set(RECIPE_LINK_FLAGS --specs=nano.specs -u _printf_float -lm -lgcc -mthumb -Wl,--cref -Wl,--check-sections
    -Wl,--gc-sections -Wl,--unresolved-symbols=report-all -Wl,--warn-common -Wl,--warn-unresolved-symbols)
set(RECIPE_LINK_LIBS "${VARIANT_DIR}/lib_f103.a" -Wl,--whole-archive ${CMAKE_BINARY_DIR}/libopencm_core.a
    -Wl,--no-whole-archive -Wl,--end-group)
string(JOIN " " _flags ${RECIPE_LINK_FLAGS})
string(JOIN " " _libs ${RECIPE_LINK_LIBS})
set(CMAKE_CXX_LINK_EXECUTABLE
  "<CMAKE_CXX_COMPILER> -Os -Wl,--gc-sections -mcpu=cortex-m3 \"-T${LDSCRIPT}\" \"-Wl,-Map,<TARGET>.map\" \"-L${VARIANT_DIR}/ld\" -o <TARGET> \"-L<CMAKE_CURRENT_BINARY_DIR>\" ${_flags} -Wl,--start-group <OBJECTS> ${_libs}")
add_dependencies(palmpick_opencm904.elf opencm_core)
set_target_properties(palmpick_opencm904.elf PROPERTIES LINK_DEPENDS "${LDSCRIPT};${CMAKE_BINARY_DIR}/libopencm_core.a")

# The same link without the recipe's `-u _printf_float`: what that one flag costs (check_image.py).
list(REMOVE_ITEM RECIPE_LINK_FLAGS -u _printf_float)
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/no_printf_float.elf
  COMMAND ${CMAKE_CXX_COMPILER} -Os -Wl,--gc-sections -mcpu=cortex-m3 -T${LDSCRIPT} -o ${CMAKE_BINARY_DIR}/no_printf_float.elf
          -Wl,-Map,${CMAKE_BINARY_DIR}/no_printf_float.elf.map
          ${RECIPE_LINK_FLAGS} -Wl,--start-group $<TARGET_OBJECTS:sketch_objects>
          $<TARGET_OBJECTS:lib_dynamixel2arduino> $<TARGET_OBJECTS:lib_servo> ${RECIPE_LINK_LIBS}
  DEPENDS palmpick_opencm904.elf
  COMMENT "the image linked without -u _printf_float, for its cost" COMMAND_EXPAND_LISTS VERBATIM)

# The host shim (firmware/shim) declares nothing the real headers lack: shim_check.py writes one check per
# declaration, compiled here against the board package, Dynamixel2Arduino and Servo (not linked).
file(GLOB SHIM_HEADERS CONFIGURE_DEPENDS ${FW_DIR}/shim/*.h)
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/shim_check.cpp
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/shim_check.py ${FW_DIR}/shim ${CMAKE_BINARY_DIR}/shim_check.cpp
  DEPENDS ${SHIM_HEADERS} ${CMAKE_CURRENT_SOURCE_DIR}/shim_check.py
  COMMENT "shim_check.cpp: every declaration of firmware/shim against the real headers" VERBATIM)
add_library(shim_check OBJECT ${CMAKE_BINARY_DIR}/shim_check.cpp)
board_flags(shim_check)
target_include_directories(shim_check PRIVATE ${D2A_DIR}/src ${SERVO_DIR})

# The heap Dynamixel2Arduino's constructor takes, as compiled here (check_image.py reads it; not linked).
add_library(heap_probe OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/heap_probe.cpp)
board_flags(heap_probe)
target_include_directories(heap_probe PRIVATE ${D2A_DIR}/src)
add_dependencies(palmpick_opencm904.elf heap_probe)

# recipe.objcopy.hex.pattern (-O binary) after each link; the size and the off-board checks of the image on
# every build (cheap: they read the ELF, the map and the .bin), so `make test` prints them each time.
add_custom_command(TARGET palmpick_opencm904.elf POST_BUILD
  COMMAND arm-none-eabi-objcopy -O binary $<TARGET_FILE:palmpick_opencm904.elf> ${CMAKE_BINARY_DIR}/palmpick_opencm904.bin
  VERBATIM)
add_custom_target(image_check ALL
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_image.py $<TARGET_FILE:palmpick_opencm904.elf>
          --map $<TARGET_FILE:palmpick_opencm904.elf>.map --bin ${CMAKE_BINARY_DIR}/palmpick_opencm904.bin
          --ldscript ${LDSCRIPT} --probe $<TARGET_OBJECTS:heap_probe> --json ${CMAKE_BINARY_DIR}/image.json
          --without-printf-float ${CMAKE_BINARY_DIR}/no_printf_float.elf
  DEPENDS palmpick_opencm904.elf ${CMAKE_BINARY_DIR}/no_printf_float.elf heap_probe shim_check
          ${CMAKE_CURRENT_SOURCE_DIR}/check_image.py
  VERBATIM)
