#!/usr/bin/env bash
# bench/serial_sig_bench.sh - the per-message cost of signing (issue 18, firmware/apq_sig.h)
# on the serial link's messages: the host's ns (bench/serial_sig_bench.c, REPS rounds,
# median and min-max) and the Cortex-M4's instructions (firmware/arm/sig_bench_arm.c
# under qemu-system-arm -icount: QEMU counts instructions exactly but is not
# cycle-accurate and models no DWT cycle counter, so these are instructions,
# not cycles; a real STM32F407 at 168 MHz needs at least one cycle each, more
# with flash wait states). Run by bench/bench.sh and `make bench-sig`.
set -euo pipefail
cd "$(dirname "$0")/.."
reps=${REPS:-${BENCH_REPS:-7}}
build/bench/apq_serial_sig_bench "$reps"
elf=build/arm/5x5/apq_sig_bench.elf
if [ -f "$elf" ] && command -v qemu-system-arm >/dev/null; then
    # -icount shift=4: every instruction is 16 ns of virtual time, which SysTick
    # counts; the image calibrates ticks per instruction with a loop of known length.
    timeout 120 qemu-system-arm -M netduinoplus2 -display none -monitor none -serial none \
        -chardev stdio,id=semi -semihosting-config enable=on,target=native,chardev=semi \
        -icount shift=4,sleep=off -kernel "$elf" |
        sed -E 's/^sig_bench: /signing on the Cortex-M4 (QEMU -icount; instructions, not cycles): /'
else
    echo "signing on the Cortex-M4: skipped (needs $elf and qemu-system-arm: make $elf)"
fi
