"""Is one converted Verilog module the same as another up to renamed signals?

    python -m fireflyp.verilog_equivalence OLD.v NEW.v [--map]

For a change to the MyHDL that should not change the hardware (a refactoring that
only moves where signals are named, say): both texts are tokenized (comments
dropped, block labels and the order of a combinational sensitivity list ignored)
and split into module items at nesting depth 0, each declaration, ``assign``,
``always`` or ``initial`` block one item. The declared names found in only one
text are paired by the items themselves: items whose shape (those names as
placeholders) is unique on both sides pair up, and so do their names, position
by position, until nothing more pairs. The texts are equivalent when that
renaming is one to one and turns the old items into exactly the new items, as a
multiset: the order of a module's items does not change what it does; the order
inside each item is kept. Exit status 0 when equivalent, 1 when not (the
unmatched items are printed).
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import re
from pathlib import Path

_TOKEN = re.compile(
    r"""
    (?P<skip>//[^\n]*|/\*.*?\*/|\s+)
  | (?P<string>"(?:\\.|[^"\\])*")
  | (?P<number>\d*'[sS]?[bodhBODH][0-9a-fA-FxzXZ_?]+|\d+(?:\.\d+)?)
  | (?P<name>[A-Za-z_$][A-Za-z0-9_$]*)
  | (?P<op><<<|>>>|===|!==|<=|>=|==|!=|&&|\|\||<<|>>|\*\*|\S)
""",
    re.S | re.X,
)
_OPEN = {"begin", "case", "casez", "casex", "fork", "function", "task"}
_CLOSE = {"end", "endcase", "join", "endfunction", "endtask"}
_ITEM_START = {
    "reg",
    "wire",
    "integer",
    "assign",
    "always",
    "initial",
    "input",
    "output",
    "inout",
    "module",
    "endmodule",
    "localparam",
    "parameter",
    "function",
    "task",
}
_DECLARATION = {"reg", "wire", "input", "output", "inout", "integer"}
_IDENTIFIER = re.compile(r"[A-Za-z_]\w*")

Item = tuple[str, ...]


def tokens(text: str) -> list[str]:
    """The tokens of ``text``, comments and white space dropped, every block label
    (``begin : name``) replaced by ``<label>``."""
    out = [m.group() for m in _TOKEN.finditer(text) if m.lastgroup != "skip"]
    for i in range(len(out) - 2):
        if out[i] == "begin" and out[i + 1] == ":":
            out[i + 2] = "<label>"
    return out


def items(toks: list[str]) -> list[Item]:
    """The module items: a new one starts at each item keyword at nesting depth 0."""
    found: list[Item] = []
    current: list[str] = []
    depth = 0
    for t in toks:
        if depth == 0 and t in _ITEM_START and current:
            found.append(tuple(current))
            current = []
        current.append(t)
        depth += (t in _OPEN) - (t in _CLOSE)
    if current:
        found.append(tuple(current))
    return found


def declared(module_items: list[Item]) -> set[str]:
    """The names the declarations declare (the first identifier after the keyword,
    a range and ``signed``)."""
    names = set()
    for item in module_items:
        if item[0] not in _DECLARATION:
            continue
        k = 1
        while k < len(item) and item[k] in ("[", "signed"):
            k = item.index("]", k) + 1 if item[k] == "[" else k + 1
        if k < len(item) and _IDENTIFIER.fullmatch(item[k]):
            names.add(item[k])
    return names


def canonical(item: Item) -> Item:
    """``item`` with a combinational sensitivity list sorted: ``always @(a, b)`` is
    ``always @(b, a)``."""
    if item[:3] != ("always", "@", "(") or ")" not in item:
        return item
    close = item.index(")")
    inside = item[3:close]
    if "posedge" in inside or "negedge" in inside:
        return item
    names = sorted(t for t in inside if t not in (",", "or"))
    return item[:3] + tuple(x for n in names for x in (n, ","))[:-1] + item[close:]


def pair_names(old: list[Item], new: list[Item], gone: set[str], came: set[str]) -> dict[str, str]:
    """The renaming ``gone`` -> ``came`` that the items show (see the module doc)."""
    mapping: dict[str, str] = {}
    while True:
        taken = set(mapping.values())
        left, right = collections.defaultdict(list), collections.defaultdict(list)
        for item in old:
            if any(t in gone and t not in mapping for t in item):
                left[tuple("<?>" if t in gone and t not in mapping else mapping.get(t, t) for t in item)].append(item)
        for item in new:
            if any(t in came and t not in taken for t in item):
                right[tuple("<?>" if t in came and t not in taken else t for t in item)].append(item)
        learnt = 0
        for shape, olds in left.items():
            news = right.get(shape, [])
            if len(olds) == 1 and len(news) == 1:
                for a, b in zip(olds[0], news[0]):
                    if a in gone and a not in mapping and b in came and b not in taken:
                        mapping[a] = b
                        taken.add(b)
                        learnt += 1
        if not learnt:
            return mapping


@dataclasses.dataclass
class Comparison:
    renamed: dict[str, str]  # old name -> new name
    unpaired_old: list[str]  # declared only in the old text, no counterpart found
    unpaired_new: list[str]
    only_old: list[Item]  # items left over after the renaming
    only_new: list[Item]
    count: int  # items in the old text

    @property
    def equivalent(self) -> bool:
        return not (self.unpaired_old or self.unpaired_new or self.only_old or self.only_new)

    def summary(self) -> str:
        verdict = "equivalent up to renaming" if self.equivalent else "NOT equivalent"
        return (
            f"{verdict}: {self.count} module items, {len(self.renamed)} signals renamed, "
            f"{len(self.only_old)} old and {len(self.only_new)} new items unmatched, "
            f"{len(self.unpaired_old) + len(self.unpaired_new)} names without a counterpart"
        )


def compare(old_text: str, new_text: str) -> Comparison:
    """Compare two Verilog modules (see the module doc)."""
    old, new = items(tokens(old_text)), items(tokens(new_text))
    old_names, new_names = declared(old), declared(new)
    gone, came = old_names - new_names, new_names - old_names
    mapping = pair_names(old, new, gone, came)
    renamed = collections.Counter(canonical(tuple(mapping.get(t, t) for t in item)) for item in old)
    target = collections.Counter(canonical(item) for item in new)
    return Comparison(
        renamed=mapping,
        unpaired_old=sorted(gone - set(mapping)),
        unpaired_new=sorted(came - set(mapping.values())),
        only_old=list((renamed - target).elements()),
        only_new=list((target - renamed).elements()),
        count=len(old),
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--map", action="store_true", help="print every renamed signal")
    args = parser.parse_args(argv)
    for path in (args.old, args.new):
        if not path.is_file():
            parser.error(f"{path}: no such file")
    result = compare(args.old.read_text(), args.new.read_text())
    print(f"{args.old} -> {args.new}: {result.summary()}")
    if args.map:
        for a, b in sorted(result.renamed.items()):
            print(f"  {a} -> {b}")
    for name in result.unpaired_old[:10]:
        print(f"  only in {args.old}: {name}")
    for name in result.unpaired_new[:10]:
        print(f"  only in {args.new}: {name}")
    for label, left in (("old", result.only_old), ("new", result.only_new)):
        for item in left[:5]:
            print(f"  {label} item: {' '.join(item)[:240]}")
    return 0 if result.equivalent else 1


if __name__ == "__main__":
    raise SystemExit(main())
