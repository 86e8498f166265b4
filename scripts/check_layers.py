#!/usr/bin/env python3
"""Checks the module layering of docs/DESIGN.md ("Layering") from the #include lines.

A module is a folder of src/ (and include/teleaid/ for its headers). Every
`#include "teleaid/<module>/..."` in a module's files is an arrow from that module to <module>;
an arrow must point to a module on a strictly lower level (or the module itself). Files of src/app
may include anything; bench/ and tests/ are outside the product and not checked.

Usage: scripts/check_layers.py [REPO_ROOT] [--graph]
Exit 0 when every arrow points downward; 1 with one line per offending #include otherwise.
"""
import pathlib
import re
import sys

# From the bottom. Modules on one level may not include each other.
LEVELS = [
    ["image"],
    ["geometry"],
    ["vision", "sim"],
    ["track", "display", "input", "goal", "calib", "trials"],
    ["capture"],
    ["service", "pipeline"],
    ["config"],
    ["devices"],  # the device factories: only app includes them
    ["app"],
]
LEVEL_OF = {m: i for i, level in enumerate(LEVELS) for m in level}
INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]teleaid/([a-z_]+)/')
EXTRA_APP_FILES = []  # files outside src/ compiled into the teleaid binary (none)


def module_files(root):
    for base in (root / "src", root / "include" / "teleaid"):
        if not base.is_dir():
            continue
        for path in sorted(base.rglob("*")):
            if path.suffix not in (".hpp", ".cpp", ".h", ".in"):
                continue
            rel = path.relative_to(base)
            if len(rel.parts) < 2:
                continue  # e.g. include/teleaid/result.hpp: below every module
            yield rel.parts[0], path
    for name in EXTRA_APP_FILES:
        path = root / name
        if path.is_file():
            yield "app", path


def main(argv):
    show_graph = "--graph" in argv
    args = [a for a in argv[1:] if not a.startswith("--")]
    root = pathlib.Path(args[0] if args else pathlib.Path(__file__).resolve().parent.parent)
    errors = []
    graph = {}
    for module, path in module_files(root):
        if module not in LEVEL_OF:
            errors.append(f"{path.relative_to(root)}: module '{module}' is not in the layering")
            continue
        for line_no, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            m = INCLUDE.match(line)
            if not m:
                continue
            target = m.group(1)
            if target == module:
                continue
            graph.setdefault(module, set()).add(target)
            if target not in LEVEL_OF:
                errors.append(f"{path.relative_to(root)}:{line_no}: includes unknown module '{target}'")
            elif module != "app" and LEVEL_OF[target] >= LEVEL_OF[module]:
                how = "same level as" if LEVEL_OF[target] == LEVEL_OF[module] else "above"
                errors.append(f"{path.relative_to(root)}:{line_no}: {module} -> {target} "
                              f"({target} is {how} {module}): {line.strip()}")
    if show_graph:
        for module in sorted(graph, key=lambda m: (LEVEL_OF.get(m, 99), m)):
            print(f"{module} -> {', '.join(sorted(graph[module], key=lambda m: (LEVEL_OF.get(m, 99), m)))}")
    for e in errors:
        print(e)
    if errors:
        print(f"check_layers: {len(errors)} include(s) against the layering", file=sys.stderr)
        return 1
    print("check_layers: every module include points downward")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
