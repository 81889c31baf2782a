/* apq_blake2s.c - BLAKE2s as RFC 7693 specifies it (sections 2 and 3). */
#include "apq_blake2s.h"

#include <string.h>

/* The SHA-256 initial values (RFC 7693 section 2.6). */
static const uint32_t blake2s_iv[8] = {0x6A09E667u, 0xBB67AE85u, 0x3C6EF372u, 0xA54FF53Au,
                                       0x510E527Fu, 0x9B05688Cu, 0x1F83D9ABu, 0x5BE0CD19u};

/* The message word permutations of the ten rounds (section 2.7). */
static const uint8_t blake2s_sigma[10][16] = {
    {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15}, {14, 10, 4, 8, 9, 15, 13, 6, 1, 12, 0, 2, 11, 7, 5, 3},
    {11, 8, 12, 0, 5, 2, 15, 13, 10, 14, 3, 6, 7, 1, 9, 4}, {7, 9, 3, 1, 13, 12, 11, 14, 2, 6, 5, 10, 4, 0, 15, 8},
    {9, 0, 5, 7, 2, 4, 10, 15, 14, 1, 11, 12, 6, 8, 3, 13}, {2, 12, 6, 10, 0, 11, 8, 3, 4, 13, 7, 5, 15, 14, 1, 9},
    {12, 5, 1, 15, 14, 13, 4, 10, 0, 7, 6, 3, 9, 2, 8, 11}, {13, 11, 7, 14, 12, 1, 3, 9, 5, 0, 15, 4, 8, 6, 2, 10},
    {6, 15, 14, 9, 11, 3, 0, 8, 12, 2, 13, 7, 1, 4, 10, 5}, {10, 2, 8, 4, 7, 6, 1, 5, 15, 11, 9, 14, 3, 12, 13, 0},
};

static inline uint32_t rotr32(uint32_t x, unsigned n)
{
    return (x >> n) | (x << (32u - n));
}

static inline uint32_t load32_le(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

/* The mixing function G (section 3.1), rotations 16, 12, 8, 7. */
#define BLAKE2S_G(a, b, c, d, x, y)                                                                              \
    do {                                                                                                         \
        v[a] = v[a] + v[b] + (x);                                                                                \
        v[d] = rotr32(v[d] ^ v[a], 16);                                                                          \
        v[c] = v[c] + v[d];                                                                                      \
        v[b] = rotr32(v[b] ^ v[c], 12);                                                                          \
        v[a] = v[a] + v[b] + (y);                                                                                \
        v[d] = rotr32(v[d] ^ v[a], 8);                                                                           \
        v[c] = v[c] + v[d];                                                                                      \
        v[b] = rotr32(v[b] ^ v[c], 7);                                                                           \
    } while (0)

/* The compression function F (section 3.2) over s->buf. */
static void blake2s_compress(apq_blake2s_t *s, int last)
{
    uint32_t m[16], v[16];
    for (int i = 0; i < 16; i++) { m[i] = load32_le(s->buf + 4 * i); }
    for (int i = 0; i < 8; i++) {
        v[i] = s->h[i];
        v[i + 8] = blake2s_iv[i];
    }
    v[12] ^= s->t[0];
    v[13] ^= s->t[1];
    if (last) { v[14] = ~v[14]; }
    for (int r = 0; r < 10; r++) {
        const uint8_t *z = blake2s_sigma[r];
        BLAKE2S_G(0, 4, 8, 12, m[z[0]], m[z[1]]);
        BLAKE2S_G(1, 5, 9, 13, m[z[2]], m[z[3]]);
        BLAKE2S_G(2, 6, 10, 14, m[z[4]], m[z[5]]);
        BLAKE2S_G(3, 7, 11, 15, m[z[6]], m[z[7]]);
        BLAKE2S_G(0, 5, 10, 15, m[z[8]], m[z[9]]);
        BLAKE2S_G(1, 6, 11, 12, m[z[10]], m[z[11]]);
        BLAKE2S_G(2, 7, 8, 13, m[z[12]], m[z[13]]);
        BLAKE2S_G(3, 4, 9, 14, m[z[14]], m[z[15]]);
    }
    for (int i = 0; i < 8; i++) { s->h[i] ^= v[i] ^ v[i + 8]; }
}

static void blake2s_count(apq_blake2s_t *s, uint32_t bytes)
{
    s->t[0] += bytes;
    if (s->t[0] < bytes) { s->t[1]++; }
}

int apq_blake2s_init(apq_blake2s_t *s, size_t out_len, const void *key, size_t key_len)
{
    if (out_len < 1 || out_len > APQ_BLAKE2S_MAX_OUT_BYTES || key_len > APQ_BLAKE2S_MAX_KEY_BYTES) { return -1; }
    memset(s, 0, sizeof *s);
    memcpy(s->h, blake2s_iv, sizeof s->h);
    /* Parameter block word 0: digest length, key length, fanout 1, depth 1. */
    s->h[0] ^= 0x01010000u ^ ((uint32_t)key_len << 8) ^ (uint32_t)out_len;
    s->out_len = (uint8_t)out_len;
    if (key_len > 0) {
        /* The key, zero-padded, is the first block (section 3.3). */
        apq_blake2s_update(s, key, key_len);
        s->buf_len = APQ_BLAKE2S_BLOCK_BYTES;
    }
    return 0;
}

void apq_blake2s_update(apq_blake2s_t *s, const void *in, size_t len)
{
    const uint8_t *p = in;
    while (len > 0) {
        /* A full block is compressed only once more input follows: the last
         * block must be compressed by final, flagged as the last. */
        if (s->buf_len == APQ_BLAKE2S_BLOCK_BYTES) {
            blake2s_count(s, APQ_BLAKE2S_BLOCK_BYTES);
            blake2s_compress(s, 0);
            s->buf_len = 0;
        }
        size_t take = APQ_BLAKE2S_BLOCK_BYTES - s->buf_len;
        if (take > len) { take = len; }
        memcpy(s->buf + s->buf_len, p, take);
        s->buf_len = (uint8_t)(s->buf_len + take);
        p += take;
        len -= take;
    }
}

void apq_blake2s_final(apq_blake2s_t *s, void *out)
{
    blake2s_count(s, s->buf_len);
    memset(s->buf + s->buf_len, 0, APQ_BLAKE2S_BLOCK_BYTES - s->buf_len);
    blake2s_compress(s, 1);
    uint8_t *o = out;
    for (unsigned i = 0; i < s->out_len; i++) { o[i] = (uint8_t)(s->h[i / 4] >> (8 * (i % 4))); }
}
