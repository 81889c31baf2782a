/* test_frame.c - the serial link's framing (apq_frame.c: COBS, CRC-16, the
 * byte-at-a-time decoder) and message codec (apq_wire.c): the CRC's check
 * value, COBS against published examples, every message round trip through
 * a frame, and every kind of damage (a flipped, lost or extra byte, a
 * truncated, oversized or runt frame, line noise) dropped and counted while
 * the next good frame still gets through; signed frames (wire version 5, 6: the short trailer,
 * apq_wire_seal / apq_wire_rx_open): a round trip in both directions, every
 * flipped bit of a signed payload (with a CRC that matches, as a forger
 * would send it) dropped and counted, a replay, an unsigned frame to a keyed
 * receiver, a signed one to a keyless receiver, another key and another
 * sender each dropped and counted. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "apq_frame.h"
#include "apq_wire.h"

/* ---- helpers ---- */

/* Feed bytes one at a time; copy out every delivered payload (at most max). */
typedef struct {
    int count;
    size_t len[8];
    uint8_t payload[8][APQ_FRAME_MAX_PAYLOAD];
} delivered_t;

static void feed(apq_frame_dec_t *dec, const uint8_t *bytes, size_t n, delivered_t *out)
{
    for (size_t i = 0; i < n; i++) {
        const uint8_t *p = NULL;
        size_t len = apq_frame_dec_push(dec, bytes[i], &p);
        if (len > 0) {
            assert_non_null(p);
            assert_true(len <= APQ_FRAME_MAX_PAYLOAD);
            if (out->count < 8) {
                out->len[out->count] = len;
                memcpy(out->payload[out->count], p, len);
            }
            out->count++;
        }
    }
}

static apq_obs_t sample_obs(void)
{
    apq_obs_t o = {.trial = 123456789u, .mode = APQ_MODE_EVAL, .flags = APQ_FLAG_TRIAL_END | APQ_FLAG_GOAL,
                   .pos = {7, 24, 4095, 3}, .last_action = {APQ_ACTION_W, APQ_ACTION_E, APQ_ACTION_N, APQ_ACTION_S},
                   .reward = {-2621 /* -0.04 */, -6554 /* -0.1 */, -9830, 0}};
    return o;
}

static size_t step_frame(uint8_t *frame, int64_t seq)
{
    uint8_t payload[APQ_WIRE_STEP_LEN];
    apq_obs_t o = sample_obs();
    size_t n = apq_wire_encode_step(payload, seq, &o);
    return apq_frame_encode(payload, n, frame, APQ_FRAME_MAX_WIRE);
}

static uint32_t xorshift(uint32_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 17;
    *s ^= *s << 5;
    return *s;
}

/* ---- CRC ---- */

static void test_crc16_check_value(void **state)
{
    /* CRC-16/IBM-3740 ("CCITT-FALSE"): poly 0x1021, init 0xFFFF, no
     * reflection, no final XOR. The catalogue's check value: */
    assert_int_equal(apq_crc16((const uint8_t *)"123456789", 9), 0x29B1);
    assert_int_equal(apq_crc16(NULL, 0), 0xFFFF);
    /* one byte at a time gives the same */
    uint16_t crc = APQ_CRC16_INIT;
    for (const char *c = "123456789"; *c; c++) { crc = apq_crc16_update(crc, (uint8_t)*c); }
    assert_int_equal(crc, 0x29B1);
    /* not reflected: "A" is 0xB915 in this CRC (the reflected CRC-16/KERMIT-like ones differ) */
    assert_int_equal(apq_crc16((const uint8_t *)"A", 1), 0xB915);
}

/* ---- COBS ---- */

static void cobs_case(const uint8_t *in, size_t n, const uint8_t *want, size_t wn)
{
    uint8_t out[600], back[600];
    size_t got = apq_cobs_encode(in, n, out, sizeof out);
    assert_int_equal(got, wn);
    assert_memory_equal(out, want, wn);
    for (size_t i = 0; i < got; i++) { assert_int_not_equal(out[i], 0); }
    assert_int_equal(apq_cobs_decode(out, got, back), (int)n);
    if (n > 0) { assert_memory_equal(back, in, n); }
}

static void test_cobs_published_examples(void **state)
{
    /* The examples of Cheshire & Baker's scheme as usually tabulated. */
    cobs_case((const uint8_t[]){0x00}, 1, (const uint8_t[]){0x01, 0x01}, 2);
    cobs_case((const uint8_t[]){0x00, 0x00}, 2, (const uint8_t[]){0x01, 0x01, 0x01}, 3);
    cobs_case((const uint8_t[]){0x00, 0x11, 0x00}, 3, (const uint8_t[]){0x01, 0x02, 0x11, 0x01}, 4);
    cobs_case((const uint8_t[]){0x11, 0x22, 0x00, 0x33}, 4, (const uint8_t[]){0x03, 0x11, 0x22, 0x02, 0x33}, 5);
    cobs_case((const uint8_t[]){0x11, 0x22, 0x33, 0x44}, 4, (const uint8_t[]){0x05, 0x11, 0x22, 0x33, 0x44}, 5);
    cobs_case((const uint8_t[]){0x11, 0x00, 0x00, 0x00}, 4, (const uint8_t[]){0x02, 0x11, 0x01, 0x01, 0x01}, 5);
    cobs_case(NULL, 0, (const uint8_t[]){0x01}, 1);

    uint8_t in[256], want[260];
    /* 01..FE (254 bytes): one full block, nothing after it */
    for (int i = 0; i < 254; i++) { in[i] = (uint8_t)(i + 1); }
    want[0] = 0xFF;
    memcpy(want + 1, in, 254);
    cobs_case(in, 254, want, 255);
    /* 00 01..FE (255 bytes) */
    in[0] = 0;
    for (int i = 1; i < 255; i++) { in[i] = (uint8_t)i; }
    want[0] = 0x01;
    want[1] = 0xFF;
    for (int i = 1; i < 255; i++) { want[i + 1] = (uint8_t)i; }
    cobs_case(in, 255, want, 256);
    /* 01..FF (255 bytes): a full block, then a block of one */
    for (int i = 0; i < 255; i++) { in[i] = (uint8_t)(i + 1); }
    want[0] = 0xFF;
    for (int i = 0; i < 254; i++) { want[i + 1] = (uint8_t)(i + 1); }
    want[255] = 0x02;
    want[256] = 0xFF;
    cobs_case(in, 255, want, 257);
    /* 02..FF 00 (255 bytes): a full block, the zero, an empty last block */
    for (int i = 0; i < 254; i++) { in[i] = (uint8_t)(i + 2); }
    in[254] = 0;
    want[0] = 0xFF;
    for (int i = 0; i < 254; i++) { want[i + 1] = (uint8_t)(i + 2); }
    want[255] = 0x01;
    want[256] = 0x01;
    cobs_case(in, 255, want, 257);
}

static void test_cobs_refuses_bad_input_and_small_buffers(void **state)
{
    uint8_t out[8];
    /* a block running past the end: a truncated frame */
    assert_int_equal(apq_cobs_decode((const uint8_t[]){0x05, 0x11, 0x22}, 3, out), -1);
    /* a zero inside the encoded bytes */
    assert_int_equal(apq_cobs_decode((const uint8_t[]){0x03, 0x11, 0x00}, 3, out), -1);
    assert_int_equal(apq_cobs_decode((const uint8_t[]){0x00}, 1, out), -1);
    /* encoding into a buffer one byte short fails instead of overrunning */
    const uint8_t in[4] = {0x11, 0x22, 0x33, 0x44};
    uint8_t small[5] = {0};
    assert_int_equal(apq_cobs_encode(in, 4, small, 4), 0);
    assert_int_equal(apq_cobs_encode(in, 4, small, 5), 5);
    assert_int_equal(apq_cobs_encode((const uint8_t[]){0, 0, 0}, 3, small, 3), 0);
}

/* ---- frames ---- */

static void test_frame_layout_and_limits(void **state)
{
    uint8_t frame[APQ_FRAME_MAX_WIRE + 8];
    const uint8_t payload[3] = {'A', 0x00, 0x7F};
    size_t n = apq_frame_encode(payload, 3, frame, sizeof frame);
    /* 0x00, COBS of 'A' 00 7F crc_lo crc_hi, 0x00 */
    assert_int_equal(n, 1 + 6 + 1);
    assert_int_equal(frame[0], 0);
    assert_int_equal(frame[n - 1], 0);
    for (size_t i = 1; i + 1 < n; i++) { assert_int_not_equal(frame[i], 0); }
    uint8_t raw[8];
    assert_int_equal(apq_cobs_decode(frame + 1, n - 2, raw), 5);
    uint16_t crc = apq_crc16(payload, 3);
    assert_memory_equal(raw, payload, 3);
    assert_int_equal(raw[3], crc & 0xFF); /* little-endian */
    assert_int_equal(raw[4], crc >> 8);
    /* limits: nothing empty, nothing over the largest payload, no overrun */
    uint8_t big[APQ_FRAME_MAX_PAYLOAD + 1];
    memset(big, 0xAA, sizeof big);
    assert_int_equal(apq_frame_encode(big, 0, frame, sizeof frame), 0);
    assert_int_equal(apq_frame_encode(big, APQ_FRAME_MAX_PAYLOAD + 1, frame, sizeof frame), 0);
    assert_true(apq_frame_encode(big, APQ_FRAME_MAX_PAYLOAD, frame, APQ_FRAME_MAX_WIRE) > 0);
    assert_int_equal(apq_frame_encode(big, APQ_FRAME_MAX_PAYLOAD, frame, APQ_FRAME_MAX_PAYLOAD), 0);
    /* the largest payload, all non-zero, is the largest frame */
    assert_int_equal(apq_frame_encode(big, APQ_FRAME_MAX_PAYLOAD, frame, sizeof frame) <= APQ_FRAME_MAX_WIRE, 1);
}

static void test_frames_decode_byte_at_a_time_back_to_back(void **state)
{
    /* Three frames, with idle zeros between, one byte at a time: each
     * payload comes out whole exactly once, nothing counted as dropped. */
    uint8_t stream[3 * APQ_FRAME_MAX_WIRE + 8];
    size_t n = 0;
    const uint8_t p1[1] = {0x42};
    const uint8_t p2[4] = {0x00, 0x00, 0x00, 0x00};
    uint8_t p3[APQ_FRAME_MAX_PAYLOAD];
    for (size_t i = 0; i < sizeof p3; i++) { p3[i] = (uint8_t)(i * 7); }
    n += apq_frame_encode(p1, sizeof p1, stream + n, APQ_FRAME_MAX_WIRE);
    stream[n++] = 0;
    stream[n++] = 0;
    n += apq_frame_encode(p2, sizeof p2, stream + n, APQ_FRAME_MAX_WIRE);
    n += apq_frame_encode(p3, sizeof p3, stream + n, APQ_FRAME_MAX_WIRE);
    apq_frame_dec_t dec;
    apq_frame_dec_init(&dec);
    delivered_t d = {0};
    feed(&dec, stream, n, &d);
    assert_int_equal(d.count, 3);
    assert_int_equal(d.len[0], 1);
    assert_memory_equal(d.payload[0], p1, 1);
    assert_int_equal(d.len[1], 4);
    assert_memory_equal(d.payload[1], p2, 4);
    assert_int_equal(d.len[2], sizeof p3);
    assert_memory_equal(d.payload[2], p3, sizeof p3);
    assert_int_equal(dec.stats.ok, 3);
    assert_int_equal(apq_frame_dropped(&dec.stats), 0);
}

/* A damaged frame followed by a good one: the damaged one is not delivered
 * and is counted once; the good one is delivered. */
static void expect_dropped_then_good(const uint8_t *bad, size_t bad_len)
{
    uint8_t good[APQ_FRAME_MAX_WIRE];
    size_t good_len = step_frame(good, 77);
    apq_frame_dec_t dec;
    apq_frame_dec_init(&dec);
    delivered_t d = {0};
    feed(&dec, bad, bad_len, &d);
    assert_int_equal(d.count, 0);
    assert_true(apq_frame_dropped(&dec.stats) >= 1);
    feed(&dec, good, good_len, &d);
    assert_int_equal(d.count, 1);
    int64_t seq;
    apq_obs_t o;
    assert_int_equal(apq_wire_decode_step(d.payload[0], d.len[0], &seq, &o), 0);
    assert_int_equal(seq, 77);
}

static void test_every_flipped_byte_is_caught(void **state)
{
    uint8_t frame[APQ_FRAME_MAX_WIRE], bad[APQ_FRAME_MAX_WIRE];
    size_t n = step_frame(frame, 5);
    static const uint8_t masks[] = {0x01, 0x80, 0xFF, 0x5A, 0x10};
    int cases = 0;
    /* every byte between the delimiters, several patterns each */
    for (size_t i = 1; i + 1 < n; i++) {
        for (size_t m = 0; m < sizeof masks; m++) {
            memcpy(bad, frame, n);
            bad[i] ^= masks[m];
            expect_dropped_then_good(bad, n);
            cases++;
        }
    }
    assert_true(cases >= 5 * 30);
}

static void test_every_lost_or_extra_byte_is_caught(void **state)
{
    uint8_t frame[APQ_FRAME_MAX_WIRE], bad[APQ_FRAME_MAX_WIRE + 1];
    size_t n = step_frame(frame, 6);
    for (size_t i = 1; i + 1 < n; i++) {
        /* byte i lost */
        memcpy(bad, frame, i);
        memcpy(bad + i, frame + i + 1, n - i - 1);
        expect_dropped_then_good(bad, n - 1);
        /* an extra byte before byte i */
        memcpy(bad, frame, i);
        bad[i] = 0x33;
        memcpy(bad + i + 1, frame + i, n - i);
        expect_dropped_then_good(bad, n + 1);
    }
}

static void test_truncated_frames_are_caught(void **state)
{
    uint8_t frame[APQ_FRAME_MAX_WIRE], bad[APQ_FRAME_MAX_WIRE];
    size_t n = step_frame(frame, 8);
    /* the frame cut short at every length, then its end delimiter */
    for (size_t keep = 2; keep + 1 < n; keep++) {
        memcpy(bad, frame, keep);
        bad[keep] = 0;
        expect_dropped_then_good(bad, keep + 1);
    }
    /* a frame whose end delimiter was lost runs into the next one: the two
     * are one bad frame, and the frame after them is fine again */
    uint8_t second[APQ_FRAME_MAX_WIRE], two[2 * APQ_FRAME_MAX_WIRE];
    size_t n2 = step_frame(second, 9);
    memcpy(two, frame, n - 1);             /* without its end zero */
    memcpy(two + n - 1, second + 1, n2 - 1); /* without its leading zero */
    expect_dropped_then_good(two, n - 1 + n2 - 1);
}

static void test_oversized_and_runt_frames_are_counted(void **state)
{
    apq_frame_dec_t dec;
    apq_frame_dec_init(&dec);
    delivered_t d = {0};
    uint8_t junk[300];
    memset(junk, 0x5A, sizeof junk);
    junk[0] = 0;
    junk[sizeof junk - 1] = 0;
    feed(&dec, junk, sizeof junk, &d);
    assert_int_equal(d.count, 0);
    assert_int_equal(dec.stats.oversize, 1);
    /* a runt: valid COBS of two bytes, no room for a payload and a CRC */
    const uint8_t runt[] = {0x00, 0x03, 0x11, 0x22, 0x00};
    feed(&dec, runt, sizeof runt, &d);
    assert_int_equal(dec.stats.runt, 1);
    /* empty frames are idle line, not errors */
    const uint8_t idle[] = {0, 0, 0, 0};
    feed(&dec, idle, sizeof idle, &d);
    assert_int_equal(apq_frame_dropped(&dec.stats), 2);
    expect_dropped_then_good(junk, sizeof junk);
}

static void test_line_noise_never_delivers_and_resyncs(void **state)
{
    /* Seeded random garbage, then a good frame: the garbage is dropped (and
     * counted), the frame's leading zero ends it, the frame gets through. */
    uint32_t s = 12345;
    for (int round = 0; round < 200; round++) {
        uint8_t noise[400];
        size_t n = 1 + xorshift(&s) % sizeof noise;
        for (size_t i = 0; i < n; i++) {
            uint32_t r = xorshift(&s);
            noise[i] = (r & 0x300) == 0 ? 0 : (uint8_t)r; /* about one byte in four a zero */
        }
        uint8_t good[APQ_FRAME_MAX_WIRE];
        size_t gl = step_frame(good, 1000 + round);
        apq_frame_dec_t dec;
        apq_frame_dec_init(&dec);
        delivered_t d = {0};
        feed(&dec, noise, n, &d);
        assert_int_equal(d.count, 0); /* (a CRC-16 lets 1 in 65536 random frames through; not these) */
        feed(&dec, good, gl, &d);
        assert_int_equal(d.count, 1);
        int64_t seq;
        apq_obs_t o;
        assert_int_equal(apq_wire_decode_step(d.payload[0], d.len[0], &seq, &o), 0);
        assert_int_equal(seq, 1000 + round);
    }
}

/* A receiver that starts listening in the middle of a frame (a UART
 * switched on while the other end sends, as the image's is when QEMU
 * connects the bridge before the firmware has enabled it) sees that
 * frame's tail. The tail is no damaged frame: it is discarded and counted
 * as unsynced bytes, and the next frame arrives whole. */
static void test_listening_mid_frame_counts_the_tail(void **state)
{
    uint8_t first[APQ_FRAME_MAX_WIRE], next[APQ_FRAME_MAX_WIRE], stream[2 * APQ_FRAME_MAX_WIRE];
    size_t n1 = step_frame(first, 41), n2 = step_frame(next, 42);
    for (size_t cut = 0; cut < n1; cut++) {
        size_t n = n1 - cut;
        memcpy(stream, first + cut, n);
        memcpy(stream + n, next, n2);
        apq_frame_dec_t dec;
        apq_frame_dec_init(&dec);
        delivered_t d = {0};
        feed(&dec, stream, n + n2, &d);
        /* cut 0: the whole first frame, leading delimiter and all */
        size_t expect_frames = cut == 0 ? 2 : 1;
        assert_int_equal(d.count, expect_frames);
        int64_t seq;
        apq_obs_t o;
        assert_int_equal(apq_wire_decode_step(d.payload[expect_frames - 1], d.len[expect_frames - 1], &seq, &o), 0);
        assert_int_equal(seq, 42);
        assert_int_equal(apq_frame_dropped(&dec.stats), 0);
        /* the bytes before the first zero: none at cut 0, the whole encoded
         * body at cut 1, nothing when only the end delimiter is left */
        assert_int_equal(dec.stats.unsynced, cut == 0 ? 0 : n - 1);
    }
    /* once synchronised, garbage is a damaged frame again, not unsynced */
    apq_frame_dec_t dec;
    apq_frame_dec_init(&dec);
    delivered_t d = {0};
    const uint8_t garbage[] = {0x00, 0x05, 0x11, 0x00};
    feed(&dec, garbage, sizeof garbage, &d);
    assert_int_equal(dec.stats.unsynced, 0);
    assert_int_equal(dec.stats.bad_cobs, 1);
}

/* ---- messages ---- */

static void roundtrip(const uint8_t *payload, size_t n, delivered_t *d)
{
    uint8_t frame[APQ_FRAME_MAX_WIRE];
    size_t fl = apq_frame_encode(payload, n, frame, sizeof frame);
    assert_true(fl > 0 && fl <= APQ_FRAME_MAX_WIRE);
    apq_frame_dec_t dec;
    apq_frame_dec_init(&dec);
    *d = (delivered_t){0};
    feed(&dec, frame, fl, d);
    assert_int_equal(d->count, 1);
    assert_int_equal(d->len[0], n);
    assert_memory_equal(d->payload[0], payload, n);
}

static void test_step_and_action_round_trip(void **state)
{
    uint8_t buf[APQ_WIRE_MAX_LEN];
    delivered_t d;
    apq_obs_t o = sample_obs(), back;
    int64_t seq;
    size_t n = apq_wire_encode_step(buf, 0x0102030405060708LL, &o);
    assert_int_equal(n, APQ_WIRE_STEP_LEN);
    /* little-endian on the wire */
    assert_int_equal(buf[0], 'S');
    assert_int_equal(buf[1], 0x08);
    assert_int_equal(buf[8], 0x01);
    roundtrip(buf, n, &d);
    assert_int_equal(apq_wire_type(d.payload[0], d.len[0]), APQ_WIRE_STEP);
    assert_int_equal(apq_wire_decode_step(d.payload[0], d.len[0], &seq, &back), 0);
    assert_int_equal(seq, 0x0102030405060708LL);
    assert_int_equal(back.trial, o.trial);
    assert_int_equal(back.mode, o.mode);
    assert_int_equal(back.flags, o.flags);
    for (int i = 0; i < APQ_MAX_ROBOTS; i++) { /* every robot's fields, four of them (wire version 4) */
        assert_int_equal(back.pos[i], o.pos[i]);
        assert_int_equal(back.last_action[i], o.last_action[i]);
        assert_int_equal(back.reward[i], o.reward[i]); /* negative Q16.16 survives */
    }
    assert_int_equal(buf[16 + 2 * 2], 4095 & 0xFF); /* robot 2's cell, little-endian at 16 + 2k */
    assert_int_equal(buf[16 + 2 * 2 + 1], 4095 >> 8);
    /* extremes of the signed fields */
    o.reward[0] = INT32_MIN;
    o.reward[1] = INT32_MAX;
    apq_wire_encode_step(buf, INT64_MIN, &o);
    assert_int_equal(apq_wire_decode_step(buf, APQ_WIRE_STEP_LEN, &seq, &back), 0);
    assert_true(seq == INT64_MIN);
    assert_int_equal(back.reward[0], INT32_MIN);
    assert_int_equal(back.reward[1], INT32_MAX);

    uint8_t action;
    n = apq_wire_encode_action(buf, 987654321012LL, APQ_ACTION_NONE);
    assert_int_equal(n, APQ_WIRE_ACTION_LEN);
    roundtrip(buf, n, &d);
    assert_int_equal(apq_wire_decode_action(d.payload[0], d.len[0], &seq, &action), 0);
    assert_true(seq == 987654321012LL);
    assert_int_equal(action, APQ_ACTION_NONE);
}

static void test_config_ack_report_round_trip(void **state)
{
    uint8_t buf[APQ_WIRE_MAX_LEN];
    delivered_t d;
    apq_wire_config_t c = {.version = APQ_WIRE_VERSION, .robot_id = 1, .informed = 1, .sample_len = 4,
                           .alpha0_q16 = 32768, .alpha_decay_trials = 2000, .epsilon0_q16 = 6554,
                           .epsilon_decay_trials = 500, .run_seed = 0xFEDCBA9876543210ull}, cb;
    size_t n = apq_wire_encode_config(buf, &c);
    assert_int_equal(n, APQ_WIRE_CONFIG_LEN);
    roundtrip(buf, n, &d);
    assert_int_equal(apq_wire_decode_config(d.payload[0], d.len[0], &cb), 0);
    assert_int_equal(cb.version, c.version);
    assert_int_equal(cb.robot_id, 1);
    assert_int_equal(cb.informed, 1);
    assert_int_equal(cb.sample_len, 4);
    assert_int_equal(cb.alpha0_q16, 32768);
    assert_int_equal(cb.alpha_decay_trials, 2000);
    assert_int_equal(cb.epsilon0_q16, 6554);
    assert_int_equal(cb.epsilon_decay_trials, 500);
    assert_true(cb.run_seed == 0xFEDCBA9876543210ull);

    apq_wire_ack_t a = {.status = APQ_WIRE_OK, .history_len = 8, .map_width = 23, .map_height = 23,
                        .map_hash = 0x164a7d03u, .gamma_q16 = 62259, .success_q16 = 58982,
                        .reward_step_q16 = -2621, .agent_bytes = 41944, .config = c,
                        .q_checksum = 0x094e9d3au, .q_bits = 16, .num_robots = 4}, ab;
    n = apq_wire_encode_ack(buf, &a);
    assert_int_equal(n, APQ_WIRE_ACK_LEN);
    roundtrip(buf, n, &d);
    assert_int_equal(apq_wire_decode_ack(d.payload[0], d.len[0], &ab), 0);
    assert_int_equal(ab.status, APQ_WIRE_OK);
    assert_int_equal(ab.history_len, 8);
    assert_int_equal(ab.map_width, 23);
    assert_int_equal(ab.map_height, 23);
    assert_int_equal(ab.map_hash, 0x164a7d03u);
    assert_int_equal(ab.gamma_q16, 62259);
    assert_int_equal(ab.success_q16, 58982);
    assert_int_equal(ab.reward_step_q16, -2621); /* negative: two's complement back */
    assert_int_equal(ab.agent_bytes, 41944);
    assert_int_equal(ab.q_checksum, 0x094e9d3au);
    assert_int_equal(ab.q_bits, 16);
    assert_int_equal(ab.num_robots, 4);
    assert_int_equal(buf[60], 4);
    assert_true(ab.config.run_seed == c.run_seed);
    assert_int_equal(ab.config.epsilon0_q16, 6554);

    apq_wire_report_t r = {.seq = 123456, .q_checksum = 0xb41945dau, .updates = 1ull << 40,
                           .steps_answered = 99999, .duplicates = 7, .dropped_stale = 3, .dropped_invalid = 1,
                           .wire = {.frames_ok = 100001, .bad_crc = 2, .bad_cobs = 3, .runt = 4, .oversize = 5,
                                    .bad_type = 6, .bad_len = 7, .uart_overrun = 8, .unconfigured = 9,
                                    .unsynced = 10},
                           .store = APQ_WIRE_STORE_SPARSE, .store_capacity = 65536, .store_used = 0x12345678u,
                           .skipped_updates = 0xFEDCBA9876543210ull, .agent_bytes = 36432,
                           .value_capacity = 4096, .values_used = 0xA0B0C0D0u}, rb;
    n = apq_wire_encode_report(buf, &r);
    assert_int_equal(n, APQ_WIRE_REPORT_LEN);
    roundtrip(buf, n, &d);
    assert_int_equal(apq_wire_decode_report(d.payload[0], d.len[0], &rb), 0);
    assert_int_equal(rb.seq, 123456);
    assert_int_equal(rb.q_checksum, 0xb41945dau);
    assert_true(rb.updates == 1ull << 40);
    assert_int_equal(rb.steps_answered, 99999);
    assert_int_equal(rb.duplicates, 7);
    assert_int_equal(rb.dropped_stale, 3);
    assert_int_equal(rb.dropped_invalid, 1);
    assert_int_equal(rb.wire.frames_ok, 100001);
    assert_int_equal(rb.wire.bad_crc, 2);
    assert_int_equal(rb.wire.bad_cobs, 3);
    assert_int_equal(rb.wire.runt, 4);
    assert_int_equal(rb.wire.oversize, 5);
    assert_int_equal(rb.wire.bad_type, 6);
    assert_int_equal(rb.wire.bad_len, 7);
    assert_int_equal(rb.wire.uart_overrun, 8);
    assert_int_equal(rb.wire.unconfigured, 9);
    assert_int_equal(rb.wire.unsynced, 10);
    /* the store account: at the end of the message, after the counters */
    assert_int_equal(rb.store, APQ_WIRE_STORE_SPARSE);
    assert_int_equal(rb.store_capacity, 65536);
    assert_int_equal(rb.store_used, 0x12345678u);
    assert_true(rb.skipped_updates == 0xFEDCBA9876543210ull);
    assert_int_equal(rb.agent_bytes, 36432);
    assert_int_equal(rb.value_capacity, 4096);
    assert_int_equal(rb.values_used, 0xA0B0C0D0u);
    assert_int_equal(buf[118], 0xD0); /* values_used at 118, little-endian */
    assert_int_equal(buf[89], APQ_WIRE_STORE_SPARSE);
    assert_int_equal(buf[98], 0x10); /* little-endian */
    assert_int_equal(buf[105], 0xFE);
    /* a dense robot's account (its capacity: every joint state of 23x23) */
    r.store = APQ_WIRE_STORE_DENSE;
    r.store_capacity = 279841;
    r.store_used = 153;
    r.skipped_updates = 0;
    r.agent_bytes = 18750000;
    apq_wire_encode_report(buf, &r);
    roundtrip(buf, APQ_WIRE_REPORT_LEN, &d);
    assert_int_equal(apq_wire_decode_report(d.payload[0], d.len[0], &rb), 0);
    assert_int_equal(rb.store, APQ_WIRE_STORE_DENSE);
    assert_int_equal(rb.store_capacity, 279841);
    assert_int_equal(rb.store_used, 153);
    assert_true(rb.skipped_updates == 0);
    assert_int_equal(rb.agent_bytes, 18750000);
    /* the version 1 REPORT (89 bytes, no store account) is refused: wrong length */
    assert_int_equal(apq_wire_type(buf, 89), -2);
    assert_int_equal(apq_wire_decode_report(buf, 89, &rb), -1);
    /* version 5: the signature counts at 122.., keyed at 146; version 4's 122 bytes are refused */
    r.wire.sig_accepted = 0x01020304u;
    r.wire.sig_unsigned = 11;
    r.wire.sig_bad_mac = 12;
    r.wire.sig_unknown_sender = 13;
    r.wire.sig_replayed = 14;
    r.wire.sig_no_key = 15;
    r.wire.keyed = 1;
    apq_wire_encode_report(buf, &r);
    assert_int_equal(buf[122], 0x04);
    assert_int_equal(buf[146], 1);
    assert_int_equal(apq_wire_decode_report(buf, APQ_WIRE_REPORT_LEN, &rb), 0);
    assert_int_equal(rb.wire.sig_accepted, 0x01020304u);
    assert_int_equal(rb.wire.sig_unsigned, 11);
    assert_int_equal(rb.wire.sig_bad_mac, 12);
    assert_int_equal(rb.wire.sig_unknown_sender, 13);
    assert_int_equal(rb.wire.sig_replayed, 14);
    assert_int_equal(rb.wire.sig_no_key, 15);
    assert_int_equal(rb.wire.keyed, 1);
    assert_int_equal(apq_wire_decode_report(buf, 122, &rb), -1);
}

/* ---- signed frames (version 5; the 13-byte short trailer since 6) ---- */

static apq_sig_key_t test_key(uint8_t salt)
{
    apq_sig_key_t k;
    for (int i = 0; i < APQ_SIG_KEY_BYTES; i++) { k.bytes[i] = (uint8_t)(i * 7 + salt); }
    return k;
}

#define BASE 1766000000000000ull /* a counter base: microseconds since 1970 in 2025 */

/* A frame carrying buf[0..n) signed by tx (NULL: unsigned); frame bytes returned. */
static size_t signed_frame(apq_sig_tx_t *tx, const uint8_t *msg, size_t n, uint8_t *frame)
{
    uint8_t payload[APQ_FRAME_MAX_PAYLOAD];
    memcpy(payload, msg, n);
    n = apq_wire_seal(tx, payload, n);
    assert_true(n > 0);
    size_t fl = apq_frame_encode(payload, n, frame, APQ_FRAME_MAX_WIRE);
    assert_true(fl > 0);
    return fl;
}

/* Decode one frame and open it: the rx_open result, the message in d. */
static int receive(apq_wire_rx_t *w, const uint8_t *frame, size_t fl, delivered_t *d, size_t *len)
{
    apq_frame_dec_t dec;
    apq_frame_dec_init(&dec);
    *d = (delivered_t){0};
    feed(&dec, frame, fl, d);
    assert_int_equal(d->count, 1);
    return apq_wire_rx_open(w, d->payload[0], d->len[0], len);
}

static uint32_t sig_drops(const apq_wire_rx_t *w)
{
    uint32_t n = w->no_key;
    for (int v = 1; v < APQ_SIG_VERDICTS; v++) { n += w->sig.dropped[v]; }
    return n;
}

static void test_signed_frames_round_trip(void **state)
{
    apq_sig_key_t key = test_key(1);
    apq_sig_tx_t bridge_tx, image_tx;
    apq_wire_rx_t image_rx, bridge_rx;
    apq_sig_tx_init(&bridge_tx, &key, APQ_SIG_SENDER_BRIDGE, BASE);
    apq_sig_tx_init(&image_tx, &key, 1, BASE);
    apq_wire_rx_init(&image_rx);
    apq_wire_rx_init(&bridge_rx);
    /* the KEY frame: unsigned, taken in any state */
    uint8_t buf[APQ_WIRE_MAX_LEN], frame[APQ_FRAME_MAX_WIRE];
    apq_wire_key_t km = {.key = key, .counter_base = BASE}, kb;
    size_t n = apq_wire_encode_key(buf, &km), len = 0;
    assert_int_equal(n, APQ_WIRE_KEY_LEN);
    delivered_t d;
    assert_int_equal(receive(&image_rx, frame, signed_frame(NULL, buf, n, frame), &d, &len), APQ_WIRE_KEY);
    assert_int_equal(apq_wire_decode_key(d.payload[0], len, &kb), 0);
    assert_memory_equal(kb.key.bytes, key.bytes, APQ_SIG_KEY_BYTES);
    assert_true(kb.counter_base == BASE);
    apq_wire_rx_key(&image_rx, &kb.key, APQ_SIG_SENDER_BIT(APQ_SIG_SENDER_BRIDGE), kb.counter_base);
    apq_wire_rx_key(&bridge_rx, &key, APQ_SIG_SENDER_BIT(1), BASE);
    /* a STEP to the image: 44 bytes and the trailer, the largest signed message fits a frame */
    apq_obs_t o = sample_obs(), back;
    int64_t seq;
    n = apq_wire_encode_step(buf, 77, &o);
    size_t fl = signed_frame(&bridge_tx, buf, n, frame);
    assert_int_equal(receive(&image_rx, frame, fl, &d, &len), APQ_WIRE_STEP);
    assert_int_equal(d.len[0], APQ_WIRE_STEP_LEN + APQ_WIRE_SIG_BYTES);
    assert_int_equal(len, APQ_WIRE_STEP_LEN);
    assert_int_equal(apq_wire_decode_step(d.payload[0], len, &seq, &back), 0);
    assert_int_equal(seq, 77);
    assert_int_equal(back.pos[2], o.pos[2]);
    assert_int_equal(image_rx.sig.accepted, 1);
    /* the sender and the counter's low bits in the short trailer: the bridge, BASE + 1 */
    assert_int_equal(APQ_WIRE_SIG_BYTES, 13);
    assert_int_equal(d.payload[0][APQ_WIRE_STEP_LEN], APQ_SIG_SENDER_BRIDGE);
    assert_int_equal(d.payload[0][APQ_WIRE_STEP_LEN + 4], (uint8_t)(BASE + 1));
    /* the answers to the bridge, signed as robot 1; the REPORT, the largest, fits */
    n = apq_wire_encode_action(buf, 77, APQ_ACTION_E);
    assert_int_equal(receive(&bridge_rx, frame, signed_frame(&image_tx, buf, n, frame), &d, &len), APQ_WIRE_ACTION);
    uint8_t action;
    assert_int_equal(apq_wire_decode_action(d.payload[0], len, &seq, &action), 0);
    assert_int_equal(action, APQ_ACTION_E);
    apq_wire_report_t r = {.seq = 78, .q_checksum = 0x12345678u}, rb;
    n = apq_wire_encode_report(buf, &r);
    assert_true(n + APQ_WIRE_SIG_BYTES <= APQ_FRAME_MAX_PAYLOAD);
    assert_int_equal(receive(&bridge_rx, frame, signed_frame(&image_tx, buf, n, frame), &d, &len), APQ_WIRE_REPORT);
    assert_int_equal(apq_wire_decode_report(d.payload[0], len, &rb), 0);
    assert_int_equal(rb.q_checksum, 0x12345678u);
    assert_int_equal(bridge_rx.sig.accepted, 2);
    assert_int_equal(sig_drops(&bridge_rx) + sig_drops(&image_rx), 0);
    /* the counts as the REPORT carries them */
    apq_wire_counters_t c = {0};
    apq_wire_rx_counts(&bridge_rx, &c);
    assert_int_equal(c.sig_accepted, 2);
    assert_int_equal(c.keyed, 1);
    /* without keys both ends take unsigned messages */
    apq_wire_rx_t plain;
    apq_wire_rx_init(&plain);
    n = apq_wire_encode_step(buf, 5, &o);
    assert_int_equal(receive(&plain, frame, signed_frame(NULL, buf, n, frame), &d, &len), APQ_WIRE_STEP);
    assert_int_equal(len, APQ_WIRE_STEP_LEN);
}

static void test_signed_frame_with_a_flipped_bit_is_dropped_and_counted(void **state)
{
    apq_sig_key_t key = test_key(2);
    apq_sig_tx_t tx;
    apq_wire_rx_t rx;
    apq_sig_tx_init(&tx, &key, APQ_SIG_SENDER_BRIDGE, BASE);
    apq_wire_rx_init(&rx);
    apq_wire_rx_key(&rx, &key, APQ_SIG_SENDER_BIT(APQ_SIG_SENDER_BRIDGE), BASE);
    uint8_t payload[APQ_FRAME_MAX_PAYLOAD], frame[APQ_FRAME_MAX_WIRE];
    apq_obs_t o = sample_obs();
    size_t n = apq_wire_seal(&tx, payload, apq_wire_encode_step(payload, 9, &o));
    /* every bit of the signed payload, the CRC made right again (a forger's
     * frame, not line noise): never taken, every one counted */
    uint32_t refused = 0;
    for (size_t i = 0; i < n; i++) {
        for (int bit = 0; bit < 8; bit++) {
            uint8_t bad[APQ_FRAME_MAX_PAYLOAD];
            memcpy(bad, payload, n);
            bad[i] ^= (uint8_t)(1u << bit);
            size_t len = 0;
            int t = apq_wire_rx_open(&rx, bad, n, &len);
            assert_true(t < 0);
            if (t == APQ_WIRE_RX_SIG) { refused++; }
            else { assert_int_equal(i, 0); } /* the type byte: another type's length, or none */
        }
    }
    assert_int_equal(rx.sig.accepted, 0);
    assert_int_equal(refused, (n - 1) * 8);
    assert_int_equal(rx.sig.dropped[APQ_SIG_BAD_MAC] + rx.sig.dropped[APQ_SIG_UNSIGNED], refused);
    assert_true(rx.sig.dropped[APQ_SIG_BAD_MAC] >= (n - 1) * 8 - 5 * 8); /* all but the magic and version */
    /* the frame as sent is still taken: a refusal does not move the counter */
    size_t len = 0;
    delivered_t d;
    size_t fl = apq_frame_encode(payload, n, frame, sizeof frame);
    assert_int_equal(receive(&rx, frame, fl, &d, &len), APQ_WIRE_STEP);
    assert_int_equal(rx.sig.accepted, 1);
}

static void test_replayed_and_foreign_frames_are_dropped_and_counted(void **state)
{
    apq_sig_key_t key = test_key(3), other = test_key(4);
    apq_sig_tx_t tx, old_tx, wrong_key_tx, robot_tx;
    apq_wire_rx_t rx, keyless;
    apq_sig_tx_init(&tx, &key, APQ_SIG_SENDER_BRIDGE, BASE);
    apq_sig_tx_init(&old_tx, &key, APQ_SIG_SENDER_BRIDGE, BASE - 1000); /* an earlier boot's bridge */
    apq_sig_tx_init(&wrong_key_tx, &other, APQ_SIG_SENDER_BRIDGE, BASE + 50);
    apq_sig_tx_init(&robot_tx, &key, 1, BASE + 60); /* the image's own frames reflected back */
    apq_wire_rx_init(&rx);
    apq_wire_rx_init(&keyless);
    apq_wire_rx_key(&rx, &key, APQ_SIG_SENDER_BIT(APQ_SIG_SENDER_BRIDGE), BASE);
    uint8_t buf[APQ_WIRE_MAX_LEN], frame[APQ_FRAME_MAX_WIRE];
    apq_obs_t o = sample_obs();
    size_t n = apq_wire_encode_step(buf, 1, &o), len = 0;
    delivered_t d;
    size_t fl = signed_frame(&tx, buf, n, frame);
    assert_int_equal(receive(&rx, frame, fl, &d, &len), APQ_WIRE_STEP);
    /* the same frame again: a replay */
    assert_int_equal(receive(&rx, frame, fl, &d, &len), APQ_WIRE_RX_SIG);
    assert_int_equal(rx.sig.dropped[APQ_SIG_REPLAYED], 1);
    /* the same step re-sent, signed anew: taken */
    assert_int_equal(receive(&rx, frame, signed_frame(&tx, buf, n, frame), &d, &len), APQ_WIRE_STEP);
    /* counters at or below the KEY's base (a recording of an earlier boot): replays */
    assert_int_equal(receive(&rx, frame, signed_frame(&old_tx, buf, n, frame), &d, &len), APQ_WIRE_RX_SIG);
    assert_int_equal(rx.sig.dropped[APQ_SIG_REPLAYED], 2);
    /* another key: a bad MAC; another sender: unknown; no trailer: unsigned */
    assert_int_equal(receive(&rx, frame, signed_frame(&wrong_key_tx, buf, n, frame), &d, &len), APQ_WIRE_RX_SIG);
    assert_int_equal(rx.sig.dropped[APQ_SIG_BAD_MAC], 1);
    assert_int_equal(receive(&rx, frame, signed_frame(&robot_tx, buf, n, frame), &d, &len), APQ_WIRE_RX_SIG);
    assert_int_equal(rx.sig.dropped[APQ_SIG_UNKNOWN_SENDER], 1);
    assert_int_equal(receive(&rx, frame, signed_frame(NULL, buf, n, frame), &d, &len), APQ_WIRE_RX_SIG);
    assert_int_equal(rx.sig.dropped[APQ_SIG_UNSIGNED], 1);
    assert_int_equal(rx.sig.accepted, 2);
    /* a keyless receiver (an image the KEY did not reach) takes no signed step */
    assert_int_equal(receive(&keyless, frame, signed_frame(&tx, buf, n, frame), &d, &len), APQ_WIRE_RX_NO_KEY);
    assert_int_equal(keyless.no_key, 1);
    /* a signed frame of a wrong length is a bad length, keyed or not */
    uint8_t p[APQ_FRAME_MAX_PAYLOAD];
    memcpy(p, buf, n);
    size_t sn = apq_wire_seal(&tx, p, n);
    assert_int_equal(apq_wire_rx_open(&rx, p, sn - 1, &len), APQ_WIRE_RX_BAD_LEN);
    assert_int_equal(apq_wire_rx_open(&keyless, p, sn + 1, &len), APQ_WIRE_RX_BAD_LEN);
    p[0] = 'Z';
    assert_int_equal(apq_wire_rx_open(&rx, p, sn, &len), APQ_WIRE_RX_BAD_TYPE);
    /* KEY is never signed: its length only */
    apq_wire_key_t km = {.key = key, .counter_base = BASE};
    n = apq_wire_encode_key(p, &km);
    assert_int_equal(apq_wire_rx_open(&rx, p, n, &len), APQ_WIRE_KEY);
    assert_int_equal(apq_wire_rx_open(&rx, p, n + APQ_WIRE_SIG_BYTES, &len), APQ_WIRE_RX_BAD_LEN);
    assert_null(apq_wire_channel(APQ_WIRE_KEY));
    assert_string_equal(apq_wire_channel(APQ_WIRE_STEP), "serial:STEP");
}

static void test_wrong_type_or_length_is_refused(void **state)
{
    uint8_t buf[APQ_WIRE_MAX_LEN + 1];
    apq_obs_t o = sample_obs();
    int64_t seq;
    uint8_t action;
    apq_wire_config_t c;
    size_t n = apq_wire_encode_step(buf, 3, &o);
    assert_int_equal(apq_wire_type(buf, n - 1), -2);
    assert_int_equal(apq_wire_type(buf, n + 1), -2);
    assert_int_equal(apq_wire_decode_step(buf, n - 1, &seq, &o), -1);
    /* a step is not an action or a config, whatever its length */
    assert_int_equal(apq_wire_decode_action(buf, n, &seq, &action), -1);
    assert_int_equal(apq_wire_decode_action(buf, APQ_WIRE_ACTION_LEN, &seq, &action), -1);
    assert_int_equal(apq_wire_decode_config(buf, n, &c), -1);
    buf[0] = 'Z';
    assert_int_equal(apq_wire_type(buf, n), -1);
    assert_int_equal(apq_wire_type(buf, 0), -1);
    /* every message fits a frame signed, the REPORT being the largest */
    assert_true(APQ_WIRE_MAX_LEN + APQ_WIRE_SIG_BYTES <= APQ_FRAME_MAX_PAYLOAD);
    assert_int_equal(APQ_WIRE_MAX_LEN, APQ_WIRE_REPORT_LEN);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc16_check_value),
        cmocka_unit_test(test_cobs_published_examples),
        cmocka_unit_test(test_cobs_refuses_bad_input_and_small_buffers),
        cmocka_unit_test(test_frame_layout_and_limits),
        cmocka_unit_test(test_frames_decode_byte_at_a_time_back_to_back),
        cmocka_unit_test(test_every_flipped_byte_is_caught),
        cmocka_unit_test(test_every_lost_or_extra_byte_is_caught),
        cmocka_unit_test(test_truncated_frames_are_caught),
        cmocka_unit_test(test_oversized_and_runt_frames_are_counted),
        cmocka_unit_test(test_line_noise_never_delivers_and_resyncs),
        cmocka_unit_test(test_listening_mid_frame_counts_the_tail),
        cmocka_unit_test(test_step_and_action_round_trip),
        cmocka_unit_test(test_config_ack_report_round_trip),
        cmocka_unit_test(test_wrong_type_or_length_is_refused),
        cmocka_unit_test(test_signed_frames_round_trip),
        cmocka_unit_test(test_signed_frame_with_a_flipped_bit_is_dropped_and_counted),
        cmocka_unit_test(test_replayed_and_foreign_frames_are_dropped_and_counted),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
