/* facts_probe.c - the host's C conversions and hash on stdin lines, for
 * tests/python/test_facts.py, which compares the Python ones with them:
 *   q16 X     q16_from_double(X), X any strtod text (hex floats are exact)
 *   text Q    q16_text(Q)
 *   fnv HEX   fnv1a32_bytes of the bytes HEX spells ("-": no bytes), as 8 hex digits
 *   fnv64 HEX fnv1a64_bytes of them, as 16 hex digits
 * one answer line each. Built as build/tests/facts_probe (tests/tests.mk). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fnv1a.h"
#include "q16_double.h"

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
        } else {
            fprintf(stderr, "facts_probe: unknown request '%s'\n", line);
            return 2;
        }
    }
    return 0;
}
