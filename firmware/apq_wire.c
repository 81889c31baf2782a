/* apq_wire.c - fixed-size little-endian messages of the serial link.
 *
 * Layouts (offsets in bytes, after the type byte at 0):
 *   config body (28):  0 version u8, 1 robot_id u8, 2 informed u8, 3 sample_len u8,
 *                      4 alpha0_q16 i32, 8 alpha_decay_trials u32, 12 epsilon0_q16 i32,
 *                      16 epsilon_decay_trials u32, 20 run_seed u64
 *   CONFIG 'C' (29):   1 config body
 *   ACK 'K' (60):      1 status u8, 2 history_len u8, 3 q_bits u8, 4 map_width u16,
 *                      6 map_height u16, 8 map_hash u32, 12 gamma_q16 i32,
 *                      16 agent_bytes u32, 20 q_checksum u32, 24 config body,
 *                      52 success_q16 i32, 56 reward_step_q16 i32, 60 num_robots u8
 *   STEP 'S' (44):     1 seq i64, 9 trial u32, 13 mode u8, 14 flags u8, 15 reserved u8,
 *                      16 pos[4] u16, 24 last_action[4] u8, 28 reward_q16[4] i32
 *                      (APQ_MAX_ROBOTS robots; those past the map's are 0)
 *   ACTION 'A' (10):   1 seq i64, 9 action u8
 *   REPORT 'R' (114):  1 seq i64, 9 q_checksum u32, 13 updates u64, 21 steps_answered u64,
 *                      29 duplicates u64, 37 dropped_stale u64, 45 dropped_invalid u64,
 *                      53 frames_ok, bad_crc, bad_cobs, runt, oversize, bad_type,
 *                      bad_len, uart_overrun, unconfigured: u32 each,
 *                      89 store u8, 90 store_capacity u32, 94 store_used u32,
 *                      98 skipped_updates u64, 106 agent_bytes u32, 110 unsynced u32,
 *                      114 value_capacity u32, 118 values_used u32
 * (version 1's REPORT was the first 89 bytes, version 2's ACK the first 52
 * and its REPORT the first 110, version 3's STEP had two robots (29 bytes),
 * its ACK the first 60 bytes and its REPORT the first 114:
 * the version check of CONFIG keeps an image and a bridge of different
 * versions apart). */
#include "apq_wire.h"

#include "apq_frame.h"

_Static_assert(APQ_WIRE_MAX_LEN <= APQ_FRAME_MAX_PAYLOAD, "every message fits a frame");

static void put16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void put32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++) { p[i] = (uint8_t)(v >> (8 * i)); }
}

static void put64(uint8_t *p, uint64_t v)
{
    for (int i = 0; i < 8; i++) { p[i] = (uint8_t)(v >> (8 * i)); }
}

static uint16_t get16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

static uint32_t get32(const uint8_t *p)
{
    uint32_t v = 0;
    for (int i = 3; i >= 0; i--) { v = (v << 8) | p[i]; }
    return v;
}

static uint64_t get64(const uint8_t *p)
{
    uint64_t v = 0;
    for (int i = 7; i >= 0; i--) { v = (v << 8) | p[i]; }
    return v;
}

/* Two's complement back to signed without implementation-defined casts. */
static int32_t s32(uint32_t v) { return v <= 0x7FFFFFFFu ? (int32_t)v : -(int32_t)(~v) - 1; }
static int64_t s64(uint64_t v)
{
    return v <= 0x7FFFFFFFFFFFFFFFull ? (int64_t)v : -(int64_t)(~v) - 1;
}

enum { CONFIG_BODY = 28 };

static void put_config(uint8_t *p, const apq_wire_config_t *m)
{
    p[0] = m->version;
    p[1] = m->robot_id;
    p[2] = m->informed;
    p[3] = m->sample_len;
    put32(p + 4, (uint32_t)m->alpha0_q16);
    put32(p + 8, m->alpha_decay_trials);
    put32(p + 12, (uint32_t)m->epsilon0_q16);
    put32(p + 16, m->epsilon_decay_trials);
    put64(p + 20, m->run_seed);
}

static void get_config(const uint8_t *p, apq_wire_config_t *m)
{
    m->version = p[0];
    m->robot_id = p[1];
    m->informed = p[2];
    m->sample_len = p[3];
    m->alpha0_q16 = s32(get32(p + 4));
    m->alpha_decay_trials = get32(p + 8);
    m->epsilon0_q16 = s32(get32(p + 12));
    m->epsilon_decay_trials = get32(p + 16);
    m->run_seed = get64(p + 20);
}

size_t apq_wire_encode_config(uint8_t *buf, const apq_wire_config_t *m)
{
    buf[0] = APQ_WIRE_CONFIG;
    put_config(buf + 1, m);
    return APQ_WIRE_CONFIG_LEN;
}

size_t apq_wire_encode_ack(uint8_t *buf, const apq_wire_ack_t *m)
{
    buf[0] = APQ_WIRE_ACK;
    buf[1] = m->status;
    buf[2] = m->history_len;
    buf[3] = m->q_bits;
    put16(buf + 4, m->map_width);
    put16(buf + 6, m->map_height);
    put32(buf + 8, m->map_hash);
    put32(buf + 12, (uint32_t)m->gamma_q16);
    put32(buf + 16, m->agent_bytes);
    put32(buf + 20, m->q_checksum);
    put_config(buf + 24, &m->config);
    put32(buf + 52, (uint32_t)m->success_q16);
    put32(buf + 56, (uint32_t)m->reward_step_q16);
    buf[60] = m->num_robots;
    return APQ_WIRE_ACK_LEN;
}

size_t apq_wire_encode_step(uint8_t *buf, int64_t seq, const apq_obs_t *obs)
{
    buf[0] = APQ_WIRE_STEP;
    put64(buf + 1, (uint64_t)seq);
    put32(buf + 9, obs->trial);
    buf[13] = obs->mode;
    buf[14] = obs->flags;
    buf[15] = 0;
    for (int i = 0; i < APQ_MAX_ROBOTS; i++) {
        put16(buf + 16 + 2 * i, obs->pos[i]);
        buf[24 + i] = obs->last_action[i];
        put32(buf + 28 + 4 * i, (uint32_t)obs->reward[i]);
    }
    return APQ_WIRE_STEP_LEN;
}

size_t apq_wire_encode_action(uint8_t *buf, int64_t seq, uint8_t action)
{
    buf[0] = APQ_WIRE_ACTION;
    put64(buf + 1, (uint64_t)seq);
    buf[9] = action;
    return APQ_WIRE_ACTION_LEN;
}

size_t apq_wire_encode_report(uint8_t *buf, const apq_wire_report_t *m)
{
    buf[0] = APQ_WIRE_REPORT;
    put64(buf + 1, (uint64_t)m->seq);
    put32(buf + 9, m->q_checksum);
    put64(buf + 13, m->updates);
    put64(buf + 21, m->steps_answered);
    put64(buf + 29, m->duplicates);
    put64(buf + 37, m->dropped_stale);
    put64(buf + 45, m->dropped_invalid);
    const apq_wire_counters_t *w = &m->wire;
    const uint32_t c[9] = {w->frames_ok, w->bad_crc, w->bad_cobs, w->runt, w->oversize,
                           w->bad_type, w->bad_len, w->uart_overrun, w->unconfigured};
    for (int i = 0; i < 9; i++) { put32(buf + 53 + 4 * i, c[i]); }
    buf[89] = m->store;
    put32(buf + 90, m->store_capacity);
    put32(buf + 94, m->store_used);
    put64(buf + 98, m->skipped_updates);
    put32(buf + 106, m->agent_bytes);
    put32(buf + 110, m->wire.unsynced);
    put32(buf + 114, m->value_capacity);
    put32(buf + 118, m->values_used);
    return APQ_WIRE_REPORT_LEN;
}

int apq_wire_type(const uint8_t *p, size_t len)
{
    if (len == 0) { return -1; }
    size_t want;
    switch (p[0]) {
    case APQ_WIRE_CONFIG: want = APQ_WIRE_CONFIG_LEN; break;
    case APQ_WIRE_ACK: want = APQ_WIRE_ACK_LEN; break;
    case APQ_WIRE_STEP: want = APQ_WIRE_STEP_LEN; break;
    case APQ_WIRE_ACTION: want = APQ_WIRE_ACTION_LEN; break;
    case APQ_WIRE_REPORT: want = APQ_WIRE_REPORT_LEN; break;
    default: return -1;
    }
    return len == want ? p[0] : -2;
}

static int is(const uint8_t *p, size_t len, int type) { return apq_wire_type(p, len) == type; }

int apq_wire_decode_config(const uint8_t *p, size_t len, apq_wire_config_t *m)
{
    if (!is(p, len, APQ_WIRE_CONFIG)) { return -1; }
    get_config(p + 1, m);
    return 0;
}

int apq_wire_decode_ack(const uint8_t *p, size_t len, apq_wire_ack_t *m)
{
    if (!is(p, len, APQ_WIRE_ACK)) { return -1; }
    m->status = p[1];
    m->history_len = p[2];
    m->q_bits = p[3];
    m->map_width = get16(p + 4);
    m->map_height = get16(p + 6);
    m->map_hash = get32(p + 8);
    m->gamma_q16 = s32(get32(p + 12));
    m->agent_bytes = get32(p + 16);
    m->q_checksum = get32(p + 20);
    get_config(p + 24, &m->config);
    m->success_q16 = s32(get32(p + 52));
    m->reward_step_q16 = s32(get32(p + 56));
    m->num_robots = p[60];
    return 0;
}

int apq_wire_decode_step(const uint8_t *p, size_t len, int64_t *seq, apq_obs_t *obs)
{
    if (!is(p, len, APQ_WIRE_STEP)) { return -1; }
    *seq = s64(get64(p + 1));
    obs->trial = get32(p + 9);
    obs->mode = p[13];
    obs->flags = p[14];
    for (int i = 0; i < APQ_MAX_ROBOTS; i++) {
        obs->pos[i] = get16(p + 16 + 2 * i);
        obs->last_action[i] = p[24 + i];
        obs->reward[i] = s32(get32(p + 28 + 4 * i));
    }
    return 0;
}

int apq_wire_decode_action(const uint8_t *p, size_t len, int64_t *seq, uint8_t *action)
{
    if (!is(p, len, APQ_WIRE_ACTION)) { return -1; }
    *seq = s64(get64(p + 1));
    *action = p[9];
    return 0;
}

int apq_wire_decode_report(const uint8_t *p, size_t len, apq_wire_report_t *m)
{
    if (!is(p, len, APQ_WIRE_REPORT)) { return -1; }
    m->seq = s64(get64(p + 1));
    m->q_checksum = get32(p + 9);
    m->updates = get64(p + 13);
    m->steps_answered = get64(p + 21);
    m->duplicates = get64(p + 29);
    m->dropped_stale = get64(p + 37);
    m->dropped_invalid = get64(p + 45);
    uint32_t c[9];
    for (int i = 0; i < 9; i++) { c[i] = get32(p + 53 + 4 * i); }
    m->wire = (apq_wire_counters_t){.frames_ok = c[0], .bad_crc = c[1], .bad_cobs = c[2], .runt = c[3],
                                    .oversize = c[4], .bad_type = c[5], .bad_len = c[6],
                                    .uart_overrun = c[7], .unconfigured = c[8], .unsynced = get32(p + 110)};
    m->store = p[89];
    m->store_capacity = get32(p + 90);
    m->store_used = get32(p + 94);
    m->skipped_updates = get64(p + 98);
    m->agent_bytes = get32(p + 106);
    m->value_capacity = get32(p + 114);
    m->values_used = get32(p + 118);
    return 0;
}
