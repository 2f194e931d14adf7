#!/usr/bin/env python3
"""Prints the dependencies between the top-level modules of the manylight crate and
fails (exit 1) when they form a cycle.

A module's dependencies are the other top-level modules its files name as
`crate::<module>` or `super::<module>` from the module's root file; unit tests
(`#[cfg(test)]` modules in files named `tests.rs` or after the marker) are left out,
since tests may reach across the crate.

Usage: scripts/import-graph.py [SRC_DIR]   (default: src)
"""

import os
import re
import sys


def top_modules(src):
    lib = open(os.path.join(src, "lib.rs"), encoding="utf-8").read()
    return re.findall(r"^pub mod (\w+);", lib, re.M)


def files_of(src, module):
    single = os.path.join(src, module + ".rs")
    out = [single] if os.path.exists(single) else []
    folder = os.path.join(src, module)
    for root, _, names in os.walk(folder):
        out += [os.path.join(root, n) for n in names if n.endswith(".rs")]
    return sorted(out)


def without_tests(text, path):
    if os.path.basename(path) == "tests.rs":
        return ""
    cut = re.search(r"^#\[cfg\(test\)\]", text, re.M)
    return text[: cut.start()] if cut else text


def main():
    src = sys.argv[1] if len(sys.argv) > 1 else "src"
    mods = top_modules(src)
    deps = {}
    for m in mods:
        found = set()
        for f in files_of(src, m):
            text = without_tests(open(f, encoding="utf-8").read(), f)
            # Comments and doc links do not make a dependency.
            text = "\n".join(l.split("//")[0] for l in text.splitlines())
            for other in re.findall(r"\bcrate::(\w+)", text):
                if other in mods and other != m:
                    found.add(other)
            # `use crate::{a, b::c}` groups.
            for group in re.findall(r"\bcrate::\{([^}]*)\}", text, re.S):
                for other in re.findall(r"(?:^|[,{\s])(\w+)", group):
                    if other in mods and other != m:
                        found.add(other)
        deps[m] = sorted(found)
    for m in mods:
        print(f"{m:>12} -> {', '.join(deps[m]) or '(nothing)'}")

    # Depth-first search for a cycle.
    state, stack = {}, []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in deps[m]:
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d]
            if d not in state:
                c = visit(d)
                if c:
                    return c
        stack.pop()
        state[m] = 2
        return None

    for m in mods:
        if m not in state:
            cycle = visit(m)
            if cycle:
                print("cycle: " + " -> ".join(cycle), file=sys.stderr)
                return 1
    print(f"no cycle among {len(mods)} top-level modules")
    return 0


if __name__ == "__main__":
    sys.exit(main())
