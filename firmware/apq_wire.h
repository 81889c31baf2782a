/* apq_wire.h - the robot's messages on a serial link, fixed size, little-endian.
 *
 * The payloads that apq_frame.h frames between the bridge (host) and the
 * robot image (firmware). The first byte names the message; every message
 * has one fixed length, and a payload of another length is refused. All
 * integers are little-endian, signed ones two's complement. The bridge
 * translates to and from the LCM messages (lcmtypes/); the firmware encodes
 * and decodes these into plain structs without a heap.
 *
 *   bridge -> robot  KEY     'Y'  the run's key and a counter base (keyed runs only, never signed)
 *   bridge -> robot  CONFIG  'C'  the run's parameters; answered by CONFIG_ACK
 *   robot -> bridge  ACK     'K'  status, the parameters in force, the build's map, ROM values and sizes
 *   bridge -> robot  STEP    'S'  one apq_step_t: seq and the observation
 *   robot -> bridge  ACTION  'A'  the answer to a STEP: seq and action
 *   robot -> bridge  REPORT  'R'  the answer to a SHUTDOWN STEP: checksum, counters, store account
 *
 * Signing (version 5, issue 18; version 6: the short trailer). In a keyed run the bridge first sends KEY:
 * the run's 32-byte key (the serial line is the robot's private link; the
 * key never goes on the LCM bus) and a counter base (the host's clock in
 * microseconds, so the image's counters grow across its boots though it has
 * no clock). From then on every other payload in both directions is the
 * message followed by the 13-byte short apq_sig trailer (apq_sig.h,
 * APQ_SIG_SHORT_BYTES: sender, the counter's low 32 bits, the 64-bit tag;
 * version 5 sent the 24-byte full one): the bridge signs as
 * APQ_SIG_SENDER_BRIDGE, the image as its robot id; the MAC's channel is the
 * message's name, "serial:CONFIG", "serial:STEP", ... (apq_wire_channel); each
 * re-send is signed again with the next counter. A receiver with a key takes
 * only signed messages from its one peer with a counter above the last one
 * (and above the KEY's base) and counts every drop (apq_sig_rx_t); a receiver
 * without a key takes only unsigned ones and counts a signed one as no_key.
 * So an image that has no key never takes a keyed bridge's CONFIG or STEPs,
 * and an image that has one never takes an unsigned frame. A bridge with no
 * key (--insecure) sends no KEY: the image then runs unsigned.
 *
 * Byte layouts are in apq_wire.c, next to the code that writes them. */
#ifndef APQ_WIRE_H
#define APQ_WIRE_H

#include <stddef.h>
#include <stdint.h>
#include "apq_sig.h"
#include "apq_types.h"

/* 2: the REPORT carries the store account (1 had none); 3: the ACK states
 * every ROM value (success and step reward too), for the bridge's check;
 * 4: up to APQ_MAX_ROBOTS robots (STEP's arrays, ACK's robot count, the
 * REPORT's value store account); 5: signed frames (KEY, the trailer, the
 * REPORT's signature counts). */
#define APQ_WIRE_VERSION 6

enum {
    APQ_WIRE_KEY = 'Y',
    APQ_WIRE_CONFIG = 'C',
    APQ_WIRE_ACK = 'K',
    APQ_WIRE_STEP = 'S',
    APQ_WIRE_ACTION = 'A',
    APQ_WIRE_REPORT = 'R'
};

/* Message lengths, type byte included (a signed payload is the message and
 * APQ_WIRE_SIG_BYTES more). */
enum {
    APQ_WIRE_KEY_LEN = 41,
    APQ_WIRE_CONFIG_LEN = 29,
    APQ_WIRE_ACK_LEN = 61,
    APQ_WIRE_STEP_LEN = 44,
    APQ_WIRE_ACTION_LEN = 10,
    APQ_WIRE_REPORT_LEN = 147,
    APQ_WIRE_MAX_LEN = 147
};

/* CONFIG_ACK status. */
enum {
    APQ_WIRE_OK = 0,
    APQ_WIRE_ERR_VERSION = 1, /* the bridge speaks another APQ_WIRE_VERSION */
    APQ_WIRE_ERR_PARAMS = 2,  /* apq_params_check or the robot id refused them */
    APQ_WIRE_ERR_BUSY = 3     /* already configured with other parameters */
};

/* The run's parameters: those of firmware/host/robot_main.c's options. */
typedef struct {
    uint8_t version;        /* APQ_WIRE_VERSION */
    uint8_t robot_id;       /* 0 .. the build's robots - 1 */
    uint8_t informed;       /* 1: equation 6 from ROM */
    uint8_t sample_len;     /* l */
    int32_t alpha0_q16;
    uint32_t alpha_decay_trials;
    int32_t epsilon0_q16;
    uint32_t epsilon_decay_trials;
    uint64_t run_seed;      /* the robot derives its stream with rng_robot_seed */
} apq_wire_config_t;

/* The robot's answer to a CONFIG: its verdict and what its build is. */
typedef struct {
    uint8_t status;         /* APQ_WIRE_OK or an APQ_WIRE_ERR_* */
    uint8_t history_len;    /* p, fixed at build time */
    uint16_t map_width, map_height;
    uint32_t map_hash;      /* APQ_MAP_HASH of the build: the bridge refuses another map's steps */
    /* The world values built into the ROM (apq_rom_values_t): the bridge
     * states them in its answers and refuses a world with others. */
    int32_t gamma_q16, success_q16, reward_step_q16;
    uint32_t agent_bytes;   /* sizeof(apq_agent_t) */
    apq_wire_config_t config; /* the parameters in force (an echo the bridge checks) */
    uint32_t q_checksum;    /* of the table after apq_init */
    uint8_t q_bits;         /* 32 or 16 */
    uint8_t num_robots;     /* APQ_NUM_ROBOTS: the robots of the build's map */
} apq_wire_ack_t;

/* Serial-link counters of the robot's receiver (apq_frame_stats_t and the
 * message layer above it, and the UART driver's). */
typedef struct {
    uint32_t frames_ok, bad_crc, bad_cobs, runt, oversize;
    uint32_t bad_type;      /* a good frame with an unknown first byte */
    uint32_t bad_len;       /* a good frame with the wrong length for its type */
    uint32_t uart_overrun;  /* bytes lost in the UART or its receive ring */
    uint32_t unconfigured;  /* STEPs before a CONFIG, dropped */
    uint32_t unsynced;      /* bytes before the first delimiter: a frame cut by the UART's switching on */
    /* The signature check (version 5): the receiver's apq_sig_rx_t counts,
     * and no_key: signed frames while it had no key, and KEY frames refused
     * (after the configuration, or with another key). */
    uint32_t sig_accepted, sig_unsigned, sig_bad_mac, sig_unknown_sender, sig_replayed, sig_no_key;
    uint8_t keyed;          /* 1: the receiver had a key and took only signed frames */
} apq_wire_counters_t;

/* The REPORT's store kinds (apq.h's APQ_STORE_*, which the bridge, built for
 * no map, does not include). */
enum { APQ_WIRE_STORE_DENSE = 0, APQ_WIRE_STORE_SPARSE = 1, APQ_WIRE_STORE_VALUES = 2 };

/* The robot's final account (robot_report_t without what the bridge knows). */
typedef struct {
    int64_t seq;            /* of the SHUTDOWN step */
    uint32_t q_checksum;
    uint64_t updates, steps_answered, duplicates, dropped_stale, dropped_invalid;
    apq_wire_counters_t wire;
    /* The Q store (apq_store_stats), as a host robot reports it: the kind
     * (APQ_WIRE_STORE_*), the joint states it can hold and those it holds
     * learned in, the updates skipped for want of a slot; sizeof(apq_agent_t). */
    uint8_t store;
    uint32_t store_capacity, store_used;
    uint64_t skipped_updates;
    uint32_t agent_bytes;
    uint32_t value_capacity, values_used; /* the value store's (APQ_WIRE_STORE_VALUES), else 0 */
} apq_wire_report_t;

/* The run's key as KEY carries it. */
typedef struct {
    apq_sig_key_t key;
    uint64_t counter_base;  /* both ends' first counter is above it */
} apq_wire_key_t;

/* Encoders write exactly the APQ_WIRE_*_LEN bytes into buf (at least that
 * large) and return the length. */
size_t apq_wire_encode_key(uint8_t *buf, const apq_wire_key_t *m);
size_t apq_wire_encode_config(uint8_t *buf, const apq_wire_config_t *m);
size_t apq_wire_encode_ack(uint8_t *buf, const apq_wire_ack_t *m);
size_t apq_wire_encode_step(uint8_t *buf, int64_t seq, const apq_obs_t *obs);
size_t apq_wire_encode_action(uint8_t *buf, int64_t seq, uint8_t action);
size_t apq_wire_encode_report(uint8_t *buf, const apq_wire_report_t *m);

/* The message type of a payload when its length is right for it; -1 for
 * an unknown type, -2 for a known type with the wrong length. */
int apq_wire_type(const uint8_t *p, size_t len);

/* Decoders: 0 on success, -1 when p is not a payload of that type and
 * length. Values are not range-checked here: the agent and the link do it. */
int apq_wire_decode_key(const uint8_t *p, size_t len, apq_wire_key_t *m);
int apq_wire_decode_config(const uint8_t *p, size_t len, apq_wire_config_t *m);
int apq_wire_decode_ack(const uint8_t *p, size_t len, apq_wire_ack_t *m);
int apq_wire_decode_step(const uint8_t *p, size_t len, int64_t *seq, apq_obs_t *obs);
int apq_wire_decode_action(const uint8_t *p, size_t len, int64_t *seq, uint8_t *action);
int apq_wire_decode_report(const uint8_t *p, size_t len, apq_wire_report_t *m);

/* ---- signing (version 5; the short trailer since 6) ---- */

#define APQ_WIRE_SIG_BYTES APQ_SIG_SHORT_BYTES /* a signed message's bytes after the message */

/* The MAC's channel of a message type ("serial:STEP", ...), NULL for KEY
 * (never signed) and unknown types. */
const char *apq_wire_channel(uint8_t type);

/* Sign the message buf[0..len) in place (buf holds at least
 * len + APQ_WIRE_SIG_BYTES): the signed length. tx NULL (no key): len. */
size_t apq_wire_seal(apq_sig_tx_t *tx, uint8_t *buf, size_t len);

/* A receiver's signature state: without a key it takes unsigned messages,
 * with one only signed messages from the `allowed` senders. */
typedef struct {
    uint8_t keyed;
    apq_sig_key_t key;
    uint16_t allowed;       /* APQ_SIG_SENDER_BIT mask */
    apq_sig_rx_t sig;
    uint32_t no_key;        /* signed payloads while keyless (and what the port adds) */
} apq_wire_rx_t;

void apq_wire_rx_init(apq_wire_rx_t *w);
/* Take the key: from now on only signed messages of `allowed` senders with a
 * counter above counter_base (a recording of an earlier boot is a replay). */
void apq_wire_rx_key(apq_wire_rx_t *w, const apq_sig_key_t *key, uint16_t allowed, uint64_t counter_base);

/* What apq_wire_rx_open says besides a message type. */
enum {
    APQ_WIRE_RX_BAD_TYPE = -1, /* an unknown first byte */
    APQ_WIRE_RX_BAD_LEN = -2,  /* a known type of a length neither it nor it signed has */
    APQ_WIRE_RX_SIG = -3,      /* dropped by the signature check (counted in w->sig) */
    APQ_WIRE_RX_NO_KEY = -4    /* signed, but the receiver has no key (counted in w->no_key) */
};

/* A received payload p[0..n): its message type with *len the message's
 * length (the trailer cut off), or an APQ_WIRE_RX_*. A KEY is returned as
 * such (unsigned, of its length) whatever the state: the port decides. */
int apq_wire_rx_open(apq_wire_rx_t *w, const uint8_t *p, size_t n, size_t *len);

/* The receiver's counts into the REPORT's counters. */
void apq_wire_rx_counts(const apq_wire_rx_t *w, apq_wire_counters_t *c);

#endif
