"""No import loops in src/palmpick, not even lazy ones, and the layering of docs/architecture.md's module map.

The graph is built from the source, not by importing it: every `import` and `from ... import` anywhere in a
module (function bodies, `if TYPE_CHECKING:` blocks and module `__getattr__` included) is an edge from that
module to the module it names (`from a import b` names `a.b` when that is a module of ours, else `a`). A loop
in that graph is a loop whether Python meets it at start-up or on the first call of a function.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent / "src"
PACKAGE = "palmpick"


def _modules() -> dict[str, Path]:
    found = {}
    for path in sorted((ROOT / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        found[".".join(parts)] = path
    return found


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _imported(module: str, tree: ast.AST) -> Iterator[str]:
    """The modules of ours that `module` names in any import statement anywhere in its body."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: from the module's package, one level up per extra dot
                base = module.split(".") if _is_package(module) else module.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                yield sub if sub in MODULES else target


def import_graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        graph[name] = {t for t in _imported(name, tree) if t in MODULES and t != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each with one loop through it."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                components.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return [_loop_through(graph, comp) for comp in components]


def _loop_through(graph: dict[str, set[str]], comp: list[str]) -> list[str]:
    """One loop inside a component, start -> ... -> start, found breadth first: what to read to undo it."""
    members = set(comp)
    start = comp[0]
    paths = {start: [start]}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v] & members):
                if w == start:
                    return paths[v] + [start]
                if w not in paths:
                    paths[w] = paths[v] + [w]
                    nxt.append(w)
        frontier = nxt
    return comp


def test_the_graph_sees_lazy_and_relative_imports():
    # an import inside a function and a relative one are edges like any other (what the loop test relies on)
    lazy = ast.parse("def f():\n    from palmpick.arm import selection\n    import palmpick.errors\n")
    assert set(_imported("palmpick.camera.spec", lazy)) == {"palmpick.arm.selection", "palmpick.errors"}
    relative = ast.parse("from .usb import UsbCamera\nfrom ..errors import ConfigError\n")
    assert set(_imported("palmpick.camera.spec", relative)) == {"palmpick.camera.usb", "palmpick.errors"}
    graph = import_graph()
    print(f"{len(graph)} modules, {sum(map(len, graph.values()))} import edges")
    assert len(graph) > 100 and "palmpick.errors" in graph["palmpick.cli"]


def test_no_import_loops():
    found = cycles(import_graph())
    for loop in found:
        print(" -> ".join(loop))
    assert not found, f"{len(found)} import loop(s): " + "; ".join(" -> ".join(c) for c in found)


# ---- layering: what each package may import (docs/architecture.md, "Module map") ----------------------
# A top-level module (config.py, mapping.py, pipeline.py) counts as a package of its own; "palmpick" is the
# package's __init__ (the version). Edges inside a package are free.
FOUNDATION = {"errors", "fields", "lazy", "paper", "palmpick"}
MAY_IMPORT: dict[str, set[str]] = {
    "errors": set(),
    "paper": set(),
    "fields": {"errors"},
    "lazy": set(),  # a package's names imported on first use (PEP 562)
    "palmpick": set(),
    "configs": set(),  # the paper's robot config (a TOML file and an empty __init__)
    "board_config": FOUNDATION,
    "arm": FOUNDATION,  # the maths of the paper's arm: no hands, no robots
    "camera": FOUNDATION,
    "perception": FOUNDATION | {"arm", "camera"},  # the fruit detector, 3D location, tracker (numpy)
    "hand": FOUNDATION | {"record"},  # the recording readers (record/leap_json.py, mcap_reader.py)
    "mapping_config": FOUNDATION,  # the [mapping] section, read by every command with the robot config
    "mapping": FOUNDATION | {"hand", "mapping_config"},
    "signal": FOUNDATION | {"hand"},
    "link": FOUNDATION | {"config"},  # the board's parameter table comes from the robot config
    "config": FOUNDATION
    | {
        "arm",
        "assist",
        "board_config",
        "control",
        "hand",
        "mapping_config",
        "perception",
        "remote",
        "signal",
    },
    # the picking assist: the fruit the operator means, from perception; it shapes the target the loop
    # gives the safety gate through a protocol of control's, so control never imports it
    "assist": FOUNDATION | {"arm", "control", "hand", "mapping", "perception", "signal", "track"},
    "track": FOUNDATION | {"arm", "hand", "mapping", "signal"},  # the frame path, below replay and control
    "pipeline": FOUNDATION | {"arm", "config", "hand", "mapping", "signal", "track"},
    "control": FOUNDATION | {"arm", "config", "hand", "mapping", "robots", "signal", "track"},
    "robots": FOUNDATION | {"arm", "config", "control", "hand", "link", "mapping"},
    "record": FOUNDATION | {"config", "control", "hand"},
    # (the picking assist wired in when the caller gives it the fruit: palmpick.assist.attach)
    "session": FOUNDATION | {"assist", "config", "control", "link", "record", "robots", "signal", "track"},
    "live_fruit": FOUNDATION | {"assist", "config", "control"},  # the assist's fruit in a live session
    # the synthetic harvesting mission: a scene, an operator, and the session they run in
    "mission": FOUNDATION
    | {"arm", "assist", "config", "control", "hand", "mapping", "perception", "robots", "session"},
    "hmi": FOUNDATION
    | {"arm", "camera", "config", "control", "hand", "link", "live_fruit", "perception", "record", "robots"}
    | {"session"}
    | {"signal"},  # perception: the camera's pinhole model, to circle the meant fruit in its picture
    "remote": FOUNDATION | {"config", "control", "hand", "hmi", "robots", "session", "signal", "track"},
    "benchmarks": FOUNDATION
    | {
        "arm",
        "config",
        "control",
        "hand",
        "hmi",  # bench interface: the operator page in a browser
        "link",
        "mapping",
        "mission",  # bench harvest: the synthetic mission in each assist mode
        "perception",
        "pipeline",
        "record",
        "remote",
        "robots",
        "signal",
        "track",
    },
    "commands": FOUNDATION
    | {"arm", "camera", "config", "control", "hand", "hmi", "link", "mapping", "pipeline", "record", "remote"}
    | {"robots", "session", "signal", "track", "benchmarks", "live_fruit", "mission"},
    "cli": FOUNDATION | {"commands"},
}


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def test_every_package_imports_only_what_the_module_map_allows():
    graph = import_graph()
    assert {_package(m) for m in graph} == set(MAY_IMPORT), "a package is missing from MAY_IMPORT"
    bad = []
    for module, targets in sorted(graph.items()):
        for target in sorted(targets):
            src, dst = _package(module), _package(target)
            if src == dst or dst in MAY_IMPORT[src]:
                continue
            bad.append(f"{module} -> {target} ({src} may import {sorted(MAY_IMPORT[src])})")
    for line in bad:
        print(line)
    assert not bad, f"{len(bad)} import(s) against the module map"
