"""The .ino -> .cpp step of arduino-builder, for the image build (firmware/image/CMakeLists.txt).

arduino-builder compiles a sketch as C++ after two edits: `#include <Arduino.h>` on top, and a prototype for
every top-level function the sketch defines, placed before the first definition (so a sketch may call a
function defined further down). `#line` directives keep the compiler's messages on the .ino's own lines.
Usage: python3 ino2cpp.py SKETCH.ino OUT.cpp
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

# A definition at brace depth 0: return type, name, parameters, then the opening brace on the same line.
_DEFINITION = re.compile(
    r"^(?P<head>[A-Za-z_][\w:<>*&\s]*?[\s*&])(?P<name>[A-Za-z_]\w*)\s*\((?P<args>[^;{}]*)\)\s*\{"
)
_COMMENT_OR_TEXT = re.compile(r'//[^\n]*|/\*.*?\*/|"(?:\\.|[^"\\])*"|\'(?:\\.|[^\'\\])*\'', re.S)


def _blank(m: re.Match[str]) -> str:
    # keep line numbers: a comment or a string literal becomes spaces, its newlines stay
    return re.sub(r"[^\n]", " ", m.group(0))


def top_level_functions(text: str) -> list[tuple[int, str]]:
    """(line index, prototype) of every function defined at brace depth 0, in order."""
    code = _COMMENT_OR_TEXT.sub(_blank, text)
    found: list[tuple[int, str]] = []
    depth = 0
    for i, line in enumerate(code.split("\n")):
        if depth == 0 and not line.lstrip().startswith("#"):
            m = _DEFINITION.match(line)
            if m and m.group("name") not in {"if", "for", "while", "switch"}:
                found.append((i, f"{m.group('head').strip()} {m.group('name')}({m.group('args').strip()});"))
        depth += line.count("{") - line.count("}")
    return found


def convert(text: str, ino_path: str) -> str:
    lines = text.split("\n")
    funcs = top_level_functions(text)
    out = ["#include <Arduino.h>", f'#line 1 "{ino_path}"']
    if not funcs:
        return "\n".join(out + lines)
    first = funcs[0][0]
    out += lines[:first]
    out += [proto for _, proto in funcs]
    out.append(f'#line {first + 1} "{ino_path}"')
    out += lines[first:]
    return "\n".join(out)


def main(argv: list[str]) -> int:
    src, dst = Path(argv[1]), Path(argv[2])
    text = convert(src.read_text(), str(src))
    dst.write_text(text)  # always: the build reruns this only when the .ino or this script changed
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
