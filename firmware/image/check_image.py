"""The OpenCM 9.04 image checked off the board: size against the board's limits, vector table, what it pulls in.

Run by the image build after the link (firmware/image/CMakeLists.txt) and by tests/test_firmware_image.py:
  python3 check_image.py IMAGE.elf --map IMAGE.elf.map --bin IMAGE.bin --ldscript opencm_flash.ld
                         --probe heap_probe.o [--json image.json]
Exit status 1 (and the reason on stderr) when the image does not fit or its vector table is wrong.

* Flash: every section the .bin holds (vector table, code, constants, init arrays, .data's initial values);
  limit boards.txt upload.maximum_size 116,736 B (the 114 KiB after ROBOTIS' 12 KiB bootloader).
* RAM: .data + .bss + the stack reserve (the linker script's _Min_Stack_Size) + the heap the libraries take
  at start-up; limit upload.ram.maximum_size 20,480 B. Also checked: the linker script's own layout, .data +
  .bss + ._user_heap_stack (its _Min_Heap_Size heap reserve and the stack reserve). The heap at start-up - Dynamixel2Arduino's constructor: `new SerialPortHandler` and Master's `new uint8_t[buf]`; the
  USB CDC class's USBD_malloc at enumeration - is computed from the sizes as compiled (heap_probe.o, same
  flags; the map's cross references list every caller of malloc) plus newlib-nano's
  chunk overhead (nano-mallocr.c: 4 B head, 8 B alignment), and must fit the heap reserve (_sbrk in the
  variant's syscalls.c hands out memory from `end` upwards, up to the stack pointer).
* Vector table: at FLASH's origin (0x08003000, where the bootloader jumps; system_stm32f1xx.c sets
  VTOR = FLASH_BASE | VECT_TAB_OFFSET 0x3000), word 0 the initial stack pointer inside RAM, word 1 the reset
  handler inside flash with the Thumb bit set.
"""

from __future__ import annotations

import argparse
import json
import re
import struct
import subprocess
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

FLASH_MAX = 116_736  # boards.txt OpenCM904.upload.maximum_size
RAM_MAX = 20_480  # boards.txt OpenCM904.upload.ram.maximum_size
FLASH_SECTIONS = {".isr_vector", ".text", ".rodata", ".ARM.extab", ".ARM", ".preinit_array", ".init_array",
                  ".fini_array", ".data"}  # fmt: skip
RAM_SECTIONS = {".data", ".bss", "._user_heap_stack"}
# newlib-nano malloc (newlib/libc/stdlib/nano-mallocr.c): CHUNK_OFFSET 4 (the size head), MALLOC_PADDING 4
# (MALLOC_ALIGN 8 - CHUNK_ALIGN 4), request rounded up to CHUNK_ALIGN 4, at least MALLOC_MINCHUNK 12.
NANO_CHUNK_HEAD, NANO_PADDING, NANO_MINCHUNK = 4, 4, 12
# What the link recipe's `-u _printf_float` and the board package's printf wrappers bring in.
PRINTF_SYMBOLS = ("_ZN5Print6printfEPKcz", "vcp_printf", "_printf_float", "_printf_i", "_vfprintf_r",
                  "_svfprintf_r", "_dtoa_r", "vsnprintf", "_vsnprintf_r")  # fmt: skip
PRINTF_NAMES = {"_ZN5Print6printfEPKcz": "Print::printf"}
# The board package's printf wrappers: their size as compiled into core.a, next to what the link kept.
BOARD_PRINTF = {"Print::printf(char const*, ...)": "Print::printf", "vcp_printf": "vcp_printf"}
# The heap's entry points, as the map's cross reference table names them.
HEAP_SYMBOLS = {"malloc", "free", "calloc", "realloc", "_malloc_r", "_free_r", "_calloc_r", "_realloc_r",
                "operator new(unsigned int)", "operator new[](unsigned int)", "operator delete(void*)",
                "operator delete[](void*)", "operator delete(void*, unsigned int)"}  # fmt: skip
HEAP_ALLOCATORS = {"malloc", "calloc", "realloc", "_malloc_r", "_calloc_r", "_realloc_r",
                   "operator new(unsigned int)", "operator new[](unsigned int)"}  # fmt: skip
PALMPICK_ORIGINS = {"sketch", "palmpick core"}


@dataclass
class Report:
    flash_bytes: int
    flash_max: int
    ram_bytes: int
    ram_layout: int
    ram_max: int
    ram_static: int
    heap_reserve: int
    stack_reserve: int
    heap_at_startup: int
    heap_detail: dict[str, int]
    sections: dict[str, int]
    flash_origin: int
    vector_sp: int
    vector_reset: int
    reset_handler: int
    printf_symbols: dict[str, int]
    board_printf: dict[str, tuple[int, int]]
    heap_callers: dict[str, list[str]]
    by_origin: dict[str, int]
    printf_float_cost: dict[str, int] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)


def linker_script(text: str) -> dict[str, int]:
    out: dict[str, int] = {}
    for name in ("FLASH", "RAM"):
        m = re.search(
            rf"{name}\s*\([a-z]+\)\s*:\s*ORIGIN\s*=\s*(0x[0-9A-Fa-f]+)\s*,\s*LENGTH\s*=\s*(\d+)K", text
        )
        if not m:
            raise SystemExit(f"linker script: no {name} region")
        out[f"{name}_origin"], out[f"{name}_length"] = int(m.group(1), 16), int(m.group(2)) * 1024
    for sym in ("_Min_Heap_Size", "_Min_Stack_Size", "_estack"):
        m = re.search(rf"{sym}\s*=\s*(0x[0-9A-Fa-f]+|\d+)\s*;", text)
        if not m:
            raise SystemExit(f"linker script: no {sym}")
        out[sym] = int(m.group(1), 0)
    return out


def sections(elf: Path) -> dict[str, tuple[int, int]]:
    """name -> (size, address) from arm-none-eabi-size -A."""
    out = subprocess.run(
        ["arm-none-eabi-size", "-A", str(elf)], capture_output=True, text=True, check=True
    ).stdout
    found = {}
    for line in out.splitlines():
        m = re.match(r"^(\.\S+)\s+(\d+)\s+(\d+)", line)
        if m:
            found[m.group(1)] = (int(m.group(2)), int(m.group(3)))
    return found


def symbols(elf: Path) -> dict[str, tuple[int, int]]:
    """name -> (address, size) from arm-none-eabi-nm -S."""
    out = subprocess.run(
        ["arm-none-eabi-nm", "-S", str(elf)], capture_output=True, text=True, check=True
    ).stdout
    table = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4:
            table[parts[3]] = (int(parts[0], 16), int(parts[1], 16))
        elif len(parts) == 3 and parts[0] != "U":
            table.setdefault(parts[2], (int(parts[0], 16), 0))
    return table


def heap_probe(obj: Path) -> dict[str, int]:
    """sizeof(DYNAMIXEL::SerialPortHandler), DEFAULT_DXL_BUF_LENGTH and sizeof(USBD_CDC_HandleTypeDef) as
    compiled (heap_probe.cpp)."""
    raw = obj.with_suffix(".probe.bin")
    subprocess.run(
        ["arm-none-eabi-objcopy", "-O", "binary", "-j", ".pp_probe", str(obj), str(raw)], check=True
    )
    handler, buf, cdc = struct.unpack("<III", raw.read_bytes()[:12])
    return {"SerialPortHandler": handler, "packet_buf": buf, "USBD_CDC_HandleTypeDef": cdc}


def nano_chunk(request: int) -> int:
    size = (request + 3) // 4 * 4 + NANO_PADDING + NANO_CHUNK_HEAD
    return max(size, NANO_MINCHUNK)


def origin_of(path: str) -> str:
    p = path.replace("\\", "/")
    if "libopencm_core.a" in p:
        return "board package (cores/arduino + variants/OpenCM904)"
    if "lib_dynamixel2arduino" in p:
        return "Dynamixel2Arduino"
    if "lib_servo" in p:
        return "Servo"
    if ".ino.cpp" in p:
        return "sketch"
    if "sketch_objects.dir" in p:
        return "palmpick core"
    if "libc_nano" in p or "libm" in p or "libg_nano" in p:
        return "newlib-nano (libc, libm)"
    if "libgcc" in p or "crt" in p or "libstdc++" in p or "libsupc++" in p:
        return "libgcc / libstdc++"
    return "other"


def by_origin(map_text: str, flash: tuple[int, int]) -> dict[str, int]:
    """Flash bytes per origin, from the map's input sections placed in flash (.data counted at its LMA)."""
    totals: dict[str, int] = {}
    lo, hi = flash
    # " .text.name  0xADDR  0xSIZE  path" (the name may stand alone on the line before)
    pattern = re.compile(r"^ (\.\S+)?\s+0x([0-9a-f]{8,16})\s+0x([0-9a-f]+)\s+(\S.*\.(?:o|obj)\)?)$", re.M)
    in_data = False
    for line in map_text.splitlines():
        if line.startswith(".data"):
            in_data = True
        elif line.startswith(".bss") or line.startswith("._user_heap_stack"):
            in_data = False
        m = pattern.match(line)
        if not m:
            continue
        addr, size = int(m.group(2), 16), int(m.group(3), 16)
        if size == 0 or not (lo <= addr < hi or in_data):
            continue
        key = origin_of(m.group(4))
        totals[key] = totals.get(key, 0) + size
    return dict(sorted(totals.items(), key=lambda kv: -kv[1]))


def cross_references(map_text: str, wanted: set[str]) -> dict[str, list[str]]:
    """symbol -> the input files that reference it (the map's --cref table, after the file defining it)."""
    table = map_text.split("Cross Reference Table", 1)[-1]
    refs: dict[str, list[str]] = {}
    current: str | None = None
    for line in table.splitlines():
        if not line.strip() or line.startswith("Symbol "):
            continue
        if not line[0].isspace():
            m = re.match(r"^(.*?)\s{2,}(\S.*)$", line) or re.match(r"^(\S+)\s+(\S.*)$", line)
            current = m.group(1).strip() if m and m.group(1).strip() in wanted else None
            if current:
                refs[current] = []
        elif current:
            refs[current].append(line.strip())
    return refs


def archive_sizes(archive: Path, names: dict[str, str]) -> dict[str, int]:
    out = subprocess.run(
        ["arm-none-eabi-nm", "-S", "-C", str(archive)], capture_output=True, text=True
    ).stdout
    sizes: dict[str, int] = {}
    for line in out.splitlines():
        m = re.match(r"^[0-9a-f]+ ([0-9a-f]+) [Tt] (.*)$", line)
        if m and m.group(2) in names:
            sizes[names[m.group(2)]] = int(m.group(1), 16)
    return sizes


def footprint(elf: Path) -> tuple[int, int]:
    """(flash, static RAM) of an image: the sections the .bin holds; .data + .bss."""
    secs = sections(elf)
    flash = sum(size for name, (size, _) in secs.items() if name in FLASH_SECTIONS)
    return flash, sum(secs.get(n, (0, 0))[0] for n in (".data", ".bss"))


def check(
    elf: Path,
    map_file: Path,
    bin_file: Path,
    ldscript: Path,
    probe: Path,
    without_printf_float: Path | None = None,
) -> Report:
    ld = linker_script(ldscript.read_text())
    secs = sections(elf)
    syms = symbols(elf)
    flash = sum(size for name, (size, _) in secs.items() if name in FLASH_SECTIONS)
    static = sum(secs.get(n, (0, 0))[0] for n in (".data", ".bss"))
    heap_stack = secs.get("._user_heap_stack", (0, 0))[0]
    detail = heap_probe(probe)
    heap = sum(nano_chunk(v) for v in detail.values())
    ram = static + ld["_Min_Stack_Size"] + heap
    problems: list[str] = []
    if flash > FLASH_MAX:
        problems.append(f"flash {flash} B > {FLASH_MAX} B")
    if ram > RAM_MAX:
        problems.append(f"RAM {ram} B > {RAM_MAX} B")
    if static + heap_stack > RAM_MAX:
        problems.append(f"the linker script's layout {static + heap_stack} B > {RAM_MAX} B")
    if heap > ld["_Min_Heap_Size"]:
        problems.append(f"the libraries' start-up heap {heap} B > the heap reserve {ld['_Min_Heap_Size']} B")
    # The vector table: the .bin's first words, where the bootloader jumps.
    vec_addr = secs[".isr_vector"][1]
    image = bin_file.read_bytes()
    sp, reset = struct.unpack("<II", image[:8])
    ram_lo, ram_hi = ld["RAM_origin"], ld["RAM_origin"] + ld["RAM_length"]
    fl_lo, fl_hi = ld["FLASH_origin"], ld["FLASH_origin"] + ld["FLASH_length"]
    if vec_addr != fl_lo:
        problems.append(f".isr_vector at {vec_addr:#010x}, not at the flash origin {fl_lo:#010x}")
    if syms.get("g_pfnVectors", (None,))[0] != fl_lo:
        problems.append("g_pfnVectors (startup_stm32f103xb.S) is not at the flash origin")
    if not ram_lo < sp <= ram_hi or sp % 8:
        problems.append(f"initial SP {sp:#010x} not 8-byte aligned inside RAM {ram_lo:#x}..{ram_hi:#x}")
    handler = syms.get("Reset_Handler", (0, 0))[0]
    if not reset & 1 or not fl_lo <= (reset & ~1) < fl_hi or reset & ~1 != handler:
        problems.append(f"reset vector {reset:#010x} is not Reset_Handler {handler:#010x} | 1 in flash")
    if len(image) < flash:
        problems.append(f".bin holds {len(image)} B, less than the flash sections")
    printf = {PRINTF_NAMES.get(s, s): syms[s][1] for s in PRINTF_SYMBOLS if s in syms}
    fl_range = (fl_lo, fl_hi)
    map_text = map_file.read_text(errors="replace")
    compiled = archive_sizes(elf.parent / "libopencm_core.a", BOARD_PRINTF)
    linked = {
        "Print::printf": syms.get("_ZN5Print6printfEPKcz", (0, 0))[1],
        "vcp_printf": syms.get("vcp_printf", (0, 0))[1],
    }
    board_printf = {k: (compiled.get(k, 0), linked[k]) for k in linked}
    # Who references the heap: the libraries may (at start-up); palmpick's own objects must not allocate
    # (the virtual destructors' deleting variants reference operator delete, never called: no object of
    # palmpick's is on the heap). The cross references cover every input section, kept or not.
    heap_callers: dict[str, list[str]] = {}
    for sym, files in cross_references(map_text, HEAP_SYMBOLS).items():
        for f in files:
            heap_callers.setdefault(origin_of(f), []).append(f"{sym} <- {Path(f.rstrip(')')).name}")
            if origin_of(f) in PALMPICK_ORIGINS and sym in HEAP_ALLOCATORS:
                problems.append(f"{origin_of(f)} allocates: {sym} referenced by {f}")
    report = Report(
        flash_bytes=flash,
        flash_max=FLASH_MAX,
        ram_bytes=ram,
        ram_layout=static + heap_stack,
        ram_max=RAM_MAX,
        ram_static=static,
        heap_reserve=ld["_Min_Heap_Size"],
        stack_reserve=ld["_Min_Stack_Size"],
        heap_at_startup=heap,
        heap_detail=detail,
        sections={n: s for n, (s, _) in secs.items() if n in FLASH_SECTIONS | RAM_SECTIONS},
        flash_origin=vec_addr,
        vector_sp=sp,
        vector_reset=reset,
        reset_handler=handler,
        printf_symbols=printf,
        board_printf=board_printf,
        heap_callers=heap_callers,
        by_origin=by_origin(map_text, fl_range),
        problems=problems,
    )
    if without_printf_float is not None:
        bare_flash, bare_ram = footprint(without_printf_float)
        report.printf_float_cost = {"flash": flash - bare_flash, "ram": static - bare_ram}
    return report


def describe(r: Report) -> str:
    lines = [
        f"opencm904 image: flash {r.flash_bytes} / {r.flash_max} B ({100 * r.flash_bytes / r.flash_max:.1f} %), "
        f"RAM {r.ram_bytes} / {r.ram_max} B ({100 * r.ram_bytes / r.ram_max:.1f} %)",
        f"  RAM = static {r.ram_static} B (.data + .bss) + stack reserve {r.stack_reserve} B + the libraries' "
        f"start-up heap {r.heap_at_startup} B (new SerialPortHandler {r.heap_detail['SerialPortHandler']} B, "
        f"packet buffer {r.heap_detail['packet_buf']} B, the USB CDC class data "
        f"{r.heap_detail['USBD_CDC_HandleTypeDef']} B, in newlib-nano chunks; inside the {r.heap_reserve} B heap "
        f"reserve); the linker script's layout with its reserves: {r.ram_layout} B",
        f"  vector table at {r.flash_origin:#010x}: SP {r.vector_sp:#010x}, reset {r.vector_reset:#010x} "
        f"(Reset_Handler {r.reset_handler:#010x} | Thumb)",
        "  printf: the board's wrappers "
        + ", ".join(f"{k} {c} B in core.a, {ln} B linked" for k, (c, ln) in r.board_printf.items())
        + "; linked from newlib-nano (-u _printf_float in the link recipe): "
        + ", ".join(f"{k} {v} B" for k, v in r.printf_symbols.items())
        + (
            f"; -u _printf_float costs {r.printf_float_cost['flash']} B of flash, {r.printf_float_cost['ram']} B of"
            " RAM (the same link without it)"
            if r.printf_float_cost
            else ""
        ),
        "  heap referenced by: "
        + ", ".join(
            f"{k} ({sorted({c.split(' <- ')[0] for c in v})})" for k, v in sorted(r.heap_callers.items())
        ),
        "  flash by origin: " + ", ".join(f"{k} {v} B" for k, v in r.by_origin.items()),
    ]
    lines += [f"  PROBLEM: {p}" for p in r.problems]
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("elf", type=Path)
    ap.add_argument("--map", type=Path, required=True)
    ap.add_argument("--bin", type=Path, required=True)
    ap.add_argument("--ldscript", type=Path, required=True)
    ap.add_argument("--probe", type=Path, required=True)
    ap.add_argument("--json", type=Path)
    ap.add_argument(
        "--without-printf-float", type=Path, help="the same image linked without -u _printf_float"
    )
    a = ap.parse_args(argv)
    report = check(a.elf, a.map, a.bin, a.ldscript, a.probe, a.without_printf_float)
    sys.stdout.write(describe(report) + "\n")
    if a.json:
        a.json.write_text(json.dumps(asdict(report), indent=1) + "\n")
    if report.problems:
        sys.stderr.write("the image does not pass: " + "; ".join(report.problems) + "\n")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
