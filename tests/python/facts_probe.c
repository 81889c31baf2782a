/* facts_probe.c - the host's C conversions and hash on stdin lines, for
 * tests/python/test_facts.py, which compares the Python ones with them:
 *   q16 X     q16_from_double(X), X any strtod text (hex floats are exact)
 *   text Q    q16_text(Q)
 *   fnv HEX   fnv1a32_bytes of the bytes HEX spells ("-": no bytes), as 8 hex digits
 *   fnv64 HEX fnv1a64_bytes of them, as 16 hex digits
 *   b2s N KEYHEX MSGHEX   BLAKE2s with an N-byte digest, keyed ("-": no key)
 *   sig KEYHEX SENDER COUNTER CHANNEL MSGHEX   apq_sig_trailer's 24 bytes
 *   sigshort KEYHEX SENDER COUNTER CHANNEL MSGHEX   apq_sig_sign_short's 13 bytes
 *     (a sender whose next counter is COUNTER)
 * one answer line each. Built as build/tests/facts_probe (tests/tests.mk). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "apq_blake2s.h"
#include "apq_sig.h"
#include "fnv1a.h"
#include "q16_double.h"

/* The bytes HEX spells ("-": none), at most cap of them. */
static size_t unhex(const char *h, unsigned char *out, size_t cap)
{
    size_t n = 0;
    for (h = strcmp(h, "-") == 0 ? "" : h; h[0] && h[1] && n < cap; h += 2) {
        char two[3] = {h[0], h[1], '\0'};
        out[n++] = (unsigned char)strtoul(two, NULL, 16);
    }
    return n;
}

static void print_hex(const unsigned char *b, size_t n)
{
    for (size_t i = 0; i < n; i++) { printf("%02x", b[i]); }
    printf("\n");
}

int main(void)
{
    static char line[1 << 16];
    static unsigned char bytes[1 << 15];
    while (fgets(line, sizeof line, stdin)) {
        char *arg = strchr(line, ' ');
        if (!arg) { fprintf(stderr, "facts_probe: no argument in '%s'\n", line); return 2; }
        *arg++ = '\0';
        arg[strcspn(arg, "\n")] = '\0';
        if (strcmp(line, "q16") == 0) {
            printf("%d\n", (int)q16_from_double(strtod(arg, NULL)));
        } else if (strcmp(line, "text") == 0) {
            char buf[40];
            q16_text((q16_16_t)strtol(arg, NULL, 10), buf, sizeof buf);
            printf("%s\n", buf);
        } else if (strcmp(line, "fnv") == 0 || strcmp(line, "fnv64") == 0) {
            size_t n = 0;
            for (const char *h = strcmp(arg, "-") == 0 ? "" : arg; h[0] && h[1] && n < sizeof bytes; h += 2) {
                char two[3] = {h[0], h[1], '\0'};
                bytes[n++] = (unsigned char)strtoul(two, NULL, 16);
            }
            if (line[3] == '6') {
                printf("%016llx\n", (unsigned long long)fnv1a64_bytes(FNV1A64_INIT, bytes, n));
            } else {
                printf("%08x\n", (unsigned)fnv1a32_bytes(FNV1A32_INIT, bytes, n));
            }
        } else if (strcmp(line, "b2s") == 0) {
            char keyhex[200], msghex[sizeof line];
            unsigned out_len = 0;
            unsigned char key[64], out[32];
            if (sscanf(arg, "%u %199s %s", &out_len, keyhex, msghex) != 3) { return 2; }
            size_t key_len = unhex(keyhex, key, sizeof key), n = unhex(msghex, bytes, sizeof bytes);
            apq_blake2s_t s;
            if (apq_blake2s_init(&s, out_len, key, key_len) != 0) { printf("refused\n"); continue; }
            apq_blake2s_update(&s, bytes, n);
            apq_blake2s_final(&s, out);
            print_hex(out, out_len);
        } else if (strcmp(line, "sig") == 0 || strcmp(line, "sigshort") == 0) {
            char keyhex[200], channel[300], msghex[sizeof line];
            unsigned sender = 0;
            unsigned long long counter = 0;
            if (sscanf(arg, "%199s %u %llu %299s %s", keyhex, &sender, &counter, channel, msghex) != 5) { return 2; }
            apq_sig_key_t key;
            if (unhex(keyhex, key.bytes, sizeof key.bytes) != sizeof key.bytes) { return 2; }
            size_t n = unhex(msghex, bytes, sizeof bytes);
            if (strcmp(line, "sig") == 0) {
                unsigned char trailer[APQ_SIG_TRAILER_BYTES];
                apq_sig_trailer(&key, (uint8_t)sender, counter, channel, bytes, n, trailer);
                print_hex(trailer, sizeof trailer);
            } else { /* a sender whose next counter is COUNTER */
                apq_sig_tx_t tx;
                apq_sig_tx_init(&tx, &key, (uint8_t)sender, counter - 1);
                if (apq_sig_sign_short(&tx, channel, bytes, n, sizeof bytes) != n + APQ_SIG_SHORT_BYTES) { return 2; }
                print_hex(bytes + n, APQ_SIG_SHORT_BYTES);
            }
        } else {
            fprintf(stderr, "facts_probe: unknown request '%s'\n", line);
            return 2;
        }
    }
    return 0;
}
