/* apq_wire.c - fixed-size little-endian messages of the serial link.
 *
 * Layouts (offsets in bytes, after the type byte at 0):
 *   KEY 'Y' (41):      1 key[32], 33 counter_base u64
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
 *                      114 value_capacity u32, 118 values_used u32,
 *                      122 sig_accepted, sig_unsigned, sig_bad_mac, sig_unknown_sender,
 *                      sig_replayed, sig_no_key: u32 each, 146 keyed u8 (147 bytes)
 * A signed payload is one of these and its 24-byte apq_sig trailer.
 * (version 1's REPORT was the first 89 bytes, version 2's ACK the first 52
 * and its REPORT the first 110, version 3's STEP had two robots (29 bytes),
 * its ACK the first 60 bytes and its REPORT the first 114, version 4 had
no KEY, no trailer and a REPORT of the first 122 bytes:
 * the version check of CONFIG keeps an image and a bridge of different
 * versions apart). */
#include "apq_wire.h"

#include "apq_frame.h"

_Static_assert(APQ_WIRE_MAX_LEN + APQ_WIRE_SIG_BYTES <= APQ_FRAME_MAX_PAYLOAD, "every signed message fits a frame");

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

size_t apq_wire_encode_key(uint8_t *buf, const apq_wire_key_t *m)
{
    buf[0] = APQ_WIRE_KEY;
    for (int i = 0; i < APQ_SIG_KEY_BYTES; i++) { buf[1 + i] = m->key.bytes[i]; }
    put64(buf + 33, m->counter_base);
    return APQ_WIRE_KEY_LEN;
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
    const uint32_t g[6] = {w->sig_accepted, w->sig_unsigned, w->sig_bad_mac, w->sig_unknown_sender,
                           w->sig_replayed, w->sig_no_key};
    for (int i = 0; i < 6; i++) { put32(buf + 122 + 4 * i, g[i]); }
    buf[146] = w->keyed;
    return APQ_WIRE_REPORT_LEN;
}

/* The message length of a type, 0 for an unknown type. */
static size_t length_of(uint8_t type)
{
    switch (type) {
    case APQ_WIRE_KEY: return APQ_WIRE_KEY_LEN;
    case APQ_WIRE_CONFIG: return APQ_WIRE_CONFIG_LEN;
    case APQ_WIRE_ACK: return APQ_WIRE_ACK_LEN;
    case APQ_WIRE_STEP: return APQ_WIRE_STEP_LEN;
    case APQ_WIRE_ACTION: return APQ_WIRE_ACTION_LEN;
    case APQ_WIRE_REPORT: return APQ_WIRE_REPORT_LEN;
    default: return 0;
    }
}

int apq_wire_type(const uint8_t *p, size_t len)
{
    if (len == 0) { return -1; }
    size_t want = length_of(p[0]);
    if (want == 0) { return -1; }
    return len == want ? p[0] : -2;
}

static int is(const uint8_t *p, size_t len, int type) { return apq_wire_type(p, len) == type; }

int apq_wire_decode_key(const uint8_t *p, size_t len, apq_wire_key_t *m)
{
    if (!is(p, len, APQ_WIRE_KEY)) { return -1; }
    for (int i = 0; i < APQ_SIG_KEY_BYTES; i++) { m->key.bytes[i] = p[1 + i]; }
    m->counter_base = get64(p + 33);
    return 0;
}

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
    m->wire.sig_accepted = get32(p + 122);
    m->wire.sig_unsigned = get32(p + 126);
    m->wire.sig_bad_mac = get32(p + 130);
    m->wire.sig_unknown_sender = get32(p + 134);
    m->wire.sig_replayed = get32(p + 138);
    m->wire.sig_no_key = get32(p + 142);
    m->wire.keyed = p[146];
    return 0;
}

/* ---- signing ---- */

const char *apq_wire_channel(uint8_t type)
{
    switch (type) {
    case APQ_WIRE_CONFIG: return "serial:CONFIG";
    case APQ_WIRE_ACK: return "serial:ACK";
    case APQ_WIRE_STEP: return "serial:STEP";
    case APQ_WIRE_ACTION: return "serial:ACTION";
    case APQ_WIRE_REPORT: return "serial:REPORT";
    default: return NULL;
    }
}

size_t apq_wire_seal(apq_sig_tx_t *tx, uint8_t *buf, size_t len)
{
    if (!tx) { return len; }
    return apq_sig_sign_short(tx, apq_wire_channel(buf[0]), buf, len, len + APQ_WIRE_SIG_BYTES);
}

void apq_wire_rx_init(apq_wire_rx_t *w)
{
    w->keyed = 0;
    for (int i = 0; i < APQ_SIG_KEY_BYTES; i++) { w->key.bytes[i] = 0; }
    w->allowed = 0;
    apq_sig_rx_init(&w->sig);
    w->no_key = 0;
}

void apq_wire_rx_key(apq_wire_rx_t *w, const apq_sig_key_t *key, uint16_t allowed, uint64_t counter_base)
{
    w->keyed = 1;
    w->key = *key;
    w->allowed = allowed;
    /* Every allowed sender's first counter must be above the base: as if a
     * message with the base had been accepted from each. Every sender's
     * short-trailer counter is read relative to it (apq_sig_accept_short). */
    for (int s = 0; s < APQ_SIG_MAX_SENDERS; s++) { w->sig.last[s] = counter_base; }
    w->sig.seen |= allowed;
}

int apq_wire_rx_open(apq_wire_rx_t *w, const uint8_t *p, size_t n, size_t *len)
{
    if (n == 0) { return APQ_WIRE_RX_BAD_TYPE; }
    const size_t want = length_of(p[0]);
    if (want == 0) { return APQ_WIRE_RX_BAD_TYPE; }
    if (p[0] == APQ_WIRE_KEY) {
        if (n != want) { return APQ_WIRE_RX_BAD_LEN; }
        *len = n;
        return p[0];
    }
    if (n != want && n != want + APQ_WIRE_SIG_BYTES) { return APQ_WIRE_RX_BAD_LEN; }
    if (!w->keyed) {
        if (n == want) {
            *len = n;
            return p[0];
        }
        w->no_key++;
        return APQ_WIRE_RX_NO_KEY;
    }
    size_t msg_len = 0;
    if (n == want) {
        w->sig.dropped[APQ_SIG_UNSIGNED]++; /* of its bare length: no trailer */
        return APQ_WIRE_RX_SIG;
    }
    if (apq_sig_accept_short(&w->sig, &w->key, w->allowed, apq_wire_channel(p[0]), p, n, &msg_len, NULL) !=
        APQ_SIG_OK) {
        return APQ_WIRE_RX_SIG;
    }
    *len = msg_len;
    return p[0];
}

void apq_wire_rx_counts(const apq_wire_rx_t *w, apq_wire_counters_t *c)
{
    c->sig_accepted = w->sig.accepted;
    c->sig_unsigned = w->sig.dropped[APQ_SIG_UNSIGNED];
    c->sig_bad_mac = w->sig.dropped[APQ_SIG_BAD_MAC];
    c->sig_unknown_sender = w->sig.dropped[APQ_SIG_UNKNOWN_SENDER];
    c->sig_replayed = w->sig.dropped[APQ_SIG_REPLAYED];
    c->sig_no_key = w->no_key;
    c->keyed = w->keyed;
}
