/* sim_json.c - the streaming JSON writer. */
#include "sim_json.h"

#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

void sim_json_init(sim_json_t *j, char *buf, size_t size)
{
    memset(j, 0, sizeof *j);
    j->buf = buf;
    j->size = size;
    if (size == 0) { j->failed = 1; } else { buf[0] = '\0'; }
}

static void put(sim_json_t *j, const char *text, size_t n)
{
    if (j->failed) { return; }
    if (j->len + n + 1 > j->size) {
        j->failed = 1;
        return;
    }
    memcpy(j->buf + j->len, text, n);
    j->len += n;
    j->buf[j->len] = '\0';
}

static void putf(sim_json_t *j, const char *fmt, ...)
{
    char tmp[64];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(tmp, sizeof tmp, fmt, ap);
    va_end(ap);
    if (n < 0 || (size_t)n >= sizeof tmp) {
        j->failed = 1;
        return;
    }
    put(j, tmp, (size_t)n);
}

/* Before any value: the comma that separates it from the previous item. */
static void value_start(sim_json_t *j)
{
    if (j->after_key) {
        j->after_key = 0;
        return;
    }
    if (j->depth > 0) {
        if (j->has_items[j->depth - 1]) { put(j, ", ", 2); }
        j->has_items[j->depth - 1] = 1;
    }
}

static void open_container(sim_json_t *j, char c)
{
    value_start(j);
    if (j->depth >= SIM_JSON_MAX_DEPTH) {
        j->failed = 1;
        return;
    }
    put(j, &c, 1);
    j->has_items[j->depth++] = 0;
}

static void close_container(sim_json_t *j, char c)
{
    if (j->depth == 0 || j->after_key) {
        j->failed = 1;
        return;
    }
    j->depth--;
    put(j, &c, 1);
}

void sim_json_begin_object(sim_json_t *j) { open_container(j, '{'); }
void sim_json_end_object(sim_json_t *j) { close_container(j, '}'); }
void sim_json_begin_array(sim_json_t *j) { open_container(j, '['); }
void sim_json_end_array(sim_json_t *j) { close_container(j, ']'); }

/* Length of the valid UTF-8 sequence at s (1..4), or 0 when it is not one. */
static size_t utf8_sequence(const unsigned char *s)
{
    unsigned char c = s[0];
    size_t n;
    uint32_t cp;
    if (c < 0x80) { return 1; }
    if (c >= 0xC2 && c <= 0xDF) { n = 2; cp = c & 0x1Fu; }
    else if (c >= 0xE0 && c <= 0xEF) { n = 3; cp = c & 0x0Fu; }
    else if (c >= 0xF0 && c <= 0xF4) { n = 4; cp = c & 0x07u; }
    else { return 0; }
    for (size_t k = 1; k < n; k++) {
        if ((s[k] & 0xC0u) != 0x80u) { return 0; }
        cp = (cp << 6) | (s[k] & 0x3Fu);
    }
    /* Overlong forms, surrogates and code points past U+10FFFF are not UTF-8. */
    if ((n == 3 && cp < 0x800) || (n == 4 && (cp < 0x10000 || cp > 0x10FFFF)) || (cp >= 0xD800 && cp <= 0xDFFF)) {
        return 0;
    }
    return n;
}

static void escaped(sim_json_t *j, const char *text)
{
    const unsigned char *s = (const unsigned char *)text;
    put(j, "\"", 1);
    while (*s) {
        unsigned char c = *s;
        if (c == '"' || c == '\\') {
            char e[2] = {'\\', (char)c};
            put(j, e, 2);
            s++;
        } else if (c < 0x20) {
            putf(j, "\\u%04x", c);
            s++;
        } else {
            size_t n = utf8_sequence(s);
            if (n == 0) {
                put(j, "\\ufffd", 6);
                s++;
            } else {
                put(j, (const char *)s, n);
                s += n;
            }
        }
    }
    put(j, "\"", 1);
}

void sim_json_key(sim_json_t *j, const char *key)
{
    if (j->depth == 0 || j->after_key) {
        j->failed = 1;
        return;
    }
    value_start(j);
    escaped(j, key);
    put(j, ": ", 2);
    j->after_key = 1;
}

void sim_json_string(sim_json_t *j, const char *s)
{
    value_start(j);
    escaped(j, s ? s : "");
}

void sim_json_string_or_null(sim_json_t *j, const char *s)
{
    if (s == NULL || s[0] == '\0') {
        sim_json_null(j);
    } else {
        sim_json_string(j, s);
    }
}

void sim_json_int(sim_json_t *j, int64_t v)
{
    value_start(j);
    putf(j, "%" PRId64, v);
}

void sim_json_uint(sim_json_t *j, uint64_t v)
{
    value_start(j);
    putf(j, "%" PRIu64, v);
}

void sim_json_double(sim_json_t *j, double v)
{
    value_start(j);
    if (!isfinite(v)) {
        put(j, "null", 4);
        return;
    }
    char tmp[40];
    int n = snprintf(tmp, sizeof tmp, "%.17g", v);
    if (n < 0 || (size_t)n >= sizeof tmp) {
        j->failed = 1;
        return;
    }
    /* "%.17g" of an integral value has no point: keep it a JSON float-looking number. */
    if (strpbrk(tmp, ".eEn") == NULL && (size_t)n + 2 < sizeof tmp) {
        memcpy(tmp + n, ".0", 3);
        n += 2;
    }
    put(j, tmp, (size_t)n);
}

void sim_json_bool(sim_json_t *j, int v)
{
    value_start(j);
    if (v) { put(j, "true", 4); } else { put(j, "false", 5); }
}

void sim_json_null(sim_json_t *j)
{
    value_start(j);
    put(j, "null", 4);
}

int sim_json_finish(sim_json_t *j)
{
    if (j->failed || j->depth != 0 || j->after_key || j->len > (size_t)INT32_MAX) { return -1; }
    return (int)j->len;
}
