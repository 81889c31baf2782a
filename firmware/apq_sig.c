/* apq_sig.c - the signing recipe of apq_sig.h over BLAKE2s-64. */
#include "apq_sig.h"

#include <string.h>

#include "apq_blake2s.h"

static const uint8_t sig_magic[4] = {'A', 'P', 'Q', 's'};
static const uint8_t sig_domain[8] = {'A', 'P', 'Q', '-', 'S', 'I', 'G', '1'};

static void put_be(uint8_t *p, uint64_t v, int bytes)
{
    for (int i = bytes - 1; i >= 0; i--, v >>= 8) { p[i] = (uint8_t)v; }
}

static uint64_t get_be64(const uint8_t *p)
{
    uint64_t v = 0;
    for (int i = 0; i < 8; i++) { v = v << 8 | p[i]; }
    return v;
}

void apq_sig_tag(const apq_sig_key_t *key, const char *channel, const uint8_t *msg, size_t len,
                 const uint8_t head[16], uint8_t tag[APQ_SIG_TAG_BYTES])
{
    size_t ch_len = channel ? strlen(channel) : 0;
    if (ch_len > 255) { ch_len = 255; } /* LCM's channels are at most 63 */
    uint8_t ch_len_byte = (uint8_t)ch_len, msg_len_be[4];
    put_be(msg_len_be, (uint64_t)(uint32_t)len, 4);
    apq_blake2s_t s;
    apq_blake2s_init(&s, APQ_SIG_TAG_BYTES, key->bytes, APQ_SIG_KEY_BYTES);
    apq_blake2s_update(&s, sig_domain, sizeof sig_domain);
    apq_blake2s_update(&s, &ch_len_byte, 1);
    apq_blake2s_update(&s, channel ? channel : "", ch_len);
    apq_blake2s_update(&s, msg_len_be, 4);
    apq_blake2s_update(&s, msg, len);
    apq_blake2s_update(&s, head, 16);
    apq_blake2s_final(&s, tag);
}

void apq_sig_trailer(const apq_sig_key_t *key, uint8_t sender, uint64_t counter, const char *channel,
                     const uint8_t *msg, size_t len, uint8_t trailer[APQ_SIG_TRAILER_BYTES])
{
    memcpy(trailer, sig_magic, 4);
    trailer[4] = sender;
    trailer[5] = APQ_SIG_VERSION;
    trailer[6] = trailer[7] = 0;
    put_be(trailer + 8, counter, 8);
    apq_sig_tag(key, channel, msg, len, trailer, trailer + 16);
}

void apq_sig_tx_init(apq_sig_tx_t *tx, const apq_sig_key_t *key, uint8_t sender, uint64_t counter_base)
{
    tx->key = *key;
    tx->sender = sender;
    tx->counter = counter_base;
}

size_t apq_sig_sign(apq_sig_tx_t *tx, const char *channel, uint8_t *buf, size_t len, size_t cap)
{
    if (cap < APQ_SIG_TRAILER_BYTES || len > cap - APQ_SIG_TRAILER_BYTES) { return 0; }
    tx->counter++;
    apq_sig_trailer(&tx->key, tx->sender, tx->counter, channel, buf, len, buf + len);
    return len + APQ_SIG_TRAILER_BYTES;
}

/* Equal tags, in time independent of where they differ. */
static int tags_equal(const uint8_t *a, const uint8_t *b)
{
    uint8_t diff = 0;
    for (int i = 0; i < APQ_SIG_TAG_BYTES; i++) { diff |= (uint8_t)(a[i] ^ b[i]); }
    return diff == 0;
}

apq_sig_verdict_t apq_sig_open(const apq_sig_key_t *key, const char *channel, const uint8_t *data, size_t len,
                               size_t *msg_len, uint8_t *sender, uint64_t *counter)
{
    if (len < APQ_SIG_TRAILER_BYTES) { return APQ_SIG_UNSIGNED; }
    const size_t n = len - APQ_SIG_TRAILER_BYTES;
    const uint8_t *t = data + n;
    if (memcmp(t, sig_magic, 4) != 0 || t[5] != APQ_SIG_VERSION) { return APQ_SIG_UNSIGNED; }
    if (msg_len) { *msg_len = n; }
    if (sender) { *sender = t[4]; }
    if (counter) { *counter = get_be64(t + 8); }
    uint8_t tag[APQ_SIG_TAG_BYTES];
    apq_sig_tag(key, channel, data, n, t, tag);
    return tags_equal(tag, t + 16) ? APQ_SIG_OK : APQ_SIG_BAD_MAC;
}

void apq_sig_rx_init(apq_sig_rx_t *rx)
{
    memset(rx, 0, sizeof *rx);
}

/* The full trailer's head of (sender, counter): what both forms' tags cover. */
static void head_of(uint8_t sender, uint64_t counter, uint8_t head[16])
{
    memcpy(head, sig_magic, 4);
    head[4] = sender;
    head[5] = APQ_SIG_VERSION;
    head[6] = head[7] = 0;
    put_be(head + 8, counter, 8);
}

size_t apq_sig_sign_short(apq_sig_tx_t *tx, const char *channel, uint8_t *buf, size_t len, size_t cap)
{
    if (cap < APQ_SIG_SHORT_BYTES || len > cap - APQ_SIG_SHORT_BYTES) { return 0; }
    tx->counter++;
    uint8_t head[16];
    head_of(tx->sender, tx->counter, head);
    uint8_t *t = buf + len;
    t[0] = tx->sender;
    put_be(t + 1, (uint32_t)tx->counter, 4);
    apq_sig_tag(&tx->key, channel, buf, len, head, t + 5);
    return len + APQ_SIG_SHORT_BYTES;
}

/* The counter a short trailer's low 32 bits stand for: c = (last's upper
 * half | low) if its tag matches, else its neighbour on the other side of
 * last (c + 2^32 when c is at or below last: the count passed a boundary;
 * c - 2^32 when above: a replay from before one). */
static apq_sig_verdict_t open_short(const apq_sig_key_t *key, const char *channel, const uint8_t *data, size_t n,
                                    uint64_t last, uint64_t *counter)
{
    const uint8_t *t = data + n;
    const uint64_t low = (uint64_t)t[1] << 24 | (uint64_t)t[2] << 16 | (uint64_t)t[3] << 8 | t[4];
    const uint64_t c = (last & ~(uint64_t)0xFFFFFFFFu) | low, step = (uint64_t)1 << 32;
    const int up = c <= last;
    const uint64_t candidates[2] = {c, up ? c + step : c - step};
    for (int k = 0; k < (up || c >= step ? 2 : 1); k++) {
        uint8_t head[16], tag[APQ_SIG_TAG_BYTES];
        head_of(t[0], candidates[k], head);
        apq_sig_tag(key, channel, data, n, head, tag);
        if (tags_equal(tag, t + 5)) {
            *counter = candidates[k];
            return APQ_SIG_OK;
        }
    }
    return APQ_SIG_BAD_MAC;
}

/* The sender's and the counter's checks of a verdict by tag, and its count. */
static apq_sig_verdict_t judge(apq_sig_rx_t *rx, uint16_t allowed, apq_sig_verdict_t v, uint8_t who,
                               uint64_t counter)
{
    if (v == APQ_SIG_OK && (who >= APQ_SIG_MAX_SENDERS || !(allowed & APQ_SIG_SENDER_BIT(who)))) {
        v = APQ_SIG_UNKNOWN_SENDER;
    }
    if (v == APQ_SIG_OK && (rx->seen & APQ_SIG_SENDER_BIT(who)) && counter <= rx->last[who]) { v = APQ_SIG_REPLAYED; }
    if (v == APQ_SIG_OK) {
        rx->last[who] = counter;
        rx->seen |= APQ_SIG_SENDER_BIT(who);
        rx->accepted++;
    } else {
        rx->dropped[v]++;
    }
    return v;
}

apq_sig_verdict_t apq_sig_accept(apq_sig_rx_t *rx, const apq_sig_key_t *key, uint16_t allowed, const char *channel,
                                 const uint8_t *data, size_t len, size_t *msg_len, uint8_t *sender)
{
    uint8_t who = 0;
    uint64_t counter = 0;
    apq_sig_verdict_t v = apq_sig_open(key, channel, data, len, msg_len, &who, &counter);
    v = judge(rx, allowed, v, who, counter);
    if (sender) { *sender = who; }
    return v;
}

apq_sig_verdict_t apq_sig_accept_short(apq_sig_rx_t *rx, const apq_sig_key_t *key, uint16_t allowed,
                                       const char *channel, const uint8_t *data, size_t len, size_t *msg_len,
                                       uint8_t *sender)
{
    if (len < APQ_SIG_SHORT_BYTES) {
        rx->dropped[APQ_SIG_UNSIGNED]++;
        return APQ_SIG_UNSIGNED;
    }
    const size_t n = len - APQ_SIG_SHORT_BYTES;
    const uint8_t who = data[n];
    uint64_t counter = 0;
    const uint64_t last = who < APQ_SIG_MAX_SENDERS ? rx->last[who] : 0;
    apq_sig_verdict_t v = open_short(key, channel, data, n, last, &counter);
    v = judge(rx, allowed, v, who, counter);
    if (msg_len) { *msg_len = n; }
    if (sender) { *sender = who; }
    return v;
}

const char *apq_sig_verdict_name(apq_sig_verdict_t v)
{
    switch (v) {
    case APQ_SIG_OK: return "ok";
    case APQ_SIG_UNSIGNED: return "unsigned";
    case APQ_SIG_BAD_MAC: return "bad-mac";
    case APQ_SIG_UNKNOWN_SENDER: return "unknown-sender";
    case APQ_SIG_REPLAYED: return "replayed";
    default: return "?";
    }
}
