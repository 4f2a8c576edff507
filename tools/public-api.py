#!/usr/bin/env python3
"""Counts facegen-core's public API from its rustdoc HTML (stable toolchain, no nightly JSON).

Run `cargo doc -p facegen-core --no-deps` first, then `tools/public-api.py` (or pass another
crate's doc folder, e.g. `target/doc/facegen_core`).

What it counts, per public module (the crate root is `facegen_core`):

- items: every entry of the crate's `all.html` (structs, enums, traits, functions, type aliases,
  constants, statics, macros), at the path where rustdoc documents it. An item re-exported from
  a private module is documented (and counted) where it is re-exported; a `pub use` of an item
  that is already public elsewhere is a link, not a second item, and is not counted;
- members of those items, from each item's page: inherent methods and associated constants
  (the `Implementations` section: trait implementations such as `Clone::clone` are not
  counted), public fields (named and tuple), enum variants and their fields, and a trait's
  methods;
- modules: public modules, the root included.

`--list` prints every item and member path instead of the table (to diff two states);
`--json` prints the counts as JSON.
"""

import argparse
import html
import json
import re
import sys
from collections import Counter, defaultdict
from pathlib import Path

ITEM_KINDS = {
    "structs": "struct",
    "enums": "enum",
    "traits": "trait",
    "functions": "fn",
    "types": "type",
    "type-aliases": "type",
    "constants": "const",
    "statics": "static",
    "macros": "macro",
    "unions": "union",
    "derives": "macro",
    "attributes": "macro",
}

# Member anchors on an item page, by kind.
MEMBER_PATTERNS = {
    "method": re.compile(r'id="(?:method|tymethod)\.([A-Za-z0-9_]+)"'),
    "assoc const": re.compile(r'id="associatedconstant\.([A-Za-z0-9_]+)"'),
    "field": re.compile(r'id="structfield\.([A-Za-z0-9_]+)"'),
    "variant": re.compile(r'id="variant\.([A-Za-z0-9_]+)"'),
    "variant field": re.compile(r'id="variant\.([A-Za-z0-9_]+)\.field\.([A-Za-z0-9_]+)"'),
}

# Where an item page's own API ends: trait implementations and what the compiler derives.
END_OF_INHERENT = re.compile(
    r'id="(?:trait-implementations|synthetic-implementations|blanket-implementations)"'
)


def items(doc: Path):
    """(kind, path, page) for each entry of all.html."""
    text = (doc / "all.html").read_text(encoding="utf-8")
    crate = doc.name
    out = []
    for section in re.finditer(
        r'<h3 id="([a-z-]+)">.*?</h3>\s*<ul class="all-items">(.*?)</ul>', text, re.S
    ):
        kind = ITEM_KINDS.get(section.group(1))
        if kind is None:
            sys.exit(f"unknown section '{section.group(1)}' in all.html: update ITEM_KINDS")
        for link in re.finditer(r'<a href="([^"]+)">(.*?)</a>', section.group(2)):
            path = html.unescape(re.sub(r"<[^>]+>", "", link.group(2)))
            out.append((kind, f"{crate}::{path}", doc / link.group(1)))
    if not out:
        sys.exit(f"no items found in {doc / 'all.html'}: has rustdoc's layout changed?")
    return out


def members(page: Path):
    """(kind, name) for each public member documented on an item page."""
    text = page.read_text(encoding="utf-8")
    end = END_OF_INHERENT.search(text)
    text = text[: end.start()] if end else text
    found = []
    seen = set()
    for kind, pattern in MEMBER_PATTERNS.items():
        for m in pattern.finditer(text):
            name = ".".join(m.groups())
            key = (kind, name)
            if key not in seen:
                seen.add(key)
                found.append(key)
    return found


def modules(doc: Path):
    """Public module paths: every folder of the doc tree with an index.html."""
    crate = doc.name
    out = []
    for index in sorted(doc.rglob("index.html")):
        rel = index.parent.relative_to(doc)
        out.append("::".join([crate, *rel.parts]))
    return out


def module_of(path: str, kind: str, all_modules: set) -> str:
    """The module an item path lives in."""
    parent = path.rsplit("::", 1)[0]
    return parent if parent in all_modules else path.split("::")[0]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "doc",
        nargs="?",
        default=Path(__file__).resolve().parent.parent / "target/doc/facegen_core",
        type=Path,
        help="the crate's rustdoc folder (default: target/doc/facegen_core)",
    )
    parser.add_argument("--list", action="store_true", help="print every path")
    parser.add_argument("--json", action="store_true", help="print the counts as JSON")
    args = parser.parse_args()
    if not (args.doc / "all.html").exists():
        sys.exit(f"{args.doc / 'all.html'} not found: run `cargo doc -p facegen-core --no-deps`")

    mods = modules(args.doc)
    mod_set = set(mods)
    per_module = defaultdict(Counter)
    paths = [f"mod {m}" for m in mods]
    for kind, path, page in items(args.doc):
        module = module_of(path, kind, mod_set)
        per_module[module][kind] += 1
        paths.append(f"{kind} {path}")
        for member_kind, name in members(page):
            per_module[module][member_kind] += 1
            paths.append(f"{member_kind} {path}::{name}")

    item_kinds = ["struct", "enum", "trait", "fn", "type", "const", "static", "macro", "union"]
    member_kinds = ["method", "assoc const", "field", "variant", "variant field"]
    totals = Counter()
    for c in per_module.values():
        totals.update(c)
    n_items = sum(totals[k] for k in item_kinds)
    n_members = sum(totals[k] for k in member_kinds)

    if args.list:
        print("\n".join(sorted(paths)))
        return
    if args.json:
        print(
            json.dumps(
                {
                    "modules": mods,
                    "items": n_items,
                    "members": n_members,
                    "by_kind": dict(totals),
                    "by_module": {m: dict(c) for m, c in sorted(per_module.items())},
                },
                indent=2,
            )
        )
        return

    kinds = [k for k in item_kinds + member_kinds if totals[k]]
    width = max(len(m) for m in mods) if mods else 10
    widths = {k: max(6, len(k)) for k in kinds}
    print(f"{'module':<{width}}  " + "  ".join(f"{k:>{widths[k]}}" for k in kinds) + "    items  members")
    for m in mods:
        c = per_module.get(m, Counter())
        row_items = sum(c[k] for k in item_kinds)
        row_members = sum(c[k] for k in member_kinds)
        print(
            f"{m:<{width}}  "
            + "  ".join(f"{c[k]:>{widths[k]}}" for k in kinds)
            + f"  {row_items:>7}  {row_members:>7}"
        )
    print(
        f"{'total':<{width}}  "
        + "  ".join(f"{totals[k]:>{widths[k]}}" for k in kinds)
        + f"  {n_items:>7}  {n_members:>7}"
    )
    print(
        f"\n{len(mods)} public modules, {n_items} public items, {n_members} public members "
        f"(methods, associated constants, fields, variants): {n_items + n_members} in all"
    )


if __name__ == "__main__":
    main()
