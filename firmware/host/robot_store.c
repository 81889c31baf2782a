/* robot_store.c - atomic checkpoints and the step journal. */
#define _POSIX_C_SOURCE 200809L
#include "robot_store.h"

#include "fnv1a.h"

#include <errno.h>
#include <fcntl.h>
#include <libgen.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const char STORE_MAGIC[8] = {'A', 'P', 'Q', 'C', 'K', 'P', 'T', '1'};
#define JOURNAL_MAGIC 0x4A515041u /* "APQJ" */

typedef struct {
    char magic[8];
    uint32_t version;
    uint32_t map_hash;
    uint32_t agent_size, link_size, counters_size;
    uint32_t robot_id;
    uint32_t store_kind;       /* since version 2: APQ_STORE_DENSE or APQ_STORE_SPARSE */
    uint32_t store_capacity;   /* joint states (dense) or slots (sparse) */
    uint32_t q_bits;           /* APQ_Q_BITS */
    uint32_t pad;
    uint64_t seed;
    uint64_t payload_fnv;
    uint64_t header_fnv;       /* over every byte above */
} store_header_t;

uint64_t store_fnv64(const void *data, size_t len, uint64_t h) { return fnv1a64_bytes(h, data, len); }

#define FNV64_INIT FNV1A64_INIT

static uint64_t payload_fnv(const robot_state_t *st)
{
    uint64_t h = store_fnv64(st->agent, sizeof *st->agent, FNV64_INIT);
    h = store_fnv64(st->link, sizeof *st->link, h);
    return store_fnv64(st->counters, sizeof *st->counters, h);
}

static int write_all(int fd, const void *data, size_t len)
{
    const uint8_t *p = data;
    while (len > 0) {
        ssize_t n = write(fd, p, len);
        if (n < 0) {
            if (errno == EINTR) { continue; }
            return -1;
        }
        p += n;
        len -= (size_t)n;
    }
    return 0;
}

int store_save(const char *path, const robot_state_t *st, const robot_identity_t *id, char *err, size_t err_size)
{
    store_header_t h;
    memset(&h, 0, sizeof h);
    memcpy(h.magic, STORE_MAGIC, sizeof h.magic);
    h.version = STORE_VERSION;
    h.map_hash = APQ_MAP_HASH;
    h.agent_size = (uint32_t)sizeof *st->agent;
    h.link_size = (uint32_t)sizeof *st->link;
    h.counters_size = (uint32_t)sizeof *st->counters;
    h.robot_id = id->robot_id;
    h.store_kind = APQ_STORE_KIND;
    h.store_capacity = APQ_STORE_CAPACITY;
    h.q_bits = APQ_Q_BITS;
    h.seed = id->seed;
    h.payload_fnv = payload_fnv(st);
    h.header_fnv = store_fnv64(&h, offsetof(store_header_t, header_fnv), FNV64_INIT);

    char tmp[1100];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) {
        snprintf(err, err_size, "cannot create %s: %s", tmp, strerror(errno));
        return STORE_ERR_IO;
    }
    int bad = write_all(fd, &h, sizeof h) || write_all(fd, st->agent, sizeof *st->agent) ||
              write_all(fd, st->link, sizeof *st->link) || write_all(fd, st->counters, sizeof *st->counters) ||
              fsync(fd) != 0;
    bad |= close(fd) != 0;
    if (bad || rename(tmp, path) != 0) {
        snprintf(err, err_size, "cannot write %s: %s", path, strerror(errno));
        unlink(tmp);
        return STORE_ERR_IO;
    }
    /* Make the rename itself durable. */
    char dir[1100];
    snprintf(dir, sizeof dir, "%s", path);
    int dfd = open(dirname(dir), O_RDONLY);
    if (dfd >= 0) {
        fsync(dfd);
        close(dfd);
    }
    return STORE_OK;
}

int store_parse(const uint8_t *buf, size_t len, robot_state_t *st, const robot_identity_t *id, char *err,
                size_t err_size)
{
    store_header_t h;
    /* The magic and the version come first in every version's header: read
     * them before anything whose layout depends on the version. */
    const size_t head = offsetof(store_header_t, version) + sizeof h.version;
    if (len < head) {
        snprintf(err, err_size, "truncated: %zu bytes, shorter than the %zu-byte header", len, sizeof h);
        return STORE_ERR_FORMAT;
    }
    memset(&h, 0, sizeof h);
    memcpy(&h, buf, head);
    if (memcmp(h.magic, STORE_MAGIC, sizeof h.magic) != 0) {
        snprintf(err, err_size, "not an APQ checkpoint (bad magic)");
        return STORE_ERR_FORMAT;
    }
    if (h.version != STORE_VERSION) {
        snprintf(err, err_size, "format version %u, this robot reads version %u%s", h.version, STORE_VERSION,
                 h.version < STORE_VERSION ? " (written by an older build; it cannot be converted)" : "");
        return STORE_ERR_MISMATCH;
    }
    if (len < sizeof h) {
        snprintf(err, err_size, "truncated: %zu bytes, shorter than the %zu-byte header", len, sizeof h);
        return STORE_ERR_FORMAT;
    }
    memcpy(&h, buf, sizeof h);
    if (h.header_fnv != store_fnv64(&h, offsetof(store_header_t, header_fnv), FNV64_INIT)) {
        snprintf(err, err_size, "header checksum mismatch (corrupt file)");
        return STORE_ERR_FORMAT;
    }
    if (h.store_kind != APQ_STORE_KIND || h.store_capacity != APQ_STORE_CAPACITY) {
        char theirs[64], ours[64];
        snprintf(theirs, sizeof theirs, h.store_kind == APQ_STORE_SPARSE ? "the sparse Q store with %u slots"
                 : h.store_kind == APQ_STORE_DENSE ? "the dense Q store (%u states)" : "an unknown Q store (%u)",
                 h.store_capacity);
        snprintf(ours, sizeof ours, APQ_STORE_KIND == APQ_STORE_SPARSE ? "the sparse Q store with %u slots"
                 : "the dense Q store (%u states)", (unsigned)APQ_STORE_CAPACITY);
        snprintf(err, err_size, "written by a robot with %s; this robot has %s (QSTORE=%s): resume with the "
                                "build that wrote it", theirs, ours,
                 APQ_STORE_KIND == APQ_STORE_SPARSE ? "sparse" : "dense");
        return STORE_ERR_MISMATCH;
    }
    if (h.q_bits != APQ_Q_BITS) {
        snprintf(err, err_size, "written by a robot with %u-bit Q values; this robot has %d-bit ones", h.q_bits,
                 APQ_Q_BITS);
        return STORE_ERR_MISMATCH;
    }
    if (h.map_hash != APQ_MAP_HASH || h.agent_size != sizeof *st->agent || h.link_size != sizeof *st->link ||
        h.counters_size != sizeof *st->counters) {
        snprintf(err, err_size, "written by a robot built for another map or build (map hash 0x%08x, state %u bytes; "
                                "this robot: 0x%08x, %zu bytes)",
                 h.map_hash, h.agent_size, (unsigned)APQ_MAP_HASH, sizeof *st->agent);
        return STORE_ERR_MISMATCH;
    }
    size_t want = sizeof h + h.agent_size + h.link_size + h.counters_size;
    if (len != want) {
        snprintf(err, err_size, "%s: %zu bytes, expected %zu", len < want ? "truncated" : "trailing bytes", len, want);
        return STORE_ERR_FORMAT;
    }
    if (h.robot_id != id->robot_id || h.seed != id->seed) {
        snprintf(err, err_size, "belongs to robot %u with seed %llu, not robot %u with seed %llu", h.robot_id,
                 (unsigned long long)h.seed, id->robot_id, (unsigned long long)id->seed);
        return STORE_ERR_MISMATCH;
    }
    /* Check the payload before touching the caller's state. */
    const uint8_t *p = buf + sizeof h;
    uint64_t f = store_fnv64(p, h.agent_size + h.link_size + h.counters_size, FNV64_INIT);
    if (f != h.payload_fnv) {
        snprintf(err, err_size, "payload checksum mismatch (corrupt file)");
        return STORE_ERR_FORMAT;
    }
    apq_params_t ap;
    memcpy(&ap, (const uint8_t *)p + offsetof(apq_agent_t, params), sizeof ap);
    const apq_params_t *want_p = &id->params;
    if (ap.alpha0 != want_p->alpha0 || ap.alpha_decay_trials != want_p->alpha_decay_trials ||
        ap.epsilon0 != want_p->epsilon0 || ap.epsilon_decay_trials != want_p->epsilon_decay_trials ||
        ap.sample_len != want_p->sample_len || ap.informed != want_p->informed) {
        snprintf(err, err_size, "saved with other learning parameters than this command line's");
        return STORE_ERR_MISMATCH;
    }
    /* The learning state itself must be one this core can run on (history
     * lengths, sparse keys where their probes find them): check an aligned
     * copy before anything reaches the caller. */
    apq_agent_t *check = malloc(sizeof *check); /* host side; the firmware core stays heap-free */
    if (!check) {
        snprintf(err, err_size, "out of memory");
        return STORE_ERR_IO;
    }
    memcpy(check, p, h.agent_size);
    int bad_state = apq_state_check(check) != APQ_OK;
    free(check);
    if (bad_state) {
        snprintf(err, err_size, "inconsistent learning state (corrupt file)");
        return STORE_ERR_FORMAT;
    }
    memcpy(st->agent, p, h.agent_size);
    memcpy(st->link, p + h.agent_size, h.link_size);
    memcpy(st->counters, p + h.agent_size + h.link_size, h.counters_size);
    return STORE_OK;
}

int store_load(const char *path, robot_state_t *st, const robot_identity_t *id, char *err, size_t err_size)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        snprintf(err, err_size, "cannot open %s: %s", path, strerror(errno));
        return errno == ENOENT ? STORE_ERR_MISSING : STORE_ERR_IO;
    }
    size_t cap = sizeof(store_header_t) + sizeof *st->agent + sizeof *st->link + sizeof *st->counters + 1;
    uint8_t *buf = malloc(cap); /* host-side staging buffer; the firmware core stays heap-free */
    if (!buf) {
        fclose(f);
        snprintf(err, err_size, "out of memory");
        return STORE_ERR_IO;
    }
    size_t n = fread(buf, 1, cap, f);
    int bad = ferror(f);
    fclose(f);
    int rc;
    if (bad) {
        snprintf(err, err_size, "read error on %s", path);
        rc = STORE_ERR_IO;
    } else {
        char why[300];
        rc = store_parse(buf, n, st, id, why, sizeof why);
        if (rc != STORE_OK) { snprintf(err, err_size, "%s: %s", path, why); }
    }
    free(buf);
    return rc;
}

static void put32(uint8_t *p, uint32_t v) { for (int i = 0; i < 4; i++) { p[i] = (uint8_t)(v >> (8 * i)); } }
static uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

_Static_assert(APQ_NUM_ROBOTS != 2 || STORE_JOURNAL_ENTRY == 36, "a two-robot journal entry as it always was");

void store_journal_encode(uint8_t out[STORE_JOURNAL_ENTRY], int64_t seq, const apq_obs_t *obs)
{
    memset(out, 0, STORE_JOURNAL_ENTRY);
    put32(out, JOURNAL_MAGIC);
    put32(out + 4, (uint32_t)((uint64_t)seq & 0xFFFFFFFFu));
    put32(out + 8, (uint32_t)((uint64_t)seq >> 32));
    put32(out + 12, obs->trial);
    out[16] = obs->mode;
    out[17] = obs->flags;
    for (unsigned r = 0; r < APQ_NUM_ROBOTS; r++) {
        out[STORE_J_ACTION + r] = obs->last_action[r];
        out[STORE_J_POS + 2 * r] = (uint8_t)obs->pos[r];
        out[STORE_J_POS + 2 * r + 1] = (uint8_t)(obs->pos[r] >> 8);
        put32(out + STORE_J_REWARD + 4 * r, (uint32_t)obs->reward[r]);
    }
    put32(out + STORE_J_HASH, (uint32_t)store_fnv64(out, STORE_J_HASH, FNV64_INIT));
}

int store_journal_decode(const uint8_t in[STORE_JOURNAL_ENTRY], int64_t *seq, apq_obs_t *obs)
{
    if (get32(in) != JOURNAL_MAGIC || get32(in + STORE_J_HASH) != (uint32_t)store_fnv64(in, STORE_J_HASH, FNV64_INIT)) {
        return 0;
    }
    *seq = (int64_t)((uint64_t)get32(in + 4) | (uint64_t)get32(in + 8) << 32);
    memset(obs, 0, sizeof *obs);
    obs->trial = get32(in + 12);
    obs->mode = in[16];
    obs->flags = in[17];
    for (unsigned r = 0; r < APQ_NUM_ROBOTS; r++) {
        obs->last_action[r] = in[STORE_J_ACTION + r];
        obs->pos[r] = (uint16_t)(in[STORE_J_POS + 2 * r] | in[STORE_J_POS + 2 * r + 1] << 8);
        obs->reward[r] = (int32_t)get32(in + STORE_J_REWARD + 4 * r);
    }
    return 1;
}
