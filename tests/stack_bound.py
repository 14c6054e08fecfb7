#!/usr/bin/env python3
"""A stack bound from analysis, not painting: the deepest call chain of a firmware function.

Usage: stack_bound.py ELF FUNCTION [FUNCTION...]

The ELF is built with `-Z emit-stack-sizes`: LLVM then records every function's own frame in a
`.stack_sizes` section (address, ULEB128 bytes). The call graph comes from the disassembly
(`arm-none-eabi-objdump -d`): every `bl`/`blx <label>` and every branch into another function (a
tail call). A function's bound is its frame plus the largest bound of what it calls. The
analysis fails, naming the function, on what it cannot bound: recursion, a call through a
register (`blx rN`, `bx rN` other than a return). A function without a recorded frame (the
hand-written assembly of compiler-builtins, e.g. `__aeabi_uldivmod`) is bounded by every `push`,
`vpush` and `sub sp` in it, added up (more than any one path through it). Each
FUNCTION (the end of a demangled name, e.g. `self_test::tick`) gets a line
`stack-bound NAME BYTES via A > B > C`, and with several a line `stack-bound total BYTES`, their
sum: a name that starts with `+` is an exception handler that can preempt the others (nested, to
be safe), its bound with the 104-byte exception frame (8 core and 18 floating-point words). Written by hand: no crate or Debian tool
does this for Cortex-M images (cargo-call-stack needs a nightly of its own).
"""
import re
import subprocess
import sys

EXCEPTION_FRAME_BYTES = 104


def pushed(instructions):
    """Bytes every push, vpush and sub sp of a function's instructions add to the stack."""
    total = 0
    for mnemonic, operands in instructions:
        op = mnemonic.split(".")[0]
        if op in ("push", "stmdb") and (op == "push" or operands.startswith("sp!")):
            regs = re.search(r"\{(.*)\}", operands).group(1)
            total += 4 * sum(len(range_of(r)) for r in regs.split(","))
        elif op == "vpush":
            regs = re.search(r"\{(.*)\}", operands).group(1)
            width = 8 if regs.strip().startswith("d") else 4
            total += width * sum(len(range_of(r)) for r in regs.split(","))
        elif op in ("sub", "subw") and re.match(r"sp, (sp, )?#", operands):
            total += int(re.search(r"#(\d+)", operands).group(1))
    return total


def range_of(register):
    """The registers of `r4` or `d8-d15`."""
    parts = register.strip().split("-")
    if len(parts) == 1:
        return [parts[0]]
    lo, hi = (int(re.sub(r"\D", "", p)) for p in parts)
    return list(range(lo, hi + 1))


def stack_sizes(elf):
    """Function address (Thumb bit cleared) -> its own frame, bytes."""
    out = subprocess.run(["arm-none-eabi-readelf", "-S", "-W", elf], capture_output=True, text=True, check=True)
    m = re.search(r"\.stack_sizes\s+\S+\s+[0-9a-f]+\s+([0-9a-f]+)\s+([0-9a-f]+)", out.stdout)
    if not m:
        sys.exit(f"stack_bound: {elf} has no .stack_sizes section (build with -Z emit-stack-sizes)")
    offset, size = int(m.group(1), 16), int(m.group(2), 16)
    with open(elf, "rb") as f:
        f.seek(offset)
        data = f.read(size)
    sizes, i = {}, 0
    while i < len(data):
        address = int.from_bytes(data[i : i + 4], "little")
        i += 4
        value = shift = 0
        while True:
            byte = data[i]
            i += 1
            value |= (byte & 0x7F) << shift
            shift += 7
            if byte < 0x80:
                break
        sizes[address & ~1] = value
    return sizes


def functions(elf):
    """Function start address -> (demangled name, instructions as (mnemonic, operands))."""
    text = subprocess.run(
        ["arm-none-eabi-objdump", "-d", "-C", "--no-show-raw-insn", elf], capture_output=True, text=True, check=True
    ).stdout
    funcs, current = {}, None
    for line in text.splitlines():
        head = re.match(r"^([0-9a-f]+) <(.*)>:$", line)
        if head:
            current = int(head.group(1), 16)
            funcs[current] = (head.group(2), [])
            continue
        ins = re.match(r"^\s+[0-9a-f]+:\s+(\S+)\s*(.*)$", line)
        if ins and current is not None:
            funcs[current][1].append((ins.group(1), ins.group(2)))
    return funcs


def callees(instructions, starts, own):
    """Functions called or tail-called, and the indirect calls, of one function's instructions."""
    called, indirect = set(), []
    for mnemonic, operands in instructions:
        op = mnemonic.split(".")[0]
        target = re.match(r"^([0-9a-f]+) <", operands)
        if op in ("bl", "blx") and target:
            called.add(int(target.group(1), 16))
        elif op in ("blx",) or (op == "bx" and operands.strip() != "lr"):
            indirect.append(f"{mnemonic} {operands}")
        elif op.startswith("b") and target:
            address = int(target.group(1), 16)
            if address in starts and address != own:
                called.add(address)
    return called, indirect


def bound(root, funcs, sizes):
    """(bytes, chain) of the deepest call chain from root."""
    starts = set(funcs)
    memo, active = {}, []

    def visit(address):
        name = funcs[address][0]
        if address in memo:
            return memo[address]
        if address in active:
            sys.exit("stack_bound: recursion through " + " > ".join(funcs[a][0] for a in active + [address]))
        own = sizes.get(address)
        if own is None:
            own = pushed(funcs[address][1])
        called, indirect = callees(funcs[address][1], starts, address)
        if indirect:
            sys.exit(f"stack_bound: {name} calls through a register ({indirect[0]}): no bound")
        active.append(address)
        deepest = (0, [])
        for c in called:
            if c in funcs:
                deepest = max(deepest, visit(c), key=lambda x: x[0])
        active.pop()
        memo[address] = (own + deepest[0], [name] + deepest[1])
        return memo[address]

    return visit(root)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    elf, roots = sys.argv[1], sys.argv[2:]
    sizes, funcs = stack_sizes(elf), functions(elf)
    total = 0
    for root in roots:
        preempting = root.startswith("+")
        wanted = root.lstrip("+")
        found = [a for a, (n, _) in funcs.items() if n == wanted or n.endswith("::" + wanted)]
        if len(found) != 1:
            sys.exit(f"stack_bound: {wanted} names {len(found)} functions")
        size, chain = bound(found[0], funcs, sizes)
        if preempting:
            size += EXCEPTION_FRAME_BYTES
        total += size
        print(f"stack-bound {wanted} {size} via {' > '.join(chain)}")
    if len(roots) > 1:
        print(f"stack-bound total {total}")


if __name__ == "__main__":
    main()
