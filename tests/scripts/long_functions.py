#!/usr/bin/python3
"""Fails when a function in core/, detect/, render/ or app/ runs over LIMIT lines without a
comment above it saying why it stays whole ("Long (about N lines): ..."; docs/DESIGN.md,
Conventions). Functions are found by brace depth on the sources with comments and literals
stripped: a brace whose preceding text ends in a parameter list opens a function (lambdas
inside it count in its length).

usage: long_functions.py ROOT        check the sources under ROOT
       long_functions.py --selftest  check that a long function without a reason is caught
"""
import glob
import os
import re
import sys

LIMIT = 125  # "about 120"
# Known and left for the change that next rewrites them (path: function name).
KNOWN = {}
HEAD_IS_FUNCTION = re.compile(
    r"\)\s*(const)?\s*(noexcept)?\s*(override)?\s*(->\s*[\w:<>, ]+)?\s*(:.*)?$", re.S)
CONTROL = re.compile(r"\b(if|for|while|switch|catch)\s*\(")
SCOPE = re.compile(r"\b(namespace|class|struct|union|enum)\b[^()]*$")


def strip(line, state):
    """The line without comments and with string and character literals emptied."""
    out, i = "", 0
    while i < len(line):
        if state["block"]:
            j = line.find("*/", i)
            if j < 0:
                return out
            state["block"], i = False, j + 2
            continue
        if line.startswith("//", i):
            break
        if line.startswith("/*", i):
            state["block"], i = True, i + 2
            continue
        c = line[i]
        if c in "\"'":
            if c == '"' and i > 0 and line[i - 1] == "R":  # a raw string: R"(...)"
                j = line.find(')"', i)
                state["raw"] = j < 0
                i = len(line) if j < 0 else j + 2
                out += '""'
                continue
            i += 1
            while i < len(line) and line[i] != c:
                i += 2 if line[i] == "\\" else 1
            i += 1
            out += c + c
            continue
        out += c
        i += 1
    return out


def long_functions(text, limit):
    """(first line, length, head) of each function longer than limit lines."""
    lines = text.split("\n")
    state = {"block": False, "raw": False}
    scopes, pending, start, found = [], "", 1, []
    for n, raw in enumerate(lines, 1):
        if state["raw"]:  # inside a raw string literal
            if ')"' in raw:
                state["raw"] = False
            continue
        s = strip(raw, state)
        if s.lstrip().startswith("#"):
            continue
        for c in s:
            if c == "{":
                head = pending.strip()
                last = head.split("\n")[-1] if head else ""
                inside = any(k == "func" for k, _, _ in scopes)
                if SCOPE.search(head) or head.startswith('extern "C"'):
                    kind = "scope"
                elif head.startswith("PYBIND11_MODULE") or (
                        not inside and HEAD_IS_FUNCTION.search(head) and not CONTROL.search(last)):
                    kind = "func"
                else:
                    kind = "block"
                scopes.append((kind, start if head else n, re.sub(r"\s+", " ", head)))
                pending = ""
            elif c == "}":
                if scopes:
                    kind, first, head = scopes.pop()
                    if kind == "func" and n - first + 1 > limit:
                        found.append((first, n - first + 1, head))
                pending = ""
            elif c == ";":
                pending = ""
            else:
                if not pending.strip() and not c.isspace():
                    start = n
                pending += c
        pending += "\n"
    return found


def says_why(lines, first):
    """Whether the comment block just above line `first` (1-based) holds "Long (about"."""
    i = first - 2
    while i >= 0 and lines[i].lstrip().startswith("//"):
        if "Long (about" in lines[i]:
            return True
        i -= 1
    return False


def check(root):
    bad = []
    for folder in ("core", "detect", "render", "app"):
        for path in sorted(glob.glob(f"{root}/{folder}/**/*.[ch]pp", recursive=True)):
            rel = os.path.relpath(path, root)
            text = open(path, encoding="utf-8").read()
            lines = text.split("\n")
            for first, length, head in long_functions(text, LIMIT):
                if says_why(lines, first):
                    continue
                if rel in KNOWN and KNOWN[rel] in head:
                    continue
                bad.append(f"{rel}:{first}: {length} lines without a reason: {head[-80:]}")
    return bad


def selftest():
    body = "".join(f"  x += {i};\n" for i in range(LIMIT + 5))
    long_one = "int f(int x) {\n" + body + "  return x;\n}\n"
    if len(long_functions(long_one, LIMIT)) != 1:
        return ["a long function was not found"]
    if not says_why(("// Long (about 130 lines): a reason.\n" + long_one).split("\n"), 2):
        return ["a reason was not seen"]
    short = "namespace a {\nint g() {\n  return 1;\n}\n}  // namespace a\n"
    if long_functions(short, LIMIT):
        return ["a short function was taken for a long one"]
    return []


if __name__ == "__main__":
    problems = selftest() if sys.argv[1:] == ["--selftest"] else check(sys.argv[1])
    for p in problems:
        print(p)
    sys.exit(1 if problems else 0)
