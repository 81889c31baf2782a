/* test_sig.c - BLAKE2s against published vectors, and the signing recipe:
 * sign, open, and a receiver's drops (unsigned, bad tag, wrong sender,
 * replay), each counted. tests/python/test_facts.py compares BLAKE2s and
 * the trailer with Python's hashlib on random inputs. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "apq_blake2s.h"
#include "apq_sig.h"

static void hex(const uint8_t *b, size_t n, char *out)
{
    for (size_t i = 0; i < n; i++) { sprintf(out + 2 * i, "%02x", b[i]); }
}

static void digest_hex(size_t out_len, const uint8_t *key, size_t key_len, const uint8_t *msg, size_t len,
                       char *out)
{
    apq_blake2s_t s;
    uint8_t d[32];
    assert_int_equal(apq_blake2s_init(&s, out_len, key, key_len), 0);
    apq_blake2s_update(&s, msg, len);
    apq_blake2s_final(&s, d);
    hex(d, out_len, out);
}

/* RFC 7693 appendix B: BLAKE2s-256("abc"). */
static void test_rfc7693_abc(void **state)
{
    (void)state;
    char out[65];
    digest_hex(32, NULL, 0, (const uint8_t *)"abc", 3, out);
    assert_string_equal(out, "508c5e8c327c14e2e1a72ba34eeb452f37458b209ed63a294d999b4c86675982");
}

/* The BLAKE2 reference's keyed KAT (blake2s-kat.txt): key 00..1f, inputs
 * 00..(n-1); the first (n = 0), one across a block edge, and the last (255). */
static void test_reference_keyed_kat(void **state)
{
    (void)state;
    uint8_t key[32], in[255];
    for (int i = 0; i < 32; i++) { key[i] = (uint8_t)i; }
    for (int i = 0; i < 255; i++) { in[i] = (uint8_t)i; }
    char out[65];
    digest_hex(32, key, 32, in, 0, out);
    assert_string_equal(out, "48a8997da407876b3d79c0d92325ad3b89cbb754d86ab71aee047ad345fd2c49");
    digest_hex(32, key, 32, in, 255, out);
    assert_string_equal(out, "3fb735061abc519dfe979e54c1ee5bfad0a9d858b3315bad34bde999efd724dd");
}

/* Fed in pieces of every size, the digest is the one of a single update. */
static void test_pieces_equal_whole(void **state)
{
    (void)state;
    uint8_t key[32], in[200], whole[8], piece[8];
    for (int i = 0; i < 32; i++) { key[i] = (uint8_t)(7 * i + 1); }
    for (int i = 0; i < 200; i++) { in[i] = (uint8_t)(i * 13); }
    apq_blake2s_t s;
    apq_blake2s_init(&s, 8, key, 32);
    apq_blake2s_update(&s, in, sizeof in);
    apq_blake2s_final(&s, whole);
    for (size_t step = 1; step <= 65; step++) {
        apq_blake2s_init(&s, 8, key, 32);
        for (size_t at = 0; at < sizeof in; at += step) {
            apq_blake2s_update(&s, in + at, at + step > sizeof in ? sizeof in - at : step);
        }
        apq_blake2s_final(&s, piece);
        assert_memory_equal(whole, piece, 8);
    }
}

static void test_bad_lengths_refused(void **state)
{
    (void)state;
    apq_blake2s_t s;
    uint8_t key[33] = {0};
    assert_int_equal(apq_blake2s_init(&s, 0, NULL, 0), -1);
    assert_int_equal(apq_blake2s_init(&s, 33, NULL, 0), -1);
    assert_int_equal(apq_blake2s_init(&s, 8, key, 33), -1);
}

static apq_sig_key_t test_key(uint8_t seed)
{
    apq_sig_key_t k;
    for (int i = 0; i < APQ_SIG_KEY_BYTES; i++) { k.bytes[i] = (uint8_t)(seed + 31 * i); }
    return k;
}

/* A signed message opens with its sender, counter and length; its trailer is
 * laid out as apq_sig.h says. */
static void test_sign_then_open(void **state)
{
    (void)state;
    apq_sig_key_t key = test_key(1);
    apq_sig_tx_t tx;
    apq_sig_tx_init(&tx, &key, 2, 1000);
    uint8_t buf[64] = "hello, world";
    size_t n = apq_sig_sign(&tx, "APQ_ACTION", buf, 12, sizeof buf);
    assert_int_equal(n, 12 + APQ_SIG_TRAILER_BYTES);
    assert_memory_equal(buf + 12, "APQs", 4);
    assert_int_equal(buf[16], 2);
    assert_int_equal(buf[17], APQ_SIG_VERSION);
    assert_int_equal(buf[12 + 15], 1001 & 0xff);
    assert_int_equal(buf[12 + 14], 1001 >> 8);
    size_t len = 0;
    uint8_t who = 0xff;
    uint64_t counter = 0;
    assert_int_equal(apq_sig_open(&key, "APQ_ACTION", buf, n, &len, &who, &counter), APQ_SIG_OK);
    assert_int_equal(len, 12);
    assert_int_equal(who, 2);
    assert_int_equal(counter, 1001);
    /* Another channel, another key, a flipped bit: the tag fails. */
    assert_int_equal(apq_sig_open(&key, "APQ_STEP", buf, n, NULL, NULL, NULL), APQ_SIG_BAD_MAC);
    apq_sig_key_t other = test_key(2);
    assert_int_equal(apq_sig_open(&other, "APQ_ACTION", buf, n, NULL, NULL, NULL), APQ_SIG_BAD_MAC);
    for (size_t bit = 0; bit < 8 * n; bit++) {
        if (bit / 8 >= 12 && bit / 8 < 16) { continue; } /* the magic: unsigned, below */
        if (bit / 8 == 17) { continue; }                 /* the version: unsigned */
        buf[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        assert_int_equal(apq_sig_open(&key, "APQ_ACTION", buf, n, NULL, NULL, NULL), APQ_SIG_BAD_MAC);
        buf[bit / 8] ^= (uint8_t)(1u << (bit % 8));
    }
    buf[12] = 'X';
    assert_int_equal(apq_sig_open(&key, "APQ_ACTION", buf, n, NULL, NULL, NULL), APQ_SIG_UNSIGNED);
    assert_int_equal(apq_sig_open(&key, "APQ_ACTION", buf, 23, NULL, NULL, NULL), APQ_SIG_UNSIGNED);
}

static void test_sign_refuses_a_full_buffer(void **state)
{
    (void)state;
    apq_sig_key_t key = test_key(3);
    apq_sig_tx_t tx;
    apq_sig_tx_init(&tx, &key, 0, 0);
    uint8_t buf[40] = {0};
    assert_int_equal(apq_sig_sign(&tx, "C", buf, 17, sizeof buf), 0);
    assert_int_equal(tx.counter, 0);
    assert_int_equal(apq_sig_sign(&tx, "C", buf, 16, sizeof buf), 40);
    assert_int_equal(apq_sig_sign(&tx, "C", buf, 0, 10), 0);
}

/* The receiver drops and counts each kind; a re-sent message (new counter)
 * passes, its duplicate (same counter) does not. */
static void test_receiver_drops_and_counts(void **state)
{
    (void)state;
    apq_sig_key_t key = test_key(4), wrong = test_key(5);
    apq_sig_tx_t sim, robot1, forger;
    apq_sig_tx_init(&sim, &key, APQ_SIG_SENDER_SIM, 50);
    apq_sig_tx_init(&robot1, &key, 1, 10);
    apq_sig_tx_init(&forger, &wrong, APQ_SIG_SENDER_SIM, 1u << 30);
    apq_sig_rx_t rx;
    apq_sig_rx_init(&rx);
    const uint16_t only_sim = APQ_SIG_SENDER_BIT(APQ_SIG_SENDER_SIM);
    uint8_t a[64] = "step", b[64] = "step", c[64] = "step", d[64] = "step", plain[8] = "step";
    size_t na = apq_sig_sign(&sim, "S", a, 4, sizeof a);
    size_t nb = apq_sig_sign(&sim, "S", b, 4, sizeof b); /* the re-send */
    size_t nc = apq_sig_sign(&forger, "S", c, 4, sizeof c);
    size_t nd = apq_sig_sign(&robot1, "S", d, 4, sizeof d);
    size_t len = 0;
    uint8_t who = 0;
    assert_int_equal(apq_sig_accept(&rx, &key, only_sim, "S", a, na, &len, &who), APQ_SIG_OK);
    assert_int_equal(len, 4);
    assert_int_equal(who, APQ_SIG_SENDER_SIM);
    assert_int_equal(apq_sig_accept(&rx, &key, only_sim, "S", a, na, NULL, NULL), APQ_SIG_REPLAYED);
    assert_int_equal(apq_sig_accept(&rx, &key, only_sim, "S", b, nb, NULL, NULL), APQ_SIG_OK);
    assert_int_equal(apq_sig_accept(&rx, &key, only_sim, "S", a, na, NULL, NULL), APQ_SIG_REPLAYED);
    assert_int_equal(apq_sig_accept(&rx, &key, only_sim, "S", c, nc, NULL, NULL), APQ_SIG_BAD_MAC);
    assert_int_equal(apq_sig_accept(&rx, &key, only_sim, "S", d, nd, NULL, NULL), APQ_SIG_UNKNOWN_SENDER);
    assert_int_equal(apq_sig_accept(&rx, &key, only_sim, "S", plain, 4, NULL, NULL), APQ_SIG_UNSIGNED);
    assert_int_equal(rx.accepted, 2);
    assert_int_equal(rx.dropped[APQ_SIG_REPLAYED], 2);
    assert_int_equal(rx.dropped[APQ_SIG_BAD_MAC], 1);
    assert_int_equal(rx.dropped[APQ_SIG_UNKNOWN_SENDER], 1);
    assert_int_equal(rx.dropped[APQ_SIG_UNSIGNED], 1);
    /* The forger's huge counter was not recorded: the sim's next passes. */
    uint8_t e[64] = "step";
    size_t ne = apq_sig_sign(&sim, "S", e, 4, sizeof e);
    assert_int_equal(apq_sig_accept(&rx, &key, only_sim, "S", e, ne, NULL, NULL), APQ_SIG_OK);
    assert_string_equal(apq_sig_verdict_name(APQ_SIG_BAD_MAC), "bad-mac");
}

/* The short trailer (the serial line's): 13 bytes, the full trailer's tag
 * over the whole counter; its low 32 bits read relative to the receiver's
 * last, across a 2^32 boundary too; replays, other keys, other senders and
 * altered bytes get the full form's verdicts. */
static void test_short_trailer(void **state)
{
    (void)state;
    apq_sig_key_t key = test_key(6), wrong = test_key(7);
    const uint64_t base = ((uint64_t)5 << 32) | 0xFFFFFFF0u; /* 16 counters below a 2^32 boundary */
    apq_sig_tx_t tx, other, forger;
    apq_sig_tx_init(&tx, &key, APQ_SIG_SENDER_BRIDGE, base);
    apq_sig_tx_init(&other, &key, 1, base);
    apq_sig_tx_init(&forger, &wrong, APQ_SIG_SENDER_BRIDGE, base);
    apq_sig_rx_t rx;
    apq_sig_rx_init(&rx);
    for (int s = 0; s < APQ_SIG_MAX_SENDERS; s++) { rx.last[s] = base; } /* the link's base (apq_wire_rx_key) */
    rx.seen = APQ_SIG_SENDER_BIT(APQ_SIG_SENDER_BRIDGE);
    const uint16_t only = APQ_SIG_SENDER_BIT(APQ_SIG_SENDER_BRIDGE);
    /* the same tag as the full trailer of the same counter */
    uint8_t full[64] = "step", shrt[64] = "step";
    apq_sig_trailer(&key, APQ_SIG_SENDER_BRIDGE, base + 1, "serial:STEP", full, 4, full + 4);
    assert_int_equal(apq_sig_sign_short(&tx, "serial:STEP", shrt, 4, sizeof shrt), 4 + APQ_SIG_SHORT_BYTES);
    assert_int_equal(shrt[4], APQ_SIG_SENDER_BRIDGE);
    assert_int_equal(shrt[8], (uint8_t)(base + 1));
    assert_memory_equal(shrt + 4 + 5, full + 4 + 16, APQ_SIG_TAG_BYTES);
    size_t len = 0;
    uint8_t who = 0;
    assert_int_equal(apq_sig_accept_short(&rx, &key, only, "serial:STEP", shrt, 17, &len, &who), APQ_SIG_OK);
    assert_int_equal(len, 4);
    assert_int_equal(who, APQ_SIG_SENDER_BRIDGE);
    assert_true(rx.last[APQ_SIG_SENDER_BRIDGE] == base + 1);
    /* 40 messages: across the boundary the counter is read whole */
    uint8_t m[64];
    for (int i = 0; i < 40; i++) {
        memcpy(m, "step", 4);
        size_t n = apq_sig_sign_short(&tx, "serial:STEP", m, 4, sizeof m);
        assert_int_equal(apq_sig_accept_short(&rx, &key, only, "serial:STEP", m, n, NULL, NULL), APQ_SIG_OK);
        assert_true(rx.last[APQ_SIG_SENDER_BRIDGE] == tx.counter);
    }
    assert_true(tx.counter == base + 41 && (tx.counter >> 32) == 6);
    /* the last one again, and the first (its low bits from below the boundary): replays */
    assert_int_equal(apq_sig_accept_short(&rx, &key, only, "serial:STEP", m, 17, NULL, NULL), APQ_SIG_REPLAYED);
    assert_int_equal(apq_sig_accept_short(&rx, &key, only, "serial:STEP", shrt, 17, NULL, NULL), APQ_SIG_REPLAYED);
    /* another key, another channel, an altered byte: bad MAC; another sender's valid tag: unknown sender */
    uint8_t f[64] = "step", o[64] = "step";
    size_t nf = apq_sig_sign_short(&forger, "serial:STEP", f, 4, sizeof f);
    assert_int_equal(apq_sig_accept_short(&rx, &key, only, "serial:STEP", f, nf, NULL, NULL), APQ_SIG_BAD_MAC);
    memcpy(m, "step", 4);
    size_t n = apq_sig_sign_short(&tx, "serial:STEP", m, 4, sizeof m);
    assert_int_equal(apq_sig_accept_short(&rx, &key, only, "serial:ACK", m, n, NULL, NULL), APQ_SIG_BAD_MAC);
    m[1] ^= 1;
    assert_int_equal(apq_sig_accept_short(&rx, &key, only, "serial:STEP", m, n, NULL, NULL), APQ_SIG_BAD_MAC);
    m[1] ^= 1;
    assert_int_equal(apq_sig_accept_short(&rx, &key, only, "serial:STEP", m, n, NULL, NULL), APQ_SIG_OK);
    size_t no = apq_sig_sign_short(&other, "serial:STEP", o, 4, sizeof o);
    assert_int_equal(apq_sig_accept_short(&rx, &key, only, "serial:STEP", o, no, NULL, NULL),
                     APQ_SIG_UNKNOWN_SENDER);
    assert_int_equal(apq_sig_accept_short(&rx, &key, only, "serial:STEP", o, 12, NULL, NULL), APQ_SIG_UNSIGNED);
    assert_int_equal(rx.accepted, 42);
    assert_int_equal(rx.dropped[APQ_SIG_REPLAYED], 2);
    assert_int_equal(rx.dropped[APQ_SIG_BAD_MAC], 3);
    assert_int_equal(rx.dropped[APQ_SIG_UNKNOWN_SENDER], 1);
    assert_int_equal(rx.dropped[APQ_SIG_UNSIGNED], 1);
    /* no room for the trailer: nothing signed */
    assert_int_equal(apq_sig_sign_short(&tx, "C", m, 4, 16), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rfc7693_abc),
        cmocka_unit_test(test_reference_keyed_kat),
        cmocka_unit_test(test_pieces_equal_whole),
        cmocka_unit_test(test_bad_lengths_refused),
        cmocka_unit_test(test_sign_then_open),
        cmocka_unit_test(test_sign_refuses_a_full_buffer),
        cmocka_unit_test(test_receiver_drops_and_counts),
        cmocka_unit_test(test_short_trailer),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
