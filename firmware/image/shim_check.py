"""Everything the host shim (firmware/shim) declares, as C++ checks that compile only against the real headers.

The host build compiles the OpenCM 9.04 sketch against a small shim of Arduino, Dynamixel2Arduino and Servo;
the image build compiles it against the real ones. This tool keeps the two honest: it reads the shim's
headers (a small extractor for the shim's own plain style: namespaces, classes with public bases, member and
free function declarations, `extern` objects, `#define`s) and writes one check per declaration:

  class C : public B        static_assert(std::is_base_of<B, C>::value)
  R C::f(A a, B b = 1) const   static_cast<R (C::*)(A a, B b) const>(&C::f)   (that exact overload exists)
                            plus decltype(std::declval<C&>().f(std::declval<A>())) is R (the default is real)
  C(A a, B b = 1)           std::is_constructible<C, A>, std::is_constructible<C, A, B>
  R f(A)                    static_cast<R (*)(A)>(&f); for a macro f, decltype(f(std::declval<A>())) is R
  extern T x;               std::is_same<decltype(x), T>
  #define M                 #ifndef M #error

Compiled with the image's flags against the board package, Dynamixel2Arduino and Servo (the image build's
`shim_check` target; tests/test_firmware_shim.py), a declaration the real headers lack fails the build.
Only public members are checked: the shim's private state is its own.
Usage: python3 shim_check.py SHIM_DIR OUT.cpp
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

HEADERS = ("Arduino.h", "Dynamixel2Arduino.h", "Servo.h")
_COMMENT = re.compile(r"//[^\n]*|/\*.*?\*/", re.S)
_SPECIFIERS = {"virtual", "explicit", "static", "inline", "constexpr"}


@dataclass
class Decl:
    kind: str  # class, method, ctor, function, extern, macro
    scope: tuple[str, ...]  # namespaces
    cls: str = ""
    name: str = ""
    ret: str = ""
    params: list[tuple[str, bool]] = field(default_factory=list)  # (declaration without default, has default)
    const: bool = False
    bases: list[str] = field(default_factory=list)
    where: str = ""


def _split_params(text: str) -> list[str]:
    parts, depth, cur = [], 0, ""
    for ch in text:
        if ch in "<([":
            depth += 1
        elif ch in ">)]":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    if cur.strip():
        parts.append(cur)
    return [p.strip() for p in parts if p.strip() and p.strip() != "void"]


_TYPE_WORDS = {
    "int",
    "long",
    "short",
    "char",
    "unsigned",
    "signed",
    "float",
    "double",
    "bool",
    "void",
    "const",
}


def _param_type(decl: str) -> str:
    """`const int dir_pin` -> `const int`; `uint8_t* buf` -> `uint8_t*`; `uint8_t`, `unsigned long` stay."""
    m = re.match(r"^(?P<type>.*?[\w*&>])\s*\b(?P<name>[A-Za-z_]\w*)$", decl)
    if (
        m
        and m.group("name") not in _TYPE_WORDS
        and m.group("type").strip() not in {"const", "unsigned", "signed"}
    ):
        return m.group("type").strip()
    return decl


_FUNC = re.compile(r"^(?P<pre>.*?)(?P<name>~?[A-Za-z_]\w*)\s*\((?P<args>.*)\)\s*(?P<post>[\w\s=]*)$", re.S)


def _function(text: str, scope: tuple[str, ...], cls: str, where: str) -> Decl | None:
    text = re.sub(r"\)\s*:\s*[^{]*$", ")", text.strip())  # a constructor's initializer list
    m = _FUNC.match(text)
    if not m:
        return None
    name, post = m.group("name"), m.group("post")
    if name.startswith("~") or "operator" in text:
        return None
    ret = " ".join(w for w in m.group("pre").split() if w not in _SPECIFIERS)
    params = []
    for p in _split_params(m.group("args")):
        decl, _, default = p.partition("=")
        params.append((decl.strip(), bool(default.strip())))
    kind = "ctor" if cls and name == cls and not ret else ("method" if cls else "function")
    return Decl(kind, scope, cls, name, ret, params, const="const" in post.split(), where=where)


def extract(text: str, where: str) -> list[Decl]:
    decls: list[Decl] = []
    for m in re.finditer(r"^\s*#\s*define\s+([A-Za-z_]\w*)", text, re.M):
        decls.append(Decl("macro", (), name=m.group(1), where=where))
    code = _COMMENT.sub(" ", text)
    code = re.sub(r"^\s*#[^\n]*", " ", code, flags=re.M)
    stack: list[tuple[str, str, str]] = []  # (kind, name, access) kind in namespace/class/body
    buf = ""
    i = 0
    while i < len(code):
        ch = code[i]
        i += 1
        if stack and stack[-1][0] == "body":
            if ch == "{":
                stack.append(("body", "", ""))
            elif ch == "}":
                stack.pop()
            continue
        if stack and stack[-1][0] == "class":
            label = re.match(r"^\s*(public|private|protected)\s*:(?!:)", buf + ch)
            if label:
                stack[-1] = ("class", stack[-1][1], label.group(1))
                buf = ""
                continue
        if ch not in "{};":
            buf += ch
            continue
        stmt = " ".join(buf.split())
        buf = ""
        scope = tuple(n for k, n, _ in stack if k == "namespace")
        in_class = stack[-1] if stack and stack[-1][0] == "class" else None
        public = in_class is None or in_class[2] == "public"
        cls = in_class[1] if in_class else ""
        if ch == "}":
            if stack:
                stack.pop()
            continue
        if ch == "{":
            ns = re.match(r"^namespace\s*(\w*)$", stmt)
            klass = re.match(r"^(class|struct)\s+(\w+)\s*(?::\s*(.*))?$", stmt)
            if ns:
                stack.append(("namespace", ns.group(1), ""))
            elif klass:
                bases = [
                    b.replace("public", "").strip() for b in (klass.group(3) or "").split(",") if b.strip()
                ]
                decls.append(Decl("class", scope, cls=klass.group(2), bases=bases, where=where))
                stack.append(("class", klass.group(2), "public" if klass.group(1) == "struct" else "private"))
            else:
                if public and "(" in stmt and not stmt.startswith("="):
                    d = _function(stmt, scope, cls, where)
                    if d:
                        decls.append(d)
                stack.append(("body", "", ""))
            continue
        # ';'
        if not stmt or stmt.startswith("using ") or not public:
            continue
        ext = re.match(r"^extern\s+(.+?)\s+(\w+)$", stmt)
        if ext:
            decls.append(Decl("extern", scope, name=ext.group(2), ret=ext.group(1), where=where))
        elif "(" in stmt:
            d = _function(re.sub(r"\s*=\s*(0|default|delete)\s*$", "", stmt), scope, cls, where)
            if d:
                decls.append(d)
    return decls


def _qual(d: Decl) -> str:
    return "::".join((*d.scope, d.cls)) if d.cls else "::".join((*d.scope, d.name))


def checks(decls: list[Decl]) -> list[str]:
    out: list[str] = []
    for n, d in enumerate(decls):
        tag = f"{d.where}: {d.kind} {(d.cls + '::') if d.cls and d.kind != 'class' else ''}{d.name or d.cls}"
        msg = tag.replace('"', "'")
        full = [p for p, _ in d.params]
        required = [p for p, has_default in d.params if not has_default]
        types = [_param_type(p) for p in full]
        ns_open = "".join(f"namespace {s} {{ " for s in d.scope)
        ns_close = "}" * len(d.scope)
        body: list[str] = []
        if d.kind == "macro":
            out.append(f'#ifndef {d.name}\n#error "{msg}: no such macro"\n#endif')
            continue
        # the declared entity fully qualified (a global class must not pass for a namespaced one); the
        # types in its signature are looked up inside its namespace, as in the shim
        q = "::" + _qual(d)
        if d.kind == "class":
            body.append(f'static_assert(sizeof({q}) > 0, "{msg}");')
            body += [f'static_assert(std::is_base_of<{b}, {q}>::value, "{msg}: base {b}");' for b in d.bases]
        elif d.kind == "ctor":
            for k in range(len(required), len(full) + 1):
                args = ", ".join([q, *types[:k]])
                body.append(
                    f'static_assert(std::is_constructible<{args}>::value, "{msg}: ({", ".join(types[:k])})");'
                )
        elif d.kind == "method":
            const = " const" if d.const else ""
            sig = f"{d.ret} ({q}::*)({', '.join(full)}){const}"
            body.append(f"inline void pp_shim_check_{n}() {{ (void)static_cast<{sig}>(&{q}::{d.name}); }}")
            if len(required) < len(full):
                obj = f"const {q}&" if d.const else f"{q}&"
                call = ", ".join(f"std::declval<{_param_type(p)}>()" for p in required)
                body.append(
                    f"static_assert(std::is_same<decltype(std::declval<{obj}>().{d.name}({call})), {d.ret}>::value,"
                    f' "{msg}: the defaults");'
                )
        elif d.kind == "function":
            # The board's core makes some of them macros (hw/driver/delay.h: millis -> HAL_GetTick): then
            # the call with these argument types must give this return type.
            sig = f"{d.ret} (*)({', '.join(full)})"
            call = ", ".join(f"std::declval<{t}>()" for t in types)
            body.append(f"#ifdef {d.name}")
            body.append(f'static_assert(std::is_same<decltype({d.name}({call})), {d.ret}>::value, "{msg}");')
            body.append("#else")
            body.append(f"inline void pp_shim_check_{n}() {{ (void)static_cast<{sig}>(&{q}); }}")
            body.append("#endif")
        elif d.kind == "extern":
            body.append(f'static_assert(std::is_same<decltype({q}), {d.ret}>::value, "{msg}");')
        out.append(f"// {tag}\n{ns_open}\n" + "\n".join(body) + f"\n{ns_close}")
    return out


def generate(shim_dir: Path) -> str:
    decls: list[Decl] = []
    for h in HEADERS:
        decls += extract((shim_dir / h).read_text(), h)
    head = [
        "// Generated by firmware/image/shim_check.py from firmware/shim: each declaration of the shim, checked",
        "// against the real Arduino core, Dynamixel2Arduino and Servo headers. Do not edit.",
        *[f"#include <{h}>" for h in HEADERS],
        "#include <type_traits>",
        "#include <utility>",
        f"// {len(decls)} declarations",
    ]
    return "\n".join(head + checks(decls)) + "\n"


def main(argv: list[str]) -> int:
    shim_dir, out = Path(argv[1]), Path(argv[2])
    text = generate(shim_dir)
    out.write_text(text)  # always: the build reruns this only when the shim or this script changed
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
