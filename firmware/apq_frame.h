/* apq_frame.h - byte-stream framing for a serial link: COBS + CRC-16.
 *
 * A frame on the wire is
 *     0x00  COBS(payload || crc_lo || crc_hi)  0x00
 * COBS (Cheshire & Baker, consistent overhead byte stuffing) removes every
 * zero byte from the encoded part, so 0x00 only ever delimits frames and a
 * receiver re-synchronises at the next zero after any damage. The leading
 * zero ends whatever garbage preceded the frame, so line noise costs at most
 * the frame it touches. The CRC is CRC-16/IBM-3740 (often called
 * CRC-16/CCITT-FALSE): polynomial 0x1021, initial value 0xFFFF, no input or
 * output reflection, no final XOR; check value ("123456789") 0x29B1. It is
 * taken over the payload and appended little-endian. It detects every error
 * burst of up to 16 bits, so any single damaged byte.
 *
 * Transport-free, no heap, no floating point: the same code runs in the
 * firmware image (firmware/arm/port_uart.c) and in the host bridge
 * (firmware/host/bridge_main.c). The decoder takes one byte at a time and
 * holds at most one encoded frame; a bad frame is dropped and counted.
 *
 * A decoder starts unsynchronised: it cannot know whether the line was
 * already mid-frame when it began to listen (a UART switched on while the
 * other end was sending), so it discards and counts the bytes before the
 * first delimiter instead of taking them for a damaged frame. Every frame
 * starts with a delimiter, so the first whole frame is never lost. */
#ifndef APQ_FRAME_H
#define APQ_FRAME_H

#include <stddef.h>
#include <stdint.h>

/* Largest payload a frame carries: the biggest message, the REPORT (147
 * bytes), with its 24-byte signature trailer (apq_wire.h, apq_sig.h). */
#define APQ_FRAME_MAX_PAYLOAD 172
/* COBS adds one byte per started 254 bytes; +2 CRC bytes. */
#define APQ_FRAME_MAX_COBS (APQ_FRAME_MAX_PAYLOAD + 2 + (APQ_FRAME_MAX_PAYLOAD + 2) / 254 + 1)
/* A whole frame with both delimiters: the size of a transmit buffer. */
#define APQ_FRAME_MAX_WIRE (APQ_FRAME_MAX_COBS + 2)

/* CRC-16/IBM-3740 of data (see above); crc16_update continues a running CRC. */
#define APQ_CRC16_INIT 0xFFFFu
uint16_t apq_crc16_update(uint16_t crc, uint8_t byte);
uint16_t apq_crc16(const uint8_t *data, size_t len);

/* COBS of in[0..len) into out (no delimiter). Returns the encoded length,
 * or 0 when it would not fit in cap bytes. */
size_t apq_cobs_encode(const uint8_t *in, size_t len, uint8_t *out, size_t cap);
/* Inverse of apq_cobs_encode; in and out may be the same buffer (decoding
 * in place is safe: the output never overtakes the input). Returns the
 * decoded length, or -1 for input that no encoder produces (a zero byte, or
 * a block running past the end: a truncated frame). */
int apq_cobs_decode(const uint8_t *in, size_t len, uint8_t *out);

/* A whole frame (both delimiters) for payload[0..len) into out. Returns the
 * bytes to send, or 0 when len is 0 or above APQ_FRAME_MAX_PAYLOAD or the
 * frame does not fit in cap (APQ_FRAME_MAX_WIRE always fits). */
size_t apq_frame_encode(const uint8_t *payload, size_t len, uint8_t *out, size_t cap);

/* Frames seen and dropped by a decoder. An empty frame (two zeros in a row,
 * which every frame's leading delimiter makes) is idle line, not an error. */
typedef struct {
    uint32_t ok;        /* frames delivered */
    uint32_t bad_crc;   /* decoded but the CRC did not match */
    uint32_t bad_cobs;  /* not valid COBS: truncated or damaged */
    uint32_t runt;      /* fewer than 3 decoded bytes: no room for payload and CRC */
    uint32_t oversize;  /* longer than the largest frame: discarded up to the next zero */
    uint32_t unsynced;  /* bytes before the first delimiter: the tail of a frame sent before we listened */
} apq_frame_stats_t;

typedef struct {
    uint8_t buf[APQ_FRAME_MAX_COBS];
    uint16_t len;
    uint8_t overflow; /* this frame outgrew buf: drop up to the delimiter */
    uint8_t synced;   /* a delimiter has been seen since init */
    apq_frame_stats_t stats;
} apq_frame_dec_t;

void apq_frame_dec_init(apq_frame_dec_t *dec);
/* Feed one received byte. When it completes a good frame, returns the
 * payload length (1..APQ_FRAME_MAX_PAYLOAD) and sets *payload to it (valid
 * until the next call); otherwise returns 0. */
size_t apq_frame_dec_push(apq_frame_dec_t *dec, uint8_t byte, const uint8_t **payload);
/* Dropped frames of every kind (not the unsynced bytes: they are no frame). */
uint32_t apq_frame_dropped(const apq_frame_stats_t *s);

#endif
