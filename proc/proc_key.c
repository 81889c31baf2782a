/* proc_key.c - the run key from --key-file, and the process's signer and
 * receiver (proc_key.h). */
#define _POSIX_C_SOURCE 200809L
#include "proc_key.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

static int hex_value(uint8_t c)
{
    if (c >= '0' && c <= '9') { return c - '0'; }
    if (c >= 'a' && c <= 'f') { return c - 'a' + 10; }
    if (c >= 'A' && c <= 'F') { return c - 'A' + 10; }
    return -1;
}

/* Overwrite a buffer that held key material (not optimised away). */
static void wipe(void *p, size_t n)
{
    volatile uint8_t *b = p;
    while (n--) { *b++ = 0; }
}

int proc_key_load(const char *path, apq_sig_key_t *key, char *why, size_t size)
{
    int fd = open(path, O_RDONLY | O_NOCTTY);
    if (fd < 0) {
        snprintf(why, size, "cannot open the key file %s: %s", path, strerror(errno));
        return -1;
    }
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        snprintf(why, size, "the key file %s is not a regular file", path);
        close(fd);
        return -1;
    }
    if (st.st_mode & 077) {
        snprintf(why, size, "the key file %s is accessible by group or others (mode %04o); make it private: "
                            "chmod 600 %s", path, (unsigned)(st.st_mode & 07777), path);
        close(fd);
        return -1;
    }
    /* One byte more than the longest form tells a longer file. */
    uint8_t buf[2 * APQ_SIG_KEY_BYTES + 2];
    size_t n = 0;
    for (;;) {
        ssize_t r = read(fd, buf + n, sizeof buf - n);
        if (r < 0 && errno == EINTR) { continue; }
        if (r < 0) {
            snprintf(why, size, "cannot read the key file %s: %s", path, strerror(errno));
            close(fd);
            wipe(buf, sizeof buf);
            return -1;
        }
        if (r == 0 || (n += (size_t)r) == sizeof buf) { break; }
    }
    close(fd);
    int rc = 0;
    if (n == APQ_SIG_KEY_BYTES) {
        memcpy(key->bytes, buf, APQ_SIG_KEY_BYTES);
    } else if (n == 2 * APQ_SIG_KEY_BYTES || (n == 2 * APQ_SIG_KEY_BYTES + 1 && buf[n - 1] == '\n')) {
        for (int i = 0; i < APQ_SIG_KEY_BYTES && rc == 0; i++) {
            int hi = hex_value(buf[2 * i]), lo = hex_value(buf[2 * i + 1]);
            if (hi < 0 || lo < 0) {
                snprintf(why, size, "the key file %s has 64 characters but not 64 hex digits (a key is 32 bytes, "
                                    "or 64 hex digits and a newline)", path);
                rc = -1;
            } else {
                key->bytes[i] = (uint8_t)(hi << 4 | lo);
            }
        }
    } else {
        snprintf(why, size, "the key file %s has %s%zu bytes; a key is 32 bytes, or 64 hex digits and a newline",
                 path, n == sizeof buf ? "more than " : "", n == sizeof buf ? n - 1 : n);
        rc = -1;
    }
    wipe(buf, sizeof buf);
    if (rc != 0) { wipe(key, sizeof *key); }
    return rc;
}

int proc_sig_from_options(const proc_values_t *v, const char *prog, proc_sig_t *out)
{
    memset(out, 0, sizeof *out);
    out->insecure = v->v[PP_INSECURE].flag;
    if (!v->v[PP_KEY_FILE].given) {
        if (out->insecure) { return 0; }
        fprintf(stderr, "%s: no run key: give --key-file FILE (the run's key; make sim-run makes one), or "
                        "--insecure to run unsigned\n", prog);
        return 2;
    }
    char why[700];
    apq_sig_key_t key;
    if (proc_key_load(v->v[PP_KEY_FILE].text, &key, why, sizeof why) != 0) {
        fprintf(stderr, "%s: --key-file: %s\n", prog, why);
        return 2;
    }
    out->keyed = 1;
    apq_sig_tx_init(&out->tx, &key, 0, 0);
    wipe(&key, sizeof key);
    return 0;
}

void proc_sig_start(proc_sig_t *s, uint8_t sender)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    const uint64_t base = (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
    apq_sig_key_t key = s->tx.key; /* not the signer's own copy: no overlapping copy */
    apq_sig_tx_init(&s->tx, &key, sender, base);
    wipe(&key, sizeof key);
    apq_sig_rx_init(&s->rx);
}

size_t proc_sig_sign(proc_sig_t *s, const char *channel, uint8_t *buf, size_t len, size_t cap)
{
    return s->keyed ? apq_sig_sign(&s->tx, channel, buf, len, cap) : len;
}

int proc_sig_accept(proc_sig_t *s, uint16_t allowed, const char *channel, const uint8_t *data, size_t len,
                    apq_sig_verdict_t *verdict)
{
    apq_sig_verdict_t v = APQ_SIG_OK;
    if (s->keyed) { v = apq_sig_accept(&s->rx, &s->tx.key, allowed, channel, data, len, NULL, NULL); }
    if (verdict) { *verdict = v; }
    return v == APQ_SIG_OK || (v == APQ_SIG_UNSIGNED && s->insecure);
}
