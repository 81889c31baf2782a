/* apq_frame.c - COBS frames with a CRC-16 (see apq_frame.h). */
#include "apq_frame.h"

uint16_t apq_crc16_update(uint16_t crc, uint8_t byte)
{
    /* MSB first, no reflection: shift the byte in at the top. Bitwise
     * rather than a table: 8 shifts a byte cost nothing at 115200 baud,
     * and the image keeps its flash for the ROM heuristic. */
    crc = (uint16_t)(crc ^ ((uint16_t)byte << 8));
    for (int i = 0; i < 8; i++) {
        crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
    }
    return crc;
}

uint16_t apq_crc16(const uint8_t *data, size_t len)
{
    uint16_t crc = APQ_CRC16_INIT;
    for (size_t i = 0; i < len; i++) { crc = apq_crc16_update(crc, data[i]); }
    return crc;
}

size_t apq_cobs_encode(const uint8_t *in, size_t len, uint8_t *out, size_t cap)
{
    /* Each block is a code byte (1 + the non-zero bytes that follow) and
     * those bytes; a block shorter than 255 stands for a zero after it.
     * The data is taken to end in a virtual zero, which is not sent; a full
     * block (code 0xFF, no zero) that ends the data needs no block after it. */
    if (cap == 0) { return 0; }
    size_t code_at = 0, o = 1;
    uint8_t code = 1;
    for (size_t i = 0; i < len; i++) {
        if (in[i] != 0) {
            if (o >= cap) { return 0; }
            out[o++] = in[i];
            code++;
        }
        if (in[i] == 0 || (code == 0xFF && i + 1 < len)) {
            if (o >= cap) { return 0; }
            out[code_at] = code;
            code_at = o++;
            code = 1;
        }
    }
    out[code_at] = code;
    return o;
}

int apq_cobs_decode(const uint8_t *in, size_t len, uint8_t *out)
{
    size_t i = 0, o = 0;
    while (i < len) {
        uint8_t code = in[i++];
        if (code == 0) { return -1; }
        size_t run = (size_t)code - 1;
        if (run > len - i) { return -1; } /* the block runs past the end */
        for (size_t k = 0; k < run; k++) {
            if (in[i] == 0) { return -1; }
            out[o++] = in[i++];
        }
        if (code != 0xFF && i < len) { out[o++] = 0; }
    }
    return (int)o;
}

size_t apq_frame_encode(const uint8_t *payload, size_t len, uint8_t *out, size_t cap)
{
    if (len == 0 || len > APQ_FRAME_MAX_PAYLOAD || cap < 3) { return 0; }
    uint8_t raw[APQ_FRAME_MAX_PAYLOAD + 2];
    for (size_t i = 0; i < len; i++) { raw[i] = payload[i]; }
    uint16_t crc = apq_crc16(payload, len);
    raw[len] = (uint8_t)(crc & 0xFFu);
    raw[len + 1] = (uint8_t)(crc >> 8);
    out[0] = 0;
    size_t n = apq_cobs_encode(raw, len + 2, out + 1, cap - 2);
    if (n == 0) { return 0; }
    out[n + 1] = 0;
    return n + 2;
}

void apq_frame_dec_init(apq_frame_dec_t *dec)
{
    dec->len = 0;
    dec->overflow = 0;
    dec->synced = 0;
    dec->stats = (apq_frame_stats_t){0};
}

static size_t frame_end(apq_frame_dec_t *dec, const uint8_t **payload)
{
    size_t len = dec->len;
    int overflow = dec->overflow;
    dec->len = 0;
    dec->overflow = 0;
    if (overflow) {
        dec->stats.oversize++;
        return 0;
    }
    if (len == 0) { return 0; } /* idle: a delimiter after a delimiter */
    int n = apq_cobs_decode(dec->buf, len, dec->buf);
    if (n < 0) {
        dec->stats.bad_cobs++;
        return 0;
    }
    if (n < 3) {
        dec->stats.runt++;
        return 0;
    }
    size_t plen = (size_t)n - 2;
    uint16_t got = (uint16_t)(dec->buf[plen] | (dec->buf[plen + 1] << 8));
    if (apq_crc16(dec->buf, plen) != got) {
        dec->stats.bad_crc++;
        return 0;
    }
    dec->stats.ok++;
    *payload = dec->buf;
    return plen;
}

size_t apq_frame_dec_push(apq_frame_dec_t *dec, uint8_t byte, const uint8_t **payload)
{
    if (!dec->synced) {
        /* Until the first delimiter the bytes may be the tail of a frame
         * that began before we listened: count them, keep none. */
        if (byte == 0) {
            dec->synced = 1;
        } else {
            dec->stats.unsynced++;
        }
        return 0;
    }
    if (byte == 0) { return frame_end(dec, payload); }
    if (dec->overflow) { return 0; }
    if (dec->len >= sizeof dec->buf) {
        dec->overflow = 1;
        return 0;
    }
    dec->buf[dec->len++] = byte;
    return 0;
}

uint32_t apq_frame_dropped(const apq_frame_stats_t *s)
{
    return s->bad_crc + s->bad_cobs + s->runt + s->oversize;
}
