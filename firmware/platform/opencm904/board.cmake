# Included by firmware/CMakeLists.txt when cross-compiling: links the core into a Cortex-M3 image with the
# OpenCM 9.04's memory map (the ROBOTIS bootloader leaves 116,736 B of flash and 20,480 B of RAM) and checks
# its size and that nothing pulls in the heap.
set(BOARD_DIR ${CMAKE_CURRENT_SOURCE_DIR}/platform/opencm904)
add_executable(palmpick-opencm904.elf ${BOARD_DIR}/size_main.cpp)
target_link_libraries(palmpick-opencm904.elf PRIVATE pp_core)
target_link_options(palmpick-opencm904.elf PRIVATE -T${BOARD_DIR}/opencm904.ld -Wl,-Map=palmpick-opencm904.map)
set_target_properties(palmpick-opencm904.elf PROPERTIES LINK_DEPENDS ${BOARD_DIR}/opencm904.ld)
add_custom_command(TARGET palmpick-opencm904.elf POST_BUILD
  COMMAND ${CMAKE_COMMAND} -DELF=$<TARGET_FILE:palmpick-opencm904.elf> -DFLASH_MAX=116736 -DRAM_MAX=20480
          -P ${BOARD_DIR}/check_size.cmake
  VERBATIM)
