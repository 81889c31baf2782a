/* sig_bench_arm.c - the per-message cost of signing and verifying on the
 * Cortex-M4 (make bench; not a robot image).
 *
 * QEMU is not cycle-accurate and models no DWT cycle counter, so this counts
 * instructions, not cycles: run under -icount shift=S (every instruction
 * advances the virtual clock by 2^S ns), SysTick on the processor clock
 * counts that virtual time, and a calibration loop of a known instruction
 * count (two per iteration: subs, bne) converts ticks to instructions. The
 * messages are the serial link's (apq_wire.h): the bridge's STEP, the
 * image's ACTION and REPORT, each signed (apq_wire_seal) and verified
 * (apq_wire_rx_open) with the code the serial robot image links. Each is
 * the median of SIG_BENCH_REPS single calls. Output over semihosting. */
#include <stdint.h>

#include "apq_frame.h"
#include "apq_wire.h"
#include "semihost.h"

#define SIG_BENCH_REPS 9

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

static void systick_start(void)
{
    SYST_RVR = 0x00FFFFFFu;
    SYST_CVR = 0;
    SYST_CSR = 5u; /* enable, processor clock, no interrupt */
}

/* SysTick counts down, 24 bits. */
static uint32_t ticks_between(uint32_t start, uint32_t end) { return (start - end) & 0x00FFFFFFu; }

static uint32_t spin_ticks(uint32_t n)
{
    uint32_t t0 = SYST_CVR;
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
    return ticks_between(t0, SYST_CVR);
}

static void out_u32(const char *label, uint32_t v, const char *tail)
{
    char buf[16];
    int i = (int)sizeof buf - 1;
    buf[i] = 0;
    do {
        buf[--i] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v && i > 0);
    semihost_write0(label);
    semihost_write0(buf + i);
    semihost_write0(tail);
}

static uint32_t median(uint32_t *v, int n)
{
    for (int i = 1; i < n; i++) {
        for (int j = i; j > 0 && v[j - 1] > v[j]; j--) {
            uint32_t t = v[j];
            v[j] = v[j - 1];
            v[j - 1] = t;
        }
    }
    return v[n / 2];
}

static apq_sig_tx_t tx;
static apq_wire_rx_t rx;
static uint8_t msg[APQ_FRAME_MAX_PAYLOAD], signed_msg[SIG_BENCH_REPS][APQ_FRAME_MAX_PAYLOAD];

/* Ticks of sign and verify of the message msg[0..len) (median each). */
static void measure(size_t len, uint32_t *sign_ticks, uint32_t *verify_ticks)
{
    uint32_t s[SIG_BENCH_REPS], v[SIG_BENCH_REPS];
    size_t n = 0;
    for (int r = 0; r < SIG_BENCH_REPS; r++) {
        for (size_t i = 0; i < len; i++) { signed_msg[r][i] = msg[i]; }
        uint32_t t0 = SYST_CVR;
        n = apq_wire_seal(&tx, signed_msg[r], len);
        s[r] = ticks_between(t0, SYST_CVR);
    }
    for (int r = 0; r < SIG_BENCH_REPS; r++) {
        size_t got = 0;
        uint32_t t0 = SYST_CVR;
        int type = apq_wire_rx_open(&rx, signed_msg[r], n, &got);
        v[r] = ticks_between(t0, SYST_CVR);
        if (type != msg[0] || got != len) {
            semihost_write0("sig_bench: a signed message was not accepted\n");
            semihost_exit(0);
        }
    }
    *sign_ticks = median(s, SIG_BENCH_REPS);
    *verify_ticks = median(v, SIG_BENCH_REPS);
}

int main(void)
{
    systick_start();
    /* ticks per instruction, x1000: the loop's overhead cancels in the difference */
    uint32_t a = spin_ticks(20000), b = spin_ticks(60000);
    uint32_t per_kinsn = (uint32_t)(((uint64_t)(b - a) * 1000u) / 80000u);
    if (per_kinsn == 0) {
        semihost_write0("sig_bench: SysTick did not count (run under qemu-system-arm -icount shift=4)\n");
        semihost_exit(0);
    }
    apq_sig_key_t key;
    for (int i = 0; i < APQ_SIG_KEY_BYTES; i++) { key.bytes[i] = (uint8_t)(0xA5 ^ i); }
    apq_sig_tx_init(&tx, &key, APQ_SIG_SENDER_BRIDGE, 1000);
    apq_wire_rx_init(&rx);
    apq_wire_rx_key(&rx, &key, APQ_SIG_SENDER_BIT(APQ_SIG_SENDER_BRIDGE), 1000);
    static const struct { uint8_t type; uint8_t len; const char *name; } msgs[] = {
        {APQ_WIRE_STEP, APQ_WIRE_STEP_LEN, "STEP"},
        {APQ_WIRE_ACTION, APQ_WIRE_ACTION_LEN, "ACTION"},
        {APQ_WIRE_REPORT, APQ_WIRE_REPORT_LEN, "REPORT"}};
    out_u32("sig_bench: SysTick ticks per 1000 instructions ", per_kinsn, "\n");
    for (unsigned m = 0; m < sizeof msgs / sizeof msgs[0]; m++) {
        for (size_t i = 0; i < msgs[m].len; i++) { msg[i] = (uint8_t)(i * 13u + 1u); }
        msg[0] = msgs[m].type;
        uint32_t st, vt;
        measure(msgs[m].len, &st, &vt);
        semihost_write0("sig_bench: ");
        semihost_write0(msgs[m].name);
        out_u32(" ", msgs[m].len, " bytes:");
        out_u32(" sign ", (uint32_t)(((uint64_t)st * 1000u) / per_kinsn), " instructions,");
        out_u32(" verify ", (uint32_t)(((uint64_t)vt * 1000u) / per_kinsn), " instructions\n");
    }
    semihost_exit(1);
}
