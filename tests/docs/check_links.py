#!/usr/bin/env python3
"""Every relative link of the project's Markdown (README.md, docs/**/*.md) names a file or folder
of the repository: [text](path), [text](path#anchor) and <img src="path">. Web links (http:, https:,
mailto:) and in-page anchors (#...) are not followed. Links inside code blocks and code spans are
text, not links. Also every code span that names a repository source file by its path from the
root (`reconstruct/pipeline.cc`, `tests/geometry/point_grid_test.cc`: a top-level folder of the
repository, a known extension, not a wildcard or a template like <name>) must exist. Prints one line per broken
reference (file:line: target) and exits 1 when any is broken.

usage: check_links.py SOURCE_DIR | --self-test
"""
import os
import re
import sys

LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)|<img[^>]*\ssrc=\"([^\"]+)\"")


def markdown_files(root):
    yield os.path.join(root, "README.md")
    for base, _, names in os.walk(os.path.join(root, "docs")):
        for name in sorted(names):
            if name.endswith(".md"):
                yield os.path.join(base, name)


def links(path):
    """(line number, target) of every link outside code blocks and code spans."""
    in_code = False
    with open(path, encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            if line.lstrip().startswith("```"):
                in_code = not in_code
                continue
            if in_code:
                continue
            text = re.sub(r"`[^`]*`", "", line)
            for match in LINK.finditer(text):
                yield number, match.group(1) or match.group(2)


SOURCE_FILE = re.compile(r"\.(h|cc|py|sh|md|txt|cmake|json|in)$")


def code_span_paths(path, root):
    """(line number, path) of code spans naming a file by its path from the repository root."""
    tops = {d for d in os.listdir(root) if os.path.isdir(os.path.join(root, d)) and not d.startswith(".")}
    tops.discard("build")
    with open(path, encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            for match in re.finditer(r"`([^`\s]+)`", line):
                target = match.group(1).rstrip(":,;.")
                if "/" not in target or any(c in target for c in "*<{$"):
                    continue
                if target.split("/")[0] in tops and SOURCE_FILE.search(target):
                    yield number, target


def broken(root):
    out = []
    for path in markdown_files(root):
        if not os.path.exists(path):
            continue
        for number, target in links(path):
            if re.match(r"^[a-z]+:", target) or target.startswith("#"):
                continue
            file_part = target.split("#", 1)[0]
            resolved = os.path.normpath(os.path.join(os.path.dirname(path), file_part))
            if not resolved.startswith(os.path.normpath(root) + os.sep) or not os.path.exists(resolved):
                out.append(f"{os.path.relpath(path, root)}:{number}: {target}")
        for number, target in code_span_paths(path, root):
            if not os.path.exists(os.path.join(root, target)):
                out.append(f"{os.path.relpath(path, root)}:{number}: {target} (no such file)")
    return out


def self_test():
    """The checker on a small tree with one good and three broken references finds exactly those."""
    import tempfile
    with tempfile.TemporaryDirectory() as root:
        os.makedirs(os.path.join(root, "docs", "formats"))
        os.makedirs(os.path.join(root, "core"))
        open(os.path.join(root, "core", "fs.h"), "w").close()
        open(os.path.join(root, "docs", "formats", "a.md"), "w").close()
        with open(os.path.join(root, "README.md"), "w") as f:
            f.write("[ok](docs/formats/a.md#top) [web](https://x.org) [here](#x) `core/fs.h`\n"
                    "```\n[in code](missing_in_code.md)\n```\n"
                    "[gone](docs/gone.md) `[not a link](also_in_code.md)`\n")
        with open(os.path.join(root, "docs", "b.md"), "w") as f:
            f.write("[up](../core/fs.h) [outside](../../etc/passwd) `core/gone.cc` `core/*.h`\n")
        found = sorted(broken(root))
    expected = ["README.md:5: docs/gone.md", "docs/b.md:1: ../../etc/passwd", "docs/b.md:1: core/gone.cc (no such file)"]
    if found != sorted(expected):
        print(f"self-test: found {found}, expected {expected}")
        return 1
    return 0


def main():
    if sys.argv[1:] == ["--self-test"]:
        return self_test()
    if len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    problems = broken(os.path.abspath(sys.argv[1]))
    for p in problems:
        print(p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
