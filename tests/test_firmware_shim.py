"""The host shim (firmware/shim) against the real Arduino core, Dynamixel2Arduino and Servo headers, and the
sketch against the real library: a call or a declaration the real headers lack fails the compile.

Each compile uses the image build's own command line (firmware/build-image/compile_commands.json), so the
flags, defines and include folders are the ones of platform.txt / boards.txt that the image is built with.
"""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests._firmware_image import FIRMWARE, IMAGE_SRC, REPO, SKETCH, compile_like

SHIM = FIRMWARE / "shim"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, IMAGE_SRC / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


shim_check = _load("shim_check")
ino2cpp = _load("ino2cpp")


def _check_shim(shim_dir: Path, tmp_path: Path) -> subprocess.CompletedProcess[str]:
    out = tmp_path / "shim_check.cpp"
    out.write_text(shim_check.generate(shim_dir))
    return compile_like("shim_check.cpp", out)


def test_the_shim_declares_nothing_the_real_headers_lack(tmp_path, record_property):
    decls = [d for h in shim_check.HEADERS for d in shim_check.extract((SHIM / h).read_text(), h)]
    kinds = {(d.kind, d.cls, d.name) for d in decls}
    # the extractor saw what the sketch relies on: the global port handler seam, the library's classes
    assert ("class", "DXLPortHandler", "") in kinds
    assert ("ctor", "SerialPortHandler", "SerialPortHandler") in kinds
    assert ("method", "DXLPortHandler", "write") in kinds
    assert ("method", "Master", "getPort") in kinds
    assert ("method", "Servo", "attach") in kinds
    assert ("extern", "", "Serial3") in kinds
    record_property("shim_declarations", len(decls))
    result = _check_shim(SHIM, tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]


# Each edit gives the shim something the real headers do not have; the check must name it.
DRIFTS = {
    "a method the library lacks": (
        "Dynamixel2Arduino.h",
        "  void begin(unsigned long baud = 57600) { handler_.begin(baud); }",
        "  void begin(unsigned long baud = 57600) { handler_.begin(baud); }\n  bool rebootAll() { return true; }",
        "rebootAll",
    ),
    "the old shim's namespaced port handler": (
        "Dynamixel2Arduino.h",
        "class DXLPortHandler {",
        "namespace DYNAMIXEL {\nclass DXLPortHandler {",
        "DXLPortHandler",
    ),
    "a const the real Servo lacks": (
        "Servo.h",
        "int readMicroseconds() { return us_; }",
        "int readMicroseconds() const { return us_; }",
        "readMicroseconds",
    ),
    "another parameter type": (
        "Arduino.h",
        "void pinMode(uint32_t dwPin, uint32_t dwMode);",
        "void pinMode(int pin, int mode);",
        "pinMode",
    ),
    "a default argument the real one lacks": (
        "Servo.h",
        "uint8_t attach(int pin, int min, int max) {",
        "uint8_t attach(int pin, int min, int max = 2400) {",
        "attach",
    ),
}


@pytest.mark.parametrize("drift", sorted(DRIFTS))
def test_a_shim_declaration_the_real_headers_lack_fails(drift, tmp_path):
    header, old, new, name = DRIFTS[drift]
    scratch = tmp_path / "shim"
    shutil.copytree(SHIM, scratch)
    text = (scratch / header).read_text()
    assert old in text, f"the shim changed: update the drift {drift!r}"
    text = text.replace(old, new, 1)
    if drift == "the old shim's namespaced port handler":
        # close the namespace after the class, as the shim had it before the image build
        cut = text.index("};\n", text.index(new)) + 3
        text = text[:cut] + "}  // namespace DYNAMIXEL\n" + text[cut:]
    (scratch / header).write_text(text)
    result = _check_shim(scratch, tmp_path)
    assert result.returncode != 0, f"{drift}: the check compiled"
    assert name in result.stderr, result.stderr[-2000:]


def _scratch_sketch(tmp_path: Path, edit: tuple[str, str] | None = None) -> Path:
    """The sketch's folder as arduino-cli sees it (core in src/palmpick, the generated pin header), with an
    optional edit of the .ino, converted to .ino.cpp the way the image build does."""
    folder = tmp_path / "palmpick_opencm904"
    (folder / "src").mkdir(parents=True)
    (folder / "src" / "palmpick").symlink_to(FIRMWARE / "core")
    shutil.copy(SKETCH / "opencm904_io.h", folder)
    subprocess.run(
        [
            sys.executable,
            str(IMAGE_SRC / "gen_board_header.py"),
            str(REPO / "src/palmpick/configs/paper.toml"),
            str(folder / "palmpick_board.h"),
        ],
        check=True,
    )
    text = (SKETCH / "palmpick_opencm904.ino").read_text()
    if edit:
        assert edit[0] in text
        text = text.replace(edit[0], edit[1], 1)
    ino = folder / "palmpick_opencm904.ino"
    ino.write_text(text)
    cpp = folder / "palmpick_opencm904.ino.cpp"
    cpp.write_text(ino2cpp.convert(text, str(ino)))
    return cpp


SETUP_LINE = "  dxl.setPortProtocolVersion(kDxlProtocol);"


def test_the_sketch_compiles_against_the_real_library(tmp_path):
    # the control for the next test: the same procedure on the unmodified sketch, and with a call the real
    # Dynamixel2Arduino has (ping, Master's API) that the shim does not declare
    assert compile_like(".ino.cpp", _scratch_sketch(tmp_path / "as_is")).returncode == 0
    real_call = (SETUP_LINE, SETUP_LINE + "\n  dxl.ping(1);")
    result = compile_like(".ino.cpp", _scratch_sketch(tmp_path / "ping", real_call))
    assert result.returncode == 0, result.stderr[-2000:]


@pytest.mark.parametrize(
    "call",
    [
        "  dxl.setPortProtocol(1.0f);",
        "  dxl.getPort()->setBaud(57600);",
        "  DYNAMIXEL::DXLPortHandler* p = dxl.getPort();",
    ],
)
def test_a_sketch_calling_what_the_real_library_lacks_fails(call, tmp_path):
    result = compile_like(".ino.cpp", _scratch_sketch(tmp_path, (SETUP_LINE, SETUP_LINE + "\n" + call)))
    assert result.returncode != 0, f"{call!r} compiled against the real Dynamixel2Arduino"
    assert "palmpick_opencm904.ino:" in result.stderr  # reported on the .ino's own line (#line)
    assert "error" in result.stderr


def test_ino2cpp_adds_arduino_h_and_prototypes_before_the_first_definition():
    text = "// c\n#include <Servo.h>\nint twice(int x) { return 2 * x; }\nvoid setup() {\n  twice(later());\n}\nint later() {\n  return 1;\n}\nvoid loop() {}\n"
    out = ino2cpp.convert(text, "s.ino").split("\n")
    assert out[0] == "#include <Arduino.h>"
    first = out.index("int twice(int x) { return 2 * x; }")
    protos = out[out.index("#include <Servo.h>") + 1 : first]
    assert protos == ["int twice(int x);", "void setup();", "int later();", "void loop();", '#line 3 "s.ino"']
    # nothing inside a body or a namespace's braces is taken for a top-level definition
    nested = ino2cpp.top_level_functions(
        "namespace {\nint f() { return 0; }\n}\nvoid g() {\n  if (x) {\n  }\n}\n"
    )
    assert nested == [(3, "void g();")]
