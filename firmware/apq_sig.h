/* apq_sig.h - signed messages: the recipe every bus of a keyed run uses.
 *
 * A signed message is the message's bytes M (for LCM, its encoding, which
 * begins with the type's 8-byte fingerprint) followed by a 24-byte trailer:
 *
 *   offset  bytes  field
 *   0       4      magic "APQs"
 *   4       1      sender id (APQ_SIG_SENDER_*: robots 0..3, the simulator 8, ...)
 *   5       1      version, 1
 *   6       2      zero
 *   8       8      counter, big-endian: per sender, only grows
 *   16      8      tag = BLAKE2s-64 keyed with the run's 32-byte key over
 *                  "APQ-SIG1" | len(channel) (1 byte) | channel |
 *                  len(M) (4 bytes, big-endian) | M | trailer bytes 0..15
 *
 * LCM's decoders read a message and ignore what follows it, so lcm-spy, the
 * live view and unsigned robots still decode signed messages. Receivers drop
 * and count, in this order: no trailer (unsigned), a bad tag, a sender the
 * channel does not expect, and a counter not above the last accepted from
 * that sender (a replay or a duplicate). A re-sent message is signed again,
 * with a new counter. lcmtypes/README.md has a worked example, and
 * host_tools/apq_tools/sign.py the same recipe in Python (hashlib.blake2s).
 * No heap, no float: the Cortex-M4 image signs its serial frames with it. */
#ifndef APQ_SIG_H
#define APQ_SIG_H

#include <stddef.h>
#include <stdint.h>

#define APQ_SIG_KEY_BYTES 32
#define APQ_SIG_TAG_BYTES 8
#define APQ_SIG_TRAILER_BYTES 24
#define APQ_SIG_VERSION 1
#define APQ_SIG_MAX_SENDERS 16 /* sender ids 0..15 */

/* Who signs: robot k signs as k (0..3, 4..7 reserved for more robots). */
#define APQ_SIG_SENDER_SIM 8    /* the simulator (apq_sim) */
#define APQ_SIG_SENDER_BRIDGE 9 /* the host end of a robot's serial link */
#define APQ_SIG_SENDER_TOOL 10  /* host tools (tests, probes) */
#define APQ_SIG_SENDER_BIT(id) ((uint16_t)(1u << (id)))

typedef struct {
    uint8_t bytes[APQ_SIG_KEY_BYTES];
} apq_sig_key_t;

typedef enum {
    APQ_SIG_OK = 0,
    APQ_SIG_UNSIGNED,       /* shorter than a trailer, or no magic/version */
    APQ_SIG_BAD_MAC,        /* the tag does not match: another key, or altered */
    APQ_SIG_UNKNOWN_SENDER, /* a valid tag from a sender this channel does not expect */
    APQ_SIG_REPLAYED,       /* a counter not above the last one accepted from its sender */
    APQ_SIG_VERDICTS
} apq_sig_verdict_t;

/* A sender: its key, id and the last counter it used. */
typedef struct {
    apq_sig_key_t key;
    uint64_t counter;
    uint8_t sender;
} apq_sig_tx_t;

/* A receiver: the last counter accepted from each sender, and the counts of
 * what it dropped (dropped[APQ_SIG_OK] is unused; accepted counts the rest). */
typedef struct {
    uint64_t last[APQ_SIG_MAX_SENDERS];
    uint16_t seen; /* bit k: a message of sender k was accepted */
    uint32_t accepted;
    uint32_t dropped[APQ_SIG_VERDICTS];
} apq_sig_rx_t;

/* The tag of message M on `channel` (NULL: "") under the trailer's first 16
 * bytes `head`. */
void apq_sig_tag(const apq_sig_key_t *key, const char *channel, const uint8_t *msg, size_t len,
                 const uint8_t head[16], uint8_t tag[APQ_SIG_TAG_BYTES]);

/* Fill `trailer` for message M from `sender` with `counter`. */
void apq_sig_trailer(const apq_sig_key_t *key, uint8_t sender, uint64_t counter, const char *channel,
                     const uint8_t *msg, size_t len, uint8_t trailer[APQ_SIG_TRAILER_BYTES]);

/* A sender whose first message carries counter_base + 1. counter_base: a
 * process takes its clock (microseconds since 1970), so a restarted sender
 * continues above its last run's counters without storing them; an image
 * without a clock is handed one with its key. */
void apq_sig_tx_init(apq_sig_tx_t *tx, const apq_sig_key_t *key, uint8_t sender, uint64_t counter_base);

/* Append the trailer to the `len` bytes of buf (capacity `cap`) with the next
 * counter. Returns the signed length, or 0 if the trailer does not fit. */
size_t apq_sig_sign(apq_sig_tx_t *tx, const char *channel, uint8_t *buf, size_t len, size_t cap);

/* The verdict on `len` bytes of `data` by format and tag alone (no counters);
 * when not UNSIGNED, *msg_len is the message's length without its trailer,
 * *sender and *counter the trailer's. Any out pointer may be NULL. */
apq_sig_verdict_t apq_sig_open(const apq_sig_key_t *key, const char *channel, const uint8_t *data, size_t len,
                               size_t *msg_len, uint8_t *sender, uint64_t *counter);

void apq_sig_rx_init(apq_sig_rx_t *rx);

/* A receiver's verdict: apq_sig_open, then the sender must be in `allowed`
 * (APQ_SIG_SENDER_BIT mask) and its counter above the last accepted from it.
 * APQ_SIG_OK records the counter; every verdict is counted in rx. */
apq_sig_verdict_t apq_sig_accept(apq_sig_rx_t *rx, const apq_sig_key_t *key, uint16_t allowed, const char *channel,
                                 const uint8_t *data, size_t len, size_t *msg_len, uint8_t *sender);

/* The short trailer of a point-to-point link (the serial line: wire version
 * 6), 13 bytes after M:
 *
 *   offset  bytes  field
 *   0       1      sender id
 *   1       4      the counter's low 32 bits, big-endian
 *   5       8      tag: the full trailer's, over its head with the whole
 *                  64-bit counter ("APQs" | sender | 1 | 0 0 | counter)
 *
 * Unsigned is told by length (the link knows each message's). The receiver
 * reads the counter as (the upper half of the last it accepted from that
 * sender | the low bits), or, if the tag does not match that, as its
 * neighbour 2^32 away on the other side of the last; so a counter within
 * 2^32 of the last gets the same verdicts as with the full trailer (a replay
 * is a replay); rx->last[] must hold the link's counter base for every
 * sender (apq_wire_rx_key). 11 bytes fewer a frame, the same 64-bit MAC;
 * a bad frame costs two tags. */
#define APQ_SIG_SHORT_BYTES 13
size_t apq_sig_sign_short(apq_sig_tx_t *tx, const char *channel, uint8_t *buf, size_t len, size_t cap);
apq_sig_verdict_t apq_sig_accept_short(apq_sig_rx_t *rx, const apq_sig_key_t *key, uint16_t allowed,
                                       const char *channel, const uint8_t *data, size_t len, size_t *msg_len,
                                       uint8_t *sender);

/* "ok", "unsigned", "bad-mac", "unknown-sender", "replayed". */
const char *apq_sig_verdict_name(apq_sig_verdict_t v);

#endif
