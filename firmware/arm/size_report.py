#!/usr/bin/env python3
"""make size: flash, RAM and worst-case stack of the robot core.

For every map and Q width, for the host build and the Cortex-M4 build:
  flash  .text and .rodata of libapq_core.a, the ROM heuristic
         (apq_rom_single_q) counted apart from the other rodata;
  RAM    the agent (Q table, histories, header), the link state, and the
         core's own .data/.bss (none: the caller owns all state);
  stack  worst case of each core entry point: per-function frames from
         -fstack-usage/-fcallgraph-info (.ci), summed along the deepest call
         path; library callees on ARM (memset, 64-bit division) measured
         from the linked image's prologues; recursion or a dynamic frame is
         an error (exit 1).
and for ARM the robot image linked for the part and the RAM classes
(fit-*.txt: the result of the link attempts). Then, with --uart-image, the
message signing in the serial robot image (issue 18): the flash of
apq_blake2s.o and apq_sig.o as linked (from the image's link map), the
image's signing state in RAM (nm), and the stack of signing and verifying.
Everything comes from the build products; nothing is hard-coded.
"""
import argparse
import os
import re
import subprocess
import sys

errors = []


def run(cmd):
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def nm_sizes(nm, path):
    """symbol -> size (nm -S), defined symbols only."""
    out = {}
    for line in run([nm, "-S", path]).splitlines():
        f = line.split()
        if len(f) == 4:
            out[f[3]] = int(f[1], 16)
    return out


def section_sizes(size_tool, path):
    """Sum of section sizes per kind over all members of an archive/object."""
    tot = {"text": 0, "rodata": 0, "data": 0, "bss": 0}
    for line in run([size_tool, "-A", path]).splitlines():
        f = line.split()
        if len(f) < 2 or not f[1].isdigit():
            continue
        name, sz = f[0], int(f[1])
        if name.startswith(".text"):
            tot["text"] += sz
        elif name.startswith(".rodata"):
            tot["rodata"] += sz
        elif name.startswith(".data"):
            tot["data"] += sz
        elif name.startswith(".bss"):
            tot["bss"] += sz
    return tot


# ---- stack ------------------------------------------------------------------
NODE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
FRAME = re.compile(r'\\n(\d+) bytes \((static|dynamic|dynamic,bounded)\)')


def read_callgraph(ci_files):
    frames, kinds, edges = {}, {}, {}
    for path in ci_files:
        with open(path) as f:
            text = f.read()
        for title, label in NODE.findall(text):
            m = FRAME.search(label)
            if m:
                frames[title] = max(frames.get(title, 0), int(m.group(1)))
                kinds[title] = m.group(2)
        for src, dst in EDGE.findall(text):
            edges.setdefault(src, set()).add(dst)
    return frames, kinds, edges


REGLIST = re.compile(r"\{([^}]*)\}")


def count_regs(s):
    n = 0
    for part in s.split(","):
        part = part.strip()
        m = re.match(r"r(\d+)-r(\d+)$", part)
        n += int(m.group(2)) - int(m.group(1)) + 1 if m else (1 if part else 0)
    return n


def disasm_frames(objdump, elf):
    """Conservative frame (every sp decrement in the body) and callees of
    every function in an ARM image, from its disassembly."""
    frames, edges = {}, {}
    cur = None
    for line in run([objdump, "-d", "--no-show-raw-insn", elf]).splitlines():
        m = re.match(r"^[0-9a-f]+ <([^>]+)>:$", line)
        if m:
            cur = m.group(1)
            frames[cur] = 0
            edges[cur] = set()
            continue
        if cur is None or "\t" not in line:
            continue
        ins = line.split("\t", 1)[1].strip()
        op = ins.split()[0] if ins.split() else ""
        if op in ("push", "push.w") or (op.startswith("stmdb") and ins.split()[1].startswith("sp!")):
            m = REGLIST.search(ins)
            frames[cur] += 4 * count_regs(m.group(1)) if m else 0
        m = re.match(r"(str|strd)(\.w)?\s+.*\[sp, #-(\d+)\]!", ins)
        if m:
            frames[cur] += int(m.group(3))
        m = re.match(r"sub(\.w)?\s+sp, (sp, )?#(\d+)", ins)
        if m:
            frames[cur] += int(m.group(3))
        m = re.match(r"(bl|b|b\.w|b\.n)\s+[0-9a-f]+ <([^>+]+)(\+0x[0-9a-f]+)?>", ins)
        if m and m.group(2) != cur and (op == "bl" or m.group(3) is None):
            edges[cur].add(m.group(2))
    return frames, edges


def worst_stack(fn, frames, edges, lib_frames, lib_edges, label, stack=()):
    """(bytes, path, unmeasured callees) of the deepest call path from fn."""
    if fn in stack:
        errors.append(f"{label}: recursion {' -> '.join(stack + (fn,))}")
        return 0, [fn], set()
    if fn in frames:
        own, callees = frames[fn], edges.get(fn, set())
    elif fn in lib_frames:
        own, callees = lib_frames[fn], lib_edges.get(fn, set())
    else:
        return 0, [fn + "?"], {fn}
    best, best_path, unknown = 0, [], set()
    for c in sorted(callees):
        b, p, u = worst_stack(c, frames, edges, lib_frames, lib_edges, label, stack + (fn,))
        unknown |= u
        if b > best or not best_path:
            best, best_path = b, p
    return own + best, [fn] + best_path, unknown


def map_order(name):
    """Sort key of a map name: its runs of digits by value, so 5x5 < 9x9 <
    23x23 and any name (corridor, my-map.v2) sorts too."""
    return [(0, int(part), "") if part.isdigit() else (1, 0, part) for part in re.split(r"(\d+)", name) if part]


# ---- one build ----------------------------------------------------------------
def report_build(a, m, qbits, target):
    q = "" if qbits == 32 else "-q16"
    sp = "-sparse" if a.store == "sparse" else ""  # build/maps-sparse[-q16], build/arm-sparse[-q16]
    if target == "host":
        lib = f"build/maps{sp}{q}/{m}/libapq_core.a"
        su_dir = f"build/arm-host/{'sparse-' if sp else ''}q{qbits}/{m}/su"
        sizes_o = f"{su_dir}/sizes.o"
        nm, size_tool = "nm", "size"
        ci = [f"{su_dir}/{n}.ci" for n in ("apq", "apq_multi", "apq_link", "rng")]
    else:
        d = f"build/arm{sp}{q}/{m}"
        lib = f"{d}/libapq_core.a"
        sizes_o = f"{d}/obj/sizes.o"
        nm, size_tool = a.arm_prefix + "nm", a.arm_prefix + "size"
        # the core and the robot image only (the vector image has its own main)
        ci = [f"{d}/obj/{n}.ci" for n in ("apq", "apq_multi", "apq_link", "rng", "apq_rom", "robot_main_arm", "robot_fw",
                                          "startup", "port_stub")]
    sec = section_sizes(size_tool, lib)
    syms = nm_sizes(nm, lib)
    rom = syms.get("apq_rom_single_q", 0)
    sz = nm_sizes(nm, sizes_o)
    agent, qtab = sz["apq_sizeof_agent"], sz["apq_sizeof_q"]
    hb, hl, link = sz["apq_sizeof_hist_bits"], sz["apq_sizeof_hist_len"], sz["apq_sizeof_link"]
    keys, slots = sz.get("apq_sizeof_keys", 0), sz.get("apq_sizeof_slots", 0)  # sparse store only
    vkeys, values = sz.get("apq_sizeof_value_keys", 0), sz.get("apq_sizeof_values", 0)  # the N-robot value store
    row = dict(map=m, target=target, qbits=qbits, text=sec["text"], rodata=sec["rodata"] - rom, rom=rom,
               core_ram=sec["data"] + sec["bss"], agent=agent, q=qtab, hist=hb + hl,
               header=agent - qtab - hb - hl - keys - vkeys, link=link, slots=slots, values=values)

    frames, kinds, edges = read_callgraph(ci)
    for fn, k in kinds.items():
        if k == "dynamic":  # unbounded: a VLA or alloca ("dynamic,bounded" is call-argument pushes)
            errors.append(f"{m} {target} q{qbits}: {fn} has an unbounded stack frame (VLA or alloca)")
    lib_frames, lib_edges = {}, {}
    # library frames from a linked image: the build's own, else the vector map's
    img5 = f"build/arm{sp}{q}/{m}/fit/{a.part}.elf"
    if not os.path.exists(img5):
        img5 = f"build/arm{sp}{q}/{a.vec_map}/fit/{a.part}.elf"
    if target == "arm" and os.path.exists(img5):
        lib_frames, lib_edges = disasm_frames(a.arm_prefix + "objdump", img5)
    label = f"{m} {target} q{qbits}"
    stacks = {}
    for e in a.entries.split() + (["main", "Reset_Handler"] if target == "arm" else []):
        if e not in frames:
            continue
        stacks[e] = worst_stack(e, frames, edges, lib_frames, lib_edges, label)
    row["stacks"] = stacks

    out = []
    title = "host x86-64 (cc -O2 -mgeneral-regs-only)" if target == "host" else \
        "ARM Cortex-M4 (arm-none-eabi-gcc -O2 -mthumb -mfloat-abi=soft)"
    store = (f"  value store (N robots), {slots:,} states and {values:,} values" if values
             else f"  sparse store, {slots:,} slots" if sp else "")
    out.append(f"== {m}  {title}  Q {qbits}-bit" + store)
    out.append(f"  flash  core .text {row['text']:,}  .rodata {row['rodata']:,}  ROM heuristic {rom:,}"
               f"  = {row['text'] + row['rodata'] + rom:,}")
    if values:
        out.append(f"  RAM    agent {agent:,} = {slots:,} states x {(hb + hl + keys) // max(slots, 1)}"
                   f" (keys {keys:,} + histories {hb + hl:,}) + {values:,} values x {(qtab + vkeys) // max(values, 1)}"
                   f" (keys {vkeys:,} + Q {qtab:,}) + header {row['header']:,};"
                   f"  link {link:,};  core .data+.bss {row['core_ram']:,}")
    elif sp:
        out.append(f"  RAM    agent {agent:,} = {slots:,} slots x {(qtab + hb + hl + keys) // max(slots, 1)}"
                   f" (keys {keys:,} + Q {qtab:,} + histories {hb + hl:,}) + header {row['header']:,};"
                   f"  link {link:,};  core .data+.bss {row['core_ram']:,}")
    else:
        out.append(f"  RAM    agent {agent:,} = Q table {qtab:,} + histories {hb + hl:,} ({hb:,} bits + {hl:,} lengths)"
                   f" + header {row['header']:,};  link {link:,};  core .data+.bss {row['core_ram']:,}")
    parts = []
    unknown = set()
    for e, (b, path, u) in stacks.items():
        parts.append(f"{e} {b}")
        unknown |= u
    out.append("  stack  worst case (bytes): " + ", ".join(parts))
    deepest = max(stacks.items(), key=lambda kv: kv[1][0]) if stacks else None
    if deepest:
        out.append(f"         deepest path: {' > '.join(deepest[1][1])}")
    if target == "arm" and lib_frames:
        unknown = {u for u in unknown if u in lib_frames}  # the rest was optimised away: not in the image
    if target == "arm" and "Reset_Handler" in stacks:
        out.append(f"         image: Reset_Handler {stacks['Reset_Handler'][0]} + 32 (one exception frame, soft float)"
                   f" of a {a.stack_reserve:,}-byte stack reserve")
    if unknown:
        out.append(f"         not counted (library, no stack data): {', '.join(sorted(unknown))}")

    if target == "arm":
        d = f"build/arm{sp}{q}/{m}"
        fits = []
        for ld in a.fit.split():
            status = open(f"{d}/fit-{ld}.txt").read().strip()
            fits.append((ld, status))
        row["fits"] = fits
        part_elf = f"{d}/fit/{a.part}.elf"
        objs = [f"{d}/obj/{n}.o" for n in ("robot_main_arm", "robot_fw", "startup", "port_stub")]
        if os.path.exists(part_elf):
            s = section_sizes(size_tool, part_elf)
            text_img = sum(int(l.split()[1]) for l in run([size_tool, "-A", part_elf]).splitlines()
                           if l.split() and l.split()[0] in (".isr_vector", ".text", ".rodata", ".ARM.exidx"))
            stack_sec = [int(l.split()[1]) for l in run([size_tool, "-A", part_elf]).splitlines()
                         if l.split() and l.split()[0] == ".stack"][0]
            out.append(f"  image  apq_robot.elf ({a.part}): flash {text_img:,}; RAM {s['data'] + s['bss'] + stack_sec:,}"
                       f" = .data {s['data']:,} + .bss {s['bss']:,} + stack reserve {stack_sec:,}")
            row["img_ram"] = s["data"] + s["bss"] + stack_sec
        else:
            need = sum(section_sizes(size_tool, o)["bss"] + section_sizes(size_tool, o)["data"] for o in objs)
            need += row["core_ram"] + a.stack_reserve
            out.append(f"  image  apq_robot.elf ({a.part}): DOES NOT LINK - needs {need:,} bytes of RAM"
                       f" (.data+.bss {need - a.stack_reserve:,} + stack reserve {a.stack_reserve:,})")
            row["img_ram"] = need
        out.append("  fits   " + ";  ".join(f"{ld}: {st}" for ld, st in fits))
    else:
        row["img_ram"] = agent + link
    print("\n".join(out))
    return row


# ---- signing in the serial image ------------------------------------------------
SIG_OBJS = ("apq_blake2s.o", "apq_sig.o")
# port_uart.c's signing state: the receiver's check, the signer, the KEY taken
SIG_STATE = ("sig_rx", "sig_tx", "run_key", "configured")


def linked_sections(map_path):
    """(section, size, object) of every input section the link kept."""
    out, name, kept = [], None, False
    for line in open(map_path):
        if line.startswith("Linker script and memory map"):
            kept = True
            continue
        if not kept:
            continue
        m = re.match(r"^ (\.\S+)\s*$", line)
        if m:
            name = m.group(1)
            continue
        m = re.match(r"^ (\.\S+)?\s+0x[0-9a-f]+\s+0x([0-9a-f]+)\s+(\S+\.o)\s*$", line)
        if m:
            out.append((m.group(1) or name, int(m.group(2), 16), m.group(3)))
        name = None
    return out


def report_signing(a):
    elf = a.uart_image
    d = os.path.dirname(elf)
    secs = linked_sections(elf + ".map")
    flash = {o: 0 for o in SIG_OBJS}
    for sec, size, obj in secs:
        base = os.path.basename(obj)
        if base in flash and (sec.startswith(".text") or sec.startswith(".rodata")):
            flash[base] += size
    syms = nm_sizes(a.arm_prefix + "nm", elf)
    state = {n: syms.get(n, 0) for n in SIG_STATE}
    img = {l.split()[0]: int(l.split()[1]) for l in run([a.arm_prefix + "size", "-A", elf]).splitlines()
           if len(l.split()) >= 2 and l.split()[1].isdigit()}
    img_flash = sum(img.get(k, 0) for k in (".isr_vector", ".text", ".rodata", ".ARM.exidx"))
    uart_objs = ("apq_sig", "apq_blake2s", "apq_wire", "apq_frame", "port_uart", "uart_stm32", "robot_fw",
                 "robot_main_arm", "startup", "apq", "apq_multi", "apq_link", "rng", "apq_rom")
    frames, _, edges = read_callgraph([f"{d}/obj/{n}.ci" for n in uart_objs if os.path.exists(f"{d}/obj/{n}.ci")])
    lib_frames, lib_edges = disasm_frames(a.arm_prefix + "objdump", elf)
    out = [f"== signing in the serial robot image {elf} (BLAKE2s-64 tags, firmware/apq_sig.h)"]
    out.append(f"  flash  {sum(flash.values()):,} of the image's {img_flash:,}: "
               + ", ".join(f"{o} {n:,}" for o, n in flash.items()) + " (.text+.rodata as linked)")
    out.append(f"  RAM    signing state {sum(state.values()):,} of the image's .data+.bss "
               f"{img.get('.data', 0) + img.get('.bss', 0):,}: " + ", ".join(f"{n} {b}" for n, b in state.items()))
    parts = []
    for e in ("apq_wire_seal", "apq_wire_rx_open"):
        if e in frames:
            b, path, _ = worst_stack(e, frames, edges, lib_frames, lib_edges, "signing")
            parts.append(f"{e} {b} ({' > '.join(path)})")
    out.append("  stack  sign, verify (bytes): " + "; ".join(parts))
    if "Reset_Handler" in frames:
        b, path, _ = worst_stack("Reset_Handler", frames, edges, lib_frames, lib_edges, "serial image")
        out.append(f"         the serial image's worst case: Reset_Handler {b} + 32 (an exception frame) of a "
                   f"{a.stack_reserve:,}-byte stack reserve; deepest path: {' > '.join(path)}")
    print("\n".join(out))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--maps", required=True)
    p.add_argument("--part", required=True)
    p.add_argument("--fit", required=True)
    p.add_argument("--stack-reserve", type=int, required=True)
    p.add_argument("--entries", required=True)
    p.add_argument("--arm-prefix", default="arm-none-eabi-")
    p.add_argument("--vec-map", default="5x5")
    p.add_argument("--store", choices=("dense", "sparse"), default="dense")
    p.add_argument("--uart-image", help="the serial robot image whose signing code to report")
    a = p.parse_args()
    maps = sorted(a.maps.split(), key=map_order)
    rows = []
    for m in maps:
        for qbits in (32, 16):
            for target in ("host", "arm"):
                rows.append(report_build(a, m, qbits, target))
    print()
    print("summary (bytes; flash = core .text+.rodata+ROM; RAM = agent + link (+ .data/.bss/stack reserve on ARM);"
          " stack = worst of apq_step/apq_link_on_step/apq_init)" +
          ("; sparse store: Q table = the slots' Q rows" if a.store == "sparse" else ""))
    w = max([6] + [len(m) for m in maps])
    hdr = f"{'map':{w}} {'target':6} {'Q':>3} {'flash':>9} {'ROM':>8} {'Q table':>12} {'RAM':>12} {'stack':>6}  fits"
    print(hdr)
    for r in rows:
        st = max((r["stacks"][e][0] for e in ("apq_step", "apq_link_on_step", "apq_init") if e in r["stacks"]),
                 default=0)
        fits = " ".join(f"{ld}:{'yes' if s == 'ok' else 'NO'}" for ld, s in r.get("fits", []))
        print(f"{r['map']:{w}} {r['target']:6} {r['qbits']:>3} {r['text'] + r['rodata'] + r['rom']:>9,} {r['rom']:>8,}"
              f" {r['q']:>12,} {r['img_ram']:>12,} {st:>6}  {fits}")
    if a.uart_image:
        print()
        report_signing(a)
    if errors:
        for e in errors:
            print("error:", e, file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
