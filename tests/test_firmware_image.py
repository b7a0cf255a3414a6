"""The image a user flashes (make firmware-image), checked off the board from its ELF, map file and .bin:
size against boards.txt's limits, the vector table where the bootloader jumps, the heap, what it pulls in."""

from __future__ import annotations

import importlib.util
import re
import shutil
import struct
import subprocess
import sys

import pytest

from tests._firmware_image import BOARD_PACKAGE, IMAGE_SRC, built_image, configured_image_build

_spec = importlib.util.spec_from_file_location("check_image", IMAGE_SRC / "check_image.py")
check_image = importlib.util.module_from_spec(_spec)
sys.modules["check_image"] = check_image
_spec.loader.exec_module(check_image)

LDSCRIPT = BOARD_PACKAGE / "variants/OpenCM904/bsp/opencm/ldscript/opencm_flash.ld"


@pytest.fixture(scope="module")
def image():
    elf = built_image()
    build = elf.parent
    paths = {
        "without_printf_float": build / "no_printf_float.elf",
        "elf": elf,
        "map_file": build / "palmpick_opencm904.elf.map",
        "bin_file": build / "palmpick_opencm904.bin",
        "ldscript": LDSCRIPT,
        "probe": next(build.glob("CMakeFiles/heap_probe.dir/**/heap_probe.cpp.obj")),
    }
    return paths, check_image.check(**paths)


def test_the_limits_are_the_boards():
    text = (BOARD_PACKAGE / "boards.txt").read_text()
    assert "OpenCM904.upload.maximum_size=116736" in text
    assert "OpenCM904.upload.ram.maximum_size=20480" in text
    assert (check_image.FLASH_MAX, check_image.RAM_MAX) == (116_736, 20_480)


def test_the_image_fits_the_opencm904(image, record_property):
    _, r = image
    assert r.problems == []
    assert 0 < r.flash_bytes <= 116_736
    assert 0 < r.ram_bytes <= 20_480
    # RAM = static data + the stack reserve (_Min_Stack_Size 0x1000) + the libraries' start-up heap; the
    # linker script's layout (with its _Min_Heap_Size 0x800 heap reserve) fits too
    assert (r.heap_reserve, r.stack_reserve) == (0x800, 0x1000)
    assert r.ram_static == r.sections[".data"] + r.sections[".bss"]
    assert r.ram_bytes == r.ram_static + r.stack_reserve + r.heap_at_startup
    assert r.ram_layout == r.ram_static + r.sections["._user_heap_stack"] <= 20_480
    assert r.sections["._user_heap_stack"] >= r.heap_reserve + r.stack_reserve
    record_property("flash_bytes", r.flash_bytes)
    record_property("ram_bytes", r.ram_bytes)


def test_the_start_up_heap_is_what_dynamixel2arduino_and_the_usb_stack_take(image):
    _, r = image
    # Dynamixel2Arduino: new SerialPortHandler (vptr, open_state_, port_&, dir_pin_, baud_, mbedTXdelayus:
    # 6 words) and Master's new uint8_t[DEFAULT_DXL_BUF_LENGTH = 1024 on this board, utility/config.h]
    assert r.heap_detail["SerialPortHandler"] == 24
    assert r.heap_detail["packet_buf"] == 1024
    assert r.heap_detail["USBD_CDC_HandleTypeDef"] > 0
    # newlib-nano chunks: request rounded to 4, + 4 B padding + 4 B head
    assert check_image.nano_chunk(24) == 32 and check_image.nano_chunk(1024) == 1032
    assert r.heap_at_startup == sum(check_image.nano_chunk(v) for v in r.heap_detail.values())
    assert r.heap_at_startup <= r.heap_reserve
    # only the libraries allocate: nothing of palmpick's (core, sketch) references malloc or new
    for origin in ("palmpick core", "sketch"):
        assert not {c.split(" <- ")[0] for c in r.heap_callers.get(origin, [])} & check_image.HEAP_ALLOCATORS
    assert any("operator new" in c for c in r.heap_callers["Dynamixel2Arduino"])


def test_the_vector_table_is_where_the_bootloader_jumps(image):
    paths, r = image
    # system_stm32f1xx.c: VTOR = FLASH_BASE | VECT_TAB_OFFSET 0x3000; the linker script's FLASH origin
    system_c = (BOARD_PACKAGE / "variants/OpenCM904/bsp/opencm/system_stm32f1xx.c").read_text()
    assert "#define VECT_TAB_OFFSET  0x3000" in system_c
    assert r.flash_origin == 0x08003000
    # the .isr_vector section's own bytes, read from the ELF, are the .bin's first words
    raw = paths["elf"].parent / "isr_vector.bin"
    subprocess.run(
        ["arm-none-eabi-objcopy", "-O", "binary", "-j", ".isr_vector", str(paths["elf"]), str(raw)],
        check=True,
    )
    sp, reset = struct.unpack("<II", raw.read_bytes()[:8])
    assert (sp, reset) == (r.vector_sp, r.vector_reset)
    assert 0x20000000 < sp <= 0x20005000 and sp == 0x20005000  # _estack, the end of the 20 KiB
    assert reset & 1  # Thumb
    assert 0x08003000 <= reset & ~1 < 0x08003000 + 114 * 1024
    assert reset & ~1 == r.reset_handler


def test_a_broken_vector_table_is_refused(image, tmp_path):
    paths, _ = image
    for word, value, words in ((1, None, "reset vector"), (0, 0x20006000, "initial SP")):
        data = bytearray(paths["bin_file"].read_bytes())
        old = struct.unpack_from("<I", data, 4 * word)[0]
        struct.pack_into(
            "<I", data, 4 * word, old & ~1 if value is None else value
        )  # Thumb bit off / SP past RAM
        broken = tmp_path / f"broken{word}.bin"
        broken.write_bytes(bytes(data))
        r = check_image.check(**{**paths, "bin_file": broken})
        assert any(words in p for p in r.problems), r.problems


def test_what_the_board_package_pulls_in_is_listed_with_its_size(image):
    _, r = image
    # the link recipe's -u _printf_float keeps the float formatter (and its dtoa) in every image
    assert r.printf_symbols["_printf_float"] > 0 and r.printf_symbols["_dtoa_r"] > 0
    # the board's wrappers are compiled into core.a; --gc-sections drops them when nothing calls them
    assert r.board_printf["Print::printf"][0] > 0 and r.board_printf["vcp_printf"][0] > 0
    assert set(r.by_origin) >= {
        "board package (cores/arduino + variants/OpenCM904)",
        "palmpick core",
        "sketch",
        "Dynamixel2Arduino",
        "Servo",
    }
    assert "other" not in r.by_origin  # every input section placed in flash has a known origin
    assert sum(r.by_origin.values()) <= r.flash_bytes
    # the same objects linked without `-u _printf_float`: the flag's cost, measured (not the symbols' sum)
    bare_flash, _ = check_image.footprint(configured_image_build() / "no_printf_float.elf")
    assert r.printf_float_cost["flash"] == r.flash_bytes - bare_flash
    assert r.printf_float_cost["flash"] >= r.printf_symbols["_printf_float"] + r.printf_symbols["_dtoa_r"]
    text = check_image.describe(r)
    assert "Print::printf" in text and "vcp_printf" in text and "_printf_float" in text


def test_a_second_build_does_not_recompile_the_board_package():
    build = built_image().parent
    if shutil.which("make") is None:
        pytest.fail("make is missing")
    subprocess.run(
        ["cmake", "--build", str(build), "-j2"], capture_output=True, check=True
    )  # the first build
    dry = subprocess.run(["make", "-n", "-C", str(build)], capture_output=True, text=True, check=True).stdout
    assert "arm-none-eabi-gcc" not in dry and "arm-none-eabi-g++" not in dry, dry[-2000:]
    assert "check_image.py" in dry  # the size and vector-table check runs on every build


def test_the_link_is_the_recipes(image):
    paths, _ = image
    link = (configured_image_build() / "CMakeFiles/palmpick_opencm904.elf.dir/link.txt").read_text()
    for flag in (
        "--specs=nano.specs",
        "-u _printf_float",
        "-Wl,--gc-sections",
        "-Wl,--whole-archive",
        "opencm_flash.ld",
        "lib_f103.a",
    ):
        assert flag in link
    # the map's memory configuration is the linker script's: 114 KiB of flash after the bootloader, 20 KiB RAM
    memory = paths["map_file"].read_text(errors="replace").split("Memory Configuration", 1)[1][:400]
    assert re.search(r"FLASH\s+0x0+8003000\s+0x0+1c800", memory) and re.search(
        r"RAM\s+0x20000000\s+0x0+5000", memory
    )
