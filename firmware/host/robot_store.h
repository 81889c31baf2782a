/* robot_store.h - a robot's learning state on "flash": checkpoint + journal.
 *
 * Checkpoint: one file holding the whole learning state (the apq_agent_t
 * with its Q table, histories and RNG, the protocol state apq_link_t, and
 * the drop counters), behind a header with a magic, a format version, the
 * map hash, the sizes, the robot id and seed, and FNV-1a 64 checksums of the
 * header and of the payload. Written atomically: a temporary file, fsync,
 * rename, fsync of the folder. The payload is the structs' bytes, so a
 * checkpoint is valid only for the same build (the header checks it): the
 * same map, Q width and Q store (dense, or sparse with the same number of
 * slots). Version 2 added the store to the header; a version 1 checkpoint
 * (dense only, before QSTORE) is refused, as is one of the other store.
 *
 * Journal: every new step the robot accepts is appended (STORE_JOURNAL_ENTRY
 * bytes, 36 for two robots, with its
 * own checksum) before the robot acts on it, with write(2): it survives the
 * process being killed at any moment. After a checkpoint the journal is
 * emptied. To resume: load the checkpoint, replay the journal through the
 * same apq_link_on_step, and the robot is exactly where it was; a torn last
 * entry (killed mid-write) was never answered and is dropped. */
#ifndef ROBOT_STORE_H
#define ROBOT_STORE_H

#include <stddef.h>
#include <stdint.h>
#include "apq.h"
#include "apq_link.h"

#define STORE_VERSION 2u
/* A journal entry, little-endian: magic, seq (low, high), trial (u32 each),
 * mode and flags (u8), last_action[] (u8 each), pos[] (u16 each, 2-aligned),
 * reward[] (i32 each, 4-aligned), FNV-1a 64's low half of the bytes before
 * it; for the build's APQ_NUM_ROBOTS robots (36 bytes for two, as always). */
#define STORE_J_ACTION 18u
#define STORE_J_POS ((STORE_J_ACTION + APQ_NUM_ROBOTS + 1u) & ~1u)
#define STORE_J_REWARD ((STORE_J_POS + 2u * APQ_NUM_ROBOTS + 3u) & ~3u)
#define STORE_J_HASH (STORE_J_REWARD + 4u * APQ_NUM_ROBOTS)
#define STORE_JOURNAL_ENTRY (STORE_J_HASH + 4u)

typedef struct {
    uint64_t dropped_undecodable;
    uint64_t dropped_foreign;
    uint64_t restarts;         /* times this robot resumed from its store */
} robot_counters_t;

/* The state a checkpoint holds, by reference. */
typedef struct {
    apq_agent_t *agent;
    apq_link_t *link;
    robot_counters_t *counters;
} robot_state_t;

typedef struct {
    uint8_t robot_id;
    uint64_t seed;
    apq_params_t params;
} robot_identity_t;

enum { STORE_OK = 0, STORE_ERR_IO = -1, STORE_ERR_FORMAT = -2, STORE_ERR_MISMATCH = -3, STORE_ERR_MISSING = -4 };

int store_save(const char *path, const robot_state_t *st, const robot_identity_t *id, char *err, size_t err_size);
/* Load and check; the state is written only when everything checks out. */
int store_load(const char *path, robot_state_t *st, const robot_identity_t *id, char *err, size_t err_size);
/* The same checks on a buffer (what the loader and the fuzzer use). */
int store_parse(const uint8_t *buf, size_t len, robot_state_t *st, const robot_identity_t *id, char *err,
                size_t err_size);

/* Journal entries. */
void store_journal_encode(uint8_t out[STORE_JOURNAL_ENTRY], int64_t seq, const apq_obs_t *obs);
/* 1 when `in` is a whole, intact entry. */
int store_journal_decode(const uint8_t in[STORE_JOURNAL_ENTRY], int64_t *seq, apq_obs_t *obs);

uint64_t store_fnv64(const void *data, size_t len, uint64_t h);

#endif
