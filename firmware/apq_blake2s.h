/* apq_blake2s.h - BLAKE2s (RFC 7693), keyed, any digest length 1..32 bytes.
 * The MAC of signed messages (apq_sig.h) on the host and on the Cortex-M4:
 * 32-bit words only, no heap, no tables but the RFC's permutations, about
 * 1 KiB of code. Written from RFC 7693; tests/unit/test_sig.c checks it
 * against the RFC's and the reference KAT's vectors, tests/python/test_facts.py
 * against Python's hashlib.blake2s on random keys, lengths and messages.
 * BLAKE2s-64 (outlen 8) is its own function, not BLAKE2s-256 truncated: the
 * digest length is in the parameter block, as hashlib.blake2s(digest_size=8). */
#ifndef APQ_BLAKE2S_H
#define APQ_BLAKE2S_H

#include <stddef.h>
#include <stdint.h>

#define APQ_BLAKE2S_BLOCK_BYTES 64
#define APQ_BLAKE2S_MAX_OUT_BYTES 32
#define APQ_BLAKE2S_MAX_KEY_BYTES 32

typedef struct {
    uint32_t h[8];                            /* the chained state */
    uint32_t t[2];                            /* bytes compressed so far, 64-bit */
    uint8_t buf[APQ_BLAKE2S_BLOCK_BYTES];     /* the block not yet compressed */
    uint8_t buf_len;                          /* its bytes, 0..64 */
    uint8_t out_len;                          /* the digest's bytes, 1..32 */
} apq_blake2s_t;

/* 0, or -1 when out_len is not 1..32 or key_len not 0..32. */
int apq_blake2s_init(apq_blake2s_t *s, size_t out_len, const void *key, size_t key_len);
void apq_blake2s_update(apq_blake2s_t *s, const void *in, size_t len);
/* Writes out_len bytes; the state is spent (init again to reuse it). */
void apq_blake2s_final(apq_blake2s_t *s, void *out);

#endif
