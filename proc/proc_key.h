/* proc_key.h - a process's run key and its signed messages (issue 18).
 *
 * The run's key comes from --key-file: exactly 32 bytes, or 64 hex digits
 * with an optional trailing newline, in a regular file no one but its owner
 * may read or write (mode & 077 == 0, as ssh wants of a private key). The
 * key is never printed or logged: the messages name the file and what is
 * wrong with it, never its content. Without --key-file a process must be
 * given --insecure (it then signs nothing and checks nothing); with both,
 * it signs what it sends and accepts unsigned messages besides valid signed
 * ones (bad MACs, unknown senders and replays are still dropped).
 *
 * proc_sig_t is what a process holds: its signer (firmware/apq_sig.h, the
 * counter based on the wall clock in microseconds, so a restarted process
 * continues above its last run's counters) and its receiver's counts. */
#ifndef PROC_KEY_H
#define PROC_KEY_H

#include <stddef.h>
#include <stdint.h>

#include "apq_sig.h"
#include "proc_params.h"

typedef struct {
    int keyed;        /* --key-file: sign and verify */
    int insecure;     /* --insecure: accept unsigned messages */
    apq_sig_tx_t tx;  /* the signer (its key is the run's) */
    apq_sig_rx_t rx;  /* per-sender last counters and the drop counts */
} proc_sig_t;

/* Read the key file `path` into *key. 0, or -1 with the reason in `why`
 * (the path and what is wrong: missing, unreadable, not a regular file,
 * its mode, its size or content; never the key). */
int proc_key_load(const char *path, apq_sig_key_t *key, char *why, size_t size);

/* The key options of a parsed command line (--key-file, --insecure) into
 * *out, signer and receiver not started. 0, or 2 (the exit code) after a
 * message on stderr naming `prog`: an unusable key file, or neither option. */
int proc_sig_from_options(const proc_values_t *v, const char *prog, proc_sig_t *out);

/* Start the signer as `sender` (APQ_SIG_SENDER_*), its counter from now's
 * CLOCK_REALTIME in microseconds, and an empty receiver. */
void proc_sig_start(proc_sig_t *s, uint8_t sender);

/* Sign the `len` bytes of buf (capacity cap) in place: the signed length;
 * len unchanged without a key; 0 when the trailer does not fit. */
size_t proc_sig_sign(proc_sig_t *s, const char *channel, uint8_t *buf, size_t len, size_t cap);

/* A received message: 1 to take it, 0 to drop it (counted in s->rx).
 * Keyed: apq_sig_accept with the `allowed` senders; an unsigned message is
 * taken under --insecure (still counted as unsigned). Without a key every
 * message is taken, unchecked and uncounted. *verdict: the verdict
 * (APQ_SIG_OK without a key). */
int proc_sig_accept(proc_sig_t *s, uint16_t allowed, const char *channel, const uint8_t *data, size_t len,
                    apq_sig_verdict_t *verdict);

#endif
