/* test_key.c - the run key from --key-file (proc/proc_key.h): the two file
 * forms, every refusal (size, content, mode, missing, not a file) with a
 * message that never shows the key, the options' rules (no key needs
 * --insecure) and what a process takes: keyed, keyed --insecure, unkeyed. */
#define _POSIX_C_SOURCE 200809L
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "apq_sig.h"
#include "proc_key.h"
#include "proc_params.h"

static char dir[64];
static char path[128];

static int make_dir(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "/tmp/apq-test-key-XXXXXX");
    if (!mkdtemp(dir)) { return -1; }
    snprintf(path, sizeof path, "%s/run.key", dir);
    return 0;
}

static int remove_dir(void **state)
{
    (void)state;
    unlink(path);
    rmdir(dir);
    return 0;
}

/* The key file: `n` bytes of `data` with `mode`. */
static void write_key(const void *data, size_t n, mode_t mode)
{
    unlink(path);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(data, 1, n, f), n);
    assert_int_equal(fclose(f), 0);
    assert_int_equal(chmod(path, mode), 0);
}

static const uint8_t raw[32] = {0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x0a,
                                0x0b, 0x0c, 0x0d, 0x0e, 0x0f, 0xf0, 0xe1, 0xd2, 0xc3, 0xb4, 0xa5,
                                0x96, 0x87, 0x78, 0x69, 0x5a, 0x4b, 0x3c, 0x2d, 0x1e, 0x0f};
static const char raw_hex[] = "000102030405060708090a0b0c0d0e0ff0e1d2c3b4a5968778695a4b3c2d1e0f";

static void test_raw_and_hex_forms(void **state)
{
    (void)state;
    apq_sig_key_t key;
    char why[600];
    write_key(raw, 32, 0600);
    assert_int_equal(proc_key_load(path, &key, why, sizeof why), 0);
    assert_memory_equal(key.bytes, raw, 32);
    write_key(raw_hex, 64, 0400);
    memset(&key, 0, sizeof key);
    assert_int_equal(proc_key_load(path, &key, why, sizeof why), 0);
    assert_memory_equal(key.bytes, raw, 32);
    char line[66];
    snprintf(line, sizeof line, "%s\n", raw_hex);
    for (char *c = line; *c; c++) { *c = (char)(*c >= 'a' && *c <= 'f' ? *c - 32 : *c); } /* upper case */
    write_key(line, 65, 0600);
    memset(&key, 0, sizeof key);
    assert_int_equal(proc_key_load(path, &key, why, sizeof why), 0);
    assert_memory_equal(key.bytes, raw, 32);
}

/* Refused with a message naming the file and the words; never the key. */
static void refused(const char *words)
{
    apq_sig_key_t key;
    char why[600] = "";
    assert_int_equal(proc_key_load(path, &key, why, sizeof why), -1);
    if (!strstr(why, path) || !strstr(why, words)) { fail_msg("message '%s' lacks '%s'", why, words); }
    if (strstr(why, "0102030405") || strstr(why, "\x01\x02\x03")) { fail_msg("message shows the key: %s", why); }
}

static void test_sizes_and_content_refused(void **state)
{
    (void)state;
    write_key(raw, 31, 0600);
    refused("has 31 bytes");
    uint8_t more[80];
    memset(more, 'a', sizeof more);
    write_key(more, 33, 0600);
    refused("has 33 bytes");
    write_key(more, 80, 0600);
    refused("has more than 65 bytes");
    write_key(raw_hex, 63, 0600);
    refused("has 63 bytes");
    char bad[66];
    snprintf(bad, sizeof bad, "%s ", raw_hex); /* 65 bytes, not ending in a newline */
    write_key(bad, 65, 0600);
    refused("has 65 bytes");
    snprintf(bad, sizeof bad, "%s", raw_hex);
    bad[10] = 'g';
    write_key(bad, 64, 0600);
    refused("not 64 hex digits");
    write_key("", 0, 0600);
    refused("has 0 bytes");
}

static void test_mode_refused(void **state)
{
    (void)state;
    static const mode_t modes[] = {0640, 0604, 0660, 0620, 0602, 0644, 0700 | 0001};
    for (size_t i = 0; i < sizeof modes / sizeof modes[0]; i++) {
        write_key(raw, 32, modes[i]);
        refused("accessible by group or others");
    }
}

static void test_missing_and_not_a_file_refused(void **state)
{
    (void)state;
    unlink(path);
    refused("cannot open");
    apq_sig_key_t key;
    char why[600];
    assert_int_equal(proc_key_load(dir, &key, why, sizeof why), -1);
    assert_non_null(strstr(why, "not a regular file"));
}

static void test_options(void **state)
{
    (void)state;
    proc_values_t v;
    proc_sig_t sig;
    proc_params_defaults(PROC_ROBOT, &v);
    /* neither option: refused, exit 2 */
    assert_int_equal(proc_sig_from_options(&v, "test", &sig), 2);
    v.v[PP_INSECURE].flag = 1;
    assert_int_equal(proc_sig_from_options(&v, "test", &sig), 0);
    assert_int_equal(sig.keyed, 0);
    assert_int_equal(sig.insecure, 1);
    write_key(raw, 32, 0600);
    v.v[PP_KEY_FILE].given = 1;
    v.v[PP_KEY_FILE].text = path;
    assert_int_equal(proc_sig_from_options(&v, "test", &sig), 0);
    assert_int_equal(sig.keyed, 1);
    assert_memory_equal(sig.tx.key.bytes, raw, 32);
    write_key(raw, 32, 0644);
    assert_int_equal(proc_sig_from_options(&v, "test", &sig), 2);
}

/* What a receiver takes: keyed (valid only), keyed --insecure (also
 * unsigned), unkeyed (everything, uncounted). */
static void test_accept_rules(void **state)
{
    (void)state;
    apq_sig_key_t key, other;
    memcpy(key.bytes, raw, 32);
    memset(other.bytes, 7, 32);
    proc_sig_t sim = {.keyed = 1}, forger = {.keyed = 1};
    sim.tx.key = key;
    forger.tx.key = other;
    proc_sig_start(&sim, APQ_SIG_SENDER_SIM);
    proc_sig_start(&forger, APQ_SIG_SENDER_SIM);
    uint8_t good[64] = "step", forged[64] = "step", plain[64] = "step";
    const size_t ng = proc_sig_sign(&sim, "S", good, 4, sizeof good);
    const size_t nf = proc_sig_sign(&forger, "S", forged, 4, sizeof forged);
    assert_int_equal(ng, 4 + APQ_SIG_TRAILER_BYTES);
    const uint16_t only_sim = APQ_SIG_SENDER_BIT(APQ_SIG_SENDER_SIM);
    apq_sig_verdict_t verdict;
    for (int insecure = 0; insecure <= 1; insecure++) {
        proc_sig_t robot = {.keyed = 1, .insecure = insecure};
        robot.tx.key = key;
        proc_sig_start(&robot, 0);
        assert_int_equal(proc_sig_accept(&robot, only_sim, "S", plain, 4, &verdict), insecure);
        assert_int_equal(verdict, APQ_SIG_UNSIGNED);
        assert_int_equal(proc_sig_accept(&robot, only_sim, "S", forged, nf, &verdict), 0);
        assert_int_equal(verdict, APQ_SIG_BAD_MAC);
        assert_int_equal(proc_sig_accept(&robot, only_sim, "S", good, ng, &verdict), 1);
        assert_int_equal(proc_sig_accept(&robot, only_sim, "S", good, ng, &verdict), 0); /* the same bytes again */
        assert_int_equal(verdict, APQ_SIG_REPLAYED);
        assert_int_equal(robot.rx.accepted, 1);
        assert_int_equal(robot.rx.dropped[APQ_SIG_UNSIGNED], 1);
        assert_int_equal(robot.rx.dropped[APQ_SIG_BAD_MAC], 1);
        assert_int_equal(robot.rx.dropped[APQ_SIG_REPLAYED], 1);
    }
    proc_sig_t unkeyed = {.insecure = 1};
    assert_int_equal(proc_sig_sign(&unkeyed, "S", plain, 4, sizeof plain), 4); /* nothing appended */
    assert_int_equal(proc_sig_accept(&unkeyed, only_sim, "S", plain, 4, &verdict), 1);
    assert_int_equal(proc_sig_accept(&unkeyed, only_sim, "S", forged, nf, &verdict), 1);
    assert_int_equal(verdict, APQ_SIG_OK);
    assert_int_equal(unkeyed.rx.accepted, 0);
    /* The counter starts at the wall clock in microseconds: above 2020's. */
    assert_true(sim.tx.counter > UINT64_C(1577836800000000));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_raw_and_hex_forms),
        cmocka_unit_test(test_sizes_and_content_refused),
        cmocka_unit_test(test_mode_refused),
        cmocka_unit_test(test_missing_and_not_a_file_refused),
        cmocka_unit_test(test_options),
        cmocka_unit_test(test_accept_rules),
    };
    return cmocka_run_group_tests(tests, make_dir, remove_dir);
}
