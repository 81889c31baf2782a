/* sim_json.h - a small streaming JSON writer into a caller's buffer.
 *
 * For the run records of summary.json (sim_summary.c): no heap, no
 * recursion, commas and escaping handled here so that no caller builds JSON
 * with printf. Strings are escaped per RFC 8259; bytes that are not valid
 * UTF-8 (a map file may be named anything) become U+FFFD. Doubles are
 * written with 17 significant digits, so they read back as the same double;
 * NaN and infinities, which JSON cannot hold, are written as null. When the
 * buffer is too small the writer stops and sim_json_finish says so. */
#ifndef SIM_JSON_H
#define SIM_JSON_H

#include <stddef.h>
#include <stdint.h>

#define SIM_JSON_MAX_DEPTH 8

typedef struct {
    char *buf;
    size_t size;
    size_t len;
    int depth;
    uint8_t has_items[SIM_JSON_MAX_DEPTH]; /* per open container: an item was written */
    uint8_t after_key;                     /* the next value follows a key: no comma */
    uint8_t failed;                        /* overflow or misuse */
} sim_json_t;

void sim_json_init(sim_json_t *j, char *buf, size_t size);
void sim_json_begin_object(sim_json_t *j);
void sim_json_end_object(sim_json_t *j);
void sim_json_begin_array(sim_json_t *j);
void sim_json_end_array(sim_json_t *j);
void sim_json_key(sim_json_t *j, const char *key);
void sim_json_string(sim_json_t *j, const char *s);
/* A string, or null when s is NULL or empty. */
void sim_json_string_or_null(sim_json_t *j, const char *s);
void sim_json_int(sim_json_t *j, int64_t v);
void sim_json_uint(sim_json_t *j, uint64_t v);
void sim_json_double(sim_json_t *j, double v);
void sim_json_bool(sim_json_t *j, int v);
void sim_json_null(sim_json_t *j);
/* Length of the text (NUL-terminated in buf), or -1 when it did not fit or
 * containers were left open. */
int sim_json_finish(sim_json_t *j);

#endif
